"""Pure-Python closed-loop simulation of a controller on the robot model, and its metrics.

Used for tuning, tests and benchmarks.  The controller sees the TRUE plant state (no
estimator); the plant is :func:`brachiation_model.rk4_step` with its own (possibly perturbed)
:class:`~brachiation_model.RobotParams`; the torque is held over each control period
(zero-order hold).

The paper's eight setpoint schedules (Sec. 5) are available from :func:`paper_schedule`:
``theta_d(a) = [pi/a, 2 pi/a, pi/2 - pi/a]`` with

===  =======================================
1-3  a = 5, 4, 3.5 (constant)
4    a = 3 -> 3.8 at T/2
5    a = 2.6 -> 5
6    a = 4.2 -> 2.6
7    a = 3.8 -> 3   (garbled in the paper; our reading)
8    a = 3 -> 5
===  =======================================

Core module: numpy + ``brachiation_model`` only, no I/O.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Tuple

import numpy as np

from brachiation_model import RobotParams, rk4_step

from .controller_base import Controller
from .metrics import chatter_fraction

__all__ = [
    'paper_setpoint',
    'PAPER_SCHEDULE_A',
    'SetpointSchedule',
    'paper_schedule',
    'ClosedLoopResult',
    'SegmentMetrics',
    'simulate',
    'segment_metrics',
    'settling_time',
]

PAPER_SCHEDULE_A: Dict[int, Tuple[float, ...]] = {
    1: (5.0,), 2: (4.0,), 3: (3.5,),
    4: (3.0, 3.8), 5: (2.6, 5.0), 6: (4.2, 2.6), 7: (3.8, 3.0), 8: (3.0, 5.0),
}
"""Values of ``a`` per paper schedule (one value: constant; two: step at T/2)."""


def paper_setpoint(a: float) -> np.ndarray:
    """Paper setpoint ``[pi/a, 2 pi/a, pi/2 - pi/a]`` [rad] (a passive equilibrium for every a)."""
    return np.array((math.pi / a, 2.0 * math.pi / a, math.pi / 2.0 - math.pi / a))


@dataclass(frozen=True)
class SetpointSchedule:
    """Piecewise-constant joint-angle setpoints.

    Attributes
    ----------
    times : tuple of float
        Start time of each segment [s], increasing, ``times[0] == 0``.
    thetas : tuple of (3,) tuples
        Setpoint of each segment [rad].
    """

    times: Tuple[float, ...]
    thetas: Tuple[Tuple[float, float, float], ...]

    def __post_init__(self):
        if len(self.times) != len(self.thetas) or not self.times or self.times[0] != 0.0:
            raise ValueError('times and thetas must have equal, non-zero length and times[0] == 0')
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError('times must be increasing')

    def segment_index(self, t: float) -> int:
        """Index of the segment active at time ``t`` (a segment starts strictly after its time)."""
        k = 0
        for i in range(1, len(self.times)):
            if t > self.times[i]:
                k = i
        return k

    @classmethod
    def constant(cls, theta) -> 'SetpointSchedule':
        return cls((0.0,), (tuple(float(v) for v in theta),))


def paper_schedule(k: int, T: float = 40.0) -> SetpointSchedule:
    """Schedule ``k`` in 1..8 of the paper over a run of ``T`` seconds (step at ``T/2``)."""
    if k not in PAPER_SCHEDULE_A:
        raise ValueError(f'paper schedule must be 1..8, got {k!r}')
    a_vals = PAPER_SCHEDULE_A[k]
    thetas = tuple(tuple(paper_setpoint(a).tolist()) for a in a_vals)
    times = (0.0,) if len(a_vals) == 1 else (0.0, T / 2.0)
    return SetpointSchedule(times, thetas)


@dataclass(frozen=True)
class ClosedLoopResult:
    """Time histories of a closed-loop run (N control ticks).

    ``t[k]`` is the time of tick k, ``x[k]`` the plant state at that tick (the controller's
    input), ``u[k]`` the torque applied over ``[t[k], t[k] + dt)``, ``x_end`` the final state.
    """

    t: np.ndarray              # (N,) s
    x: np.ndarray              # (N, 6)
    u: np.ndarray              # (N, 2) N m, applied
    u_unclipped: np.ndarray    # (N, 2) N m
    theta_d: np.ndarray        # (N, 3) rad
    segment: np.ndarray        # (N,) int, schedule segment index
    riccati_ok: np.ndarray     # (N,) bool
    reused: np.ndarray         # (N,) bool
    saturated: np.ndarray      # (N,) bool (any joint)
    solve_us: np.ndarray       # (N,) us
    nk_iterations: np.ndarray  # (N,) int
    rho: np.ndarray            # (N,)
    V: np.ndarray              # (N,)
    messages: Tuple[Tuple[int, str], ...]   # (tick, message), non-empty messages (first 100)
    x_end: np.ndarray
    dt: float
    schedule: SetpointSchedule
    torque_limits: Tuple[float, float]
    failures: int

    @property
    def angle_error(self) -> np.ndarray:
        """(N, 3) joint-angle errors ``theta - theta_d`` [rad]."""
        return self.x[:, (0, 2, 4)] - self.theta_d

    def chatter(self, threshold: float = 0.1) -> float:
        return chatter_fraction(self.u, self.torque_limits, threshold)


def simulate(controller: Controller, plant: RobotParams, x0, schedule: SetpointSchedule,
             duration: float, dt: float = 1e-3, substeps: int = 1,
             disturbance=None) -> ClosedLoopResult:
    """Run ``controller`` in closed loop with the model plant.

    Parameters
    ----------
    controller : Controller
        Reset is NOT called (call ``controller.reset()`` yourself for a fresh run).
    plant : RobotParams
        Plant parameters (may differ from the controller's nominal model).
    x0 : (6,) array_like
        Initial plant state.
    schedule : SetpointSchedule
    duration : float
        Simulated time [s]; ``N = round(duration / dt)`` ticks.
    dt : float
        Control period [s] (torque held constant over it).
    substeps : int
        RK4 sub-steps of the plant per control period.
    disturbance : callable, optional
        ``d(t, x) -> (2,)`` torque added to the applied torque at the plant input [N m].

    Returns
    -------
    ClosedLoopResult
    """
    n = int(round(duration / dt))
    x = np.array(x0, dtype=float)
    t_arr = np.arange(n) * dt
    X = np.empty((n, 6))
    U = np.empty((n, 2))
    Uu = np.empty((n, 2))
    TH = np.empty((n, 3))
    SEG = np.empty(n, dtype=int)
    OK = np.empty(n, dtype=bool)
    RE = np.empty(n, dtype=bool)
    SAT = np.empty(n, dtype=bool)
    US = np.empty(n)
    IT = np.empty(n, dtype=int)
    RHO = np.empty(n)
    V = np.empty(n)
    msgs: List[Tuple[int, str]] = []
    seg = -1
    failures = 0
    for k in range(n):
        t = float(t_arr[k])
        s = schedule.segment_index(t)
        if s != seg:
            seg = s
            controller.set_setpoint(schedule.thetas[seg])
        out = controller.compute(x)
        X[k] = x
        U[k] = out.u
        Uu[k] = out.u_unclipped
        TH[k] = schedule.thetas[seg]
        SEG[k] = seg
        OK[k] = out.riccati_ok
        RE[k] = out.riccati_reused
        SAT[k] = out.saturated[0] or out.saturated[1]
        US[k] = out.solve_time_us
        IT[k] = out.nk_iterations
        RHO[k] = out.rho
        V[k] = out.V
        failures = out.failures
        if out.message and len(msgs) < 100:
            msgs.append((k, out.message))
        u = out.u if disturbance is None else out.u + np.asarray(disturbance(t, x), dtype=float)
        x = rk4_step(x, u, dt, plant, substeps)
    return ClosedLoopResult(t_arr, X, U, Uu, TH, SEG, OK, RE, SAT, US, IT, RHO, V, tuple(msgs), x,
                            dt, schedule, tuple(controller.config.torque_limits), failures)


def settling_time(t: np.ndarray, err: np.ndarray, tol: float = 0.01) -> float:
    """Time from ``t[0]`` after which every column of ``err`` stays within ``tol``.

    Returns ``inf`` if the error is outside the band at the last sample.
    """
    outside = np.any(np.abs(err) > tol, axis=1)
    if not outside.any():
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    if last == len(t) - 1:
        return math.inf
    return float(t[last + 1] - t[0])


@dataclass(frozen=True)
class SegmentMetrics:
    """Performance of one schedule segment."""

    segment: int
    t_start: float
    t_end: float
    settling_time: float          # s after the segment start (inf: never settled)
    steady_rmse: Tuple[float, float, float]   # per-angle RMSE over the last `window` s [rad]
    passive_error_end: float      # |th1 + th3 - pi/2| at the segment end [rad]
    passive_rate_end: float       # |dth3| at the segment end [rad/s]
    max_abs_u: Tuple[float, float]            # N m
    saturated_fraction: float
    chatter: float
    riccati_failures: int         # ticks without a fresh Riccati solution

    @property
    def steady_rmse_max(self) -> float:
        return max(self.steady_rmse)


def segment_metrics(res: ClosedLoopResult, tol: float = 0.01,
                    window: float = 10.0) -> List[SegmentMetrics]:
    """Per-segment settling time, steady-state RMSE (last ``window`` s) and torque statistics."""
    out = []
    err = res.angle_error
    for s in range(len(res.schedule.times)):
        idx = np.flatnonzero(res.segment == s)
        if idx.size == 0:
            continue
        t = res.t[idx]
        e = err[idx]
        t_end = float(t[-1] + res.dt)
        last = t >= t_end - window - 1e-12
        rmse = tuple(float(v) for v in np.sqrt(np.mean(e[last] ** 2, axis=0)))
        x_last = res.x[idx[-1]]
        u = res.u[idx]
        out.append(SegmentMetrics(
            segment=s, t_start=float(t[0]), t_end=t_end,
            settling_time=settling_time(t, e, tol),
            steady_rmse=rmse,
            passive_error_end=abs(x_last[0] + x_last[4] - math.pi / 2.0),
            passive_rate_end=abs(x_last[5]),
            max_abs_u=tuple(float(v) for v in np.max(np.abs(u), axis=0)),
            saturated_fraction=float(np.mean(res.saturated[idx])),
            chatter=chatter_fraction(u, res.torque_limits),
            riccati_failures=int(np.count_nonzero(~res.riccati_ok[idx])),
        ))
    return out
