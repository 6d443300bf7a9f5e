"""The loop's timing policies, driven by a controllable clock (no wall time, no busy machine).

- The simulator locked to the wall clock (:class:`~brachiation_sim.sim_loop.SimLoop`): late
  callbacks caught up in whole steps and counted, a backlog beyond ``catch_up_steps`` dropped and
  counted, the stand's stamps advancing with the wall.
- The controller's degraded mode (:mod:`brachiation_control.lateness`,
  :class:`~brachiation_control.controller_loop.ControllerLoop`): a late tick or an old estimate
  switches to the conservative law (the equilibrium torque with damping on the actuated rates,
  ``degraded_damping``, reported as ``DEGRADED``), ``on_time_ticks`` on-time ticks bring the
  high-gain law back; and, closed with the plant (SimLoop on the same clock), the conservative
  law holds the robot within 0.1 rad under estimate delays, starved estimators and a starved
  controller that make the high-gain law lose it.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from brachiation_common.parameter_specs import full_values
from brachiation_control.controller_loop import ControllerLoop, ControlMode
from brachiation_control.controller_settings import PARAMETER_SPECS, configs_from_values
from brachiation_control.lateness import BASELINE_DRIFT, LatenessMonitor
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
    sim = Simulator(SimConfig(time_mode='realtime', step_size=TS))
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
    assert [monitor.tick(t + k * 0.001, t + k * 0.001) for k in range(3)] == [True, True, False], \
        'the loop starts degraded: on time only after on_time_ticks on-time ticks'
    t += 0.003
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
    monitor = LatenessMonitor(late_bound=0.010, on_time_ticks=1)
    assert monitor.estimate_arrived(5.0, 1.0) == 0.0       # the first offset: the baseline
    assert monitor.estimate_arrived(5.001, 1.001) == 0.0
    # 30 ms old already (less the baseline's allowed drift over the 31 ms since)
    lag = 0.030 - BASELINE_DRIFT * 0.031
    assert 0.010 < lag < 0.030
    assert monitor.estimate_arrived(5.032, 1.002) == pytest.approx(lag)
    assert monitor.tick(5.032, 5.032) and 'estimate age' in monitor.counts.last_reason
    assert monitor.counts.max_age == pytest.approx(lag)
    assert monitor.estimate_arrived(5.033, 1.033) == pytest.approx(0.0, abs=1e-9)
    assert monitor.estimate_arrived(5.034, 0.0) == 0.0     # stamps jumped back: a new stream
    assert not LatenessMonitor(0.0, 3).tick(10.0, 0.0), 'late_bound 0: never degraded'


def _controller_loop(clock: FakeClock, **overrides) -> ControllerLoop:
    # approach_shaping off: the degraded law is judged against the setpoint's own u_d (during a
    # shaped approach it follows the approach's feedforward: docs/controller.md, open points)
    overrides = {'approach_shaping': False, **overrides}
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

    # the loop starts degraded: the high-gain law from the 5th on-time tick on
    assert [tick(TS).mode for _ in range(6)] == [ControlMode.DEGRADED] * 4 + [ControlMode.ACTIVE] * 2
    late = tick(0.030)
    assert late.mode is ControlMode.DEGRADED and 'degraded' in late.message
    u_d = loop.controller.u_d   # no angle feedback: u_d with damping on the rates only
    np.testing.assert_allclose(late.command, u_d)   # at rest: the rates are 0
    x[1], x[3] = 0.4, -0.2
    with_rates = tick(TS)
    np.testing.assert_allclose(with_rates.command, u_d - 0.5 * np.array([0.4, -0.2]))
    assert np.all(np.abs(late.command) <= np.array(loop.config.torque_limits))
    x[1] = x[3] = 0.0
    modes = [tick(TS).mode for _ in range(5)]
    assert modes == [ControlMode.DEGRADED] * 3 + [ControlMode.ACTIVE] * 2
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


def _closed_loop_errors(late_bound: float, estimate_every: int, seconds: float,
                        estimate_delay: int = 0, tick_every: int = 1, offset: float = 0.1
                        ) -> tuple[float, float, int]:
    """The plant on its wall-clock lock (SimLoop, 1 kHz) and the controller's loop on one
    controllable clock: the estimates (the true state) come every ``estimate_every`` ms, each
    ``estimate_delay`` ms old when it arrives (a starved estimator), the controller ticks every
    ``tick_every`` ms (a starved controller: the plant holds its last command, and falls back to
    damping once it is stale). Returns (max wrapped angle error over the run, over its last 3 s
    [rad], degraded ticks)."""
    clock = FakeClock()
    loop = _controller_loop(clock, late_bound=late_bound)
    x0 = np.zeros(6)
    x0[0::2] = np.array(SETPOINT_1) + offset
    plant = SimLoop(Simulator(SimConfig(time_mode='realtime', step_size=TS, initial_state=tuple(x0))),
                    SimNodeSettings(hold_until_first_command=False), log=_quiet,
                    monotonic=clock)
    history = [(0.0, plant.sim.state.copy())]
    worst = tail = 0.0
    degraded = 0
    ticks = int(seconds / TS)
    for k in range(ticks):
        plant.realtime_tick()
        history.append((plant.sim.time, plant.sim.state.copy()))
        del history[:-estimate_delay - 2]
        if k % estimate_every == 0:
            stamp, state = history[-1 - estimate_delay] if len(history) > estimate_delay \
                else history[0]
            loop.on_estimate(1.0 + stamp, state)
        if k % tick_every == 0:
            result = loop.tick()
            degraded += result.mode is ControlMode.DEGRADED
            if result.command is not None:
                plant.on_command(result.command)
        clock.now += TS
        error = wrap_angle(plant.sim.state[0::2] - np.array(SETPOINT_1))
        worst = max(worst, float(np.max(np.abs(error))))
        if k >= ticks - int(3.0 / TS):
            tail = max(tail, float(np.max(np.abs(error))))
        if worst > 3.0:
            return worst, math.inf, degraded
    return worst, tail, degraded


@pytest.mark.slow
def test_the_conservative_law_holds_the_robot_where_the_high_gain_law_loses_it():
    """Estimates 40 ms apart (each fresh when it arrives): the high-gain law loses the robot, the
    degraded mode holds it (measured, 8 s: worst 0.12 rad, the 0.1 rad start passed between the
    joints; last 3 s 0.052 rad: the damping of the late loop is low)."""
    every = 40   # [ticks]: estimates up to 40 ms old, beyond the high-gain law's margin
    never_degraded, _, _ = _closed_loop_errors(late_bound=0.0, estimate_every=every, seconds=8.0)
    worst, tail, degraded = _closed_loop_errors(late_bound=0.010, estimate_every=every,
                                                seconds=8.0)
    assert never_degraded > 1.0, f'the high-gain law held 40 ms old estimates ({never_degraded} rad)'
    assert worst < 0.15 and tail < 0.06 and degraded > 0, \
        f'the degraded mode did not hold the robot ({worst}, {tail} rad, {degraded} ticks)'


@pytest.mark.slow
@pytest.mark.parametrize('estimate_every, estimate_delay, tick_every', [
    (50, 50, 1),      # estimates 50-100 ms old
    (100, 250, 1),    # 250-350 ms old (the gaps seen under two busy loops)
    (1, 0, 60),       # the controller itself starved: a tick every 60 ms
    (80, 120, 30),    # both
])
def test_late_estimates_never_take_the_robot_more_than_0_1_rad_off(estimate_every,
                                                                    estimate_delay, tick_every):
    """The goal of issue 18 with the real-time option off under load, on a controllable clock:
    started 0.05 rad off setpoint 1, never more than 0.1 rad off, the degraded mode reported."""
    worst, _, degraded = _closed_loop_errors(0.010, estimate_every, 6.0, estimate_delay,
                                             tick_every, offset=0.05)
    assert worst <= 0.1 and degraded > 0, (worst, degraded)
