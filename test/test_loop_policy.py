"""The ROS-free loop-policy objects the nodes and the offline loop drive, against controllable
clocks: :class:`ControllerLoop` (estimates, setpoints, hand-over, stale fallbacks) and
:class:`SimLoop` (lockstep, hold until the first command, stale commands -> damping)."""
import math

import numpy as np
import pytest

from brachiation_control.controller_config import ControllerConfig
from brachiation_control.controller_loop import ControllerLoop, ControlMode
from brachiation_control.controller_settings import ControllerNodeSettings
from brachiation_model import RobotParams
from brachiation_model.hybrid import handover_setpoint, params_holding
from brachiation_sim.sim_loop import SimLoop
from brachiation_sim.sim_settings import SimNodeSettings
from brachiation_sim.simulator import SimConfig, Simulator

HANG = np.array((math.pi / 2, 0.0, 0.0))
X = np.array((math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0))


class Clock:
    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def controller_loop(tick_mode='on_estimate', model=RobotParams(), **settings):
    clock = Clock()
    log = []
    # approach_shaping off: these tests read the target the loop applied (controller.setpoint)
    loop = ControllerLoop(ControllerConfig(model=model, approach_shaping=False),
                          ControllerNodeSettings(tick_mode=tick_mode, **settings),
                          log=lambda level, text, key=None: log.append((level, text)),
                          monotonic=clock)
    return loop, clock, log


def test_no_command_before_the_first_estimate_then_the_default_setpoint():
    loop, _, _ = controller_loop()
    result = loop.tick()
    assert result.mode is ControlMode.IDLE and result.command is None
    result = loop.on_estimate(0.0, X)
    assert result.mode is ControlMode.ACTIVE and result.output is not None
    assert np.all(np.isfinite(result.command))


def test_a_stamped_setpoint_is_held_until_the_estimates_reach_it():
    loop, _, _ = controller_loop(use_default_setpoint=False)
    loop.on_setpoint(0.002, HANG)
    assert loop.on_estimate(0.001, X).mode is ControlMode.IDLE     # no setpoint yet
    assert loop.on_estimate(0.002, X).mode is ControlMode.ACTIVE
    np.testing.assert_array_equal(loop.controller.setpoint[0::2], HANG)


def test_rejected_and_gated_estimates_hold_the_last_command():
    loop, _, log = controller_loop()
    active = loop.on_estimate(0.0, X)
    held = loop.on_estimate(0.001, X * np.nan)
    assert held.mode is ControlMode.HOLD and loop.rejected_messages == 1
    np.testing.assert_array_equal(held.command, active.command)
    assert loop.on_gated_estimate().mode is ControlMode.HOLD
    assert loop.on_estimate(0.0, X) is None                        # re-sent: nothing new
    assert any('rejected state estimate' in text for _, text in log)


def test_timer_ticks_fall_back_with_the_age_of_the_estimate():
    loop, clock, _ = controller_loop(tick_mode='timer', estimate_timeout=0.05, hold_timeout=0.25,
                                     on_time_ticks=1)   # on time from its first tick
    assert loop.on_estimate(0.0, X) is None                        # timer mode: no tick here
    active = loop.tick()
    assert active.mode is ControlMode.ACTIVE
    clock.t += 0.1
    hold = loop.tick()
    assert hold.mode is ControlMode.HOLD
    np.testing.assert_array_equal(hold.command, active.command)
    clock.t += 0.2
    fallback = loop.tick()
    assert fallback.mode is ControlMode.FALLBACK
    np.testing.assert_allclose(fallback.command, loop.controller.u_d)


def test_a_fall_commands_zero_torque_until_cleared():
    loop, _, _ = controller_loop()
    loop.on_estimate(0.0, X, 'gripper_a')                          # a brachiation run
    loop.on_gripper_state(True)
    result = loop.on_estimate(0.001, X, 'gripper_a')
    assert result.mode is ControlMode.FAULT and not result.command.any()
    loop.on_gripper_state(False)
    assert loop.on_estimate(0.002, X, 'gripper_a').mode is ControlMode.ACTIVE


def test_a_fall_reported_outside_a_brachiation_run_is_rejected():
    loop, _, log = controller_loop()
    loop.on_estimate(0.0, X)                                       # frame '': no bars
    loop.on_gripper_state(True)                                    # a lone fall report
    result = loop.on_estimate(0.001, X)
    assert result.mode is ControlMode.ACTIVE and result.command.any(), result.message
    assert loop.rejected_messages == 1 and not loop.fallen
    assert any('outside a brachiation run' in text for _, text in log)


