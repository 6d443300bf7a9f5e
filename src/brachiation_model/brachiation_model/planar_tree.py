r"""Generic planar tree of N rigid links on revolute joints: dynamics and their exact Jacobians.

The paper's robot is one instance (:func:`~brachiation_model.planar_builders.paper_tree`); AcroMonk, RicMonk and any planar URDF are
others (:mod:`brachiation_model.planar_urdf`). The hand-derived 3-link model in
:mod:`brachiation_model.dynamics` stays the reference: ``test/test_planar_tree.py`` shows both
agree to 1e-12.

Description
-----------
Planar coordinates ``p = (p1, p2)``: ``e1`` horizontal, ``e2`` **down** (along gravity), so a
joint turning by ``+q`` about the common axis ``n = e1 x e2`` turns its subtree counter-clockwise
in ``(e1, e2)``, i.e. downward from ``+e1``: the paper's "from the horizontal, positive downward".
The description is taken at ``q = 0`` in that frame: link ``i`` (``0 <= i < N``, parents first)
hangs from joint ``i`` on link ``parent[i]`` (``-1``: the fixed base), joint ``i`` sits at
``joint_position[i]`` relative to joint ``parent[i]`` (the root: relative to the planar origin),
link ``i``'s centre of mass at ``com[i]`` relative to joint ``i``, mass ``m_i``, inertia ``I_i``
about ``n`` through the CoM, viscous friction ``b_i`` and ``axis_sign[i] = +-1`` (a URDF joint whose
axis is ``-n``).

Formulation (absolute link angles)
----------------------------------
With the signed ancestry matrix ``A`` (``A[i, j] = s_j`` if ``j`` is ``i`` or an ancestor of
``i``), link ``k``'s absolute angle is :math:`\varphi = A q`, and every CoM is
:math:`c_i = c^0_i + \sum_k R(\varphi_k) v_{ik}` with constant planar vectors ``v`` (``v_ii`` the
CoM offset, ``v_ik`` the offset of the next joint on the path for an ancestor ``k``). Then, with
:math:`\Delta_{kl} = \varphi_l - \varphi_k`, :math:`a_{kl} = \sum_i m_i v_{ik}\cdot v_{il}`,
:math:`b_{kl} = \sum_i m_i v_{ik}^T S v_{il}` (``S`` the rotation by +90 deg) and the first
moments :math:`w_k = \sum_i m_i v_{ik}`:

.. math::
    M^\varphi_{kl} &= a_{kl}\cos\Delta_{kl} + b_{kl}\sin\Delta_{kl} + \delta_{kl} I_k, \qquad
    c^\varphi_k = \sum_l P_{kl}\dot\varphi_l^2, \quad
    P_{kl} = -a_{kl}\sin\Delta_{kl} + b_{kl}\cos\Delta_{kl}, \\
    G^\varphi_k &= -g\,(w_{k1}\cos\varphi_k - w_{k2}\sin\varphi_k), \qquad
    V = -g \sum_i m_i c_{i2},

and in joint coordinates :math:`M(q) = A^T M^\varphi A`,
:math:`M\ddot q = S_u u - \operatorname{diag}(b)\dot q - A^T(c^\varphi + G^\varphi)`. Every
derivative is closed form (:meth:`PlanarTree.linearize`): no finite differences, no symbolic
library. State ``x = [q_0, dq_0, q_1, dq_1, ...]`` (interleaved, like the paper's model), input
``u`` = torques of the actuated joints in joint order.
"""
from __future__ import annotations

import dataclasses
from typing import Mapping, Optional, Sequence

import numpy as np

from .errors import ModelInputError, ModelParameterError
from .planar_codegen import compile_jacobian_terms, compile_x_dot

__all__ = ['PlanarLink', 'PlanarTree']

_S = np.array(((0.0, -1.0), (1.0, 0.0)))   # rotation by +90 deg in (e1, e2)


