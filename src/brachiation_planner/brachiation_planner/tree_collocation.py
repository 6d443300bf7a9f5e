r"""One swing of any planar tree by direct collocation: the free gripper from where it is to a bar.

The generalisation of :mod:`.collocation` (hard-wired to the paper's 3-link model) to a
:class:`~brachiation_model.planar_tree.PlanarTree` with any number of links, passive joints and
actuators (AcroMonk, RicMonk). Trapezoidal collocation on ``N`` uniform nodes,
``h = T/(N-1)``; decision vector every node's state ``x_k`` (2n) and torque ``u_k`` (m):

.. math::
    \min\ \sum_k w_k h \sum_j \Big(\frac{u_{k,j}}{T_{j,\max}}\Big)^2
        + w_r \sum_i \big(\dot q_{N,i}/\omega_s\big)^2

subject to the defects :math:`x_{k+1} - x_k - \tfrac h2 (f(x_k,u_k) + f(x_{k+1},u_{k+1})) = 0`
(the passive joints' equations are part of ``f``), :math:`x_0 = x_{\mathrm{start}}`, the free
gripper on the bar :math:`p_B(q_N) = P`, a slow approach :math:`\|J_B\dot q_N\| \le v_a`, and
bounds :math:`|u_{k,j}| \le \eta\,T_{j,\max}`, :math:`|\dot q_{k,i}| \le \omega_{\max}`
(``w_k`` the trapezoid weights, ``omega_s = 1`` rad/s; the terminal rate term asks for a quiet
arrival, which lowers the catch's impact loss). The defect Jacobian is assembled from the
tree's exact :meth:`~brachiation_model.planar_tree.PlanarTree.linearize` blocks, the goal's
from :func:`~brachiation_model.chain_swap.site_jacobian`; SLSQP solves it. The initial guess
interpolates the start and a configuration reaching the bar (:func:`reach_configuration`).

Core module: numpy, scipy and ``brachiation_model`` only.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import scipy.optimize

from brachiation_model.chain_swap import site_jacobian
from brachiation_model.planar_tree import PlanarTree

from .collocation import PlanningError

__all__ = ['TreeSwingProblem', 'TreeSwingPlan', 'plan_tree_swing', 'reach_configuration',
           'double_support_rest']


@dataclass(frozen=True, eq=False)
class TreeSwingProblem:
    """The inputs of one swing of a planar tree.

    Attributes
    ----------
    tree : PlanarTree
        The model of the holding frame (planar origin at the holding bar).
    start : tuple of float
        State ``[q0, dq0, q1, dq1, ...]`` at the swing's start [rad, rad/s].
    site : str
        The free gripper's site.
    target : (float, float)
        The bar's planar position ``(e1, e2)`` [m] (``e2`` down).
    duration : float
        Swing time ``T`` [s].
    nodes : int
        Collocation nodes ``N``.
    approach_speed : float
        Largest free-gripper speed at the bar [m/s].
    rate_limit : float
        ``|dq_i|`` bound at every node [rad/s].
    torque_fraction : float
        ``|u_j| <= torque_fraction * limit_j`` (headroom for the feedback).
    rest_weight : float
        ``w_r`` of the terminal rate term.
    tolerance : float
        SLSQP's ``ftol``.
    max_defect : float
        A plan is accepted with defects ``<= max_defect`` [rad, rad/s] and the approach speed
        met, also when SLSQP stops at ``max_iter`` still lowering the cost (the tracking needs
        a feasible plan, not the optimum; 1e-4 is 50x below the tracking's RMSE, 5e-3 rad).
    max_iter : int
        SLSQP iterations.
    """

    tree: PlanarTree
    start: tuple
    site: str
    target: tuple
    duration: float = 1.0
    nodes: int = 31
    approach_speed: float = 0.05
    rate_limit: float = 10.0
    torque_fraction: float = 0.8
    rest_weight: float = 0.01
    tolerance: float = 1e-7
    max_defect: float = 1e-4
    max_iter: int = 500

    def __post_init__(self) -> None:
        """Coerce to float tuples and check sizes and ranges (``ValueError`` naming the field)."""
        object.__setattr__(self, 'start', tuple(float(v) for v in self.start))
        object.__setattr__(self, 'target', tuple(float(v) for v in self.target))
        if len(self.start) != self.tree.state_dim or len(self.target) != 2:
            raise ValueError(f'start needs {self.tree.state_dim} entries and target 2')
        if self.site not in self.tree.sites:
            raise ValueError(f'unknown site {self.site!r}')
        for name in ('duration', 'approach_speed', 'rate_limit', 'torque_fraction', 'tolerance'):
            if not getattr(self, name) > 0.0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)!r}')
        if self.nodes < 3:
            raise ValueError(f'nodes must be >= 3, got {self.nodes!r}')


@dataclass(frozen=True, eq=False)
class TreeSwingPlan:
    """A planned swing: ``times`` (N,) [s], ``states`` (N, 2n), ``torques`` (N, m) [N m], and
    the solver's verdict (``converged``, ``max_defect``, ``message``)."""

    times: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    converged: bool
    max_defect: float
    message: str = ''

    def sample(self, t: float) -> tuple:
        """``(x_ref, u_ref)`` at ``t`` [s], linear between nodes, held after the last one."""
        t = min(max(float(t), 0.0), float(self.times[-1]))
        x = np.array([np.interp(t, self.times, col) for col in self.states.T])
        u = np.array([np.interp(t, self.times, col) for col in self.torques.T])
        return x, u


def reach_configuration(tree: PlanarTree, site: str, target, q_guess, tol: float = 1e-12,
                        max_iter: int = 200, max_step: float = 0.2) -> np.ndarray:
    """Angles near ``q_guess`` putting ``site`` at ``target`` [rad].

    Damped least squares (Levenberg-Marquardt) with minimum-norm steps
    ``dq = J^T (J J^T + lambda I)^{-1} (P - p(q))``, each at most ``max_step`` [rad]: the
    redundant directions stay near the guess, a straight (singular) guess still moves.

    Raises
    ------
    PlanningError
        If the target is not reached to ``tol`` [m] (out of reach).
    """
    q = np.array(q_guess, dtype=float)
    target = np.asarray(target, dtype=float)
    for _ in range(max_iter):
        miss = target - tree.site_position(q, site)
        if np.max(np.abs(miss)) <= tol:
            return q
        jac = site_jacobian(tree, q, site)
        damping = 1e-4 if np.linalg.norm(miss) > 1e-6 else 0.0
        step = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(2), miss)
        q = q + step * min(1.0, max_step / max(np.max(np.abs(step)), 1e-300))
    raise PlanningError(f'{site} cannot reach {target.tolist()} from {list(q_guess)}')


