"""The ROS-free reliability rules: estimate guard, stale-estimate fallback, command check,
setpoint time base (brachiation_control.input_guard, setpoint_queue.effect_time)."""
import math

import numpy as np
import pytest

from brachiation_control.input_guard import (EstimateGuard, EstimateLimits, EstimateRejection,
                                             FallbackMode, fallback_mode, fallback_torque,
                                             finite_command)
from brachiation_control.setpoint_queue import WALL_CLOCK_EPOCH, effect_time, on_wall_clock

X = np.array([0.6, 0.0, 1.2, 0.0, 0.9, 0.0])


def _stream(guard, stamps, x=X):
    return [guard.check(t, x) for t in stamps]


def test_guard_accepts_an_increasing_stream_and_ignores_resent_estimates():
    guard = EstimateGuard()
    assert _stream(guard, [0.001, 0.002]) == [(True, None), (True, None)]
    assert guard.check(0.002, X) == (False, None), 'a re-sent estimate is not a rejection'
    assert guard.rejected == 0 and guard.last_stamp == 0.002


@pytest.mark.parametrize('index, value, reason', [
    (0, math.nan, EstimateRejection.NON_FINITE), (1, math.inf, EstimateRejection.NON_FINITE),
    (2, 1e306, EstimateRejection.ANGLE_RANGE), (4, -1.0e5 - 0.5, EstimateRejection.ANGLE_RANGE),
    (1, 1e308, EstimateRejection.RATE_RANGE), (5, -500.1, EstimateRejection.RATE_RANGE)])
def test_guard_rejects_values_without_changing_state(index, value, reason):
    guard = EstimateGuard()
    guard.check(1.0, X)
    x = X.copy()
    x[index] = value
    assert guard.check(1.001, x) == (False, reason)
    assert guard.last_stamp == 1.0 and guard.rejections[reason] == 1
    assert guard.check(1.001, X) == (True, None), 'the bad value did not consume the stamp'


def test_a_single_wild_stamp_is_not_adopted():
    guard = EstimateGuard()
    guard.check(1.0, X)
    assert guard.check(1.0 + 3e8, X) == (False, EstimateRejection.STAMP_JUMP)   # ten years ahead
    assert guard.check(math.inf, X) == (False, EstimateRejection.INVALID_STAMP)
    assert guard.check(0.5, X) == (False, EstimateRejection.STAMP_BEFORE_LAST)
    assert guard.check(1.001, X) == (True, None), 'the real stream goes on'


def test_a_jumped_stream_is_reanchored_after_reanchor_count_consistent_estimates():
    guard = EstimateGuard(EstimateLimits(reanchor_count=3))
    guard.check(50.0, X)
    # a simulator reset: stamps back to 0
    assert _stream(guard, [0.001, 0.002]) == [(False, EstimateRejection.STAMP_BEFORE_LAST)] * 2
    assert guard.check(0.003, X) == (True, None)
    assert guard.last_stamp == 0.003 and guard.reanchors == 1
    # inconsistent wild stamps never add up to a stream
    for t in (1e9, 2e9, 3e9, 4e9, 5e9):
        assert guard.check(t, X)[0] is False
    assert guard.last_stamp == 0.003


def test_estimate_limits_are_checked():
    with pytest.raises(ValueError, match='max_abs_rate'):
        EstimateLimits(max_abs_rate=math.nan)
    with pytest.raises(ValueError, match='reanchor_count'):
        EstimateLimits(reanchor_count=0)


def test_fallback_modes_by_estimate_age():
    modes = [fallback_mode(age, 0.05, 0.25) for age in (0.0, 0.05, 0.051, 0.25, 0.2501, 1e9)]
    assert modes == [FallbackMode.ACTIVE, FallbackMode.ACTIVE, FallbackMode.HOLD,
                     FallbackMode.HOLD, FallbackMode.FEEDFORWARD, FallbackMode.FEEDFORWARD]
    last, u_d = np.array([3.0, -4.0]), np.array([0.5, 1.5])
    np.testing.assert_array_equal(fallback_torque(FallbackMode.HOLD, last, u_d), last)
    np.testing.assert_array_equal(fallback_torque(FallbackMode.FEEDFORWARD, last, u_d), u_d)


@pytest.mark.parametrize('u', [[math.nan, 300.0], [0.0, math.inf], [-math.inf, 0.0],
                               [201.0, 0.0], [0.0, 1e308], [1.0], [1.0, 2.0, 3.0]])
def test_finite_command_replaces_anything_non_finite_or_beyond_the_limits(u):
    safe, ok = finite_command(u, (200.0, 300.0), (5.0, math.nan))
    assert not ok
    np.testing.assert_array_equal(safe, [5.0, 0.0])


def test_finite_command_passes_a_good_command_unchanged():
    safe, ok = finite_command([200.0, -300.0], (200.0, 300.0), (0.0, 0.0))
    assert ok and safe.tolist() == [200.0, -300.0]


def test_effect_time_of_setpoints_on_either_time_base():
    wall = 1.8e9
    assert not on_wall_clock(12.5) and on_wall_clock(WALL_CLOCK_EPOCH)
    # simulated-time setpoint, simulated-time estimates: as stamped
    assert effect_time(12.5, 3.0, wall) == 12.5
    # wall-stamped "now" while the estimates are on simulated time: now on the estimates' clock
    assert effect_time(wall, 3.0, wall) == 3.0
    assert effect_time(wall + 2.0, 3.0, wall) == pytest.approx(5.0)
    # both on the wall clock, simulator 10 s behind: the delay, not the absolute stamp
    assert effect_time(wall + 2.0, wall - 10.0, wall) == pytest.approx(wall - 8.0)
    # both on the wall clock in step: the stamp itself
    assert effect_time(wall + 2.0, wall + 0.5, wall) == wall + 2.0


def test_the_controllers_clip_never_passes_nan():
    from brachiation_control.controller_factory import make_controller
    from brachiation_control.controller_config import ControllerConfig

    controller = make_controller(ControllerConfig())
    u, saturated = controller._clip(np.array([math.nan, 500.0]))
    assert u.tolist() == [0.0, 300.0] and saturated == (True, True)
