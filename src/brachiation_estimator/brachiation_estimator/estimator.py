r"""The estimator's stepping policy: when to start, predict, update, reject and restart (ROS-free).

:class:`StateEstimator` wraps :class:`~.hinf_filter.HInfinityKalmanFilter` and owns every
decision a stream of time-stamped measurements needs, so a node only converts messages and calls
:meth:`StateEstimator.advance` once per measurement. The rules, in the order they are applied
to a measurement ``y`` stamped ``t`` (``t_last``: stamp of the last accepted measurement):

1. **Duplicate** ``t == t_last``: a re-sent message; rejected.
2. **Stamp** ``t < t_last`` (out of order, or the stream went back) or
   ``t - t_last > max_stamp_jump`` (a wild stamp): rejected, never adopted. But if
   ``reanchor_count`` such measurements in a row are valid and consistent with each other
   (increasing stamps, gaps of at most ``max_gap``), the stream really jumped (e.g. a simulator
   reset): the filter **re-anchors**, i.e. restarts at the last of them.
3. **Value** ``|y_i| > max_abs_angle`` (e.g. 1e306 rad, a corrupted message): rejected.
   ``y = None`` or NaN/inf entries are a *missing* measurement (the sensor's "no value"): the
   estimate is predicted to ``t``, without update (``NO_MEASUREMENT``).
4. **Start**: the first measurement (after construction or :meth:`~StateEstimator.reset`) starts
   the filter at the measured angles with zero rates (or at ``x0``) and updates with it.
5. **Restart**: if the last *update* is more than ``max_gap`` before ``t``, the filter restarts
   at ``y`` (a long outage makes the old estimate worthless).
6. **Predict** the gap :math:`\Delta t = t - t_{last}` in :math:`k = \lceil \Delta t / T_{nom}
   \rceil` equal steps (:math:`T_{nom} = 1/\text{rate}`; ``k`` steps of :math:`\Delta t/k`).
7. **Gate**: if the Mahalanobis distance of the innovation
   :math:`d = \sqrt{\nu^T (C P^- C^T + R)^{-1} \nu}`, :math:`\nu = y - C\hat x^-`, exceeds
   ``gate``, the measurement is rejected and the prediction is undone. ``gate_reset_count``
   rejections in a row mean that the filter, not the sensor, is wrong: it restarts at ``y``
   (``DIVERGED``).
8. **Update**; if the filter diverged (non-finite) or the estimate left the physical range
   (``|angle| > max_abs_angle`` or ``|rate| > max_abs_rate``), the filter restarts at ``y``
   (``DIVERGED``).
9. **Angle-bias correction** (``bias_time_constant`` :math:`\tau_b > 0`; off by default): a
   plant the nominal model does not describe (a wrong mass or length, an unknown constant
   torque) biases the filter's angles at rest by the model's acceleration error over the
   filter's bandwidth squared, and a low process-noise intensity (wanted against angle noise)
   makes that bias large (0.06 rad at ``Q_rate = 1e-2``, 0.2 rad at ``1e-3``, with
   ``R = 1e-3`` and l1 x1.5 in the benchmark; 5e-6 rad with the correction at ``1e-2``). The
   mean post-update residual is that bias, so the returned estimate adds to the filter's
   angles :math:`c`, low-passed residuals:
   :math:`c \leftarrow c + \frac{\Delta t}{\tau_b + \Delta t}(y - C\hat x^+ - c)` on every
   update, reset with the filter. The filter's own state is not changed (its covariance stays
   consistent); the correction only shifts what the controller sees, and its noise is the
   measurement noise times :math:`\sqrt{\Delta t / 2\tau_b}`.

The stamps of the first 50 accepted measurements are compared with ``1/rate``
(:class:`~brachiation_common.period_check.PeriodCheck`): measurements at another period (the
simulator given another ``step_size``) are logged once as a warning; the estimate is unaffected.

A rejected measurement changes nothing but the rejection counters
(:attr:`StateEstimator.rejections`). Every estimate returned is finite.

The module has no I/O and imports only numpy and the estimator core.
"""
from __future__ import annotations

import dataclasses
import enum
import math
import operator
from typing import NamedTuple, Optional

import numpy as np

