"""Approach shaping: the planned rest-to-rest motion from the current state to a new setpoint,
the controller following it, and its effect on a paper schedule in the offline loop."""
import math

import numpy as np
import pytest

from brachiation_control.approach import (ApproachError, ApproachLimits, QUINTIC_PEAK_RATE, approach_duration,
                                          plan_approach)
from brachiation_control.controller_base import setpoint_state
from brachiation_control.controller_config import ControllerConfig
from brachiation_control.controller_factory import make_controller
from brachiation_experiments.analysis import compute_metrics
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import validate_scenario
from brachiation_model import RobotParams, equilibrium_torque, rk4_step

PARAMS = RobotParams()
LIMITS = ApproachLimits()
TORQUE_LIMITS = (200.0, 300.0)


def _paper(a: float) -> np.ndarray:
    return np.array((math.pi / a, 2 * math.pi / a, math.pi / 2 - math.pi / a))


def _rest(theta) -> np.ndarray:
    return setpoint_state(theta)


def test_plan_starts_at_the_state_and_ends_at_rest_at_the_setpoint():
    x0 = _rest(_paper(3.0)) + np.array((0.02, 0.3, -0.05, -0.2, 0.04, 0.5))   # moving, swinging
    goal = _paper(5.0)
    plan = plan_approach(x0, goal, PARAMS, LIMITS, TORQUE_LIMITS)
    x_start, _ = plan.sample(plan.start_time)
    np.testing.assert_allclose(x_start, x0, rtol=0, atol=1e-12)
    x_end, u_end = plan.sample(plan.end_time)
    np.testing.assert_allclose(x_end[[0, 1, 2, 3]], _rest(goal)[[0, 1, 2, 3]], atol=1e-12)
    np.testing.assert_allclose(x_end[[4, 5]], _rest(goal)[[4, 5]], atol=1e-8)   # planned swing
    np.testing.assert_allclose(u_end, equilibrium_torque(goal, PARAMS), atol=1e-6)


def test_duration_is_set_by_the_distance_and_the_rate_limit():
    start, goal = _paper(4.2), _paper(2.6)
    d = max(abs(goal[0] - start[0]), abs(goal[1] - start[1]))
    expected = max(LIMITS.min_time, QUINTIC_PEAK_RATE * d / LIMITS.max_rate)
    assert approach_duration(start, goal, LIMITS) == pytest.approx(expected)
    plan = plan_approach(_rest(start), goal, PARAMS, LIMITS, TORQUE_LIMITS)
    assert plan.start_time == 0.0 and plan.duration == pytest.approx(expected)
    samples = [plan.sample(t) for t in np.linspace(0.0, plan.duration, 401)]
    rates = np.array([x[[1, 3]] for x, _ in samples])
    torques = np.array([u for _, u in samples])
    # joint 2 is the quintic: its peak rate is the limit; joint 1 carries the planned bumps
    assert expected > LIMITS.min_time
    assert np.max(np.abs(rates[:, 1])) == pytest.approx(LIMITS.max_rate, rel=1e-3)
    assert np.all(np.max(np.abs(torques), axis=0)
                  <= LIMITS.torque_fraction * np.array(TORQUE_LIMITS))
    short = plan_approach(_rest(start), start + np.array((0.01, 0.01, -0.01)), PARAMS, LIMITS,
                          TORQUE_LIMITS)
    assert short.duration == pytest.approx(LIMITS.min_time)


def test_a_torque_bound_below_the_holding_torque_gives_no_plan_and_the_plain_step():
    start, goal = _paper(5.0), _paper(2.6)          # holding T1 at the goal: 14.4 N m
    with pytest.raises(ApproachError):
        plan_approach(_rest(start), goal, PARAMS, LIMITS, (27.0, 40.0))   # 13.5 N m allowed
    ctrl = make_controller(ControllerConfig(model=RobotParams(torque_limits=(27.0, 40.0))))
    ctrl.set_setpoint(goal)
    out = ctrl.compute(_rest(start), 0.0)
    assert ctrl.approach is None and 'no approach planned' in ctrl.approach_error
    np.testing.assert_allclose(out.e, _rest(start) - _rest(goal), atol=1e-15)