def test_a_fall_reported_once_is_not_believed_for_good():
    loop, _, log = controller_loop(fall_report_timeout=0.05)
    loop.on_estimate(0.0, X, 'gripper_a')
    loop.on_gripper_state(True)                                    # one report, never repeated
    stamps = np.arange(1, 121) * 0.001
    modes = [loop.on_estimate(t, X, 'gripper_a') for t in stamps]
    faults = [t for t, r in zip(stamps, modes) if r.mode is ControlMode.FAULT]
    assert faults and all(not r.command.any() for r in modes if r.mode is ControlMode.FAULT)
    assert max(faults) <= 0.05 + 1e-12                             # bounded by the timeout
    after = [r for t, r in zip(stamps, modes) if t > 0.05 + 1e-9]
    assert after and all(r.mode is ControlMode.ACTIVE and r.command.any() for r in after)
    assert all('not believed' in r.message and 'fall_report_timeout' in r.message for r in after)
    assert sum('not believed' in text for _, text in log) == 1     # logged once
    # a gripper state without the fall clears the note; a repeated report keeps the fault
    loop.on_gripper_state(False)
    assert 'not believed' not in loop.on_estimate(0.121, X, 'gripper_a').message
    for k in range(200):                                           # the simulator's repeats
        loop.on_gripper_state(True)
        result = loop.on_estimate(0.122 + 0.001 * k, X, 'gripper_a')
        assert result.mode is ControlMode.FAULT and not result.command.any()


def test_a_gripper_state_holding_a_bar_makes_a_brachiation_run():
    loop, _, _ = controller_loop()
    loop.on_estimate(0.0, X)
    loop.on_gripper_state(False)                                   # a gripper holds a bar
    loop.on_gripper_state(True)
    assert loop.on_estimate(0.001, X).mode is ControlMode.FAULT
    assert loop.rejected_messages == 0


def test_hand_over_holds_the_mapped_target_on_the_holding_gripper_model():
    asymmetric = RobotParams(m2=1.3, l2=1.3)
    loop, _, _ = controller_loop(model=asymmetric, default_setpoint=tuple(HANG))
    loop.on_estimate(0.0, X, 'gripper_a')
    loop.on_setpoint(0.5, HANG + 0.1)                              # queued in the old frame
    loop.on_estimate(0.001, X, 'gripper_b')
    assert loop.controller.gripper == 'B' and len(loop.setpoints) == 0
    assert loop.controller._params == params_holding('B', asymmetric)
    np.testing.assert_allclose(loop.controller.setpoint[0::2], handover_setpoint(HANG),
                               atol=1e-15)


def test_a_target_sent_for_the_other_frame_waits_for_the_switch():
    loop, _, _ = controller_loop(default_setpoint=tuple(HANG))
    loop.on_estimate(0.0, X, 'gripper_a')
    target = np.array((0.3, -0.2, math.pi / 2 - 0.3))
    loop.on_setpoint(0.0, target, 'gripper_b')
    loop.on_estimate(0.001, X, 'gripper_a')
    np.testing.assert_array_equal(loop.controller.setpoint[0::2], HANG)   # not yet
    loop.on_estimate(0.002, X, 'gripper_b')
    np.testing.assert_array_equal(loop.controller.setpoint[0::2], target)


def sim_loop(time_mode, **settings):
    clock = Clock()
    sim = Simulator(SimConfig(time_mode=time_mode, step_size=0.001,   # the tests' 1 ms
                              initial_state=(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
    loop = SimLoop(sim, SimNodeSettings(**settings), log=lambda *args: None, monotonic=clock)
    return loop, clock, sim


def test_lockstep_steps_once_per_command_and_resends_while_waiting():
    loop, _, sim = sim_loop('lockstep')
    assert loop.resend_due()                                      # no command yet
    assert loop.on_command([0.0, 0.0]) and sim.steps == 1
    assert not loop.resend_due()                                  # a command came meanwhile
    assert loop.resend_due()
    assert not loop.on_command([float('nan'), 0.0]) and sim.steps == 1   # rejected, kept


def test_realtime_holds_on_its_stand_then_damps_a_stale_command():
    # One step of backlog at most (catch_up_steps=1): each tick below is exactly one plant step,
    # whatever wall time the clock is moved by.
    loop, clock, sim = sim_loop('realtime', catch_up_steps=1)
    stamp = loop.stamp
    assert loop.realtime_tick() and sim.steps == 0               # on its stand: time passes
    assert loop.stamp == pytest.approx(stamp + sim.config.step_size)
    assert not loop.realtime_tick()                              # no wall time passed: no step
    loop.on_command([10.0, 0.0])
    clock.t += sim.config.step_size
    assert not loop.stale and loop.realtime_tick() and sim.steps == 1
    np.testing.assert_array_equal(sim.applied_torque, (10.0, 0.0))
    clock.t += 2 * sim.config.command_timeout
    rates = sim.state[1:4:2].copy()                # the damping acts on the rates before the step
    loop.realtime_tick()
    assert loop.stale
    expected = -np.array(sim.config.stale_damping) * rates
    np.testing.assert_allclose(sim.applied_torque, np.clip(expected, -200, 200), atol=1e-9)


def test_the_plant_stops_at_the_end_time():
    loop, _, sim = sim_loop('lockstep', end_time=0.002)
    assert loop.on_command([0.0, 0.0]) and loop.on_command([0.0, 0.0])
    assert not loop.on_command([0.0, 0.0]) and not loop.running and sim.steps == 2