from brachiation_common.node_log import LogFunction, python_log
from brachiation_common.period_check import PeriodCheck
from brachiation_common.stamp_guard import StampGuard, StampProblem
from brachiation_model.declaration import declared, validate_declared
from brachiation_model.sampling import declared_rate
from brachiation_model.state_ranges import MAX_ABS_STATE_ANGLE, MAX_ABS_STATE_RATE
from brachiation_model.hybrid import (HANDOVER_JACOBIAN, handover_covariance, handover_state,
                                      other_gripper, params_holding)

from .filter_config import FilterConfig, FilterConfigError
from .hinf_filter import HInfinityKalmanFilter
from .hinf_recursion import FilterHealth, FilterInputError

__all__ = ['EstimatorConfig', 'StepEvent', 'RejectReason', 'EstimateStep', 'StateEstimator',
           'HANDOVER_JACOBIAN']


@dataclasses.dataclass(frozen=True, eq=False)
class EstimatorConfig:
    """Filter tuning plus the stepping policy of :class:`StateEstimator` (module docstring).

    Parameters
    ----------
    filter : FilterConfig
        Tuning and nominal model of the H-infinity filter.
    init_from_first_measurement : bool
        Start (and restart) at the measured angles with zero rates; else at ``filter.x0``.
    rate : float
        Nominal measurement rate [Hz]: a gap is predicted in steps no longer than ``1/rate``.
    max_gap : float
        If the last update is longer ago than this, the filter restarts at the new measurement
        [s]. Default 1 s.
    max_stamp_jump : float
        A measurement stamped more than this after the last accepted one is rejected (a wild
        stamp), not adopted [s], ``>= max_gap``. Default 10 s.
    max_abs_angle : float
        Range of a measured or estimated angle, ``|theta_i| <= max_abs_angle`` [rad]. Default
        1e5 rad. The angles are not wrapped: a link that spins keeps adding 2 pi per turn, and
        a robot that lost control in a real-time run reached -586 rad (test_standalone_nodes on
        a machine at load 15), so a tight bound such as 100 rad would lock the estimator out of
        a physically valid stream for good. 1e5 rad is more than a link turning at
        ``max_abs_rate`` can wind up in three minutes, costs nothing in precision (the ulp at
        1e5 is 1.5e-11 rad, far below the noise) and refuses the values that break the model
        (1e306, 1e200). A glitch that is merely large (1000 rad) is the innovation gate's job.
    max_abs_rate : float
        Physical range of an estimated rate [rad/s]; an estimate beyond it is a divergence.
        Default 500 rad/s (80 turns/s; the experiments stay below 20 rad/s).
    gate : float
        Innovation gate on the Mahalanobis distance ``d`` [-] (``0``: no gate). Default 1000.
        The gate must pass model errors the filter cannot see, or it locks the estimator out of
        a robot that really moves: along closed-loop runs ``d`` stays below 4.6 at the
        configured noise (sigma = 1e-3 rad) and below 9.2 at twice that noise or with a +30 %
        mass/inertia mismatch; 100 N m of torque the estimator does not know about gives up to
        11, and a dead actuator under PD (the simulator zeroes a stale command after 0.1 s)
        about 28. A gate of 50 rejected and restarted over and over in the real-time loop of
        test_standalone_nodes on a loaded machine (stale commands, lost samples). With the
        default tuning ``sqrt(C P C^T + R)`` is about 1.4e-3 rad, so 1000 rejects a jump of
        more than ~1.4 rad between two 1 kHz samples (1400 rad/s): a corrupted value (1000 rad),
        not a motion.
    gate_reset_count : int
        This many gated measurements in a row restart the filter at the measurement. Default 5.
    reanchor_count : int
        This many consistent measurements in a row whose stamps disagree with the last accepted
        one re-anchor the filter on them. Default 5.
    bias_time_constant : float
        Time constant :math:`\tau_b` of the angle-bias correction of the returned estimate
        (rule 9 of the module docstring) [s]; 0 (default): no correction, the estimate is the
        filter's.

    Raises
    ------
    FilterConfigError
        Naming the offending field.
    """

    filter: FilterConfig = declared(default_factory=FilterConfig, description='the filter',
                                    ros_name='')
    init_from_first_measurement: bool = declared(True, description='start from the first '
                                                 'measured angles with zero rates instead of x0')
    rate: float = declared_rate('the nominal measurement rate; a longer gap is predicted in '
                                'steps of 1/rate')
    max_gap: float = declared(1.0, description='a longer gap between measurements restarts the '
                              'filter', unit='s', low=1e-3, high=3600.0)
    max_stamp_jump: float = declared(10.0, description='a measurement stamped further ahead of '
                                     'the last accepted one is refused (a wild stamp)',
                                     unit='s', low=1e-3, high=1e6)
    max_abs_angle: float = declared(MAX_ABS_STATE_ANGLE, description='physical range |theta_i| '
                                    'of a measured or estimated angle (unwrapped)', unit='rad',
                                    low=0.0, exclusive_low=True, high=1e9)
    max_abs_rate: float = declared(MAX_ABS_STATE_RATE, description='physical range of an '
                                   'estimated rate; beyond it the estimate has diverged',
                                   unit='rad/s', low=0.0, exclusive_low=True, high=1e6)
    gate: float = declared(1000.0, description='innovation gate on the Mahalanobis distance of '
                           'the innovation; 0: no gate', low=0.0, high=1e9)
    gate_reset_count: int = declared(5, description='this many gated measurements in a row '
                                     'restart the filter at the measurement', low=1, high=10000)
    reanchor_count: int = declared(5, description='this many consistent measurements in a row '
                                   'whose stamps disagree with the last accepted one re-anchor '
                                   'the filter on them', low=1, high=10000)
    bias_time_constant: float = declared(0.0, description='time constant of the angle-bias '
                                         'correction of the estimate (low-passed post-update '
                                         'residuals added to the angles); 0: off', unit='s',
                                         low=0.0, high=1e6)

    def __post_init__(self) -> None:
        """Validate every field."""
        validate_declared(self, FilterConfigError)
        if self.max_stamp_jump < self.max_gap:
            raise FilterConfigError('max_stamp_jump', f'must be >= max_gap ({self.max_gap}), '
                                                      f'got {self.max_stamp_jump}')


