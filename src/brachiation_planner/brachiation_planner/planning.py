"""What the planner node plans on a request: one declared configuration, one function (ROS-free).

:class:`PlannerConfig` declares every setting of a swing request (method, duration, nodes,
limits; the model is the shared ``model.*`` group), and :func:`plan_request` turns the latest
estimate and the next bar's offset into a :class:`~brachiation_planner.swing_plan.SwingPlan`
with :func:`~brachiation_planner.collocation.plan_swing` (cached by its inputs) or the
quasi-static baseline :func:`~brachiation_planner.quasi_static.quasi_static_swing`.

Core module: numpy, scipy and ``brachiation_model`` only.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from brachiation_model import RobotParams
from brachiation_model.declaration import check_declared, declared

from .collocation import PlanningError, SwingProblem, plan_swing
from .quasi_static import quasi_static_swing
from .swing_plan import SwingPlan

__all__ = ['PlannerConfig', 'PlannerConfigError', 'plan_request', 'METHODS']

METHODS = ('collocation', 'quasi_static')


class PlannerConfigError(ValueError):
    """A planner setting out of its declared range; the message names it."""


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of one swing plan (see :class:`~brachiation_planner.collocation.SwingProblem`)."""

    method: str = declared('collocation', description="'collocation' (direct collocation, "
                           "SLSQP) or 'quasi_static' (through passive equilibria)",
                           choices=METHODS)
    duration: float = declared(1.6, description='swing time T (collocation)', unit='s',
                               low=0.2, high=30.0)
    nodes: int = declared(31, description='collocation nodes N', low=3, high=1000)
    approach_speed: float = declared(0.05, description='largest free-gripper speed at the bar',
                                     unit='m/s', low=1e-4, high=10.0)
    rate_limit: float = declared(4.0, description='|joint rate| bound at every node',
                                 unit='rad/s', low=0.1, high=100.0)
    torque_fraction: float = declared(0.8, description='|T_j| <= this fraction of the torque '
                                      'limit (headroom for the feedback)', low=0.05, high=1.0)
    quasi_static_duration: float = declared(6.0, description='swing time of the quasi-static '
                                            'path', unit='s', low=0.2, high=120.0)
    quasi_static_nodes: int = declared(121, description='samples of the quasi-static path',
                                       low=2, high=100000)
    model: RobotParams = declared(default_factory=RobotParams, description='nominal model',
                                  ros_name='model')

    def __post_init__(self) -> None:
        check_declared(self, lambda name, reason: PlannerConfigError(f'{name} {reason}'))
        if not isinstance(self.model, RobotParams):
            raise PlannerConfigError(f'model must be a RobotParams, got {type(self.model)}')


def plan_request(config: PlannerConfig, start, target, cache_dir: Optional[Path] = None
                 ) -> SwingPlan:
    """Plan one swing from the state ``start`` (6,) to the bar at ``target`` = (dx, dy) [m].

    ``start`` and the plan are in the holding gripper's frame; ``target`` is relative to the
    holding bar.

    Raises
    ------
    PlanningError
        The collocation did not converge to its tolerance.
    ValueError
        A target out of reach, a bad start.
    """
    # rounded to 1e-12: the same geometry computed along another path hits the plan cache
    start = np.round(np.asarray(start, dtype=float), 12)
    target = tuple(round(float(v), 12) for v in target)
    if not np.all(np.isfinite(start)) or not all(np.isfinite(target)):
        raise ValueError(f'start and target must be finite, got {start.tolist()}, {target}')
    if config.method == 'quasi_static':
        plan = quasi_static_swing(start[0::2], target, config.model,
                                  duration=config.quasi_static_duration,
                                  nodes=config.quasi_static_nodes)
    else:
        problem = SwingProblem(start=tuple(start), target=tuple(target), params=config.model,
                               duration=config.duration, nodes=config.nodes,
                               approach_speed=config.approach_speed,
                               rate_limit=config.rate_limit,
                               torque_fraction=config.torque_fraction)
        plan = plan_swing(problem, cache_dir=cache_dir)
    # A degenerate request (e.g. a target on the holding bar itself) can come out of the solver
    # as NaN: it is a failed plan, never a trajectory for the controller.
    if not (np.all(np.isfinite(plan.times)) and np.all(np.isfinite(plan.states))
            and np.all(np.isfinite(plan.torques))):
        raise PlanningError(f'the plan to {target} is not finite (a degenerate target)')
    return plan
