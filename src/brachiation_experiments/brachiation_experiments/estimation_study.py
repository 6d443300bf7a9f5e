"""Estimation runs: a (possibly perturbed) plant observed by the filter, for studies and tests.

A run is the offline loop (:class:`~.offline_loop.OfflineLoop`, the one in-process plant loop:
sim_node's plant core and loop policy, the estimator node's :class:`~.estimator.StateEstimator`),
with the controller loop replaced by the study's torque: a held value, or a feedback of the
estimate. For ``k = 0 .. n_steps - 1`` (``t_k = k dt`` as a message stamp carries it, whole ns)::

    y_k     = C x_k + v_k                         (v_k ~ N(0, noise_std^2 I), optional)
    xhat_k  = estimator.advance(t_k, y_k, u_{k-1})   (predict with the held torque, update)
    u_k     = u(t_k, xhat_k)  or the constant u   (a gated y_k: u_{k-1} held, as the controller)
    x_{k+1} = simulator step with u_k held over dt

so ``x_hat[k]`` is the posterior estimate of ``x_true[k]``, the value a controller would use at
``t_k``. Pure numerics, no I/O.
"""

from __future__ import annotations

from typing import Callable, NamedTuple, Optional, Sequence, Union

import numpy as np

from brachiation_control.controller_config import ControllerConfig
from brachiation_control.controller_loop import ControlMode, TickResult
from brachiation_control.controller_settings import ControllerNodeSettings
from brachiation_estimator.estimator import EstimatorConfig
from brachiation_estimator.filter_config import FilterConfig
from brachiation_estimator.hinf_filter import HInfinityKalmanFilter
from brachiation_experiments.offline_loop import LoopConfigs, OfflineLoop
from brachiation_model import RATE_INDICES, RobotParams
from brachiation_sim.sim_config import SimConfig
from brachiation_sim.sim_settings import SimNodeSettings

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
                   dropout: Optional[Sequence[float]] = None) -> EstimationRun:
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
    dropout : (start, duration), optional
        A window of simulated time [s] without measurements (the simulator's ``dropout``
        fault: the estimator predicts through it).
    """
    sim = SimConfig(step_size=dt, substeps=plant_substeps,
                    initial_state=tuple(float(v) for v in x0_plant),
                    angle_noise_sigma=noise_std, seed=seed, model=plant_params,
                    dropout=(0.0, 0.0) if dropout is None else tuple(dropout))
    estimator = EstimatorConfig(filter=config, init_from_first_measurement=init_from_measurement,
                                rate=1.0 / dt, max_gap=max(1.0, 10.0 * dt))
    configs = LoopConfigs(sim, estimator, ControllerConfig(control_period=dt),
                          ControllerNodeSettings(rate=1.0 / dt), SimNodeSettings())
    loop = OfflineLoop(None, configs=configs, commands=_StudyTorque(u))
    n = int(n_steps)
    xs, xh, pd = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    ys = np.full((n, len(config.measured_indices)), np.nan)
    health = np.empty(n, dtype=int)
    t = np.empty(n)
    for k in range(n):
        tick = loop.tick(step_plant=k < n - 1)
        t[k], xs[k], xh[k] = tick.ns * 1e-9, tick.x, tick.x_est
        pd[k], health[k] = tick.estimate.P.diagonal(), tick.estimate.health
        if tick.y is not None:
            ys[k] = tick.y
    return EstimationRun(t, xs, xh, ys, pd, health, loop.estimator.filter)


class _StudyTorque:
    """The command stage of an estimation run (:class:`~.offline_loop.CommandStage`): the held
    torque ``u``, or ``u(t, x_hat)``; a gated estimate holds the last command."""

    def __init__(self, u: InputLike) -> None:
        self._feedback = u if callable(u) else None
        self._last = np.zeros(2) if callable(u) else np.asarray(u, dtype=float)

    def on_gripper_state(self, fallen: bool) -> None:
        """No grippers in an estimation run."""

    def on_estimate(self, stamp: float, x_hat: np.ndarray, frame: str = '') -> TickResult:
        if self._feedback is not None:
            self._last = np.asarray(self._feedback(stamp, x_hat), dtype=float)
        return TickResult(ControlMode.ACTIVE, self._last, '')

    def on_gated_estimate(self) -> TickResult:
        return TickResult(ControlMode.HOLD, self._last, 'gated estimate')


def rmse(run: EstimationRun, t_start: float = 0.0, indices: Sequence[int] = RATE_INDICES) -> float:
    """Root-mean-square estimation error over ``t >= t_start`` and the given state indices.

    Pooled over the selected components: ``sqrt(mean((x_hat - x)^2))`` [rad or rad/s].
    """
    sel = run.t >= t_start - 1e-12
    err = run.x_hat[sel][:, list(indices)] - run.x_true[sel][:, list(indices)]
    return float(np.sqrt(np.mean(err * err)))
