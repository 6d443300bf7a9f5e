"""One range per quantity that moves the robot: the physical range of its state and targets.

Wherever the same quantity enters a node (a measured angle in the estimator, an estimated one in
the controller, a reference point), it is checked against the same bound, imported from here
(issue 22: the estimator passed angles up to 1e5 rad that the controller rejected beyond 100
rad, so a robot whose passive link had wound up was locked out of control for good). The table
of every input, its range and what a rejection does is in docs/reliability.md.

Core module: standard library only.
"""
from __future__ import annotations

import math

__all__ = ['MAX_ABS_STATE_ANGLE', 'MAX_ABS_STATE_RATE', 'MAX_ABS_SETPOINT_ANGLE',
           'state_range_problem']

MAX_ABS_STATE_ANGLE = 1.0e5
"""Largest ``|theta_i|`` of the robot's state [rad] (measured, estimated, a reference point).

The angles are not wrapped: a link that spins adds 2 pi per turn (a robot that lost control in a
real-time run reached -586 rad), and the controller wraps its angle errors, so a wound-up state
is a legal one it recaptures. 1e5 rad is more than a link at :data:`MAX_ABS_STATE_RATE` winds up
in three minutes and refuses the values that break the model (1e200, 1e306)."""

MAX_ABS_STATE_RATE = 500.0
"""Largest ``|dtheta_i/dt|`` of the robot's state [rad/s] (80 turns/s; runs stay below 20)."""

MAX_ABS_SETPOINT_ANGLE = 2.0 * math.pi
"""Largest ``|theta_i|`` of a setpoint, a pose to hold [rad]: one turn covers every pose (the
controller wraps the errors), so anything beyond is a unit or sign mistake."""


def state_range_problem(x, max_abs_angle: float = MAX_ABS_STATE_ANGLE,
                        max_abs_rate: float = MAX_ABS_STATE_RATE):
    """Why the state ``x = [q1, w1, q2, w2, ...]`` is outside the robot's range, or None.

    ``|q_i| <= max_abs_angle`` [rad] and ``|w_i| <= max_abs_rate`` [rad/s]; a non-finite entry
    is a problem too (NaN fails every comparison).
    """
    values = [float(v) for v in x]
    for i, value in enumerate(values):
        bound, what, unit = ((max_abs_angle, 'angle', 'rad') if i % 2 == 0 else
                             (max_abs_rate, 'rate', 'rad/s'))
        if not abs(value) <= bound:
            return f'{what} {value:.6g} {unit} of entry {i} beyond +-{bound:g} {unit}'
    return None
