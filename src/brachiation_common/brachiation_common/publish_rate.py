r"""Publish rates per topic: which samples of a loop go out on a topic that need not follow it.

The control loop's own topics (``joint_states``, ``state_estimate``, the commands) go out at
every step; the others (ground truth, controller status, markers, diagnostics, the estimator's
``estimated_joint_states``) are for observing the robot and may go slower, each at the rate of
its own ``<topic>.rate`` parameter (issue 18, item 3: each publish costs tens of microseconds of
a 1 ms period, a MarkerArray milliseconds).

:class:`RateGate` decides on a clock the caller gives (simulated time or the estimates' stamps
in a loop: deterministic in lockstep; the steady clock for diagnostics). With rate
:math:`f > 0` the sample at time :math:`t` is due when :math:`t \ge t_{next}`; taking it sets
:math:`t_{next} = (\lfloor t f \rfloor + 1) / f`, the next multiple of the period. So the
samples sit on the grid :math:`k / f` (the first sample, then one per period, whatever the loop
rate), a loop slower than :math:`f` publishes every sample, and rate 0 means every sample.

ROS-free: the standard library only.
"""
from __future__ import annotations

import math

__all__ = ['RateGate', 'EVERY_SAMPLE', 'GRID_SLACK']

EVERY_SAMPLE = 0.0
"""Rate meaning "every sample of the loop" (no decimation)."""

GRID_SLACK = 5e-7
"""Fraction of a period of slack on the grid: ``t`` is a sum of float steps (0.001 * 33 !=
0.033), so a sample due exactly on the grid is not pushed to the next period by rounding."""


class RateGate:
    """At most ``rate`` samples per second of the caller's clock, on the grid ``k / rate``.

    Parameters
    ----------
    rate : float
        [Hz] of the clock given to :meth:`due` / :meth:`take`; 0 (:data:`EVERY_SAMPLE`): every
        sample is due.

    Raises
    ------
    ValueError
        A negative or non-finite rate.
    """

    def __init__(self, rate: float) -> None:
        if not (math.isfinite(rate) and rate >= 0.0):
            raise ValueError(f'publish rate must be finite and >= 0 Hz, got {rate}')
        self.rate = float(rate)
        self.period = 1.0 / rate if rate > 0.0 else 0.0   # [s]; 0: every sample
        self.reset()

    def reset(self) -> None:
        """The next sample is due, whatever its time (after a restart of the clock)."""
        self._next = -math.inf

    def due(self, t: float) -> bool:
        """Whether the sample at time ``t`` [s] is due (does not take it)."""
        return self.period == 0.0 or t >= self._next - GRID_SLACK * self.period

    def take(self, t: float) -> None:
        """The sample at ``t`` [s] is published: the next one is due at the next grid point."""
        if self.period > 0.0:
            self._next = (math.floor(t / self.period + GRID_SLACK) + 1) * self.period

    def __call__(self, t: float) -> bool:
        """:meth:`due` and, when due, :meth:`take`: True when the sample at ``t`` goes out."""
        if not self.due(t):
            return False
        self.take(t)
        return True
