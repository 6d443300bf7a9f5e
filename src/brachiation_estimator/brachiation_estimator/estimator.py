r"""The estimator's stepping policy: when to start, restart, predict and update (ROS-free).

:class:`StateEstimator` wraps :class:`~.hinf_filter.HInfinityKalmanFilter` and owns every
decision a measurement stream needs, so a node only converts messages and calls
:meth:`StateEstimator.advance` once per measurement:

- the first measurement starts the filter (at the measured angles with zero rates, or at
  ``FilterConfig.x0``) and is used in an update at once;
- a gap :math:`\Delta t = t - t_{last}` up to ``max_gap`` is predicted in
  :math:`k = \lceil \Delta t / T_{nom} \rceil` equal steps of :math:`\Delta t / k`
  (:math:`T_{nom} = 1/\text{rate}`), then the measurement updates the estimate;
- a longer gap restarts the filter at the new measurement;
- a re-sent stamp (equal to the last) and an older stamp are ignored.

The module has no I/O and imports only numpy and the estimator core.
"""
from __future__ import annotations

import dataclasses
import enum
import math
import numbers
from typing import Optional

import numpy as np

from .filter_config import FilterConfig, FilterConfigError
from .hinf_filter import FilterHealth, FilterInputError, HInfinityKalmanFilter

__all__ = ['EstimatorConfig', 'StepEvent', 'RejectReason', 'EstimateStep', 'StateEstimator']