class StepEvent(enum.Enum):
    """What :meth:`StateEstimator.advance` did with one measurement."""

    STARTED = 'started'            #: first measurement (or first after reset): filter started
    UPDATED = 'updated'            #: predicted to the stamp and updated
    PREDICTED = 'predicted'        #: missing measurement (None/NaN): predicted only
    RESTARTED = 'restarted'        #: last update longer than ``max_gap`` ago: restarted here
    REANCHORED = 'reanchored'      #: the stream's stamps jumped: restarted on the new stream
    RECOVERED = 'recovered'        #: the filter diverged (or was gated too often): restarted
    DIVERGED = 'diverged'          #: the filter diverged with no measurement to restart from
    REJECTED = 'rejected'          #: measurement not used; the estimator is unchanged


class RejectReason(enum.Enum):
    """Why a measurement was not used (the counts are in :attr:`StateEstimator.rejections`)."""

    DUPLICATE_STAMP = 'duplicate stamp'                #: same stamp as the last accepted
    STAMP_BEFORE_LAST = 'stamp before the last'        #: out of order, or the stream went back
    STAMP_JUMP = 'stamp too far ahead'                 #: more than max_stamp_jump ahead
    INVALID_STAMP = 'non-finite stamp'                 #: NaN/inf stamp
    OUT_OF_RANGE = 'angle out of range'                #: |y_i| > max_abs_angle
    INNOVATION_GATE = 'innovation gate'                #: Mahalanobis distance > gate
    NO_START = 'missing measurement before the start'  #: nothing to start from


#: Reasons that concern the stamp: the measurement cannot be placed in time at all.
STAMP_REASONS = frozenset((RejectReason.DUPLICATE_STAMP, RejectReason.STAMP_BEFORE_LAST,
                           RejectReason.STAMP_JUMP, RejectReason.INVALID_STAMP))


_STAMP_REASON = {StampProblem.INVALID: RejectReason.INVALID_STAMP,
                 StampProblem.DUPLICATE: RejectReason.DUPLICATE_STAMP,
                 StampProblem.BEFORE_LAST: RejectReason.STAMP_BEFORE_LAST,
                 StampProblem.JUMP: RejectReason.STAMP_JUMP}


