"""The planner's output record: one swing as sampled states and torques."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['SwingPlan']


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
