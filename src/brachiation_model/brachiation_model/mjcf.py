r"""MuJoCo model (MJCF text) of a :class:`~brachiation_model.planar_tree.PlanarTree`, and a plant.

The MJCF is generated from the same description as our model, so MuJoCo is an independent
implementation of the *same* robot (``test/test_mujoco_check.py``: forward dynamics agree to
1e-9). Mapping of the plane to MuJoCo's z-up world: ``e1 -> +x``, ``e2`` (down) ``-> -z``, so the
common joint axis ``n = e1 x e2`` is ``+y``; a planar point ``(p1, p2)`` is ``(p1, 0, -p2)``.
Every body is world-aligned at ``q = 0``, as in the description.

What is (and is not) in the MJCF
--------------------------------
- one ``hinge`` per joint, ``axis = (0, s_i, 0)``, ``damping = b_i`` (MuJoCo's joint damping is
  the same viscous torque ``-b_i dq_i``), ``armature = 0``, no range (unlimited), no
  ``frictionloss``;
- ``<inertial>`` with the link's mass, CoM and ``diaginertia = (I_i, I_i, I_i)`` (only the
  ``y`` entry acts: the angular velocity is always along ``y``; the others satisfy MuJoCo's
  triangle-inequality check);
- no geoms, and ``<flag contact="disable"/>``: no contact (grips are not modelled here);
- one ``motor`` per actuated joint, ``gear = 1``, no control limit (the caller clips, as our
  simulator does);
- ``<option integrator>``: ``RK4`` by default (our plant's integrator; MuJoCo's default is
  semi-implicit Euler with implicit damping, see ``docs/multidof.md``).

:class:`MujocoPlant` steps that model; ``mujoco`` is imported only when it is built (the model
package itself needs only numpy).
"""
from __future__ import annotations

import numpy as np

from .planar_tree import PlanarTree

__all__ = ['tree_mjcf', 'MujocoPlant']


def _xyz(planar) -> str:
    p1, p2 = planar
    return f'{float(p1)!r} 0 {-float(p2)!r}'


def tree_mjcf(tree: PlanarTree, timestep: float = 0.001, integrator: str = 'RK4') -> str:
    """MJCF XML of ``tree`` (see the module docstring for what it contains).

    Parameters
    ----------
    tree : PlanarTree
    timestep : float
        ``<option timestep>`` [s] (used only when MuJoCo steps).
    integrator : str
        ``RK4``, ``Euler``, ``implicit`` or ``implicitfast`` (MuJoCo's names).
    """
    children = {i: [] for i in range(-1, tree.n)}
    for i, parent in enumerate(tree.parents):
        children[parent].append(i)

    def body(i: int, indent: str) -> str:
        link = tree.links[i]
        inertia = repr(float(link.inertia))
        lines = [f'{indent}<body name="{link.name}_link" pos="{_xyz(link.joint_position)}">',
                 f'{indent}  <joint name="{link.name}" type="hinge" axis="0 {link.axis_sign} 0"'
                 f' damping="{float(link.damping)!r}" armature="0" limited="false"/>',
                 f'{indent}  <inertial pos="{_xyz(link.com)}" mass="{float(link.mass)!r}"'
                 f' diaginertia="{inertia} {inertia} {inertia}"/>']
        lines += [body(c, indent + '  ') for c in children[i]]
        lines.append(f'{indent}</body>')
        return '\n'.join(lines)

    motors = '\n'.join(f'    <motor name="{tree.joint_names[i]}_motor" joint="{tree.joint_names[i]}"'
                       f' gear="1" ctrllimited="false"/>' for i in tree.actuated)
    return '\n'.join([
        f'<mujoco model="{tree.name}">',
        '  <compiler angle="radian"/>',
        f'  <option gravity="0 0 {-tree.gravity!r}" timestep="{float(timestep)!r}"'
        f' integrator="{integrator}">',
        '    <flag contact="disable"/>',
        '  </option>',
        '  <worldbody>',
        *[body(i, '    ') for i in children[-1]],
        '  </worldbody>',
        '  <actuator>',
        motors,
        '  </actuator>',
        '</mujoco>',
        ''])


class MujocoPlant:
    """MuJoCo stepping of a planar tree with the interface of our integrator.

    ``step(x, u, dt, substeps)`` returns the state after ``dt`` with ``u`` held, like
    :meth:`PlanarTree.rk4_step` / :func:`brachiation_model.integration.rk4_step`: MuJoCo takes
    ``substeps`` steps of ``dt / substeps`` with its own integrator (``RK4`` by default). The
    state layout is ours, ``[q0, dq0, q1, dq1, ...]``.

    Raises
    ------
    ImportError
        If the ``mujoco`` package is not installed.
    """

    def __init__(self, tree: PlanarTree, integrator: str = 'RK4') -> None:
        import mujoco   # optional dependency: only the MuJoCo plant needs it

        self._mujoco = mujoco
        self.tree = tree
        self.model = mujoco.MjModel.from_xml_string(tree_mjcf(tree, integrator=integrator))
        self.data = mujoco.MjData(self.model)

    def forward_dynamics(self, x, u) -> np.ndarray:
        """MuJoCo's ``qacc`` after ``mj_forward`` at state ``x``, control ``u`` [rad/s^2]."""
        self._load(x, u)
        self._mujoco.mj_forward(self.model, self.data)
        return self.data.qacc.copy()

    def step(self, x, u, dt: float, substeps: int = 1) -> np.ndarray:
        """State after ``dt`` [s] from ``x`` with ``u`` held, in ``substeps`` MuJoCo steps."""
        self._load(x, u)
        self.model.opt.timestep = dt / substeps
        for _ in range(substeps):
            self._mujoco.mj_step(self.model, self.data)
        out = np.empty(2 * self.tree.n)
        out[0::2] = self.data.qpos
        out[1::2] = self.data.qvel
        return out

    def _load(self, x, u) -> None:
        x = np.asarray(x, dtype=float)
        self._mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = x[0::2]
        self.data.qvel[:] = x[1::2]
        self.data.ctrl[:] = np.asarray(u, dtype=float)
