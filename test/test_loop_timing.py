"""The loop's timing policies, driven by a controllable clock (no wall time, no busy machine).

- The simulator locked to the wall clock (:class:`~brachiation_sim.sim_loop.SimLoop`): late
  callbacks caught up in whole steps and counted, a backlog beyond ``catch_up_steps`` dropped and
  counted, the stand's stamps advancing with the wall.
- The controller's degraded mode (:mod:`brachiation_control.lateness`,
  :class:`~brachiation_control.controller_loop.ControllerLoop`): a late tick or an old estimate
  switches to the conservative law (the feedback scaled by ``degraded_gain``, reported as
  ``DEGRADED``), ``on_time_ticks`` on-time ticks
  bring the high-gain law back; and, closed with the plant, the conservative law holds the robot
  under an estimate delay that makes the high-gain law lose it.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from brachiation_common.parameter_specs import full_values
from brachiation_control.controller_loop import ControllerLoop, ControlMode
from brachiation_control.controller_settings import PARAMETER_SPECS, configs_from_values
from brachiation_control.lateness import LatenessMonitor
from brachiation_model.angles import wrap_angle
from brachiation_model.paper import SETPOINT_1
from brachiation_sim.sim_loop import SimLoop
from brachiation_sim.sim_settings import SimNodeSettings
from brachiation_sim.simulator import SimConfig, Simulator

TS = 0.001   # [s]


class FakeClock:
    """A steady clock the test advances."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _quiet(*_):
    pass


# --- the simulator locked to the wall clock -------------------------------------------------------
def _sim_loop(clock: FakeClock, **settings) -> SimLoop:
    sim = Simulator(SimConfig(time_mode='realtime'))
    return SimLoop(sim, SimNodeSettings(**settings), log=_quiet, monotonic=clock)


def test_the_plant_keeps_pace_with_the_wall_clock_through_late_callbacks():
    clock = FakeClock()
    loop = _sim_loop(clock, hold_until_first_command=False)
    loop.on_command([0.0, 0.0])
    assert loop.realtime_tick() and loop.sim.steps == 1     # the anchor: step 1
    for gap_ms, steps in ((1, 1), (1, 1), (5, 5), (0.4, 0), (0.6, 1), (1, 1)):
        clock.now += gap_ms * 1e-3
        before = loop.sim.steps
        assert loop.realtime_tick() == (steps > 0)
        assert loop.sim.steps - before == steps, f'after a {gap_ms} ms gap'
    elapsed = clock.now - 100.0
    assert loop.sim.steps == math.floor(elapsed / TS + 1e-6) + 1
    assert loop.late_steps == 4 and loop.dropped_steps == 0


def test_a_backlog_beyond_catch_up_steps_is_dropped_and_counted():
    clock = FakeClock()
    loop = _sim_loop(clock, hold_until_first_command=False, catch_up_steps=20)
    loop.on_command([0.0, 0.0])
    loop.realtime_tick()
    clock.now += 0.100    # a callback 100 ms late: 100 steps due, 20 taken
    loop.realtime_tick()
    assert loop.sim.steps == 21 and loop.late_steps == 19 and loop.dropped_steps == 80
    clock.now += TS       # re-anchored: one step per period again
    loop.realtime_tick()
    assert loop.sim.steps == 22 and loop.late_steps == 19


def test_one_step_per_callback_when_catch_up_is_one():
    clock = FakeClock()
    loop = _sim_loop(clock, hold_until_first_command=False, catch_up_steps=1)
    loop.on_command([0.0, 0.0])
    loop.realtime_tick()
    clock.now += 0.010
    loop.realtime_tick()
    assert loop.sim.steps == 2 and loop.late_steps == 0 and loop.dropped_steps == 9


def test_the_stand_stamps_advance_with_the_wall_clock():
    clock = FakeClock()
    loop = _sim_loop(clock)     # hold_until_first_command: held, time passes
    loop.realtime_tick()
    start = loop.stamp
    clock.now += 0.007
    assert loop.realtime_tick()
    assert loop.stamp - start == pytest.approx(0.007) and loop.sim.steps == 0


def test_the_catch_up_steps_integrate_with_the_held_torque():
    """Five steps caught up in one callback give the state of five steps on time."""
    clock_a, clock_b = FakeClock(), FakeClock()
    late, on_time = _sim_loop(clock_a, hold_until_first_command=False), \
        _sim_loop(clock_b, hold_until_first_command=False)
    for loop in (late, on_time):
        loop.on_command([3.0, -2.0])
        loop.realtime_tick()
    clock_a.now += 5 * TS
    late.realtime_tick()
    for _ in range(5):
        clock_b.now += TS
        on_time.realtime_tick()
    np.testing.assert_array_equal(late.sim.state, on_time.sim.state)


