"""Metrics of a closed-loop run, from arrays (ROS-free: numpy only).

The same function serves an in-memory run and a run read back from a bag
(:func:`brachiation_experiments.bag_analysis.run_data_from_bag`), so the two can be compared.

Metrics (all in SI units; states ordered x = [θ1, θ̇1, θ2, θ̇2, θ3, θ̇3]):

``rmse``
    per state, whole run, true state vs the setpoint state x_d = [θ1d, 0, θ2d, 0, θ3d, 0].
``rmse_steady``
    per state, over the last ``steady_window`` s (10 s) of every constant-setpoint segment
    (the whole segment when shorter), pooled over segments.
``steady_window_s``
    per segment, the length of the window ``rmse_steady`` used [s]: shorter than
    ``steady_window`` when the segment is, and then no steady-state figure (the tables say so).
``settling_time_s``
    per segment: time from the segment's start until all three angles are within
    ``settling_band`` (0.01 rad) of the setpoint and stay there to the segment's end; ``None``
    when they never settle.
``u_peak``, ``u_effort``
    per input: max |u_i| [N·m] and the control effort ∫u_i² dt [N²·m²·s] of the applied torque
    (not an energy: the actuators' mechanical work ∫|τ·θ̇| dt [J] is the traverse's ``work_j``).
``estimation_rmse``
    per state, estimate vs ground truth (at the estimate's stamps); ``None`` without estimates.
``riccati``
    ``solves``, ``failures``, ``solve_time_us_p50``, ``solve_time_us_p99`` from the controller
    status; ``None`` without status.
``unactuated_converged``
    True when over the last second of the run |θ3 − θ3d| < ``settling_band`` and
    |θ̇3| < ``settling_band`` rad/s; ``unactuated_last_second`` holds the two maxima
    (``angle_error_max`` [rad], ``rate_max`` [rad/s]).
``judged_against``
    ``'setpoints'`` (the schedule, above), or ``'reference'`` for a run that tracks a reference
    trajectory (``RunData.reference``, a brachiation traverse): then ``rmse`` is the tracking
    RMSE of the angles against that reference (rates: None, the reference's rates are not
    recorded), and the regulation metrics (``rmse_steady``, ``settling_time_s``,
    ``unactuated_converged``) are None / empty: they have no meaning for a traverse.
``chatter_fraction``
    fraction of ticks where some torque jumps by more than 10 % of its range (2·limit).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from brachiation_model import TORQUE_LIMITS
from brachiation_model.paper import Setpoint

ANGLES = slice(0, None, 2)   # the joint angles of x = [q0, dq0, q1, dq1, ...] (any robot)
STEADY_WINDOW_S = 10.0   # [s] default window of rmse_steady
SETTLING_BAND = 0.01     # [rad, rad/s] default band of settling and of the passive joint's rest


@dataclass
class RunData:
    """Time series of one run (times in s, relative to the run's start).

    Attributes
    ----------
    t : (N,) true-state times;  x : (N, 6) true states;  u : (N, 2) applied torque at those times
        (another robot: (N, 2J) states of J joints, (N, M) torques).
    setpoints : schedule, sorted by time, the first at or before t[0].
    t_est, x_est : estimate times (M,) and estimates (M, 6), optional.
    solve_time_us : (K,) per-tick solve times; riccati_ok : (K,) bool, optional.
    torque_limits : (2,) actuator limits [N·m], for the chatter metric.
    reference : (N, 3) target angles [rad] at the times ``t`` (NaN where unknown), optional:
        the run is then judged against this reference instead of ``setpoints``.
    passive_joints : indices of the passive joints (the paper's robot: joint 3, index 2), for
        the unactuated-convergence metric (the largest over them).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    setpoints: Sequence[Setpoint]
    torque_limits: tuple = TORQUE_LIMITS
    t_est: Optional[np.ndarray] = None
    x_est: Optional[np.ndarray] = None
    solve_time_us: Optional[np.ndarray] = None
    riccati_ok: Optional[np.ndarray] = None
    reference: Optional[np.ndarray] = None
    passive_joints: tuple = (2,)


def chatter_fraction(u, torque_limits: Sequence[float] = TORQUE_LIMITS,
                     threshold: float = 0.1) -> float:
    """Fraction of ticks where some torque jumps by more than ``threshold`` of its range.

    ``range_i = 2 * torque_limits[i]``; a tick ``k >= 1`` chatters when
    ``max_i |u[k, i] - u[k-1, i]| / range_i > threshold``.  The fraction is over the
    ``N - 1`` consecutive pairs.

    Parameters
    ----------
    u : (N, m) array_like
        Torque history [N m].
    torque_limits : m floats
        Symmetric limits [N m].
    threshold : float
        Jump size as a fraction of the range (default 10 %).

    Returns
    -------
    float
        In [0, 1]; 0 for fewer than 2 samples.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[0] < 2:
        return 0.0
    rng = 2.0 * np.asarray(torque_limits, dtype=float)
    jumps = np.abs(np.diff(u, axis=0)) > threshold * rng
    return float(np.count_nonzero(jumps.any(axis=1))) / (u.shape[0] - 1)


def setpoint_states(t: np.ndarray, setpoints: Sequence[Setpoint]) -> np.ndarray:
    """x_d(t) for each time: the latest setpoint's angles with zero rates, shape (N, 6)
    (2J for J joints)."""
    starts = np.array([s.t for s in setpoints])
    index = np.clip(np.searchsorted(starts, t, side='right') - 1, 0, len(setpoints) - 1)
    thetas = np.array([s.theta for s in setpoints], dtype=float)
    x_d = np.zeros((len(t), 2 * thetas.shape[1]))
    x_d[:, ANGLES] = thetas[index]
    return x_d


def _rmse(error: np.ndarray) -> list[float]:
    return np.sqrt(np.mean(error ** 2, axis=0)).tolist() if len(error) else \
        [None] * error.shape[1]


def target_states(run: RunData) -> np.ndarray:
    """x_d(t) the run is judged and drawn against, shape (N, 6): the reference's angles with
    NaN rates when the run has a ``reference``, else :func:`setpoint_states`."""
    if run.reference is None:
        return setpoint_states(run.t, run.setpoints)
    x_d = np.full(run.x.shape, np.nan)
    x_d[:, ANGLES] = run.reference
    return x_d


def _tracking_metrics(run: RunData) -> dict:
    """The metrics of a run judged against its ``reference`` (module docstring)."""
    error = run.x - target_states(run)
    rmse = []
    for i in range(run.x.shape[1]):
        known = np.isfinite(error[:, i])
        rmse.append(float(np.sqrt(np.mean(error[known, i] ** 2))) if known.any() else None)
    return {'judged_against': 'reference', 'rmse': rmse, 'rmse_steady': [None] * len(rmse),
            'steady_window_s': [], 'settling_time_s': [], 'unactuated_converged': None,
            'unactuated_last_second': None}


def _segments(run: RunData) -> list[tuple[float, float, Setpoint]]:
    """(start, end, setpoint) of every setpoint segment inside the run.

    A segment holds the samples ``start <= t < end``; the last one also the run's last sample.
    Setpoints superseded at or before the run's start have no segment.
    """
    first, end = float(run.t[0]), float(run.t[-1])
    points = [s for i, s in enumerate(run.setpoints) if s.t <= end and not (
        i + 1 < len(run.setpoints) and run.setpoints[i + 1].t <= first)]
    bounds = [max(s.t, first) for s in points] + [end]
    return [(bounds[i], bounds[i + 1], points[i]) for i in range(len(points))]


def settling_time(t: np.ndarray, angle_error: np.ndarray, start: float, end: float,
                  band: float, include_end: bool = True) -> Optional[float]:
    """Time after ``start`` from which every angle error stays within ``band`` until ``end``.

    ``include_end=False`` leaves out a sample at ``end`` (the next segment's first sample, whose
    error is already measured from the next setpoint).
    """
    inside = (t >= start) & ((t <= end) if include_end else (t < end))
    times, errors = t[inside], angle_error[inside]
    if len(times) == 0:
        return None
    outside = np.any(np.abs(errors) > band, axis=1)
    if outside[-1]:
        return None
    if not outside.any():
        return 0.0
    last_out = np.nonzero(outside)[0][-1]
    return float(times[last_out + 1] - start)


def compute_metrics(run: RunData, steady_window: float = STEADY_WINDOW_S,
                    settling_band: float = SETTLING_BAND) -> dict:
    """All metrics of :mod:`brachiation_experiments.analysis` for one run, as a JSON-able dict."""
    x_d = setpoint_states(run.t, run.setpoints)
    error = run.x - x_d
    steady = np.zeros(len(run.t), dtype=bool)
    settling = []
    segments = _segments(run)
    for k, (start, end, setpoint) in enumerate(segments):
        last = k == len(segments) - 1
        before_end = (run.t <= end) if last else (run.t < end)
        steady |= (run.t >= max(start, end - steady_window)) & before_end
        settling.append(settling_time(run.t, error[:, ANGLES], start, end, settling_band,
                                      include_end=last))
    dt = np.diff(run.t, prepend=run.t[0])
    last_second = run.t >= run.t[-1] - 1.0
    passive = [2 * j for j in run.passive_joints]          # joint 3: x[4], x[5]
    passive_error = float(np.max(np.abs(error[np.ix_(last_second, passive)])))
    passive_rate = float(np.max(np.abs(run.x[np.ix_(last_second, [i + 1 for i in passive])])))
    metrics = {
        'duration_s': float(run.t[-1] - run.t[0]),
        'samples': int(len(run.t)),
        'judged_against': 'setpoints',
        'rmse': _rmse(error),
        'rmse_steady': _rmse(error[steady]),
        'steady_window_s': [float(min(steady_window, end - start)) for start, end, _ in segments],
        'settling_time_s': settling,
        'u_peak': np.max(np.abs(run.u), axis=0).tolist(),
        'u_effort': np.sum(run.u ** 2 * dt[:, None], axis=0).tolist(),
        'unactuated_converged': bool(passive_error < settling_band
                                     and passive_rate < settling_band),
        'unactuated_last_second': {'angle_error_max': passive_error, 'rate_max': passive_rate},
        'chatter_fraction': chatter_fraction(run.u, run.torque_limits),
        'estimation_rmse': None,
        'riccati': None,
    }
    if run.reference is not None:
        metrics.update(_tracking_metrics(run))
    if run.t_est is not None and len(run.t_est):
        truth = np.column_stack([np.interp(run.t_est, run.t, run.x[:, i])
                                 for i in range(run.x.shape[1])])
        metrics['estimation_rmse'] = _rmse(run.x_est - truth)
    if run.solve_time_us is not None and len(run.solve_time_us):
        ok = np.asarray(run.riccati_ok, dtype=bool)
        metrics['riccati'] = {
            'solves': int(len(run.solve_time_us)),
            'failures': int(np.sum(~ok)),
            'solve_time_us_p50': float(np.percentile(run.solve_time_us, 50)),
            'solve_time_us_p99': float(np.percentile(run.solve_time_us, 99)),
        }
    return metrics
