r"""A ladder traverse of a serial-chain brachiator (RicMonk, AcroMonk), in-process (ROS-free).

Every swing: plan from the current state to the next bar by
:func:`~brachiation_planner.tree_collocation.plan_tree_swing` (the robot's own torque limits),
track the plan with the per-tick H-infinity Riccati feedback of the controller
(:class:`~brachiation_control.riccati_solver.HInfRiccatiSolver` on the tree's exact
linearisation at the reference, ``u = u_ref - K (x - x_ref)``, clipped to the limits; the last
good gain when a solve is rejected), step the true plant (RK4 of the same tree at the control
period, noise-free), catch when the free gripper comes within ``catch_radius`` of the bar
(:func:`~brachiation_model.chain_swap.catch_impact`: a rigid inelastic impact, its energy loss
recorded), release the other gripper at once and continue hanging from the caught bar in the
reversed chain's description (:func:`~brachiation_model.chain_swap.reverse_chain`). The robot
starts at rest in double support on bars 0 (holding) and -1 (RicMonk's BF manoeuvre), so
every swing carries the free gripper from the back bar to the front bar, ``2 d`` in the
holding frame, and the robot advances by ``d``.

Per swing: ``duration_s`` (release to catch), ``work_j`` :math:`=\int\sum_j|u_j\dot q_j|\,dt`
(the actuators' absolute work), ``cost_of_transport`` = work / (m g d), ``peak_torque``,
``impact_loss_j``, ``tracking_rmse`` (angles against the plan) and the catch distance.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from brachiation_control.riccati_solver import HInfRiccatiSolver
from brachiation_model.chain_swap import catch_impact, reverse_chain
from brachiation_model.robots import load_robot
from brachiation_planner.collocation import PlanningError
from brachiation_planner.tree_collocation import (TreeSwingProblem, double_support_rest,
                                                  plan_tree_swing)

__all__ = ['TreeLadderConfig', 'TreeSwing', 'TreeLadderResult', 'run_tree_ladder']


@dataclass(frozen=True)
class TreeLadderConfig:
    """Settings of one traverse.

    Attributes
    ----------
    robot : str
        A shipped robot with two grippers and ``bar_spacing`` (``ricmonk``, ``acromonk``).
    swings : int
        Swings to make (bars ``1 .. swings`` ahead of the holding bar 0).
    swing_duration : float
        Planned swing time ``T`` [s].
    nodes : int
        Collocation nodes per swing.
    control_period : float
        Plant step and controller tick [s].
    catch_radius : float
        The hook catches the bar within this distance [m].
    catch_timeout : float
        Time after ``T`` [s] to wait for the catch (the reference held at its end) before the
        swing counts as failed.
    q_diag, r, rho, stability_margin : optional
        The H-infinity weights; ``None``: the robot's tuning (``config/robots/<robot>.yaml``).
    torque_fraction : float
        The planner's share of the torque limit.
    """

    robot: str = 'ricmonk'
    swings: int = 10
    swing_duration: float = 0.75
    nodes: int = 31
    control_period: float = 1e-3
    catch_radius: float = 0.01
    catch_timeout: float = 0.3
    q_diag: Optional[tuple] = None
    r: Optional[float] = None
    rho: Optional[float] = None
    stability_margin: float = 0.0
    torque_fraction: float = 0.8


@dataclass(frozen=True)
class TreeSwing:
    """One swing's outcome (see the module docstring for the definitions)."""

    success: bool
    duration_s: float
    work_j: float
    cost_of_transport: float
    peak_torque: float
    impact_loss_j: float
    tracking_rmse: float
    catch_distance_m: float
    reason: str = ''


@dataclass
class TreeLadderResult:
    """The traverse: its swings and totals."""

    robot: str
    spacing: float
    mass: float
    swings: list = field(default_factory=list)

    @property
    def swings_completed(self) -> int:
        """Consecutive successful swings from the first."""
        count = 0
        for swing in self.swings:
            if not swing.success:
                break
            count += 1
        return count

    @property
    def energy_j(self) -> float:
        """Actuator work of all swings [J]."""
        return float(sum(s.work_j for s in self.swings))

    @property
    def cost_of_transport(self) -> float:
        """Work / (m g * distance travelled by the successful swings)."""
        distance = self.swings_completed * self.spacing
        return self.energy_j / (self.mass * 9.81 * distance) if distance else float('inf')


def _gains(config: TreeLadderConfig, tuning: dict, n: int) -> HInfRiccatiSolver:
    q_diag = config.q_diag or tuning.get('q_diag') or (1.0,) * n
    return HInfRiccatiSolver(np.diag(np.asarray(q_diag, dtype=float)),
                             config.r or float(tuning.get('r', 1.0)),
                             config.rho or float(tuning.get('rho', 1000.0)),
                             stability_margin=config.stability_margin)


