"""The planner's output record: one swing as sampled states and torques."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['SwingPlan', 'blended', 'minimum_jerk']


@dataclass(frozen=True, eq=False)
class SwingPlan:
    """One planned swing, in the frame of the holding gripper.

    Attributes
    ----------
    times : ndarray, shape (N,)
        Sample times from the swing's start [s], increasing, ``times[0] = 0``.
    states : ndarray, shape (N, 6)
        ``[th1, dth1, th2, dth2, th3, dth3]`` at the samples [rad, rad/s].
    torques : ndarray, shape (N, 2)
        Feedforward ``[T1, T2]`` [N m] (piecewise linear between samples).
    method : str
        ``'collocation'`` or ``'quasi_static'``.
    converged : bool
        Whether the optimiser met its tolerances (always True for the quasi-static path).
    max_defect : float
        Collocation: the largest trapezoidal defect [rad, rad/s]; quasi-static: the largest
        passive-joint residual [N m].
    message : str
        The optimiser's message ('' if none).
    """

    times: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    method: str = 'collocation'
    converged: bool = True
    max_defect: float = 0.0
    message: str = ''

    def __post_init__(self) -> None:
        """Check the shapes (``(N,)``, ``(N, 6)``, ``(N, 2)``, ``N >= 2``) and freeze the arrays."""
        times = np.array(self.times, dtype=float)
        states = np.array(self.states, dtype=float)
        torques = np.array(self.torques, dtype=float)
        n = times.shape[0] if times.ndim == 1 else -1
        if n < 2 or states.shape != (n, 6) or torques.shape != (n, 2):
            raise ValueError(f'SwingPlan needs times (N,), states (N, 6), torques (N, 2) with '
                             f'N >= 2, got {times.shape}, {states.shape}, {torques.shape}')
        if not np.all(np.diff(times) > 0.0):
            raise ValueError('SwingPlan times must increase')
        for name, array in (('times', times), ('states', states), ('torques', torques)):
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @property
    def duration(self) -> float:
        """``times[-1] - times[0]`` [s]."""
        return float(self.times[-1] - self.times[0])


def minimum_jerk(tau):
    """Minimum-jerk profile ``(s, ds/dtau, d2s/dtau2)`` at ``tau`` in [0, 1] (arrays):
    ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``, from 0 to 1 with zero slope and curvature at both ends.
    """
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau ** 2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def blended(plan: SwingPlan, start_delta, end_delta, t0: float = 0.0) -> SwingPlan:
    r"""``plan`` bent to a slightly different start and goal, on the clock ``t0 + times``.

    The actuated angles get :math:`(1 - s(\tau))\,\delta_0 + s(\tau)\,\delta_1` added,
    :math:`\tau = t/T` and :math:`s` the minimum-jerk profile (so the offset is ``start_delta``
    at the start, ``end_delta`` at the end, with zero rate and acceleration at both); their rates
    get the time derivative; the passive angle gets :math:`-\delta_{\theta_1}` so link 3's
    absolute direction is unchanged (the passive link cannot be steered). Torques are kept.
    Used to reuse a cached plan when the pivot and the bar are a few millimetres off the
    planned geometry.

    Parameters
    ----------
    plan : SwingPlan
    start_delta, end_delta : pair of float
        ``(d th1, d th2)`` at the start and at the end [rad].
    t0 : float
        Time of the plan's first sample [s].
    """
    start_delta = np.asarray(start_delta, dtype=float)
    end_delta = np.asarray(end_delta, dtype=float)
    s, ds, _dds = minimum_jerk((plan.times - plan.times[0]) / plan.duration)
    ds = ds / plan.duration
    offset = (1.0 - s)[:, None] * start_delta + s[:, None] * end_delta
    rate = ds[:, None] * (end_delta - start_delta)
    states = np.array(plan.states)
    states[:, 0] += offset[:, 0]
    states[:, 2] += offset[:, 1]
    states[:, 1] += rate[:, 0]
    states[:, 3] += rate[:, 1]
    states[:, 4] -= offset[:, 0]
    states[:, 5] -= rate[:, 0]
    return SwingPlan(times=t0 + plan.times - plan.times[0], states=states, torques=plan.torques,
                     method=plan.method, converged=plan.converged, max_defect=plan.max_defect,
                     message=plan.message)