def _positive(field: str, value, low: float = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not \
            math.isfinite(value) or value <= low:
        raise FilterConfigError(field, f'must be a finite number > {low:g}, got {value!r}')
    return float(value)


@dataclasses.dataclass(frozen=True, eq=False)
class EstimatorConfig:
    """Filter tuning plus the stepping policy of :class:`StateEstimator`.

    Parameters
    ----------
    filter : FilterConfig
        Tuning and nominal model of the H-infinity filter.
    init_from_first_measurement : bool
        Start (and restart) at the measured angles with zero rates; else at ``filter.x0``.
    rate : float
        Nominal measurement rate [Hz]: a gap is predicted in steps no longer than ``1/rate``.
    max_gap : float
        A longer gap between accepted measurements restarts the filter [s].

    Raises
    ------
    FilterConfigError
        Naming the offending field.
    """

    filter: FilterConfig = dataclasses.field(default_factory=FilterConfig)
    init_from_first_measurement: bool = True
    rate: float = 1000.0
    max_gap: float = 1.0

    def __post_init__(self) -> None:
        """Validate every field."""
        if not isinstance(self.filter, FilterConfig):
            raise FilterConfigError(
                'filter', f'must be a FilterConfig, got {type(self.filter).__name__}')
        if not isinstance(self.init_from_first_measurement, bool):
            raise FilterConfigError('init_from_first_measurement',
                                    f'must be a bool, got {self.init_from_first_measurement!r}')
        object.__setattr__(self, 'rate', _positive('rate', self.rate))
        object.__setattr__(self, 'max_gap', _positive('max_gap', self.max_gap))


class StepEvent(enum.Enum):
    """What :meth:`StateEstimator.advance` did with one measurement."""

    STARTED = 'started'            #: first measurement (or first after reset): filter started
    UPDATED = 'updated'            #: predicted to the stamp, then updated (or predicted only)
    RESTARTED = 'restarted'        #: gap longer than ``max_gap``: filter restarted here
    REJECTED = 'rejected'          #: measurement not used; the estimator is unchanged


class RejectReason(enum.Enum):
    """Why a measurement was not used (the counts are in :attr:`StateEstimator.rejections`)."""

    DUPLICATE_STAMP = 'duplicate stamp'            #: same stamp as the last accepted (re-sent)
    STAMP_BEFORE_LAST = 'stamp before the last'    #: out of order


@dataclasses.dataclass(frozen=True)
class EstimateStep:
    """Result of one :meth:`StateEstimator.advance` call.

    Attributes
    ----------
    t : float
        The measurement stamp [s].
    x : ndarray (6,)
        The estimate after the call [rad, rad/s] (the filter's own array: do not modify).
    P : ndarray (6, 6)
        Its covariance (the filter's own array: do not modify).
    health : FilterHealth
        Outcome of the filter step (``NO_MEASUREMENT`` for a rejected or missing measurement).
    innovation : ndarray (3,) or None
        ``y - C x^-`` of the update [rad]; ``None`` when no update was computed.
    event : StepEvent
        What happened.
    predictions : int
        Number of prediction steps performed (``k`` for a gap of ``k`` nominal periods).
    rejected : RejectReason or None
        Why the measurement was not used (``event is StepEvent.REJECTED``).
    """

    t: float
    x: np.ndarray
    P: np.ndarray
    health: FilterHealth
    innovation: Optional[np.ndarray]
    event: StepEvent
    predictions: int = 0
    rejected: Optional[RejectReason] = None

    @property
    def accepted(self) -> bool:
        """Whether the measurement was used (the estimate now refers to ``t``)."""
        return self.event is not StepEvent.REJECTED


class StateEstimator:
    """The H-infinity filter driven by a stream of time-stamped measurements.

    Parameters
    ----------
    config : EstimatorConfig, optional
        Default :class:`EstimatorConfig()`.

    Attributes
    ----------
    filter : HInfinityKalmanFilter
        The wrapped filter (its counters and tuning).
    last_stamp : float or None
        Stamp of the last accepted measurement [s]; ``None`` before the start.
    rejections : dict
        Number of rejected measurements per :class:`RejectReason`.
    """

    def __init__(self, config: Optional[EstimatorConfig] = None) -> None:
        self.config = EstimatorConfig() if config is None else config
        if not isinstance(self.config, EstimatorConfig):
            raise FilterInputError(
                f'config must be an EstimatorConfig, got {type(self.config).__name__}')
        self.filter = HInfinityKalmanFilter(self.config.filter)
        self._max_step = 1.0 / self.config.rate
        self.rejections = {reason: 0 for reason in RejectReason}
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next measurement starts the filter again."""
        self.filter.reset()
        self.last_stamp: Optional[float] = None

    def _start(self, y: Optional[np.ndarray]) -> None:
        """(Re)start at the measured angles with zero rates, or at ``x0`` (P0 either way)."""
        self.filter.reset()
        if self.config.init_from_first_measurement and y is not None and \
                np.isfinite(y).all():
            x0 = np.zeros(6)
            x0[list(self.config.filter.measured_indices)] = y
            self.filter.reset(x0)

    def _reject(self, t: float, reason: RejectReason) -> EstimateStep:
        self.rejections[reason] += 1
        return EstimateStep(t=t, x=self.filter.x, P=self.filter.P,
                            health=FilterHealth.NO_MEASUREMENT, innovation=None,
                            event=StepEvent.REJECTED, rejected=reason)

    def advance(self, t: float, y: Optional[np.ndarray], u: np.ndarray) -> EstimateStep:
        """Process the measurement ``y`` taken at ``t``, with torque ``u`` held since the last.

        Parameters
        ----------
        t : float
            Measurement stamp [s].
        y : ndarray (3,) or None
            Measured angles [rad]; ``None`` or NaN entries: predict only (``NO_MEASUREMENT``).
        u : ndarray (2,)
            Torque [N m] applied since the last measurement (held, zero-order).

        Returns
        -------
        EstimateStep
        """
        last = self.last_stamp
        if last is not None:
            if t == last:
                return self._reject(t, RejectReason.DUPLICATE_STAMP)
            if t < last:
                return self._reject(t, RejectReason.STAMP_BEFORE_LAST)
        health = FilterHealth.OK
        predictions = 0
        if last is None or t - last > self.config.max_gap:
            event = StepEvent.STARTED if last is None else StepEvent.RESTARTED
            self._start(y)
        else:
            event = StepEvent.UPDATED
            gap = t - last
            predictions = max(1, int(math.ceil(gap / self._max_step - 1e-9)))
            for _ in range(predictions):
                health = self.filter.predict(u, gap / predictions)
        self.last_stamp = t
        if health == FilterHealth.OK:
            health = self.filter.update(None if y is None or not np.isfinite(y).all() else y)
        info = self.filter.last_info
        innovation = info.innovation if info is not None and \
            health != FilterHealth.NO_MEASUREMENT else None
        return EstimateStep(t=t, x=self.filter.x, P=self.filter.P, health=health,
                            innovation=innovation, event=event, predictions=predictions)