def test_the_plan_is_a_motion_of_the_model():
    """Its feedforward, applied open loop to the model, reproduces it (the passive joint too)."""
    start, goal = _paper(3.0), _paper(5.0)
    plan = plan_approach(_rest(start), goal, PARAMS, LIMITS, TORQUE_LIMITS)
    dt = 1e-3
    x = _rest(start)
    worst = 0.0
    for k in range(int(round(plan.duration / dt))):
        x = rk4_step(x, plan.sample(k * dt)[1], dt, PARAMS)
        worst = max(worst, float(np.max(np.abs(x - plan.sample((k + 1) * dt)[0])[0::2])))
    assert worst < 2e-3, worst          # open loop, first-order hold of the torque


def test_the_controller_follows_the_approach_then_holds_the_setpoint():
    ctrl = make_controller(ControllerConfig())
    start, goal = _rest(_paper(4.2)), _paper(2.6)
    ctrl.set_setpoint(goal)
    out = ctrl.compute(start, 10.0)
    plan = ctrl.approach
    assert plan is not None and plan.start_time == 10.0
    assert np.max(np.abs(out.e)) < 1e-12           # the reference starts at the state
    np.testing.assert_allclose(ctrl.setpoint, start, atol=1e-12)
    ctrl.compute(start, plan.end_time + 1e-3)
    assert ctrl.approach is None
    np.testing.assert_array_equal(ctrl.setpoint, _rest(goal))
    np.testing.assert_array_equal(ctrl.u_d, equilibrium_torque(goal, PARAMS))


def test_no_approach_when_off_for_a_hand_over_or_off_the_passive_equilibrium():
    start, goal = _rest(_paper(4.2)), _paper(2.6)
    off = make_controller(ControllerConfig(approach_shaping=False))
    off.set_setpoint(goal)
    out = off.compute(start, 0.0)
    assert off.approach is None
    np.testing.assert_allclose(out.e, start - _rest(goal), atol=1e-15)   # the step itself
    on = make_controller(ControllerConfig())
    on.set_setpoint(goal + np.array((0.0, 0.0, 0.2)))   # theta1 + theta3 != pi/2
    on.compute(start, 0.0)
    assert on.approach is None
    on.set_setpoint(goal)
    on.compute(_rest(goal), 0.0)
    on.compute(_rest(goal), 5.0)                          # approach over
    on.hand_over('B')
    on.compute(_rest(goal), 5.001)
    assert on.approach is None
    mpc_like = make_controller(ControllerConfig(controller_type='lqr'))
    mpc_like.set_setpoint(goal)
    mpc_like.compute(start, 0.0)
    assert mpc_like.approach is not None                 # the baselines share the shaping


def _paper_8(shaping: bool, duration: float = 28.0):
    return validate_scenario({
        'name': 'paper_8_short', 'duration': duration, 'control_period': 0.001,
        'time_mode': 'lockstep',
        'setpoints': [{'t': 0.0, 'theta': ['pi/3', '2*pi/3', 'pi/2 - pi/3']},
                      {'t': 20.0, 'theta': ['pi/5', '2*pi/5', 'pi/2 - pi/5']}],
        'controller': {'approach_shaping': shaping}})


@pytest.mark.slow
def test_paper_schedule_8_settles_within_3_s_with_shaping_and_not_without():
    # schedule 8 cut to 28 s: the steady RMSE over the last 5 s of each segment
    shaped = compute_metrics(run_offline(_paper_8(True)).run, steady_window=5.0)
    assert all(s is not None and s <= 3.0 for s in shaped['settling_time_s']), shaped
    assert max(shaped['rmse_steady'][i] for i in (0, 2, 4)) <= 1e-6
    assert shaped['chatter_fraction'] == 0.0
    plain = compute_metrics(run_offline(_paper_8(False)).run, steady_window=5.0)
    assert plain['settling_time_s'][1] > 3.0, plain['settling_time_s']   # the swing left over
    assert max(shaped['u_peak']) < max(plain['u_peak'])
