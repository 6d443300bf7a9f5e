"""Stamped setpoints, checked once and applied when the estimate's time reaches them (ROS-free).

A setpoint ``(t, theta)`` takes effect at time ``t`` (the stamp of a ``setpoint`` message, on the
simulator's / robot's clock): it is applied at the first controller tick whose state estimate is
stamped ``>= t`` (:func:`brachiation_model.paper.active_setpoint` is the same rule for a whole
schedule). A whole schedule can therefore be sent at once. The controller node and the offline loop
both use :class:`SetpointQueue`, so they switch on the same tick.

Every setpoint is checked here, once:

- three finite angles within ``±max_angle`` [rad] (a physical joint range; the model is
  2π-periodic, a larger value is a mistake, not a pose);
- the passive joint must be in equilibrium there, ``|G3(theta)| <= passive_tolerance`` [N m]
  (``theta1 + theta3 = pi/2``), else the error cannot converge to zero: with the policy ``warn``
  the setpoint is accepted with a warning, with ``reject`` it is refused.
"""
from __future__ import annotations

import bisect
import enum
import math
from typing import Optional, Sequence

import numpy as np

from brachiation_model import RobotParams, passive_joint_residual
from brachiation_model.paper import SETPOINT_1
from brachiation_model.state_ranges import MAX_ABS_SETPOINT_ANGLE

__all__ = ['SetpointPolicy', 'SetpointError', 'SetpointQueue', 'PASSIVE_TOLERANCE',
           'default_setpoint', 'MAX_SETPOINT_ANGLE', 'passive_equilibrium_warning', 'WALL_CLOCK_EPOCH',
           'on_wall_clock', 'effect_time']

PASSIVE_TOLERANCE = 1e-6
"""Largest gravity torque on the passive joint of an accepted setpoint [N m]."""

MAX_SETPOINT_ANGLE = MAX_ABS_SETPOINT_ANGLE   # [rad] brachiation_model.state_ranges
"""Largest accepted |theta_i| of a setpoint [rad]."""


def passive_equilibrium_warning(theta: np.ndarray, model: RobotParams) -> str:
    """'' when the passive joint is in equilibrium at ``theta`` (``|G3| <= PASSIVE_TOLERANCE``),
    else why the setpoint cannot be held at rest (the one passive-equilibrium check)."""
    residual = passive_joint_residual(theta, model)
    if abs(residual) <= PASSIVE_TOLERANCE:
        return ''
    if model.robot != 'paper':
        return (f'setpoint {np.asarray(theta).tolist()} is not an equilibrium of the passive '
                f'joints (largest gravity torque on one {abs(residual):.3g} N*m)')
    return (f'setpoint {np.asarray(theta).tolist()} is not an equilibrium of the passive joint '
            f'(theta1 + theta3 != pi/2, |G3| = {abs(residual):.3g} N*m)')


def default_setpoint(settings, model: RobotParams) -> tuple:
    """The node's ``default_setpoint`` for ``model``'s robot [rad].

    The paper's setpoint 1 is the declared default; for another robot that default stands for
    the robot hanging at rest (:meth:`~brachiation_model.robots.RobotDescription.rest_angles`:
    a passive equilibrium). An explicitly given setpoint is returned as given.
    """
    theta = tuple(settings.default_setpoint)
    if model.robot == 'paper' or theta != tuple(SETPOINT_1):
        return theta
    from brachiation_model.robots import cached_robot
    return tuple(cached_robot(model.robot).rest_angles().tolist())


WALL_CLOCK_EPOCH = 1e9
"""Stamps at or after this [s] (2001-09-09 in Unix time) are on the wall clock; earlier ones on a
clock that started near 0 (simulated time of a lockstep run, or a schedule's own times)."""


def on_wall_clock(stamp: float) -> bool:
    """Whether ``stamp`` [s] is a wall-clock (Unix) time rather than a time from 0."""
    return stamp >= WALL_CLOCK_EPOCH


