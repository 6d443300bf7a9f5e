"""Open-loop estimation runs: a (possibly perturbed) plant observed by the filter.

Used by the tests, the benchmark and the numbers in ``docs/estimator.md``. Pure numerics, no I/O.

Sampling convention (one sample per ``dt``), for ``k = 0 .. n_steps - 1``::

    y_k      = C x_k + v_k                       (v_k ~ N(0, noise_std^2 I), optional)
    xhat_k   = filter.update(y_k) -> posterior    (recorded)
    filter.predict(u_k, dt)
    x_{k+1}  = RK4(plant_params, x_k, u_k, dt, plant_substeps)

so ``x_hat[k]`` is the posterior estimate of ``x_true[k]``, the value a controller would use at
``t = k dt``.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple, Optional, Sequence, Union

import numpy as np

from brachiation_model import ANGLE_INDICES, RATE_INDICES, RobotParams, rk4_step

from .filter_config import FilterConfig
from .hinf_filter import HInfinityKalmanFilter

__all__ = ['EstimationRun', 'run_estimation', 'rmse', 'initial_estimate']


InputLike = Union[Sequence[float], np.ndarray, Callable[[float, np.ndarray], np.ndarray]]


class EstimationRun(NamedTuple):
    """Result of :func:`run_estimation`.

    Attributes
    ----------
    t : ndarray (n,)
        Sample times [s].
    x_true, x_hat : ndarray (n, 6)
        Plant state and posterior estimate at each sample [rad, rad/s].
    y : ndarray (n, m)
        The measurements given to the filter [rad] (NaN where dropped).
    P_diag : ndarray (n, 6)
        Diagonal of the posterior covariance at each sample.
    health : ndarray (n,) of int
        :class:`~.hinf_filter.FilterHealth` code of each update.
    filter : HInfinityKalmanFilter
        The filter after the run (counters, final ``P``).
    """

    t: np.ndarray
    x_true: np.ndarray
    x_hat: np.ndarray
    y: np.ndarray
    P_diag: np.ndarray
    health: np.ndarray
    filter: HInfinityKalmanFilter


def initial_estimate(y0: np.ndarray,
                     measured_indices: Sequence[int] = ANGLE_INDICES) -> np.ndarray:
    """The first measured angles with zero rates: ``x0 = [y1, 0, y2, 0, y3, 0]``."""
    x0 = np.zeros(6)
    x0[list(measured_indices)] = y0
    return x0


def run_estimation(config: FilterConfig, plant_params: RobotParams, x0_plant: Sequence[float],
                   u: InputLike, dt: float, n_steps: int, *, noise_std: float = 0.0,
                   rng: Optional[np.random.Generator] = None, plant_substeps: int = 4,
                   init_from_measurement: bool = True,
                   drop: Optional[Callable[[int], bool]] = None) -> EstimationRun:
    """Simulate the plant and run the filter on its (noisy) angle measurements.

    Parameters
    ----------
    config : FilterConfig
        Filter tuning; its ``params`` is the filter's nominal model.
    plant_params : RobotParams
        The plant's (possibly perturbed) parameters.
    x0_plant : (6,)
        Initial plant state [rad, rad/s].
    u : (2,) or callable ``u(t, x_hat) -> (2,)``
        Held torque [N m], or a feedback of the estimate (closed-loop-like runs).
    dt : float
        Sample period [s].
    n_steps : int
        Number of samples.
    noise_std : float
        Standard deviation of the angle noise [rad].
    rng : numpy Generator, optional
        Noise source (default ``np.random.default_rng(0)``).
    plant_substeps : int
        RK4 substeps of the plant (4 by default, so plant and filter do not share an integrator).
    init_from_measurement : bool
        Start the filter at :func:`initial_estimate` of the first measurement (else ``config.x0``).
    drop : callable ``drop(k) -> bool``, optional
        Sample indices whose measurement is replaced by NaN (missing).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    filt = HInfinityKalmanFilter(config)
    idx = list(config.measured_indices)
    x = np.array(x0_plant, dtype=float)
    n = int(n_steps)
    xs = np.empty((n, 6))
    xh = np.empty((n, 6))
    ys = np.empty((n, len(idx)))
    pd = np.empty((n, 6))
    health = np.empty(n, dtype=int)
    feedback = callable(u)
    u_const = None if feedback else np.asarray(u, dtype=float)
    for k in range(n):
        y = x[idx] + (noise_std * rng.standard_normal(len(idx)) if noise_std > 0.0 else 0.0)
        if drop is not None and drop(k):
            y = np.full(len(idx), np.nan)
        if k == 0 and init_from_measurement:
            filt.reset(initial_estimate(y, idx))
        health[k] = filt.update(y)
        xs[k] = x
        xh[k] = filt.x
        pd[k] = filt.P.diagonal()
        ys[k] = y
        uk = np.asarray(u(k * dt, filt.x), dtype=float) if feedback else u_const
        filt.predict(uk, dt)
        x = rk4_step(x, uk, dt, plant_params, substeps=plant_substeps)
    return EstimationRun(np.arange(n) * dt, xs, xh, ys, pd, health, filt)


def rmse(run: EstimationRun, t_start: float = 0.0, indices: Sequence[int] = RATE_INDICES) -> float:
    """Root-mean-square estimation error over ``t >= t_start`` and the given state indices.

    Pooled over the selected components: ``sqrt(mean((x_hat - x)^2))`` [rad or rad/s].
    """
    sel = run.t >= t_start - 1e-12
    err = run.x_hat[sel][:, list(indices)] - run.x_true[sel][:, list(indices)]
    return float(np.sqrt(np.mean(err * err)))
