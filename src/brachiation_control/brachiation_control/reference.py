r"""A time-varying reference ``x_d(t)`` with its feedforward ``u_d(t)``, for trajectory tracking.

A :class:`ReferenceTrajectory` holds knots ``t_k`` with the states ``x_k`` (angles and rates of
the three joints), optionally the accelerations and the torques, and samples

* the angles by cubic Hermite interpolation on (angle, rate) at the knots, and the rates by cubic
  Hermite interpolation on (rate, acceleration): both are C¹ in time and exact at the knots.
  Knot accelerations not given are estimated from the rates (``numpy.gradient``, second order);
* the actuated accelerations as the time derivative of the rates' Hermite polynomial;
* the feedforward ``u_d``: linear between the given knot torques (the first-order hold of a
  collocation plan), or, without torques, the model's inverse dynamics at the sampled state
  (:func:`~brachiation_model.inverse_dynamics.underactuated_inverse_dynamics`: the passive
  joint's equation is the constraint that fixes ``θ̈3``, the first two rows give ``T1, T2``).

Outside ``[t_0, t_N]`` the time is clamped: the reference is held at its end points (state,
accelerations and torques of the first / last knot).

Core module: numpy and ``brachiation_model`` only; no I/O.
"""
from __future__ import annotations

import bisect
import math
from typing import Optional

import numpy as np

from brachiation_model.inverse_dynamics import underactuated_inverse_dynamics
from brachiation_model.params import RobotParams

from .controller_config import ControllerInputError

__all__ = ['MAX_REFERENCE_POINTS', 'PASSIVE_EFFORT_TOLERANCE', 'REFERENCE_POINTS_PER_TICK', 'ReferenceTrajectory',
           'TrajectoryError', 'hermite', 'reference_from_points']


MAX_REFERENCE_POINTS = 10_000
"""Most knots a received reference may have (10 s at 1 kHz; the planner sends ~121). A larger
one is refused with the reason: its one-off check and set-up (numpy over every knot, inverse
dynamics) is a few ms at this size and grows with it, and it runs between two ticks (the reading
of the message itself is spread over the ticks: ``REFERENCE_POINTS_PER_TICK``)."""
REFERENCE_POINTS_PER_TICK = 1000
"""Knots of a received reference read per control tick (about 0.2-1 ms of numpy; the controller
node's ``_advance_reference``): a 10 000-point reference takes effect 10 ticks after it arrives."""
PASSIVE_EFFORT_TOLERANCE = 1e-9
"""Largest |effort| accepted on the passive joint 3 of a received reference [N m]."""


class TrajectoryError(ControllerInputError):
    """A reference trajectory with wrong shapes, non-finite values or non-increasing times."""


def hermite(s: float, h: float, p0, m0, p1, m1):
    r"""Cubic Hermite polynomial and its time derivative at ``s = (t - t_0)/h`` in ``[0, 1]``.

    .. math:: p(s) = h_{00} p_0 + h_{10} h m_0 + h_{01} p_1 + h_{11} h m_1,

    ``h00 = 2s³ − 3s² + 1``, ``h10 = s³ − 2s² + s``, ``h01 = −2s³ + 3s²``, ``h11 = s³ − s²``;
    ``dp/dt = (h00' p0 + h10' h m0 + h01' p1 + h11' h m1) / h``.

    Parameters
    ----------
    s : float
        Normalised time in the interval.
    h : float
        Interval length [s] (> 0).
    p0, m0, p1, m1 : ndarray
        Values and time derivatives at both ends.

    Returns
    -------
    (p, dp_dt) : tuple of ndarray
    """
    s2 = s * s
    s3 = s2 * s
    p = ((2.0 * s3 - 3.0 * s2 + 1.0) * p0 + (s3 - 2.0 * s2 + s) * h * m0
         + (3.0 * s2 - 2.0 * s3) * p1 + (s3 - s2) * h * m1)
    dp = ((6.0 * s2 - 6.0 * s) * (p0 - p1) / h + (3.0 * s2 - 4.0 * s + 1.0) * m0
          + (3.0 * s2 - 2.0 * s) * m1)
    return p, dp


def _array(values, shape_tail: tuple, name: str, rows: int) -> np.ndarray:
    try:
        array = np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f'{name} must be numeric: {exc}') from None
    if array.shape != (rows,) + shape_tail:
        raise TrajectoryError(f'{name} must have shape {(rows,) + shape_tail}, got {array.shape}')
    if not np.all(np.isfinite(array)):
        raise TrajectoryError(f'{name} must be finite')
    array.setflags(write=False)
    return array