class EstimateStep(NamedTuple):
    """Result of one :meth:`StateEstimator.advance` call.

    Attributes
    ----------
    t : float
        The measurement stamp [s].
    x : ndarray (6,)
        The estimate after the call [rad, rad/s], always finite (the filter's own array: do
        not modify). Unchanged for a rejected measurement.
    P : ndarray (6, 6)
        Its covariance (the filter's own array: do not modify).
    health : FilterHealth
        ``OK`` / ``THETA_FALLBACK`` (updated), ``NO_MEASUREMENT`` (predicted only, or rejected),
        ``DIVERGED`` (the filter had diverged and was restarted).
    event : StepEvent
        What happened.
    innovation : ndarray (m,) or None
        ``y - C x^-`` [rad] when it was computed (also for a gated measurement), else ``None``.
    distance : float
        Mahalanobis distance of the innovation [-] (NaN when not computed).
    predictions : int
        Number of prediction steps performed (``k`` for a gap of ``k`` nominal periods).
    rejected : RejectReason or None
        Why the measurement was not used (``event is StepEvent.REJECTED``).
    """

    t: float
    x: np.ndarray
    P: np.ndarray
    health: FilterHealth
    event: StepEvent
    innovation: Optional[np.ndarray] = None
    distance: float = math.nan
    predictions: int = 0
    rejected: Optional[RejectReason] = None

    @property
    def accepted(self) -> bool:
        """Whether the measurement was used (the estimate now refers to ``t``)."""
        return self.event is not StepEvent.REJECTED