def double_support_rest(tree: PlanarTree, site: str, target, q_guess) -> np.ndarray:
    """The pose of least potential energy with ``site`` on the bar at ``target`` [rad]: how the
    robot hangs from two bars with its joints relaxed (e.g. RicMonk's tail hanging down).

    ``min V(q)`` subject to ``p_site(q) = target`` (SLSQP, exact gradients
    ``dV/dq = G(q)``, the constraint's from :func:`site_jacobian`), from the reaching pose
    nearest ``q_guess``.

    Raises
    ------
    PlanningError
        If the target is out of reach or the minimisation fails.
    """
    start = reach_configuration(tree, site, target, q_guess)
    target = np.asarray(target, dtype=float)
    result = scipy.optimize.minimize(
        tree.potential_energy, start, jac=tree.gravity_torque, method='SLSQP',
        constraints=[{'type': 'eq', 'fun': lambda q: tree.site_position(q, site) - target,
                      'jac': lambda q: site_jacobian(tree, q, site)}],
        options={'maxiter': 200, 'ftol': 1e-14})
    if not result.success:
        raise PlanningError(f'no double-support rest pose for {site} at {target.tolist()}: '
                            f'{result.message}')
    return reach_configuration(tree, site, target, result.x)


def _swing_goal(tree: PlanarTree, site: str, target, q_start) -> np.ndarray:
    """The guess's end pose: the double-support rest at ``target`` reached from the start
    mirrored in the vertical through the pivot (``-q``: a reflection turns every joint the
    other way), each link's absolute angle then taken as the equivalent (mod 2 pi) that moves
    it the short way, except the free gripper's link, which swings *through the bottom*
    (its path passes the angle at which the gripper hangs straight below its joint): the same
    motion whichever way the description's ``q = 0`` points (both hand-over frames)."""
    q_goal = double_support_rest(tree, site, target, -np.asarray(q_start))
    phi_start, phi_goal = tree.A @ q_start, tree.A @ q_goal
    phi = phi_start + (phi_goal - phi_start + np.pi) % (2.0 * np.pi) - np.pi
    body, offset = tree.sites[site]
    down = 0.5 * np.pi - np.arctan2(offset[1], offset[0])     # R(phi) offset along +e2
    lo, hi = sorted((phi_start[body], phi[body]))
    if not np.any(np.abs(((lo - down) // (2 * np.pi)) - ((hi - down) // (2 * np.pi))) > 0):
        phi[body] += -2.0 * np.pi if phi[body] > phi_start[body] else 2.0 * np.pi
    return tree._ainv @ phi


class _Transcription:
    """Index bookkeeping, objective and constraints of one :class:`TreeSwingProblem`."""

    def __init__(self, p: TreeSwingProblem) -> None:
        self.p, self.tree = p, p.tree
        self.n, self.nx, self.nu = p.nodes, p.tree.state_dim, p.tree.m
        self.h = p.duration / (self.n - 1)
        self.xs = self.nx * self.n
        self.size = (self.nx + self.nu) * self.n
        weights = np.full(self.n, self.h)
        weights[[0, -1]] *= 0.5
        self.weights = np.repeat(weights, self.nu) / np.tile(p.tree.effort_limits ** 2, self.n)
        self.end = self.nx * (self.n - 1)

    def split(self, z):
        return z[:self.xs].reshape(self.n, self.nx), z[self.xs:].reshape(self.n, self.nu)

    def objective(self, z):
        u = z[self.xs:]
        rates = z[self.end + 1:self.end + self.nx:2]
        return float(self.weights @ (u * u) + self.p.rest_weight * rates @ rates)

    def objective_grad(self, z):
        grad = np.zeros(self.size)
        grad[self.xs:] = 2.0 * self.weights * z[self.xs:]
        grad[self.end + 1:self.end + self.nx:2] = 2.0 * self.p.rest_weight * z[
            self.end + 1:self.end + self.nx:2]
        return grad

    def equalities(self, z):
        x, u = self.split(z)
        f = np.array([self.tree.x_dot(xk, uk) for xk, uk in zip(x, u)])
        defects = x[1:] - x[:-1] - 0.5 * self.h * (f[1:] + f[:-1])
        goal = self.tree.site_position(x[-1, 0::2], self.p.site) - np.array(self.p.target)
        return np.concatenate((defects.ravel(), x[0] - np.array(self.p.start), goal))

    def equalities_jac(self, z):
        x, u = self.split(z)
        nx, nu, h = self.nx, self.nu, self.h
        jac = np.zeros(((self.n - 1) * nx + nx + 2, self.size))
        blocks = [self.tree.linearize(xk, uk) for xk, uk in zip(x, u)]
        eye = np.eye(nx)
        for k in range(self.n - 1):
            rows = slice(nx * k, nx * (k + 1))
            jac[rows, nx * k:nx * (k + 1)] = -eye - 0.5 * h * blocks[k][0]
            jac[rows, nx * (k + 1):nx * (k + 2)] = eye - 0.5 * h * blocks[k + 1][0]
            jac[rows, self.xs + nu * k:self.xs + nu * (k + 1)] = -0.5 * h * blocks[k][1]
            jac[rows, self.xs + nu * (k + 1):self.xs + nu * (k + 2)] = -0.5 * h * blocks[k + 1][1]
        base = nx * (self.n - 1)
        jac[base:base + nx, :nx] = eye
        jac[base + nx:, self.end:self.end + nx:2] = site_jacobian(self.tree, x[-1, 0::2],
                                                                  self.p.site)
        return jac

    def _site_speed(self, z):
        q, dq = z[self.end:self.end + self.nx:2], z[self.end + 1:self.end + self.nx:2]
        jac = site_jacobian(self.tree, q, self.p.site)
        return q, dq, jac, jac @ dq

    def approach(self, z):
        _q, _dq, _jac, v = self._site_speed(z)
        return np.array([self.p.approach_speed ** 2 - v @ v])

    def approach_jac(self, z):
        q, dq, jac, v = self._site_speed(z)
        row = np.zeros(self.size)
        row[self.end + 1:self.end + self.nx:2] = -2.0 * jac.T @ v
        step = 1e-7        # d(J)/dq by central differences: 2 n cheap evaluations
        for i in range(self.tree.n):
            dq_i = np.zeros(self.tree.n)
            dq_i[i] = step
            dj = (site_jacobian(self.tree, q + dq_i, self.p.site)
                  - site_jacobian(self.tree, q - dq_i, self.p.site)) / (2.0 * step)
            row[self.end + 2 * i] = -2.0 * v @ (dj @ dq)
        return row[None, :]

    def bounds(self):
        lower, upper = np.full(self.size, -np.inf), np.full(self.size, np.inf)
        lower[1:self.xs:2], upper[1:self.xs:2] = -self.p.rate_limit, self.p.rate_limit
        limits = np.tile(self.tree.effort_limits * self.p.torque_fraction, self.n)
        lower[self.xs:], upper[self.xs:] = -limits, limits
        return scipy.optimize.Bounds(lower, upper)

    def initial_guess(self):
        start = np.array(self.p.start)
        q_start = start[0::2]
        q_goal = _swing_goal(self.tree, self.p.site, self.p.target, q_start)
        s = np.linspace(0.0, 1.0, self.n)[:, None]
        states = np.zeros((self.n, self.nx))
        states[:, 0::2] = (1.0 - s) * q_start + s * q_goal
        states[:, 1::2] = (q_goal - q_start) / self.p.duration
        states[0] = start
        torques = np.zeros((self.n, self.nu))
        return np.concatenate((states.ravel(), torques.ravel()))


def plan_tree_swing(problem: TreeSwingProblem, strict: bool = True,
                    guess: Optional[TreeSwingPlan] = None) -> TreeSwingPlan:
    """Plan one swing (module docstring).

    ``guess``: a plan of a similar swing (same nodes) to start from instead of the
    interpolated guess (its first state replaced by the start): the ladder's previous swing in
    the same frame, which cuts the iterations.

    Raises
    ------
    PlanningError
        With ``strict``: the plan is not feasible (a defect above ``max_defect`` or the
        approach too fast).
    """
    tr = _Transcription(problem)
    constraints = [{'type': 'eq', 'fun': tr.equalities, 'jac': tr.equalities_jac},
                   {'type': 'ineq', 'fun': tr.approach, 'jac': tr.approach_jac}]
    if guess is not None and guess.states.shape == (problem.nodes, problem.tree.state_dim):
        states = np.array(guess.states)
        start = np.array(problem.start)
        # the same pose may carry other multiples of 2 pi (angles are not wrapped)
        turns = np.round((start[0::2] - states[0, 0::2]) / (2.0 * np.pi))
        states[:, 0::2] += 2.0 * np.pi * turns
        states[0] = start
        z0 = np.concatenate((states.ravel(), np.ravel(guess.torques)))
    else:
        z0 = tr.initial_guess()
    result = scipy.optimize.minimize(tr.objective, z0, jac=tr.objective_grad,
                                     bounds=tr.bounds(), constraints=constraints, method='SLSQP',
                                     options={'maxiter': problem.max_iter,
                                              'ftol': problem.tolerance})
    states, torques = tr.split(result.x)
    defect = float(np.abs(tr.equalities(result.x)).max())
    plan = TreeSwingPlan(times=np.linspace(0.0, problem.duration, problem.nodes),
                         states=states.copy(), torques=torques.copy(),
                         converged=bool(result.success), max_defect=defect,
                         message=str(result.message))
    feasible = (defect <= problem.max_defect
                and tr.approach(result.x)[0] >= -0.1 * problem.approach_speed ** 2)
    if strict and not feasible:
        raise PlanningError(f'swing to {problem.target} not planned: {plan.message} '
                            f'(largest defect {defect:.2e})')
    return plan