def _track(tree, solver, plan, x, target, site, config):
    """Track ``plan`` from ``x`` until the catch or the timeout: ``(x, t, work, peak, sq_err,
    ticks, caught, distance)``."""
    dt = config.control_period
    limits = tree.effort_limits
    act = [2 * i + 1 for i in tree.actuated]
    end = plan.times[-1]
    K_good = None
    work = peak = sq_err = 0.0
    ticks, t = 0, 0.0
    target = np.asarray(target, dtype=float)
    distance = float(np.linalg.norm(tree.site_position(x[0::2], site) - target))
    while t <= end + config.catch_timeout:
        x_ref, u_ref = plan.sample(t)
        A, B = tree.linearize(x_ref, u_ref)
        res = solver.solve(A, B)
        if res.ok:
            K_good = res.K
        u = u_ref if K_good is None else u_ref - K_good @ (x - x_ref)
        u = np.clip(u, -limits, limits)
        x_next = tree.rk4_step(x, u, dt)
        work += dt * float(np.sum(np.abs(u * 0.5 * (x[act] + x_next[act]))))
        peak = max(peak, float(np.max(np.abs(u))))
        sq_err += float(np.sum((x[0::2] - x_ref[0::2]) ** 2))
        x, t, ticks = x_next, t + dt, ticks + 1
        previous = distance
        distance = float(np.linalg.norm(tree.site_position(x[0::2], site) - target))
        # the hook closes inside the radius at the plan's end or at the closest approach
        if (t >= 0.8 * end and distance <= config.catch_radius
                and (t >= end or distance > previous)):
            return x, t, work, peak, sq_err, ticks, True, distance
    return x, t, work, peak, sq_err, ticks, False, distance


def run_tree_ladder(config: TreeLadderConfig = TreeLadderConfig(),
                    on_swing: Optional[Callable[[int, TreeSwing], None]] = None
                    ) -> TreeLadderResult:
    """Traverse ``config.swings`` bars (module docstring); ``on_swing(k, swing)`` after each.

    Raises
    ------
    ValueError
        A robot without two grippers or a bar spacing.
    """
    robot = load_robot(config.robot)
    if robot.bar_spacing is None or set(robot.grippers) != {'grasping', 'free'}:
        raise ValueError(f'{config.robot}: a ladder needs two grippers and a bar spacing')
    d = float(robot.bar_spacing)
    frames = [(robot.tree, robot.grippers['grasping'], robot.grippers['free'])]
    swap = reverse_chain(*frames[0])
    frames.append((swap.tree, swap.grasping, swap.free))
    swaps = [swap, reverse_chain(*frames[1])]
    result = TreeLadderResult(robot=config.robot, spacing=d, mass=float(robot.tree.masses.sum()))
    tree, _hold, free = frames[0]
    guess = np.zeros(tree.n)        # arm 1 leaning forward, the middle links hanging, the
    guess[0], guess[1:-1], guess[-1] = 0.5, -0.5, 2.0   # last arm folded up to the back bar
    x = tree.state(double_support_rest(tree, free, (-d, 0.0), guess))
    pivot = np.zeros(2)                           # world (e1, e2) of the holding gripper
    frame = 0
    last_plans = [None, None]                     # each frame's last plan: the next's guess
    solvers = [_gains(config, robot.tuning.get('controller', {}), f[0].state_dim) for f in frames]
    for k in range(1, config.swings + 1):
        tree, _hold, free = frames[frame]
        target = (k * d - pivot[0], -pivot[1])
        problem = TreeSwingProblem(tree=tree, start=tuple(x), site=free, target=target,
                                   duration=config.swing_duration, nodes=config.nodes,
                                   torque_fraction=config.torque_fraction)
        try:
            try:          # from this frame's last plan, else from the interpolated guess
                plan = plan_tree_swing(problem, guess=last_plans[frame])
            except PlanningError:
                if last_plans[frame] is None:
                    raise
                plan = plan_tree_swing(problem)
            last_plans[frame] = plan
        except PlanningError as exc:
            result.swings.append(TreeSwing(False, 0.0, 0.0, float('inf'), 0.0, 0.0, float('nan'),
                                           float('nan'), reason=f'planning: {exc}'))
            break
        x, t, work, peak, sq_err, ticks, caught, distance = _track(
            tree, solvers[frame], plan, x, target, free, config)
        rmse = float(np.sqrt(sq_err / (ticks * tree.n)))
        if not caught:
            result.swings.append(TreeSwing(False, t, work, work / (result.mass * 9.81 * d), peak,
                                           0.0, rmse, distance, reason='missed the bar'))
            break
        x, lost = catch_impact(tree, x, free)
        result.swings.append(TreeSwing(True, t, work, work / (result.mass * 9.81 * d), peak,
                                       lost, rmse, distance))
        if on_swing is not None:
            on_swing(k, result.swings[-1])
        pivot = pivot + tree.site_position(x[0::2], free)
        x = swaps[frame].state(x)
        frame = 1 - frame
    return result