class StateEstimator:
    """The H-infinity filter driven by a stream of time-stamped measurements (module docstring).

    Parameters
    ----------
    config : EstimatorConfig, optional
        Default :class:`EstimatorConfig()`.
    log : LogFunction, optional
        Where the sample-period warning goes (default: Python logging; the node: its logger).

    Attributes
    ----------
    filter : HInfinityKalmanFilter
        The wrapped filter (its counters and tuning).
    last_stamp : float or None
        Stamp of the last accepted measurement [s]; ``None`` before the start.
    rejections : dict
        Number of rejected measurements per :class:`RejectReason`.
    events : dict
        Number of measurements per :class:`StepEvent`.
    """

    def __init__(self, config: Optional[EstimatorConfig] = None,
                 log: Optional[LogFunction] = None) -> None:
        self.config = EstimatorConfig() if config is None else config
        if not isinstance(self.config, EstimatorConfig):
            raise FilterInputError(
                f'config must be an EstimatorConfig, got {type(self.config).__name__}')
        cfg = self.config
        self.filter = HInfinityKalmanFilter(cfg.filter)
        self._n = cfg.filter.params.state_dim          # 2N states
        self._n_inputs = cfg.filter.params.input_dim   # M torques
        self._max_step = 1.0 / cfg.rate
        # gaps that ceil(gap / max_step - 1e-9) surely predicts in one step (the common case)
        self._one_step_gap = self._max_step * (1.0 + 0.5e-9)
        self._angles = list(cfg.filter.measured_indices)
        self._angle_limits = [cfg.max_abs_angle] * len(self._angles)
        self._state_limits = [cfg.max_abs_angle if i in self._angles else cfg.max_abs_rate
                              for i in range(self._n)]
        self.rejections = {reason: 0 for reason in RejectReason}
        self.events = {event: 0 for event in StepEvent}
        self.gripper = 'A'                  # the frame of the measurements (see hand_over)
        self._stamps = StampGuard(cfg.max_stamp_jump, cfg.reanchor_count, cfg.max_gap)
        # the measurements' stamps against the one sample period this node was given
        self.period_check = PeriodCheck(self._max_step, f'rate = {cfg.rate:g} Hz')
        self._log = log or python_log
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next measurement starts the filter again (always recovers)."""
        self.filter.reset()
        self.last_stamp: Optional[float] = None
        self._last_update_stamp = -math.inf
        self._gated_in_a_row = 0
        self._stamps.clear()                # stamp-rejected but valid measurements
        self.angle_bias = np.zeros(len(self._angles))   # rad, rule 9 (stays 0 when off)

    def hand_over(self, gripper: str) -> None:
        """The measurements are now taken hanging from ``gripper`` ('A' or 'B'): the hand-over.

        The filter's model becomes ``params_holding(gripper, nominal)`` (links 1, 2 exchanged
        for B) and, once started, the estimate moves to the new frame (``x <- handover_state(x)``,
        ``P <- J P J^T``, the angle bias by J's angle part: :mod:`brachiation_model.hybrid`), an
        isometry of the robot: no restart, no lost rates. The same gripper again: no change.
        """
        other_gripper(gripper)                      # checks the name
        if gripper == self.gripper:
            return
        self.gripper = gripper
        flt = self.filter
        flt.params = params_holding(gripper, self.config.filter.params)
        if self.last_stamp is None:
            return                                  # nothing to map before the start
        if flt.state is not flt.x:                  # d, p restart at 0: their frame changed
            flt.reset(handover_state(flt.state), handover_covariance(flt.state_covariance))
        else:
            flt.x = handover_state(flt.x)
            flt.P = handover_covariance(flt.P)
        if self._angles == [0, 2, 4]:
            self.angle_bias = HANDOVER_JACOBIAN[0::2, 0::2] @ self.angle_bias

    # --------------------------------------------------------------------------- helpers
    def _output(self) -> np.ndarray:
        """The estimate returned: the filter's (without its disturbance states), its angles
        shifted by the bias (rule 9)."""
        if self.config.bias_time_constant == 0.0:
            return self.filter.state
        x = self.filter.state.copy()
        x[self._angles] += self.angle_bias
        return x

    def _track_bias(self, y: np.ndarray, dt: float) -> None:
        """Low-pass the post-update residual ``y - C x^+`` into the angle bias (rule 9)."""
        tau = self.config.bias_time_constant
        if tau > 0.0:
            residual = y - self.filter.x[self._angles]
            self.angle_bias += dt / (tau + dt) * (residual - self.angle_bias)

    def _step(self, t, health, event, **fields) -> EstimateStep:
        self.events[event] += 1
        return EstimateStep(t, self._output(), self.filter.state_covariance, health, event,
                            **fields)

    def _reject(self, t: float, reason: RejectReason, **fields) -> EstimateStep:
        self.rejections[reason] += 1
        return self._step(t, FilterHealth.NO_MEASUREMENT, StepEvent.REJECTED, rejected=reason,
                          **fields)

    def _in_range(self, y_list) -> bool:
        """``|y_i| <= max_abs_angle`` for all i (False for NaN: it fails every comparison)."""
        return all(map(operator.le, map(abs, y_list), self._angle_limits))

    def _plausible(self, x: np.ndarray) -> bool:
        """``x`` finite and within the physical ranges of angles and rates."""
        return all(map(operator.le, map(abs, x.tolist()), self._state_limits))

    def _start(self, t: float, y: np.ndarray, event: StepEvent,
               health: Optional[FilterHealth] = None) -> EstimateStep:
        """(Re)start at ``y`` (angles measured, rates 0; or ``x0``), P0, and update with ``y``."""
        flt = self.filter
        flt.reset()
        self.angle_bias = np.zeros(len(self._angles))
        if self.config.init_from_first_measurement:
            x0 = np.zeros(self._n)
            x0[self._angles] = y
            flt.reset(x0)
        update_health = flt.update(y)
        self.last_stamp = self._last_update_stamp = t
        self._gated_in_a_row = 0
        self._stamps.clear()
        info = flt.last_info
        return self._step(t, update_health if health is None else health, event,
                          innovation=info.innovation)

    def _stamp_rejection(self, t: float, y, y_ok: bool, reason: RejectReason) -> EstimateStep:
        """Reject a measurement whose stamp disagrees with the stream; re-anchor if it persists
        (the one :class:`~brachiation_common.stamp_guard.StampGuard`, gaps up to ``max_gap``)."""
        if self._stamps.reanchored(t, y_ok):
            return self._start(t, y, StepEvent.REANCHORED)
        return self._reject(t, reason)

    # --------------------------------------------------------------------------- the policy
    def advance(self, t: float, y: Optional[np.ndarray], u: np.ndarray) -> EstimateStep:
        """Process the measurement ``y`` taken at ``t``, with torque ``u`` held since the last.

        Parameters
        ----------
        t : float
            Measurement stamp [s].
        y : ndarray (m,) or None
            Measured angles [rad]; ``None`` or NaN/inf entries: missing (predict only).
        u : ndarray (2,)
            Torque [N m] applied since the last measurement (held, zero-order), finite.

        Returns
        -------
        EstimateStep

        Raises
        ------
        FilterInputError
            If ``y`` (not None) or ``u`` has the wrong shape, or ``u`` is not finite.
        """
        flt = self.filter
        cfg = self.config
        if type(u) is not np.ndarray:
            u = np.asarray(u, dtype=float)
        if u.shape != (self._n_inputs,) or not math.isfinite(sum(u.tolist())):
            raise FilterInputError(
                f'u must be a finite ({self._n_inputs},) vector [N m], got {u!r}')
        missing = y is None
        if not missing:
            if type(y) is not np.ndarray:
                y = np.asarray(y, dtype=float)
            if y.shape != (len(self._angles),):
                raise FilterInputError(f'y must have shape ({len(self._angles)},), '
                                       f'got {y.shape}')
            y_list = y.tolist()
            missing = not math.isfinite(sum(y_list))
        y_ok = not missing and self._in_range(y_list)

        last = self.last_stamp
        problem = self._stamps.problem(t, last)
        if problem is StampProblem.INVALID or problem is StampProblem.DUPLICATE:
            return self._reject(t, _STAMP_REASON[problem])
        if problem is not None:
            return self._stamp_rejection(t, y, y_ok, _STAMP_REASON[problem])
        if not missing and not y_ok:
            return self._reject(t, RejectReason.OUT_OF_RANGE)
        if last is None:
            if missing:
                return self._reject(t, RejectReason.NO_START)
            return self._start(t, y, StepEvent.STARTED)
        if y_ok and t - self._last_update_stamp > cfg.max_gap:
            return self._start(t, y, StepEvent.RESTARTED)

        saved = flt._snapshot()
        gap = t - last
        if gap <= self._one_step_gap:
            predictions, dt = 1, gap
        else:
            predictions = int(math.ceil(gap / self._max_step - 1e-9))
            dt = gap / predictions
        health = FilterHealth.OK
        for _ in range(predictions):
            health = flt._predict(u, dt)
            if health == FilterHealth.DIVERGED:
                break
        if health != FilterHealth.DIVERGED:
            if missing:
                health = flt.update(None)
                event = StepEvent.PREDICTED
            else:
                health = flt._update(y, cfg.gate if cfg.gate > 0.0 else math.inf)
                info = flt.last_info
                if info.gated:
                    flt._restore(saved)
                    self._gated_in_a_row += 1
                    if self._gated_in_a_row >= cfg.gate_reset_count:
                        return self._start(t, y, StepEvent.RECOVERED, FilterHealth.DIVERGED)
                    return self._reject(t, RejectReason.INNOVATION_GATE,
                                        innovation=info.innovation, distance=info.distance)
                flt.step_count += 1
                self._gated_in_a_row = 0
                event = StepEvent.UPDATED
        if health == FilterHealth.DIVERGED or not self._plausible(flt.x):
            if y_ok:
                return self._start(t, y, StepEvent.RECOVERED, FilterHealth.DIVERGED)
            flt.reset()                      # nothing to restart from: wait for a measurement
            self.last_stamp = None
            return self._step(t, FilterHealth.DIVERGED, StepEvent.DIVERGED,
                              predictions=predictions)
        self.last_stamp = t
        self._stamps.clear()
        mismatch = self.period_check.on_stamp(t)
        if mismatch is not None:
            self._log('warning', f'sample period: {mismatch}', None)
        if missing:
            return self._step(t, health, event, predictions=predictions)
        self._last_update_stamp = t
        self._track_bias(y, gap)
        info = flt.last_info
        self.events[event] += 1
        return EstimateStep(t, self._output(), flt.state_covariance, health, event,
                            info.innovation, info.distance, predictions)
