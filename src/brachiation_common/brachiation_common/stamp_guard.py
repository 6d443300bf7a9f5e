"""The one stamp guard of a time-stamped stream (ROS-free): the estimator's measurements and the
controller's estimates pass the same rules.

A sample stamped ``t`` after the last accepted one at ``t_last`` is

- a **duplicate** if ``t == t_last`` (a re-sent message: nothing new);
- **before the last** if ``t < t_last`` (out of order, or the stream went back);
- a **jump** if ``t - t_last > max_stamp_jump`` (a wild stamp);
- **invalid** if ``t`` is not finite.

A rejected stamp is never adopted, so one wild stamp cannot latch the stream off. When the
stream itself jumped (a simulator reset back to 0, a restart on another clock), ``reanchor_count``
valid samples in a row off the stream, with increasing stamps at most ``reanchor_gap`` apart,
**re-anchor** the stream on the last of them.
"""
from __future__ import annotations

import enum
import math
from typing import Optional

__all__ = ['StampProblem', 'StampGuard']


class StampProblem(enum.Enum):
    """Why a stamp cannot be placed on the stream."""

    INVALID = 'non-finite stamp'
    DUPLICATE = 'duplicate stamp'
    BEFORE_LAST = 'stamp before the last'
    JUMP = 'stamp too far ahead'


class StampGuard:
    """The rules of the module docstring; the caller keeps the last accepted stamp.

    Parameters
    ----------
    max_stamp_jump : float
        Largest accepted step beyond the last accepted stamp [s].
    reanchor_count : int
        Valid samples off the stream in a row that re-anchor it (>= 1).
    reanchor_gap : float
        Largest step between two of them [s].
    """

    def __init__(self, max_stamp_jump: float, reanchor_count: int, reanchor_gap: float) -> None:
        self.max_stamp_jump = float(max_stamp_jump)
        self.reanchor_count = int(reanchor_count)
        self.reanchor_gap = float(reanchor_gap)
        self.reanchors = 0
        self._candidates: list[float] = []

    def clear(self) -> None:
        """Forget the samples off the stream (call on every accepted sample and on a reset)."""
        self._candidates.clear()

    def problem(self, t: float, last: Optional[float]) -> Optional[StampProblem]:
        """What is wrong with ``t`` given the last accepted stamp ``last`` (None: any)."""
        if not math.isfinite(t):
            return StampProblem.INVALID
        if last is None:
            return None
        if t == last:
            return StampProblem.DUPLICATE
        if t < last:
            return StampProblem.BEFORE_LAST
        if t - last > self.max_stamp_jump:
            return StampProblem.JUMP
        return None

    def reanchored(self, t: float, valid: bool) -> bool:
        """A sample at ``t`` off the stream (before the last, or a jump): whether it completes a
        new consistent stream. ``valid``: its values are usable (only those count)."""
        if not valid:
            return False
        stamps = self._candidates
        if stamps and not 0.0 < t - stamps[-1] <= self.reanchor_gap:
            stamps.clear()
        stamps.append(t)
        if len(stamps) < self.reanchor_count:
            return False
        self.reanchors += 1
        return True
