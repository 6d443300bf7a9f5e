"""The integral action steps by the actual time between ticks (the estimates' stamps)."""
import numpy as np

from brachiation_control.controller_config import ControllerConfig
from brachiation_control.hinf_controller import MAX_INTEGRAL_STEPS, HInfinityController
from brachiation_model import paper


def _law_config(**fields) -> ControllerConfig:
    """A configuration whose setpoints go straight to the feedback law (``approach_shaping``
    off): these tests pin the law at a fixed setpoint; the shaping is test_control_approach.py's."""
    return ControllerConfig(**{'approach_shaping': False, **fields})

THETA = np.array(paper.SETPOINT_1)
NEAR = np.array([THETA[0] + 0.01, 0.0, THETA[1] - 0.01, 0.0, THETA[2], 0.0])   # inside the limit


def _integral_after(times, period=0.001):
    controller = HInfinityController(_law_config(control_period=period))
    controller.set_setpoint(THETA)
    for t in times:
        controller.compute(NEAR, t)
    return controller.integral_torque


def test_integral_follows_the_tick_period_not_the_configured_one():
    nominal = _integral_after([0.001 * k for k in range(5)])
    # the same five ticks 2 ms apart integrate twice as much per tick after the first
    slow = _integral_after([0.002 * k for k in range(5)])
    first = _integral_after([0.0])
    np.testing.assert_allclose(slow - first, 2.0 * (nominal - first), rtol=1e-12)
    # and a controller configured for 2 ms but ticking every 1 ms integrates like the 1 ms one
    np.testing.assert_allclose(_integral_after([0.001 * k for k in range(1, 5)], period=0.002)
                               - _integral_after([0.001], period=0.002),
                               nominal - _integral_after([0.0, 0.001]), rtol=1e-12)


def test_a_gap_in_the_estimates_is_not_integrated_as_a_whole():
    gap = _integral_after([0.0, 10.0]) - _integral_after([0.0])
    one = _integral_after([0.0, 0.001]) - _integral_after([0.0])
    np.testing.assert_allclose(gap, MAX_INTEGRAL_STEPS * one, rtol=1e-12)
