r"""What the controller does with a state estimate before and after it goes bad (ROS-free).

Two decisions the controller node delegates here, so that they are testable without ROS:

**Which estimates are used** (:class:`EstimateGuard`). An estimate ``(t, x)`` with
``x = [th1, dth1, th2, dth2, th3, dth3]`` is accepted only if

- ``t`` is finite, ``t > t_last`` (``t_last``: stamp of the last accepted estimate; an equal stamp
  is a re-sent message, ignored without counting) and ``t - t_last <= max_stamp_jump`` [s];
- every entry is finite, ``|th_i| <= max_abs_angle`` [rad] and ``|dth_i| <= max_abs_rate`` [rad/s].

A rejected estimate changes nothing but a counter (:attr:`EstimateGuard.rejections`): a single wild
stamp (years ahead) is never adopted, so it cannot latch the controller off. When the stream itself
jumped (a simulator reset back to 0, an estimator restarted on another clock), ``reanchor_count``
valid estimates in a row with increasing stamps, each within ``max_stamp_jump`` of the one before,
*re-anchor* the guard on the new stream: it accepts the last of them. The stamp rules are the
one :class:`~brachiation_common.stamp_guard.StampGuard` the estimator uses too.

**What torque is commanded when no fresh estimate is available** (:func:`fallback_torque`), in
timer mode, as a function of the age ``a`` of the last accepted estimate (wall time since it
arrived):

======================================  =====================================================
``a <= estimate_timeout``               normal control (``MODE_ACTIVE``)
``estimate_timeout < a <= hold_timeout`` *hold*: the last command, i.e. the last good gain on the
                                        last good estimate (``MODE_HOLD``)
``a > hold_timeout``                    *feedforward only*: the equilibrium torque ``u_d`` of the
                                        setpoint, which holds the robot at rest there
                                        (``MODE_FALLBACK``; zero if ``use_feedforward`` is off)
======================================  =====================================================

Zero torque mid-swing drops the robot; the held command is the best guess for a short dropout,
and once the estimate is too old to trust, ``u_d`` is the one torque that is right at the
setpoint, independent of a state the controller no longer knows (a damping law would need rates
it does not have).

:func:`finite_command` is the last check before a command is published: a non-finite torque is
replaced (and counted by the caller), so no published command is ever NaN or infinite.

Core module: imports numpy and the ROS-free stamp guard only.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from brachiation_common.stamp_guard import StampGuard, StampProblem
from brachiation_model.declaration import declared, validate_declared
from brachiation_model.state_ranges import MAX_ABS_STATE_ANGLE, MAX_ABS_STATE_RATE

__all__ = ['EstimateLimits', 'EstimateRejection', 'EstimateGuard', 'FallbackMode',
           'fallback_mode', 'fallback_torque', 'finite_command']


class EstimateRejection(enum.Enum):
    """Why an estimate was not used (counts in :attr:`EstimateGuard.rejections`)."""

    INVALID_STAMP = 'non-finite stamp'
    STAMP_BEFORE_LAST = 'stamp before the last accepted'
    STAMP_JUMP = 'stamp too far ahead of the last accepted'
    NON_FINITE = 'non-finite value'
    ANGLE_RANGE = 'angle out of range'
    RATE_RANGE = 'rate out of range'


@dataclass(frozen=True)
class EstimateLimits:
    """Ranges of an acceptable estimate (see the module docstring).

    Parameters
    ----------
    max_abs_angle : float
        ``|th_i|`` bound [rad]; default the estimator's, ``state_ranges.MAX_ABS_STATE_ANGLE``
        (1e5 rad: the angles are not wrapped, a wound-up link is a legal state; 100 rad locked a
        robot whose passive link had spun out of control for good).
    max_abs_rate : float
        ``|dth_i|`` bound [rad/s]; default ``state_ranges.MAX_ABS_STATE_RATE``.
    max_stamp_jump : float
        Largest accepted step of the stamp beyond the last accepted one [s].
    reanchor_count : int
        Consistent stamp-rejected estimates in a row that re-anchor the guard (>= 1).

    Declared here once (default, range, description); the controller node exposes the four as
    its parameters of the same names (:class:`~.controller_settings.ControllerNodeSettings`).
    """

    max_abs_angle: float = declared(MAX_ABS_STATE_ANGLE, description='estimates with a larger '
                                    '|angle| are rejected (the estimator\'s range: '
                                    'brachiation_model.state_ranges)', unit='rad', low=1.0, high=1e6)
    max_abs_rate: float = declared(MAX_ABS_STATE_RATE, description='estimates with a larger '
                                   '|rate| are rejected', unit='rad/s', low=1.0, high=1e6)
    max_stamp_jump: float = declared(10.0, description='estimates stamped further ahead of the '
                                     'last accepted one are rejected', unit='s', low=1e-3,
                                     high=1e6)
    reanchor_count: int = declared(5, description='this many consistent estimates in a row off '
                                   'the last accepted stamp re-anchor on the new stream', low=1,
                                   high=1000)

    def __post_init__(self) -> None:
        validate_declared(self, lambda name, reason: ValueError(f'{name} {reason}'))


class EstimateGuard:
    """Accepts or rejects each estimate of a stream (module docstring); no other state.

    Attributes
    ----------
    last_stamp : float or None
        Stamp of the last accepted estimate [s] (None before the first).
    rejections : dict
        Rejected estimates per :class:`EstimateRejection`.
    reanchors : int
        Times the guard re-anchored on a new stream.
    """

    def __init__(self, limits: EstimateLimits = EstimateLimits(), joints: int = 3) -> None:
        self.limits = limits
        self._bounds = [limits.max_abs_angle, limits.max_abs_rate] * joints   # per (q, dq)
        self.rejections = {reason: 0 for reason in EstimateRejection}
        self._stamps = StampGuard(limits.max_stamp_jump, limits.reanchor_count,
                                  limits.max_stamp_jump)
        self.reset()

    @property
    def reanchors(self) -> int:
        """Times the guard re-anchored on a new stream."""
        return self._stamps.reanchors

    def reset(self) -> None:
        """Forget the stream (the counters are kept)."""
        self.last_stamp: Optional[float] = None
        self._stamps.clear()

    @property
    def rejected(self) -> int:
        """Total number of rejected estimates."""
        return sum(self.rejections.values())

    def value_problem(self, x) -> Optional[EstimateRejection]:
        """Why the state ``x`` (2N,) is unusable, or None when it is finite and within range."""
        values = np.asarray(x, dtype=float).reshape(-1).tolist()
        if len(values) != len(self._bounds) or not math.isfinite(sum(values)):
            return EstimateRejection.NON_FINITE
        for i, (value, bound) in enumerate(zip(values, self._bounds)):
            if abs(value) > bound:
                return EstimateRejection.ANGLE_RANGE if i % 2 == 0 else \
                    EstimateRejection.RATE_RANGE
        return None

    def check(self, t: float, x) -> tuple[bool, Optional[EstimateRejection]]:
        """Decide on the estimate ``x`` stamped ``t`` [s].

        Returns
        -------
        (accepted, reason)
            ``(True, None)``: use it (``last_stamp`` is now ``t``); ``(False, None)``: a re-sent
            estimate (same stamp), nothing new; ``(False, reason)``: rejected and counted.
        """
        problem = self._stamps.problem(t, None)         # a non-finite stamp first
        reason = None if problem is None else EstimateRejection.INVALID_STAMP
        if reason is None:
            reason = self.value_problem(x)
        if reason is None:
            problem = self._stamps.problem(t, self.last_stamp)
            if problem is StampProblem.DUPLICATE:
                return False, None
            if problem is not None and not self._stamps.reanchored(t, True):
                reason = _STAMP_REJECTIONS[problem]
        if reason is not None:
            self.rejections[reason] += 1
            return False, reason
        self.last_stamp = t
        self._stamps.clear()
        return True, None


_STAMP_REJECTIONS = {StampProblem.BEFORE_LAST: EstimateRejection.STAMP_BEFORE_LAST,
                     StampProblem.JUMP: EstimateRejection.STAMP_JUMP}


class FallbackMode(enum.IntEnum):
    """What the controller commands for a given age of its last estimate (module docstring)."""

    ACTIVE = 0      # a fresh estimate: normal control
    HOLD = 1        # the last command, held
    FEEDFORWARD = 2  # the setpoint's equilibrium torque only


def fallback_mode(age: float, estimate_timeout: float, hold_timeout: float) -> FallbackMode:
    """The :class:`FallbackMode` for an estimate ``age`` [s] (wall time since it arrived)."""
    if age <= estimate_timeout:
        return FallbackMode.ACTIVE
    if age <= hold_timeout:
        return FallbackMode.HOLD
    return FallbackMode.FEEDFORWARD


def fallback_torque(mode: FallbackMode, last_command: np.ndarray,
                    feedforward: np.ndarray) -> np.ndarray:
    """The torque [N m] of a stale tick: ``last_command`` (HOLD) or ``feedforward``."""
    return np.array(last_command if mode is FallbackMode.HOLD else feedforward, dtype=float)


def finite_command(u, limits, replacement) -> tuple[np.ndarray, bool]:
    """``(u, True)`` if ``u`` is finite and within ``±limits``, else ``(replacement, False)``.

    Parameters
    ----------
    u : array_like (2,)
        Torque [N m] about to be published.
    limits : array_like (2,)
        Actuator limits ``|T_i| <= limits[i]`` [N m].
    replacement : array_like (2,)
        Finite torque within the limits, published instead of a bad ``u``.
    """
    values = np.asarray(u, dtype=float).reshape(-1)
    bound = np.asarray(limits, dtype=float)
    # on Python floats: np.all(np.abs(...) <= ...) cost ~5 us a tick on 2 values (a profile of
    # controller_node at 500 Hz: 5.6 % of its samples)
    if values.shape == bound.shape and all(
            abs(v) <= b for v, b in zip(values.tolist(), bound.tolist())):  # False for NaN
        return values, True
    return np.clip(np.nan_to_num(np.asarray(replacement, dtype=float)), -bound, bound), False