class ReferenceTrajectory:
    """Knots of a reference motion and its sampling (module docstring).

    Parameters
    ----------
    times : array_like, shape (N,)
        Knot times [s], strictly increasing, on the estimates' time base (N >= 1).
    states : array_like, shape (N, 6)
        ``[th1, dth1, th2, dth2, th3, dth3]`` at the knots [rad, rad/s].
    torques : array_like, shape (N, 2), optional
        ``[T1, T2]`` at the knots [N m]; None: from the inverse dynamics.
    accelerations : array_like, shape (N, 3), optional
        ``[ddth1, ddth2, ddth3]`` at the knots [rad/s^2]; None: estimated from the rates.
    params : RobotParams, optional
        Model of the inverse dynamics (needed by :meth:`sample` when ``torques`` is None; a
        controller always uses its own model, :meth:`with_params`).

    Raises
    ------
    TrajectoryError
        Wrong shapes, non-finite values, times not strictly increasing.
    """

    def __init__(self, times, states, torques=None, accelerations=None,
                 params: Optional[RobotParams] = None):
        try:
            t = np.array(times, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TrajectoryError(f'times must be numeric: {exc}') from None
        if t.ndim != 1 or t.size == 0:
            raise TrajectoryError('times must be a non-empty 1-D sequence')
        n = t.size
        self._times = _array(t, (), 'times', n)
        if n > 1 and not np.all(np.diff(self._times) > 0.0):
            raise TrajectoryError('times must be strictly increasing')
        self._states = _array(states, (6,), 'states', n)
        self._torques = None if torques is None else _array(torques, (2,), 'torques', n)
        self._given_accelerations = accelerations is not None
        if accelerations is not None:
            acc = _array(accelerations, (3,), 'accelerations', n)
        elif n == 1:
            acc = np.zeros((1, 3))
        else:
            acc = np.gradient(self._states[:, 1::2], self._times, axis=0,
                              edge_order=2 if n > 2 else 1)
        self._accelerations = np.array(acc)
        self._accelerations.setflags(write=False)
        self._params = params
        self._time_list = self._times.tolist()

    # --- properties ----------------------------------------------------------------------
    @property
    def times(self) -> np.ndarray:
        return self._times

    @property
    def states(self) -> np.ndarray:
        return self._states

    @property
    def torques(self) -> Optional[np.ndarray]:
        return self._torques

    @property
    def accelerations(self) -> np.ndarray:
        """Knot accelerations (given, or estimated from the rates)."""
        return self._accelerations

    @property
    def start_time(self) -> float:
        return self._time_list[0]

    @property
    def end_time(self) -> float:
        return self._time_list[-1]

    @property
    def duration(self) -> float:
        return self._time_list[-1] - self._time_list[0]

    def with_params(self, params: RobotParams) -> 'ReferenceTrajectory':
        """The same knots with ``params`` as the inverse-dynamics model."""
        return ReferenceTrajectory(self._times, self._states, self._torques,
                                   self._accelerations if self._given_accelerations else None,
                                   params)

    def shifted(self, offset: float) -> 'ReferenceTrajectory':
        """The same motion ``offset`` [s] later."""
        return ReferenceTrajectory(self._times + offset, self._states, self._torques,
                                   self._accelerations if self._given_accelerations else None,
                                   self._params)

    # --- sampling ------------------------------------------------------------------------
    def _interval(self, t: float):
        """``(i, s, h)``: interval index, normalised time, length; t clamped to the knots."""
        times = self._time_list
        if len(times) == 1 or t <= times[0]:
            return 0, 0.0, 1.0
        if t >= times[-1]:
            i = len(times) - 2
            return i, 1.0, times[-1] - times[-2]
        i = bisect.bisect_right(times, t) - 1
        h = times[i + 1] - times[i]
        return i, (t - times[i]) / h, h

    def sample_motion(self, t: float):
        """``(x_d (6,), accelerations (3,))`` at ``t`` [s] from the Hermite interpolation."""
        if not math.isfinite(t):
            raise TrajectoryError(f'sample time must be finite, got {t!r}')
        i, s, h = self._interval(t)
        q, w, a = self._states[:, 0::2], self._states[:, 1::2], self._accelerations
        if len(self._time_list) == 1:
            x = self._states[0].copy()
            return x, a[0].copy()
        j = i + 1
        angles, _ = hermite(s, h, q[i], w[i], q[j], w[j])
        rates, accelerations = hermite(s, h, w[i], a[i], w[j], a[j])
        x = np.empty(6)
        x[0::2], x[1::2] = angles, rates
        return x, accelerations

    def sample(self, t: float):
        """``(x_d (6,), u_d (2,))`` at time ``t`` [s] (module docstring).

        ``u_d``: linear in the knot torques, or the inverse dynamics of the model at ``x_d`` with
        the sampled ``θ̈1, θ̈2``.
        """
        x, accelerations = self.sample_motion(t)
        if self._torques is None:
            if self._params is None:
                raise TrajectoryError('a reference without torques needs the model for its '
                                      'inverse dynamics: use with_params(params)')
            u, _ = underactuated_inverse_dynamics(x, accelerations[:2], self._params)
            return x, u
        i, s, _h = self._interval(t)
        if len(self._time_list) == 1:
            return x, self._torques[0].copy()
        return x, (1.0 - s) * self._torques[i] + s * self._torques[i + 1]


def reference_from_points(start: float, times, positions, velocities, accelerations=None,
                          efforts=None, *, max_abs_angle: float = math.inf,
                          max_abs_rate: float = math.inf, torque_limits=(0.0, 0.0),
                          params: Optional[RobotParams] = None) -> ReferenceTrajectory:
    """A :class:`ReferenceTrajectory` from trajectory points, checked like every input at the edge.

    Parameters
    ----------
    start : float
        Time of the first point's ``time_from_start = 0`` on the estimates' clock [s].
    times : array_like (N,)
        Times from ``start`` [s], strictly increasing, ``>= 0``.
    positions, velocities : array_like (N, 3)
        Joint angles [rad] and rates [rad/s], joints 1..3.
    accelerations : array_like (N, 3), optional
        [rad/s^2]; None: estimated from the rates.
    efforts : array_like (N, 3), optional
        [N m]; joint 3 is passive and must be 0 (``|T3| <= PASSIVE_EFFORT_TOLERANCE``); None: the
        inverse dynamics.
    max_abs_angle, max_abs_rate : float
        Bounds on ``|angle|`` [rad] and ``|rate|`` [rad/s] (the controller's estimate bounds).
    torque_limits : (2,) float
        ``|T1|, |T2|`` bounds [N m] on the efforts (0: no limit).

    Raises
    ------
    TrajectoryError
        Wrong shapes, non-finite, out of range, too many points, non-increasing times, a torque
        on the passive joint.
    """
    t = np.array(times, dtype=float).reshape(-1)
    n = t.size
    if n == 0:
        raise TrajectoryError('a reference needs at least one point')
    if n > MAX_REFERENCE_POINTS:
        raise TrajectoryError(f'a reference has at most {MAX_REFERENCE_POINTS} points, got {n}')
    if not math.isfinite(start):
        raise TrajectoryError(f'start time must be finite, got {start!r}')
    q = _array(positions, (3,), 'positions', n)
    w = _array(velocities, (3,), 'velocities', n)
    if t[0] < 0.0:
        raise TrajectoryError(f'times from start must be >= 0, got {t[0]}')
    if np.max(np.abs(q)) > max_abs_angle:
        raise TrajectoryError(f'|angle| {np.max(np.abs(q)):.6g} rad > {max_abs_angle} rad')
    if np.max(np.abs(w)) > max_abs_rate:
        raise TrajectoryError(f'|rate| {np.max(np.abs(w)):.6g} rad/s > {max_abs_rate} rad/s')
    torques = None
    if efforts is not None:
        e = _array(efforts, (3,), 'efforts', n)
        if np.max(np.abs(e[:, 2])) > PASSIVE_EFFORT_TOLERANCE:
            raise TrajectoryError(f'joint 3 is passive: its effort must be 0, got up to '
                                  f'{np.max(np.abs(e[:, 2])):.6g} N*m')
        for joint, limit in enumerate(torque_limits):
            peak = float(np.max(np.abs(e[:, joint])))
            if limit > 0.0 and peak > limit:
                raise TrajectoryError(f'effort of joint {joint + 1} up to {peak:.6g} N*m exceeds '
                                      f'its limit {limit} N*m')
        torques = e[:, :2]
    states = np.empty((n, 6))
    states[:, 0::2], states[:, 1::2] = q, w
    return ReferenceTrajectory(start + t, states, torques, accelerations, params)
