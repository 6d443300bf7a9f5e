"""Estimation runs: a (possibly perturbed) plant observed by the filter, for studies and tests.

The plant is sim_node's core (:class:`brachiation_sim.simulator.Simulator`: RK4, torque
limits, seeded angle noise) and the estimator is the node's core
(:class:`~.estimator.StateEstimator`), stepped exactly as the nodes step them; only the torque
comes from a held value or a feedback of the estimate instead of the controller. For ``k = 0 ..
n_steps - 1``::

    y_k     = C x_k + v_k                         (v_k ~ N(0, noise_std^2 I), optional)
    xhat_k  = estimator.advance(k dt, y_k, u_{k-1})   (predict with the held torque, update)
    u_k     = u(k dt, xhat_k)  or the constant u
    x_{k+1} = simulator.step() with u_k held over dt

so ``x_hat[k]`` is the posterior estimate of ``x_true[k]``, the value a controller would use at
``t = k dt``. Pure numerics, no I/O.
"""

from __future__ import annotations

from typing import Callable, NamedTuple, Optional, Sequence, Union

import numpy as np

from brachiation_model import RATE_INDICES, RobotParams

from brachiation_estimator.estimator import EstimatorConfig, StateEstimator
from brachiation_estimator.filter_config import FilterConfig
from brachiation_estimator.hinf_filter import HInfinityKalmanFilter
from brachiation_sim.sim_config import SimConfig
from brachiation_sim.simulator import Simulator

__all__ = ['EstimationRun', 'run_estimation', 'rmse']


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
        :class:`~brachiation_estimator.hinf_recursion.FilterHealth` code of each update.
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


def run_estimation(config: FilterConfig, plant_params: RobotParams, x0_plant: Sequence[float],
                   u: InputLike, dt: float, n_steps: int, *, noise_std: float = 0.0,
                   seed: int = 0, plant_substeps: int = 4, init_from_measurement: bool = True,
                   drop: Optional[Callable[[int], bool]] = None) -> EstimationRun:
    """Simulate the plant and run the estimator on its (noisy) angle measurements.

    Parameters
    ----------
    config : FilterConfig
        Filter tuning; its ``params`` is the filter's nominal model.
    plant_params : RobotParams
        The plant's (possibly perturbed) parameters, torque limits included.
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
    seed : int
        Seed of the simulator's noise generator.
    plant_substeps : int
        RK4 substeps of the plant (4 by default, so plant and filter do not share an integrator).
    init_from_measurement : bool
        Start the filter at the first measured angles with zero rates (else ``config.x0``).
    drop : callable ``drop(k) -> bool``, optional
        Sample indices whose measurement is missing (the estimator predicts through them).
    """
    sim = Simulator(SimConfig(step_size=dt, substeps=plant_substeps,
                              initial_state=tuple(float(v) for v in x0_plant),
                              angle_noise_sigma=noise_std, seed=seed, model=plant_params))
    estimator = StateEstimator(EstimatorConfig(
        filter=config, init_from_first_measurement=init_from_measurement, rate=1.0 / dt,
        max_gap=max(1.0, 10.0 * dt)))
    n = int(n_steps)
    xs, xh, pd = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    ys = np.empty((n, len(config.measured_indices)))
    health = np.empty(n, dtype=int)
    feedback = callable(u)
    held = np.zeros(2) if feedback else np.asarray(u, dtype=float)
    for k in range(n):
        y = sim.measure()
        if drop is not None and drop(k):
            y = np.full(len(y), np.nan)
        step = estimator.advance(k * dt, None if np.isnan(y).any() else y, held)
        xs[k], xh[k], pd[k], ys[k], health[k] = sim.state, step.x, step.P.diagonal(), y, \
            step.health
        if feedback:
            held = np.asarray(u(k * dt, step.x.copy()), dtype=float)
        sim.set_command(held)
        held = sim.applied_torque.copy()
        sim.step()
    return EstimationRun(np.arange(n) * dt, xs, xh, ys, pd, health, estimator.filter)


def rmse(run: EstimationRun, t_start: float = 0.0, indices: Sequence[int] = RATE_INDICES) -> float:
    """Root-mean-square estimation error over ``t >= t_start`` and the given state indices.

    Pooled over the selected components: ``sqrt(mean((x_hat - x)^2))`` [rad or rad/s].
    """
    sel = run.t >= t_start - 1e-12
    err = run.x_hat[sel][:, list(indices)] - run.x_true[sel][:, list(indices)]
    return float(np.sqrt(np.mean(err * err)))
