r"""One swing by direct collocation: from the hanging state to the free gripper on the next bar.

Trapezoidal collocation on ``N`` uniform nodes ``t_k = k h``, ``h = T/(N-1)``; the decision
vector is every node's state ``x_k`` and torque ``u_k`` (torques linear between nodes). The
problem is

.. math::
    \min\ \sum_k w_k h \frac{\|u_k\|^2}{u_s^2}
        + w_p \Big[(\theta_{1,N}+\theta_{3,N}-\tfrac{\pi}{2})^2
        + \big((\dot\theta_{1,N}+\dot\theta_{3,N})/\omega_3\big)^2\Big]

subject to the dynamics defects
:math:`x_{k+1} - x_k - \tfrac h2\,(f(x_k, u_k) + f(x_{k+1}, u_{k+1})) = 0` (the passive joint's
equation is part of :math:`f`), :math:`x_0 = x_{\mathrm{start}}`, the free gripper on the bar,
:math:`p_B(x_N) - P = (d_x, d_y)`, a small approach speed :math:`\|J_B \dot\theta_N\| \le v_a`,
and bounds :math:`|u_{k,j}| \le \eta\,T_{j,\max}`, :math:`|\dot\theta_{k,i}| \le \omega_{\max}`
(``w_k`` the trapezoid weights; ``u_s = 10`` N m scales the torques; the terminal term asks the
passive link to arrive hanging and quiet, which shortens the settle after the catch;
:math:`\omega_3 = \sqrt{G_3'/M_{33}}` its pendulum frequency). The constraint Jacobian is
assembled sparse from the model's exact :func:`~brachiation_model.linearize` blocks
(``-I - h/2 A_k``, ``I - h/2 A_{k+1}``, ``-h/2 B_k``, ``-h/2 B_{k+1}``) and handed to SLSQP.
The initial guess is the quasi-static path (:mod:`.quasi_static`).

Plans are cached by their inputs (the frozen :class:`SwingProblem`, whose parameters are a
hashable :class:`~brachiation_model.RobotParams`): in memory (LRU) and, with ``cache_dir``, on
disk as ``.npz`` files named by a hash of the problem.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import scipy.optimize
import scipy.sparse

from brachiation_model import RobotParams, linearize, x_dot
from brachiation_model.hybrid import free_gripper_jacobian, gripper_positions

from .quasi_static import quasi_static_swing
from .swing_plan import SwingPlan

__all__ = ['SwingProblem', 'plan_swing', 'trapezoid_defects', 'PlanningError']

TORQUE_SCALE = 10.0
"""``u_s`` [N m]: torques are penalised as ``(u / u_s)^2``, of order one for this robot."""


class PlanningError(RuntimeError):
    """The optimiser did not find a plan that meets the collocation tolerance."""


@dataclass(frozen=True)
class SwingProblem:
    """The inputs of one swing (hashable: the cache key).

    Attributes
    ----------
    start : tuple of 6 float
        State at the swing's start, in the holding gripper's frame [rad, rad/s].
    target : tuple of 2 float
        Next bar relative to the holding bar ``(dx, dy)`` [m].
    params : RobotParams
        The model of the holding frame.
    duration : float
        Swing time ``T`` [s].
    nodes : int
        Collocation nodes ``N``.
    approach_speed : float
        Largest free-gripper speed at the bar [m/s].
    rate_limit : float
        ``|dth_i| <= rate_limit`` at every node [rad/s].
    torque_fraction : float
        ``|T_j| <= torque_fraction * T_j,max``: headroom for the feedback.
    passive_weight : float
        ``w_p`` of the terminal passive-link term.
    tolerance : float
        SLSQP's ``ftol`` and the largest accepted defect.
    """

    start: tuple
    target: tuple
    params: RobotParams = dataclasses.field(default_factory=RobotParams)
    duration: float = 1.6
    nodes: int = 31
    approach_speed: float = 0.05
    rate_limit: float = 8.0
    torque_fraction: float = 0.8
    passive_weight: float = 10.0
    tolerance: float = 1e-6

    def __post_init__(self) -> None:
        """Coerce to floats and check the ranges (``ValueError`` naming the field)."""
        object.__setattr__(self, 'start', tuple(float(v) for v in self.start))
        object.__setattr__(self, 'target', tuple(float(v) for v in self.target))
        if len(self.start) != 6 or len(self.target) != 2:
            raise ValueError('start must have 6 entries and target 2')
        for name in ('duration', 'approach_speed', 'rate_limit', 'torque_fraction', 'tolerance'):
            if not getattr(self, name) > 0.0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)!r}')
        if self.nodes < 3:
            raise ValueError(f'nodes must be >= 3, got {self.nodes!r}')

    def key(self) -> str:
        """A stable hash of every input (the disk cache's file name)."""
        text = repr((self.start, self.target, sorted(self.params.as_dict().items()),
                     self.duration, self.nodes, self.approach_speed, self.rate_limit,
                     self.torque_fraction, self.passive_weight, self.tolerance))
        return hashlib.sha256(text.encode()).hexdigest()[:24]


def trapezoid_defects(states, torques, times, params) -> np.ndarray:
    """``x_{k+1} - x_k - h_k/2 (f_k + f_{k+1})`` for every interval, shape ``(N-1, 6)``."""
    f = np.array([x_dot(x, u, params) for x, u in zip(states, torques)])
    h = np.diff(times)[:, None]
    return states[1:] - states[:-1] - 0.5 * h * (f[1:] + f[:-1])


class _Transcription:
    """Index bookkeeping, objective and constraints of one :class:`SwingProblem`."""

    def __init__(self, problem: SwingProblem) -> None:
        self.p = problem
        self.n = problem.nodes
        self.h = problem.duration / (self.n - 1)
        self.nx = 6 * self.n
        self.size = 8 * self.n
        weights = np.full(self.n, self.h)
        weights[[0, -1]] *= 0.5
        self.weights = np.repeat(weights, 2) / TORQUE_SCALE ** 2
        k = problem.params._dyn
        self.omega3 = math.sqrt(k[9] / k[6])   # sqrt(m3 g l3/2 / M33): link 3's pendulum
        self.pivot = (0.0, problem.params.l1 + problem.params.l2)
        self.goal = np.array((self.pivot[0] + problem.target[0],
                              self.pivot[1] + problem.target[1]))

    def split(self, z):
        return z[:self.nx].reshape(self.n, 6), z[self.nx:].reshape(self.n, 2)

    # objective ---------------------------------------------------------------------------
    def objective(self, z):
        x, _u = self.split(z)
        u = z[self.nx:]
        end = x[-1]
        angle = end[0] + end[4] - 0.5 * math.pi
        spin = (end[1] + end[5]) / self.omega3
        return float(self.weights @ (u * u) + self.p.passive_weight * (angle ** 2 + spin ** 2))

    def objective_grad(self, z):
        x, _u = self.split(z)
        grad = np.zeros(self.size)
        grad[self.nx:] = 2.0 * self.weights * z[self.nx:]
        end = x[-1]
        base = 6 * (self.n - 1)
        angle = end[0] + end[4] - 0.5 * math.pi
        spin = (end[1] + end[5]) / self.omega3
        grad[[base + 0, base + 4]] += 2.0 * self.p.passive_weight * angle
        grad[[base + 1, base + 5]] += 2.0 * self.p.passive_weight * spin / self.omega3
        return grad

    # equality constraints: defects, start, goal ----------------------------------------------
    def equalities(self, z):
        x, u = self.split(z)
        f = np.array([x_dot(xk, uk, self.p.params) for xk, uk in zip(x, u)])
        defects = x[1:] - x[:-1] - 0.5 * self.h * (f[1:] + f[:-1])
        start = x[0] - np.array(self.p.start)
        goal = gripper_positions(x[-1], self.p.params)[1] - self.goal
        return np.concatenate((defects.ravel(), start, goal))

    def equalities_jac(self, z) -> scipy.sparse.csr_matrix:
        """Sparse Jacobian of :meth:`equalities`: banded defect blocks, start, goal rows."""
        x, u = self.split(z)
        n, h = self.n, self.h
        blocks = [linearize(xk, uk, self.p.params) for xk, uk in zip(x, u)]
        a = np.array([b[0] for b in blocks])          # (N, 6, 6)
        b = np.array([b[1] for b in blocks])          # (N, 6, 2)
        eye = np.eye(6)
        rows, cols, vals = [], [], []

        def put(row0, col0, block):
            r, c = np.indices(block.shape)
            rows.append((row0 + r).ravel())
            cols.append((col0 + c).ravel())
            vals.append(block.ravel())

        for k in range(n - 1):
            put(6 * k, 6 * k, -eye - 0.5 * h * a[k])
            put(6 * k, 6 * k + 6, eye - 0.5 * h * a[k + 1])
            put(6 * k, self.nx + 2 * k, -0.5 * h * b[k])
            put(6 * k, self.nx + 2 * k + 2, -0.5 * h * b[k + 1])
        base = 6 * (n - 1)
        put(base, 0, eye)
        jac_b = free_gripper_jacobian(x[-1, 0::2], self.p.params)
        end = 6 * (n - 1)
        for i in range(3):                            # angles sit at even state indices
            put(base + 6, end + 2 * i, jac_b[:, i:i + 1])
        shape = (6 * (n - 1) + 8, self.size)
        return scipy.sparse.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape)

    # inequality: approach speed --------------------------------------------------------------
    def approach(self, z):
        x, _u = self.split(z)
        v = free_gripper_jacobian(x[-1, 0::2], self.p.params) @ x[-1, 1::2]
        return np.array([self.p.approach_speed ** 2 - v @ v])

    def approach_jac(self, z):
        x, _u = self.split(z)
        end = x[-1]
        theta, rates = end[0::2], end[1::2]
        jac_b = free_gripper_jacobian(theta, self.p.params)
        v = jac_b @ rates
        row = np.zeros(self.size)
        base = 6 * (self.n - 1)
        row[base + 1:base + 6:2] = -2.0 * (jac_b.T @ v)
        step = 1e-7          # d(J_B)/d(theta) by central differences: two tiny evaluations
        for i in range(3):
            dtheta = np.zeros(3)
            dtheta[i] = step
            dj = (free_gripper_jacobian(theta + dtheta, self.p.params)
                  - free_gripper_jacobian(theta - dtheta, self.p.params)) / (2 * step)
            row[base + 2 * i] = -2.0 * v @ (dj @ rates)
        return row[None, :]

    def bounds(self):
        lower = np.full(self.size, -np.inf)
        upper = np.full(self.size, np.inf)
        for i in (1, 3, 5):
            lower[i:self.nx:6] = -self.p.rate_limit
            upper[i:self.nx:6] = self.p.rate_limit
        limits = np.array(self.p.params.torque_limits) * self.p.torque_fraction
        lower[self.nx:] = -np.tile(limits, self.n)
        upper[self.nx:] = np.tile(limits, self.n)
        return scipy.optimize.Bounds(lower, upper)

    def initial_guess(self):
        guess = quasi_static_swing(self.p.start[0::2], self.p.target, self.p.params,
                                   self.p.duration, self.n)
        states = guess.states.copy()
        states[0] = self.p.start
        return np.concatenate((states.ravel(), guess.torques.ravel()))