# --- the controller's degraded mode ---------------------------------------------------------------
def test_lateness_monitor_enters_at_once_and_leaves_after_on_time_ticks():
    monitor = LatenessMonitor(late_bound=0.010, on_time_ticks=3)
    t = 0.0
    assert not monitor.tick(t, t)
    t += 0.001
    assert not monitor.tick(t, t - 0.0005)
    t += 0.015                                 # a late tick
    assert monitor.tick(t, t - 0.0005)
    assert 'tick period 15.0 ms' in monitor.counts.last_reason
    for k in range(3):
        t += 0.001
        assert monitor.tick(t, t) == (k < 2)   # back after the third on-time tick
    t += 0.001
    assert monitor.tick(t, t - 0.012)         # an old estimate is late too
    assert 'estimate age 12.0 ms' in monitor.counts.last_reason
    assert monitor.counts.late_ticks == 2 and monitor.counts.degraded_entries == 2
    assert not LatenessMonitor(0.0, 3).tick(10.0, 0.0), 'late_bound 0: never degraded'


def _controller_loop(clock: FakeClock, **overrides) -> ControllerLoop:
    config, settings = configs_from_values(full_values(PARAMETER_SPECS, overrides))
    return ControllerLoop(config, settings, log=_quiet, monotonic=clock,
                          wall_clock=lambda: 0.0)


def test_a_late_tick_switches_to_the_conservative_law_and_back():
    clock = FakeClock()
    loop = _controller_loop(clock, on_time_ticks=5)
    theta = np.array(SETPOINT_1) + 0.01
    x = np.zeros(6)
    x[0::2] = theta
    stamp = 1.0

    def tick(gap: float):
        nonlocal stamp
        clock.now += gap
        stamp += gap
        loop.on_estimate(stamp, x)
        return loop.tick()

    assert tick(TS).mode is ControlMode.ACTIVE
    assert tick(TS).mode is ControlMode.ACTIVE
    late = tick(0.030)
    assert late.mode is ControlMode.DEGRADED and 'degraded' in late.message
    u_d = loop.controller.u_d   # the feedback of the same estimate, halved about u_d
    np.testing.assert_allclose(late.command, u_d + 0.5 * (late.output.u - u_d))
    assert np.all(np.abs(late.command) <= np.array(loop.config.torque_limits))
    modes = [tick(TS).mode for _ in range(6)]
    assert modes == [ControlMode.DEGRADED] * 4 + [ControlMode.ACTIVE] * 2
    assert loop.lateness.counts.degraded_entries == 1


def test_stale_rules_win_over_the_degraded_mode():
    clock = FakeClock()
    loop = _controller_loop(clock)
    x = np.zeros(6)
    x[0::2] = SETPOINT_1
    loop.on_estimate(1.0, x)
    loop.tick()
    clock.now += 0.060      # > estimate_timeout (50 ms): the last command held
    assert loop.tick().mode is ControlMode.HOLD


def _closed_loop_errors(late_bound: float, estimate_every: int, seconds: float
                        ) -> tuple[float, float]:
    """The plant at 1 kHz, the controller ticking at 1 kHz on time, but the estimates coming only
    every ``estimate_every`` ticks (a starved estimator: each fresh when it arrives, then acted
    on as it ages); (max wrapped angle error over the run, over its last 3 s) [rad]."""
    clock = FakeClock()
    loop = _controller_loop(clock, late_bound=late_bound)
    x0 = np.zeros(6)
    x0[0::2] = np.array(SETPOINT_1) + 0.1
    sim = Simulator(SimConfig(initial_state=tuple(x0)))
    worst = tail = 0.0
    ticks = int(seconds / TS)
    for k in range(ticks):
        if k % estimate_every == 0:
            loop.on_estimate(1.0 + sim.time, sim.state.copy())
        result = loop.tick()
        sim.set_command(result.command)
        sim.step()
        clock.now += TS
        error = wrap_angle(sim.state[0::2] - np.array(SETPOINT_1))
        worst = max(worst, float(np.max(np.abs(error))))
        if k >= ticks - int(3.0 / TS):
            tail = max(tail, float(np.max(np.abs(error))))
        if worst > 3.0:
            return worst, math.inf
    return worst, tail


@pytest.mark.slow
def test_the_conservative_law_holds_the_robot_where_the_high_gain_law_loses_it():
    """Measured (8 s runs): high-gain law held 30 ms old estimates, lost 40 ms; degraded
    (gain 0.5) held 40 ms (worst 0.20 rad: the 0.1 rad start; last 3 s: 2.2e-3 rad), lost 60 ms."""
    every = 40   # [ticks]: estimates up to 40 ms old, beyond the high-gain law's margin
    never_degraded, _ = _closed_loop_errors(late_bound=0.0, estimate_every=every, seconds=8.0)
    worst, tail = _closed_loop_errors(late_bound=0.010, estimate_every=every, seconds=8.0)
    assert never_degraded > 1.0, f'the high-gain law held 40 ms old estimates ({never_degraded} rad)'
    assert worst < 0.25 and tail < 0.01, f'the degraded mode did not hold the robot ({worst}, ' \
        f'{tail} rad)'