@dataclasses.dataclass(frozen=True)
class PlanarLink:
    """One link of a planar tree and the joint it hangs from, described at ``q = 0``.

    Parameters
    ----------
    name : str
        Joint name (as in ``sensor_msgs/JointState``).
    parent : int
        Index of the parent link (``-1``: the fixed base); must be smaller than this link's index.
    joint_position : (float, float)
        Joint position [m] relative to the parent's joint (root: to the planar origin), ``(e1, e2)``
        with ``e2`` down, at ``q = 0``.
    com : (float, float)
        Centre of mass [m] relative to this link's joint, at ``q = 0``.
    mass : float
        [kg], >= 0.
    inertia : float
        Moment of inertia about the joint axis through the CoM [kg m^2], > 0.
    damping : float
        Viscous friction ``b`` [N m s], >= 0: joint torque ``-b dq``.
    actuated : bool
        Whether the joint has an actuator (an entry of ``u``).
    effort_limit : float
        Actuator limit [N m] (``inf``: none; ignored for a passive joint).
    axis_sign : int
        ``+1`` if the joint turns about ``+n``, ``-1`` about ``-n``.
    """

    name: str
    parent: int
    joint_position: tuple
    com: tuple
    mass: float
    inertia: float
    damping: float = 0.0
    actuated: bool = True
    effort_limit: float = float('inf')
    axis_sign: int = 1


