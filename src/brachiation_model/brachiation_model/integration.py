"""Fixed-step classic Runge-Kutta integration of the robot model.

Shared by the simulator (plant propagation) and the estimator (prediction step), so both
discretise the continuous model identically. The input is held constant over each step (zero-order
hold), matching a sampled-data controller.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from . import kernels as _kernels
from .dynamics import _accel, _floats, validate_input, validate_state
from .errors import ModelInputError
from .params import PAPER, RobotParams

__all__ = ['rk4_step', 'integrate']


def _rk4(k, s, T1, T2, h, n):
    """``n`` RK4 steps of size ``h`` on the 6-tuple ``s``, constant input; returns a 6-tuple."""
    t1, w1, t2, w2, t3, w3 = s
    hh = 0.5 * h
    h6 = h / 6.0
    for _ in range(n):
        a1, a2, a3 = _accel(k, t1, w1, t2, w2, t3, w3, T1, T2)
        v1, v2, v3 = w1 + hh * a1, w2 + hh * a2, w3 + hh * a3
        b1, b2, b3 = _accel(k, t1 + hh * w1, v1, t2 + hh * w2, v2, t3 + hh * w3, v3, T1, T2)
        y1, y2, y3 = w1 + hh * b1, w2 + hh * b2, w3 + hh * b3
        c1, c2, c3 = _accel(k, t1 + hh * v1, y1, t2 + hh * v2, y2, t3 + hh * v3, y3, T1, T2)
        z1, z2, z3 = w1 + h * c1, w2 + h * c2, w3 + h * c3
        d1, d2, d3 = _accel(k, t1 + h * y1, z1, t2 + h * y2, z2, t3 + h * y3, z3, T1, T2)
        t1 += h6 * (w1 + 2.0 * (v1 + y1) + z1)
        t2 += h6 * (w2 + 2.0 * (v2 + y2) + z2)
        t3 += h6 * (w3 + 2.0 * (v3 + y3) + z3)
        w1 += h6 * (a1 + 2.0 * (b1 + c1) + d1)
        w2 += h6 * (a2 + 2.0 * (b2 + c2) + d2)
        w3 += h6 * (a3 + 2.0 * (b3 + c3) + d3)
    return t1, w1, t2, w2, t3, w3


def rk4_step(x, u, dt: float, params: RobotParams, substeps: int = 1) -> np.ndarray:
    """Advance the state by ``dt`` seconds with the input ``u`` held constant.

    Classic 4th-order Runge-Kutta with ``substeps`` equal sub-steps of ``dt / substeps``.
    No validation (hot path): ``x`` must be a flat length-6 state, ``u`` a length-2 input,
    ``substeps`` a positive int.

    Returns
    -------
    ndarray, shape (6,)
        The new state (a new array; ``x`` is not modified).
    """
    if params.robot != PAPER:               # another robot: the generic model's RK4
        return params.tree.rk4_step(x, u, dt, substeps)
    if _kernels.is_compiled():
        return _kernels.compiled_module().rk4_step(params, x, u, dt, substeps)
    T1, T2 = _floats(u)
    return np.array(_rk4(params._dyn, _floats(x), T1, T2, dt / substeps, substeps))


def integrate(x0, u_of_t_or_const, dt: float, n_steps: int, params: RobotParams,
              substeps: int = 1, t0: float = 0.0) -> np.ndarray:
    """Integrate ``n_steps`` RK4 steps of size ``dt`` from ``x0``.

    Parameters
    ----------
    x0 : array_like, shape (6,)
        Initial state (validated).
    u_of_t_or_const : array_like, shape (2,), or callable
        A constant input, or a function ``u(t) -> [T1, T2]`` called once per step at the step's
        start time ``t = t0 + k dt`` and held over that step (zero-order hold).
    dt : float
        Step [s], > 0.
    n_steps : int
        Number of steps, >= 0.
    params : RobotParams
    substeps : int
        RK4 sub-steps per step, >= 1.
    t0 : float
        Time of ``x0`` [s] (only passed to a callable input).

    Returns
    -------
    ndarray, shape (n_steps + 1, 6)
        Row ``k`` is the state at ``t0 + k dt``; row 0 is ``x0``.

    Raises
    ------
    ModelInputError
        On a malformed ``x0``, constant input, ``dt``, ``n_steps`` or ``substeps``.
    """
    x0 = validate_state(x0, 'x0', params)
    if not isinstance(dt, numbers.Real) or not math.isfinite(dt) or dt <= 0.0:
        raise ModelInputError(f'dt must be a finite number > 0, got {dt!r}')
    if isinstance(n_steps, bool) or not isinstance(n_steps, numbers.Integral) or n_steps < 0:
        raise ModelInputError(f'n_steps must be an int >= 0, got {n_steps!r}')
    if isinstance(substeps, bool) or not isinstance(substeps, numbers.Integral) or substeps < 1:
        raise ModelInputError(f'substeps must be an int >= 1, got {substeps!r}')
    if params.robot != PAPER:
        u_const = None if callable(u_of_t_or_const) else validate_input(u_of_t_or_const,
                                                                        params=params)
        out = [x0]
        for i in range(int(n_steps)):
            u = u_of_t_or_const(t0 + i * dt) if u_const is None else u_const
            out.append(params.tree.rk4_step(out[-1], u, dt, int(substeps)))
        return np.array(out)
    k = params._dyn
    h = dt / substeps
    n = int(substeps)
    s = tuple(x0.tolist())
    out = [s]
    if callable(u_of_t_or_const):
        u_fn = u_of_t_or_const
        for i in range(int(n_steps)):
            T1, T2 = _floats(u_fn(t0 + i * dt))
            s = _rk4(k, s, T1, T2, h, n)
            out.append(s)
    else:
        T1, T2 = validate_input(u_of_t_or_const).tolist()
        for _ in range(int(n_steps)):
            s = _rk4(k, s, T1, T2, h, n)
            out.append(s)
    return np.array(out)