def _solve(problem: SwingProblem) -> SwingPlan:
    tr = _Transcription(problem)
    constraints = [
        {'type': 'eq', 'fun': tr.equalities, 'jac': lambda z: tr.equalities_jac(z).toarray()},
        {'type': 'ineq', 'fun': tr.approach, 'jac': tr.approach_jac},
    ]
    result = scipy.optimize.minimize(tr.objective, tr.initial_guess(), jac=tr.objective_grad,
                                     bounds=tr.bounds(), constraints=constraints,
                                     method='SLSQP',
                                     options={'maxiter': 300, 'ftol': problem.tolerance})
    states, torques = tr.split(result.x)
    times = np.linspace(0.0, problem.duration, problem.nodes)
    defect = float(np.abs(tr.equalities(result.x)).max())
    return SwingPlan(times=times, states=states.copy(), torques=torques.copy(),
                     method='collocation', converged=bool(result.success),
                     max_defect=defect, message=str(result.message))


@functools.lru_cache(maxsize=256)
def _cached(problem: SwingProblem) -> SwingPlan:
    return _solve(problem)


def _load(path: Path) -> SwingPlan:
    with np.load(path) as data:
        return SwingPlan(times=data['times'], states=data['states'], torques=data['torques'],
                         method='collocation', converged=bool(data['converged']),
                         max_defect=float(data['max_defect']), message=str(data['message']))


def plan_swing(problem: SwingProblem, cache_dir: Optional[Path] = None,
               strict: bool = True) -> SwingPlan:
    """Plan one swing (see the module docstring), from the cache when the same inputs were planned.

    Parameters
    ----------
    problem : SwingProblem
        The inputs.
    cache_dir : path, optional
        Directory of the disk cache (created if missing); ``None``: in memory only.
    strict : bool
        Raise :class:`PlanningError` when the optimiser fails or a defect exceeds
        ``100 * tolerance``; else return the plan with ``converged = False``.

    Returns
    -------
    SwingPlan
    """
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / f'swing-{problem.key()}.npz'
        if path.is_file():
            plan = _load(path)
        else:
            plan = _cached(problem)
            path.parent.mkdir(parents=True, exist_ok=True)
            np.savez(path, times=plan.times, states=plan.states, torques=plan.torques,
                     converged=plan.converged, max_defect=plan.max_defect, message=plan.message)
    else:
        plan = _cached(problem)
    if strict and (not plan.converged or plan.max_defect > 100.0 * problem.tolerance):
        raise PlanningError(f'swing to {problem.target} not planned: {plan.message} '
                            f'(largest defect {plan.max_defect:.2e})')
    return plan