class PlanarTree:
    """Rigid-body dynamics of a planar tree of revolute joints (see the module docstring).

    Parameters
    ----------
    links : sequence of PlanarLink
        Parents first (``links[i].parent < i``).
    gravity : float
        [m/s^2], > 0, along ``+e2``.
    sites : mapping str -> (int, (float, float)), optional
        Named points (grippers, bars) fixed to a link (``-1``: the base), offsets relative to that
        link's joint (base: the planar origin) at ``q = 0`` [m].
    name : str

    Raises
    ------
    ModelParameterError
        On a broken topology, a negative mass or damping, a non-positive inertia or gravity.
    """

    def __init__(self, links: Sequence[PlanarLink], gravity: float = 9.81,
                 sites: Optional[Mapping[str, tuple]] = None, name: str = 'planar_tree') -> None:
        links = tuple(links)
        n = len(links)
        if n < 1:
            raise ModelParameterError('a planar tree needs at least one link')
        for i, link in enumerate(links):
            if not -1 <= link.parent < i:
                raise ModelParameterError(
                    f'link {i} ({link.name!r}): parent must be in [-1, {i - 1}], got {link.parent}')
            if link.mass < 0.0 or not np.isfinite(link.mass):
                raise ModelParameterError(f'{link.name}: mass must be >= 0, got {link.mass!r}')
            if link.inertia <= 0.0 or not np.isfinite(link.inertia):
                raise ModelParameterError(
                    f'{link.name}: inertia must be > 0, got {link.inertia!r}')
            if link.damping < 0.0 or not np.isfinite(link.damping):
                raise ModelParameterError(
                    f'{link.name}: damping must be >= 0, got {link.damping!r}')
            if link.axis_sign not in (1, -1):
                raise ModelParameterError(
                    f'{link.name}: axis_sign must be +1 or -1, got {link.axis_sign!r}')
        if len({link.name for link in links}) != n:
            raise ModelParameterError('joint names must be unique')
        if not gravity > 0.0:
            raise ModelParameterError(f'gravity must be > 0, got {gravity!r}')
        self.name = name
        self.links = links
        self.gravity = float(gravity)
        self.sites = dict(sites or {})
        self.n = n
        self.joint_names = tuple(link.name for link in links)
        self.parents = tuple(link.parent for link in links)
        self.actuated = tuple(i for i, link in enumerate(links) if link.actuated)
        self.passive = tuple(i for i, link in enumerate(links) if not link.actuated)
        self.m = len(self.actuated)
        self.state_dim = 2 * n
        self.effort_limits = np.array([links[i].effort_limit for i in self.actuated])
        self.masses = np.array([link.mass for link in links])
        self.inertias = np.array([link.inertia for link in links])
        self.damping = np.array([link.damping for link in links])
        self._joint_pos = np.array([link.joint_position for link in links], dtype=float)
        self._com = np.array([link.com for link in links], dtype=float)
        self.paths = tuple(self._path(i) for i in range(n))
        self.A = np.zeros((n, n))
        for i, path in enumerate(self.paths):
            for j in path:
                self.A[i, j] = links[j].axis_sign
        self.S = np.zeros((n, self.m))
        for col, i in enumerate(self.actuated):
            self.S[i, col] = 1.0
        self._c0, self._v = self._vector_table()
        mv = self.masses[:, None, None] * self._v                          # (i, k, 2)
        self._a = np.einsum('ikd,ild->kl', mv, self._v)
        self._b = np.einsum('ikd,de,ile->kl', mv, _S, self._v)
        self._w = mv.sum(axis=0)                                           # (k, 2)
        self._pe0 = -self.gravity * float(self.masses @ self._c0[:, 1])
        self._ainv = np.linalg.inv(self.A)      # signed, two entries per row: exact
        self._ainv_t_s = self._ainv.T @ self.S
        self._fric_phi = self._ainv.T @ np.diag(self.damping) @ self._ainv
        self._x_dot_fast = compile_x_dot(self)
        self._jacobian_terms = compile_jacobian_terms(self)

    # ------------------------------------------------------------------ topology
    def _path(self, i: int) -> tuple:
        """Links from the root to ``i`` (inclusive), root first."""
        path = []
        while i >= 0:
            path.append(i)
            i = self.parents[i]
        return tuple(reversed(path))

    def _chain_vectors(self, body: int, offset) -> tuple:
        """``(c0, v)``: a point fixed to ``body`` is ``c0 + sum_k R(phi_k) v[k]``."""
        v = np.zeros((self.n, 2))
        if body < 0:
            return np.asarray(offset, dtype=float), v
        path = self.paths[body]
        c0 = self._joint_pos[path[0]].copy()
        for k, nxt in zip(path[:-1], path[1:]):
            v[k] = self._joint_pos[nxt]
        v[body] = offset
        return c0, v

    def _vector_table(self):
        c0 = np.zeros((self.n, 2))
        v = np.zeros((self.n, self.n, 2))
        for i in range(self.n):
            c0[i], v[i] = self._chain_vectors(i, self._com[i])
        return c0, v

    # ------------------------------------------------------------------ state helpers
    @property
    def angle_indices(self) -> tuple:
        """Indices of the joint angles in the state ``x``: ``(0, 2, 4, ...)``."""
        return tuple(range(0, 2 * self.n, 2))

    @property
    def rate_indices(self) -> tuple:
        """Indices of the joint rates in the state ``x``: ``(1, 3, 5, ...)``."""
        return tuple(range(1, 2 * self.n, 2))

    def state(self, q, dq=None) -> np.ndarray:
        """Interleave angles ``q`` [rad] and rates ``dq`` [rad/s] (default 0) into ``x``."""
        x = np.zeros(2 * self.n)
        x[0::2] = q
        if dq is not None:
            x[1::2] = dq
        return x

    def validate_state(self, x, name: str = 'x') -> np.ndarray:
        """Return ``x`` as a finite float array of shape ``(2N,)`` or raise ModelInputError."""
        return _vector(x, 2 * self.n, name)

    def validate_input(self, u, name: str = 'u') -> np.ndarray:
        """Return ``u`` as a finite float array of shape ``(M,)`` or raise ModelInputError."""
        return _vector(u, self.m, name)

    # ------------------------------------------------------------------ model terms
    def link_angles(self, q) -> np.ndarray:
        r"""Absolute link angles :math:`\varphi = A q` [rad] (from ``+e1``, positive down)."""
        return self.A @ np.asarray(q, dtype=float)

    def _terms(self, phi):
        """``(M_phi, P)`` at the absolute angles ``phi``."""
        delta = phi[None, :] - phi[:, None]
        cd, sd = np.cos(delta), np.sin(delta)
        m_phi = self._a * cd + self._b * sd
        m_phi[np.diag_indices(self.n)] += self.inertias
        return m_phi, self._b * cd - self._a * sd

    def _gravity_phi(self, phi) -> np.ndarray:
        w = self._w
        return -self.gravity * (w[:, 0] * np.cos(phi) - w[:, 1] * np.sin(phi))

    def mass_matrix(self, q) -> np.ndarray:
        r""":math:`M(q) = A^T M^\varphi(Aq) A` (N x N, symmetric positive definite) [kg m^2]."""
        m_phi, _ = self._terms(self.link_angles(q))
        return self.A.T @ m_phi @ self.A

    def coriolis(self, q, dq) -> np.ndarray:
        r"""Coriolis and centrifugal torques :math:`A^T P \dot\varphi^2` (N,) [N m]."""
        _, p = self._terms(self.link_angles(q))
        omega = self.A @ np.asarray(dq, dtype=float)
        return self.A.T @ (p @ (omega * omega))

    def gravity_torque(self, q) -> np.ndarray:
        r"""Gravity torques :math:`G(q) = \partial V/\partial q = A^T G^\varphi` (N,) [N m]."""
        return self.A.T @ self._gravity_phi(self.link_angles(q))

    def friction(self, dq) -> np.ndarray:
        """Viscous joint friction ``b * dq`` (N,) [N m]."""
        return self.damping * np.asarray(dq, dtype=float)

    def _rhs(self, x, u):
        """``(q, dq, phi, omega, M_phi, P, M, r)`` with ``M ddq = r`` at ``(x, u)``.

        Complex ``x`` is kept complex (for complex-step checks of :meth:`linearize`).
        """
        x = _real_or_complex(x)
        q, dq = x[0::2], x[1::2]
        phi, omega = self.A @ q, self.A @ dq
        m_phi, p = self._terms(phi)
        m_q = self.A.T @ m_phi @ self.A
        r = self.S @ np.asarray(u, dtype=float) - self.damping * dq \
            - self.A.T @ (p @ (omega * omega) + self._gravity_phi(phi))
        return q, dq, phi, omega, m_phi, p, m_q, r

    def forward_dynamics(self, x, u) -> np.ndarray:
        r"""Joint accelerations :math:`\ddot q = M^{-1}(S u - b\dot q - C - G)` (N,) [rad/s^2]."""
        *_, m_q, r = self._rhs(x, u)
        return np.linalg.solve(m_q, r)

    def x_dot(self, x, u) -> np.ndarray:
        r"""State derivative :math:`\dot x = f(x) + g(x) u`, shape ``(2N,)``; no validation.

        The hot path: straight-line float code generated for this tree
        (:mod:`brachiation_model.planar_codegen`); real inputs only.
        """
        return self._x_dot_fast(x, u)

    def x_dot_array(self, x, u) -> np.ndarray:
        r""":meth:`x_dot` computed with numpy arrays; accepts complex ``x`` (complex step)."""
        x = _real_or_complex(x)
        out = np.empty(2 * self.n, dtype=x.dtype)
        out[0::2] = x[1::2]
        out[1::2] = self.forward_dynamics(x, u)
        return out

    def f_g(self, x):
        r"""Drift ``f(x) = x_dot(x, 0)`` (2N,) and input matrix ``g(x)`` (2N, M).

        ``g``'s rate rows are :math:`M^{-1} S`, its angle rows zero.
        """
        *_, m_q, r = self._rhs(x, np.zeros(self.m))
        sol = np.linalg.solve(m_q, np.column_stack((r, self.S)))
        f = np.empty(2 * self.n)
        f[0::2] = np.asarray(x, dtype=float)[1::2]
        f[1::2] = sol[:, 0]
        g = np.zeros((2 * self.n, self.m))
        g[1::2] = sol[:, 1:]
        return f, g

    def linearize(self, x, u):
        r"""Exact Jacobians ``A = d(f + g u)/dx`` (2N, 2N) and ``B = g(x)`` (2N, M) at ``(x, u)``.

        The hot path: the terms of :meth:`linearize_array` in absolute-angle coordinates,
        generated as straight-line code (:func:`~brachiation_model.planar_codegen.
        compile_jacobian_terms`), then one solve with :math:`M^\varphi`:
        :math:`\partial\ddot q/\partial q = -A^{-1}(M^\varphi)^{-1}K^\varphi A`,
        :math:`\partial\ddot q/\partial\dot q = -A^{-1}(M^\varphi)^{-1}(D^\varphi
        + A^{-T}\operatorname{diag}(b)A^{-1})A`, :math:`B = A^{-1}(M^\varphi)^{-1}A^{-T}S`.
        """
        m_phi, k_phi, d_phi = self._jacobian_terms(x, u)
        n = self.n
        sol = np.linalg.solve(np.array(m_phi), np.hstack((k_phi, np.add(d_phi, self._fric_phi),
                                                          self._ainv_t_s)))
        jac = np.zeros((2 * n, 2 * n))
        jac[0::2, 1::2] = np.eye(n)
        jac[1::2, 0::2] = -self._ainv @ sol[:, :n] @ self.A
        jac[1::2, 1::2] = -self._ainv @ sol[:, n:2 * n] @ self.A
        b_mat = np.zeros((2 * n, self.m))
        b_mat[1::2] = self._ainv @ sol[:, 2 * n:]
        return jac, b_mat

    def linearize_array(self, x, u):
        r"""Exact Jacobians ``A = d(f + g u)/dx`` (2N, 2N) and ``B = g(x)`` (2N, M) at ``(x, u)``.

        With :math:`\ddot\varphi = A\ddot q` and :math:`Z(X) = X_{\text{off}} -
        \operatorname{diag}(X_{\text{off}}\mathbf 1)` (off-diagonal part, rows summing to zero):

        .. math::
            \frac{\partial\ddot q}{\partial q} &= -M^{-1}A^T\Big(
                Z\big(-(M^\varphi - \operatorname{diag} I)\,\operatorname{diag}\dot\varphi^2\big)
                + \operatorname{diag}\big(g(w_{k1}\sin\varphi_k + w_{k2}\cos\varphi_k)\big)
                + Z\big(P\operatorname{diag}\ddot\varphi\big)\Big)A, \\
            \frac{\partial\ddot q}{\partial\dot q} &= -M^{-1}\big(
                2A^T P\operatorname{diag}(\dot\varphi) A + \operatorname{diag} b\big).
        """
        q, dq, phi, omega, m_phi, p, m_q, r = self._rhs(x, u)
        n = self.n
        ddq_and_b = np.linalg.solve(m_q, np.column_stack((r, self.S)))
        ddq = ddq_and_b[:, 0]
        ddphi = self.A @ ddq
        q_part = m_phi.copy()
        q_part[np.diag_indices(n)] -= self.inertias
        d_bias = _zero_row_sum(-q_part * (omega * omega)[None, :]) \
            + _zero_row_sum(p * ddphi[None, :])
        w = self._w
        d_bias[np.diag_indices(n)] += self.gravity * (w[:, 0] * np.sin(phi)
                                                      + w[:, 1] * np.cos(phi))
        k_q = self.A.T @ d_bias @ self.A
        k_v = 2.0 * self.A.T @ (p * omega[None, :]) @ self.A
        k_v[np.diag_indices(n)] += self.damping
        sens = np.linalg.solve(m_q, np.column_stack((k_q, k_v)))
        jac = np.zeros((2 * n, 2 * n))
        jac[0::2, 1::2] = np.eye(n)
        jac[1::2, 0::2] = -sens[:, :n]
        jac[1::2, 1::2] = -sens[:, n:]
        b_mat = np.zeros((2 * n, self.m))
        b_mat[1::2] = ddq_and_b[:, 1:]
        return jac, b_mat

    # ------------------------------------------------------------------ energy and kinematics
    def kinetic_energy(self, x) -> float:
        r""":math:`\tfrac12\dot q^T M(q)\dot q` [J]."""
        x = np.asarray(x, dtype=float)
        m_phi, _ = self._terms(self.A @ x[0::2])
        omega = self.A @ x[1::2]
        return 0.5 * float(omega @ m_phi @ omega)

    def potential_energy(self, q) -> float:
        r""":math:`V = -g\sum_i m_i c_{i2}` [J]: zero at the planar origin's height (the URDF's
        world origin; the paper's frame for :func:`paper_tree`)."""
        phi = self.link_angles(q)
        w = self._w
        return self._pe0 - self.gravity * float(w[:, 0] @ np.sin(phi) + w[:, 1] @ np.cos(phi))

    def energy(self, x) -> float:
        """Kinetic plus potential energy [J]; ``dE/dt = u . dq_act - sum b dq^2``."""
        x = np.asarray(x, dtype=float)
        return self.kinetic_energy(x) + self.potential_energy(x[0::2])

    def point_position(self, q, body: int, offset) -> np.ndarray:
        """Planar position ``(e1, e2)`` [m] of a point fixed to link ``body`` (``-1``: base)."""
        c0, v = self._chain_vectors(body, offset)
        phi = self.link_angles(q)
        c, s = np.cos(phi), np.sin(phi)
        return c0 + np.stack((c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]), 1).sum(0)

    def site_position(self, q, name: str) -> np.ndarray:
        """Planar position [m] of the named site (see ``sites``)."""
        body, offset = self.sites[name]
        return self.point_position(q, body, offset)

    def com_positions(self, q) -> np.ndarray:
        """Centres of mass of every link, shape ``(N, 2)``, planar ``(e1, e2)`` [m]."""
        return np.array([self.point_position(q, i, self._com[i]) for i in range(self.n)])

    def joint_positions(self, q) -> np.ndarray:
        """Joint positions, shape ``(N, 2)``, planar ``(e1, e2)`` [m]."""
        return np.array([self.point_position(q, self.parents[i], self._joint_pos[i])
                         if self.parents[i] >= 0 else self._joint_pos[i]
                         for i in range(self.n)])

    # ------------------------------------------------------------------ equilibria
    def gravity_jacobian(self, q) -> np.ndarray:
        r""":math:`\partial G/\partial q = A^T\operatorname{diag}(g(w_{k1}\sin\varphi_k +
        w_{k2}\cos\varphi_k))A` (N x N)."""
        phi = self.link_angles(q)
        w = self._w
        diag = self.gravity * (w[:, 0] * np.sin(phi) + w[:, 1] * np.cos(phi))
        return self.A.T @ (diag[:, None] * self.A)

    def equilibrium_torque(self, q) -> np.ndarray:
        """Actuator torques ``u = S^T G(q)`` [N m] that hold ``q`` at rest (if the passive joints
        are in equilibrium, see :meth:`passive_residual`)."""
        return self.S.T @ self.gravity_torque(q)

    def passive_residual(self, q) -> np.ndarray:
        """Gravity torques on the passive joints at rest [N m]; zero at a passive equilibrium."""
        return self.gravity_torque(q)[list(self.passive)]

    def passive_equilibrium(self, q_guess, tol: float = 1e-12, max_iter: int = 50) -> np.ndarray:
        """Angles with the actuated joints of ``q_guess`` held and the passive ones at rest.

        Newton's method on the passive angles, ``G_p(q) = 0``, with the exact Jacobian. The
        passive-equilibrium family is parametrised by the actuated angles; which member of it
        (e.g. a passive link hanging down or standing up) depends on the guess.

        Raises
        ------
        ModelInputError
            If Newton's method does not reach ``|G_p| <= tol`` [N m] in ``max_iter`` steps.
        """
        q = np.array(q_guess, dtype=float)
        idx = list(self.passive)
        for _ in range(max_iter):
            res = self.gravity_torque(q)[idx]
            if np.max(np.abs(res), initial=0.0) <= tol:
                return q
            jac = self.gravity_jacobian(q)[np.ix_(idx, idx)]
            q[idx] -= np.linalg.solve(jac, res)
        raise ModelInputError(f'passive equilibrium not found from {list(q_guess)!r}')

    # ------------------------------------------------------------------ integration
    def rk4_step(self, x, u, dt: float, substeps: int = 1) -> np.ndarray:
        """Classic RK4 over ``dt`` [s] in ``substeps`` equal steps, ``u`` held (zero-order hold)."""
        x = np.array(x, dtype=float)
        h = dt / substeps
        for _ in range(substeps):
            k1 = self.x_dot(x, u)
            k2 = self.x_dot(x + 0.5 * h * k1, u)
            k3 = self.x_dot(x + 0.5 * h * k2, u)
            k4 = self.x_dot(x + h * k3, u)
            x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        return x


def _real_or_complex(x) -> np.ndarray:
    x = np.asarray(x)
    return x if x.dtype.kind == 'c' else x.astype(float)


def _zero_row_sum(x: np.ndarray) -> np.ndarray:
    """Off-diagonal part of ``x`` with the diagonal set so that every row sums to zero."""
    out = x.copy()
    np.fill_diagonal(out, 0.0)
    out[np.diag_indices(len(x))] = -out.sum(axis=1)
    return out


def _vector(v, n: int, name: str) -> np.ndarray:
    try:
        arr = np.array(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelInputError(f'{name} must be a numeric vector of length {n}: {exc}') from None
    if arr.shape != (n,):
        raise ModelInputError(f'{name} must have shape ({n},), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ModelInputError(f'{name} must be finite, got {arr.tolist()}')
    return arr