def effect_time(stamp: float, estimate_stamp: float, wall_now: float) -> float:
    r"""The time on the estimates' clock at which a setpoint stamped ``stamp`` takes effect.

    The estimates' stamps are the robot's time base: simulated time from 0 (lockstep), or the
    simulator's wall-clock start plus simulated time (real time), which falls behind the wall
    clock when the simulator runs slower than real time. A setpoint stamped on the wall clock
    (``stamp >= WALL_CLOCK_EPOCH``, e.g. a tool's ``now()``) means "``stamp - wall_now`` from
    now", so it is placed at

    .. math:: t = \min(\text{stamp},\; t_{\hat x} + (\text{stamp} - t_{wall}))

    (``t_x̂``: stamp of the latest estimate; ``t_wall``: the receiver's wall clock [s]). On the
    same, real-time clock this is the stamp itself (less the transport latency); on simulated
    time, or behind a slow simulator, it is the same delay on the robot's clock, instead of a
    setpoint held forever. A stamp on the time from 0 is used as it is (on a wall-clock time
    base it is in the past: applied at once).
    """
    if not on_wall_clock(stamp):
        return stamp
    return min(stamp, estimate_stamp + (stamp - wall_now))


class SetpointPolicy(str, enum.Enum):
    """What to do with a setpoint that is not an equilibrium of the passive joint."""

    WARN = 'warn'        # accept it and say why it cannot be held exactly
    REJECT = 'reject'    # refuse it


class SetpointError(ValueError):
    """A setpoint that was refused; the message says why. No state was changed."""


class SetpointQueue:
    """Setpoints waiting for their time, in stamp order.

    Parameters
    ----------
    model : RobotParams
        Model for the passive-equilibrium check.
    policy : SetpointPolicy or str
        ``warn`` or ``reject`` (see the module docstring).
    """

    def __init__(self, model: RobotParams, policy: SetpointPolicy | str = SetpointPolicy.WARN):
        self._model = model
        self._policy = SetpointPolicy(policy)
        self._times: list[float] = []
        self._thetas: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self._times)

    def clear(self) -> None:
        """Drop every pending setpoint."""
        self._times.clear()
        self._thetas.clear()

    def check(self, theta: Sequence[float]) -> tuple[np.ndarray, str]:
        """Validate ``theta``; return it as an array and a warning ('' when none).

        Raises
        ------
        SetpointError
            Wrong length, non-finite or out-of-range angle, or off the passive equilibrium with
            the ``reject`` policy.
        """
        values = np.asarray(theta, dtype=float)
        joints = self._model.state_dim // 2
        if values.shape != (joints,):
            raise SetpointError(f'a setpoint has {joints} joint angles, got {values.size}')
        if not np.all(np.isfinite(values)):
            raise SetpointError(f'setpoint angles must be finite, got {values.tolist()}')
        if np.any(np.abs(values) > MAX_SETPOINT_ANGLE):
            raise SetpointError(f'setpoint angles must be within ±{MAX_SETPOINT_ANGLE:.4f} rad, '
                                f'got {values.tolist()}')
        reason = passive_equilibrium_warning(values, self._model)
        if not reason:
            return values, ''
        if self._policy is SetpointPolicy.REJECT:
            raise SetpointError(reason)
        return values, reason + ': accepted, but the error cannot converge to zero there'

    def push(self, t: float, theta: Sequence[float]) -> str:
        """Queue ``theta`` to take effect at time ``t`` [s]; return a warning ('' when none).

        A setpoint with the same ``t`` as a queued one replaces it (the newest wins).

        Raises
        ------
        SetpointError
            See :meth:`check`, or a non-finite ``t``.
        """
        if not math.isfinite(t):
            raise SetpointError(f'setpoint stamp must be finite, got {t!r}')
        values, warning = self.check(theta)
        index = bisect.bisect_left(self._times, t)
        if index < len(self._times) and self._times[index] == t:
            self._thetas[index] = values
        else:
            self._times.insert(index, t)
            self._thetas.insert(index, values)
        return warning

    def pop_due(self, t: float) -> Optional[np.ndarray]:
        """The newest setpoint with time ``<= t`` (earlier due ones are superseded), or None."""
        count = bisect.bisect_right(self._times, t)
        if count == 0:
            return None
        theta = self._thetas[count - 1]
        del self._times[:count], self._thetas[:count]
        return theta
