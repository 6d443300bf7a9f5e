"""The engine that steps the true plant: our RK4 of the model, or MuJoCo (``plant.engine``).

Both are plant classes with one method, ``step(x, u, dt, substeps)``: the state after ``dt`` [s]
from ``x = [q0, dq0, q1, dq1, ...]`` with the actuator torques ``u`` [N m] held (zero-order
hold), in ``substeps`` equal sub-steps. The simulator (:class:`~.simulator.Simulator`) holds one
and never asks which.

- ``rk4`` (default): :func:`brachiation_model.integration.rk4_step` of the plant's
  :class:`~brachiation_model.RobotParams` (the hand-derived model for the paper's robot, the
  generic planar tree for another), our physics.
- ``mujoco``: :class:`brachiation_model.mjcf.MujocoPlant`, the same robot from the same
  description (the :class:`~brachiation_model.planar_tree.PlanarTree` written as MJCF: the paper
  robot's tree from its -- possibly scaled -- parameters, another robot's from its URDF / chain)
  stepped by MuJoCo's ``RK4`` integrator, an independent implementation of the dynamics
  (MuJoCo's own mass matrix, bias forces and passive damping). docs/multidof.md states where its
  semantics differ from ours.

ROS-free: numpy, and ``mujoco`` when that engine is chosen.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from brachiation_model import RobotParams, rk4_step
from brachiation_model.params import PAPER

__all__ = ['ENGINES', 'PlantEngine', 'RungeKuttaPlant', 'make_plant_engine']

ENGINES = ('rk4', 'mujoco')
"""Values of ``plant.engine``."""


class PlantEngine(Protocol):
    """What the simulator needs of a plant: one zero-order-hold step."""

    def step(self, x, u, dt: float, substeps: int = 1) -> np.ndarray:
        """State after ``dt`` [s] from ``x`` with ``u`` held, in ``substeps`` sub-steps."""


class RungeKuttaPlant:
    """Our model stepped by classic RK4 (:func:`brachiation_model.integration.rk4_step`)."""

    def __init__(self, params: RobotParams) -> None:
        self.params = params

    def step(self, x, u, dt: float, substeps: int = 1) -> np.ndarray:
        return rk4_step(x, u, dt, self.params, substeps)


def make_plant_engine(engine: str, params: RobotParams) -> PlantEngine:
    """The plant of ``params`` stepped by ``engine`` (one of :data:`ENGINES`).

    Raises
    ------
    ValueError
        Unknown engine.
    ImportError
        ``mujoco`` chosen but the package is not installed.
    """
    if engine == 'rk4':
        return RungeKuttaPlant(params)
    if engine == 'mujoco':
        from brachiation_model.mjcf import MujocoPlant
        from brachiation_model.planar_builders import paper_tree

        tree = paper_tree(params) if params.robot == PAPER else params.tree
        return MujocoPlant(tree, integrator='RK4')
    raise ValueError(f"plant engine must be one of {', '.join(ENGINES)}, got {engine!r}")
