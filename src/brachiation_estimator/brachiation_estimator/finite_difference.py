r"""The simplest rate "filter": backward finite differences of the measured angles (ROS-free).

The baseline a filter has to beat. :class:`FiniteDifferenceEstimator` has the interface of
:class:`~.estimator.StateEstimator` (``advance(t, y, u) -> EstimateStep``, ``reset()``), so it
plugs into the same loop:

.. math::

    \hat\theta_k = y_k, \qquad
    \hat{\dot\theta}_k = \frac{y_k - y_{k-1}}{t_k - t_{k-1}},

with zero rates at the first measurement (and after a gap longer than ``max_gap``). It uses no
model and no torque (``u`` is ignored), so angle noise of standard deviation
:math:`\sigma` reaches the rates amplified to :math:`\sqrt 2\,\sigma / T_s` (7e-1 rad/s for
1e-3 rad at 500 Hz). A missing or non-finite measurement holds the last estimate
(``NO_MEASUREMENT``); re-sent and older stamps are rejected as by :class:`StateEstimator`.

Imports numpy and the estimator's result types only.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .estimator import EstimateStep, RejectReason, StepEvent
from .hinf_recursion import FilterHealth

__all__ = ['FiniteDifferenceEstimator']

_ANGLES = (0, 2, 4)
_RATES = (1, 3, 5)


class FiniteDifferenceEstimator:
    """Angles as measured, rates by backward differences (see the module docstring).

    Parameters
    ----------
    max_gap : float
        A longer gap between accepted measurements restarts with zero rates [s], > 0.

    Raises
    ------
    ValueError
        ``max_gap`` not a finite number > 0.
    """

    def __init__(self, max_gap: float = 1.0) -> None:
        if not (isinstance(max_gap, (int, float)) and math.isfinite(max_gap) and max_gap > 0):
            raise ValueError(f'max_gap must be a finite number > 0 s, got {max_gap!r}')
        self.max_gap = float(max_gap)
        self.rejections = {reason: 0 for reason in RejectReason}
        self._no_covariance = np.full((6, 6), math.nan)   # a difference has none
        self._no_covariance.setflags(write=False)
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next measurement starts again with zero rates."""
        self.x = np.zeros(6)
        self.last_stamp: Optional[float] = None

    def _step(self, t: float, health: FilterHealth, event: StepEvent,
              rejected: Optional[RejectReason] = None) -> EstimateStep:
        return EstimateStep(t=t, x=self.x, P=self._no_covariance, health=health,
                            innovation=None, event=event, rejected=rejected)

    def advance(self, t: float, y: Optional[np.ndarray], u: np.ndarray) -> EstimateStep:
        """Take the measurement ``y`` [rad] stamped ``t`` [s]; ``u`` is not used."""
        last = self.last_stamp
        if last is not None and t <= last:
            reason = RejectReason.DUPLICATE_STAMP if t == last else RejectReason.STAMP_BEFORE_LAST
            self.rejections[reason] += 1
            return self._step(t, FilterHealth.NO_MEASUREMENT, StepEvent.REJECTED, reason)
        if y is None or not np.isfinite(y).all():
            if last is None:
                return self._step(t, FilterHealth.NO_MEASUREMENT, StepEvent.REJECTED)
            return self._step(t, FilterHealth.NO_MEASUREMENT, StepEvent.UPDATED)
        angles = np.asarray(y, dtype=float)
        x = np.empty(6)
        x[list(_ANGLES)] = angles
        if last is None or t - last > self.max_gap:
            event = StepEvent.STARTED if last is None else StepEvent.RESTARTED
            x[list(_RATES)] = 0.0
        else:
            event = StepEvent.UPDATED
            x[list(_RATES)] = (angles - self.x[list(_ANGLES)]) / (t - last)
        self.x = x
        self.last_stamp = t
        return self._step(t, FilterHealth.OK, event)
