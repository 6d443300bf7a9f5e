r"""The brachiation state machine: hang → swing → catch → release → settle → next swing.

A pure core, driven by :meth:`BrachiationMachine.step` ``(t, status) -> Actions`` once per tick
(no clock of its own, no sleeping, no ROS); the in-process traverse
(:mod:`brachiation_experiments.traverse`) and the state-machine node call it the same way.

Phases (:class:`Phase`):

``hang``
    At the start: hold the start pose (setpoint) for ``hang_time``, then swing.
``swing``
    Track the planned swing (a reference, :class:`~.swing_plan.SwingPlan` on the tick clock).
    The free gripper's grip is commanded closed ``close_lead`` before the plan ends; the plant
    reports the catch (``double_support``). No catch by ``catch_timeout`` after the plan's end:
    the swing failed (phase ``failed``, the robot keeps hanging on the setpoint of the plan's
    end).
``catch``
    Both grippers hold; after ``release_delay`` the gripper the model hangs from opens — the
    hand-over: :attr:`Actions.handover` tells the consumers to switch to the other gripper's
    frame (:func:`brachiation_model.hybrid.handover_state`, swapped parameters).
``settle``
    Hanging from the new bar, regulate to the next swing's start pose (the double-support pose,
    link 3 hanging) until the passive link is quiet (``|phi3 - pi/2| <= settle_angle`` and
    ``|dphi3| <= settle_rate``, ``phi3 = th1 + th3``), at least ``settle_min`` and at most
    ``settle_max``; then the next swing, or ``done`` at the last bar.
``failed``
    A missed catch or a fall (the plant reported ``fall``); terminal.

Plans come from an injected ``planner(start_state, target_offset, params) -> SwingPlan`` (e.g.
:func:`~.collocation.plan_swing` on a :class:`~.collocation.SwingProblem`), called with the
*nominal* start pose and bar offset of each swing, so identical geometry hits the planner's cache;
the plan is then bent by a few millimetres to the actual pivot and bar
(:func:`~.swing_plan.blended`).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from brachiation_model import RobotParams
from brachiation_model.hybrid import (double_support_configuration, handover_state,
                                      other_gripper, params_holding)

from .swing_plan import SwingPlan, blended

__all__ = ['Phase', 'MachineConfig', 'PlantStatus', 'Actions', 'SwingRecord',
           'BrachiationMachine', 'rest_pose']


class Phase(str, enum.Enum):
    """Phase of the state machine (published as its state)."""

    HANG = 'hang'
    SWING = 'swing'
    CATCH = 'catch'
    SETTLE = 'settle'
    DONE = 'done'
    FAILED = 'failed'


@dataclass(frozen=True)
class MachineConfig:
    """Timing and thresholds of the machine [s, rad, rad/s]."""

    hang_time: float = 0.2
    close_lead: float = 0.15
    catch_timeout: float = 1.0
    release_delay: float = 0.02
    settle_min: float = 0.3
    settle_max: float = 3.0
    settle_angle: float = 0.03
    settle_rate: float = 0.15


@dataclass(frozen=True)
class PlantStatus:
    """What the machine reads each tick.

    Attributes
    ----------
    status : str
        ``'hanging'``, ``'double_support'`` or ``'fall'`` (the plant's contact status).
    holding : str
        The gripper the model (and ``x_hat``) hangs from, 'A' or 'B'.
    pivot : pair of float
        World position of the holding gripper [m].
    x_hat : array_like, shape (6,)
        The state estimate in the holding gripper's frame.
    """

    status: str
    holding: str
    pivot: tuple
    x_hat: np.ndarray


@dataclass
class Actions:
    """What to do this tick (``None`` / empty: nothing new).

    Attributes
    ----------
    phase : Phase
        The phase after this tick.
    reference : SwingPlan or None
        A new reference to track (times on the tick clock).
    setpoint : ndarray (3,) or None
        A new setpoint ``theta_d`` to regulate to (in the frame after any hand-over).
    grips : list of (str, bool)
        Grip commands ``(gripper, closed)`` in order.
    handover : bool
        The holding gripper opens this tick while the other holds: switch frames.
    """

    phase: Phase
    reference: Optional[SwingPlan] = None
    setpoint: Optional[np.ndarray] = None
    grips: list = field(default_factory=list)
    handover: bool = False


@dataclass
class SwingRecord:
    """One attempted swing: its bars, times and outcome (metrics are the traverse's)."""

    index: int
    from_bar: int
    to_bar: int
    start_time: float
    plan_duration: float
    catch_time: Optional[float] = None
    success: bool = False
    failure: str = ''


def rest_pose(offset_xy, params: RobotParams) -> np.ndarray:
    """The double-support pose for a bar at ``offset_xy`` with link 3 hanging: ``theta (3,)``."""
    t1, t2 = double_support_configuration(offset_xy, params)
    return np.array((t1, t2, 0.5 * math.pi - t1))


class BrachiationMachine:
    """Hang → swing → catch → release → settle → next (module docstring).

    Parameters
    ----------
    bars : array_like, shape (K, 2)
        World bar positions [m]; gripper A starts on bar 0.
    params : RobotParams
        The nominal model in gripper A's frame (swapped for B by the machine).
    planner : callable
        ``planner(start_state (6,), target_offset (2,), params) -> SwingPlan``.
    config : MachineConfig, optional
    """

    def __init__(self, bars, params: RobotParams,
                 planner: Callable[[tuple, tuple, RobotParams], SwingPlan],
                 config: Optional[MachineConfig] = None) -> None:
        self.bars = np.asarray(bars, dtype=float)
        if self.bars.ndim != 2 or self.bars.shape[1] != 2 or len(self.bars) < 2:
            raise ValueError(f'bars must be (K >= 2, 2), got {self.bars.shape}')
        self.params = params
        self.planner = planner
        self.config = config or MachineConfig()
        self.phase = Phase.HANG
        self.bar = 0                  # bar held by the holding gripper
        self.previous_bar: Optional[int] = None
        self.swings: list[SwingRecord] = []
        self._since = None            # start time of the current phase [s]
        self._plan: Optional[SwingPlan] = None
        self._grip_closed = False

    # ---------------------------------------------------------------------------- helpers
    def _nominal_start(self, holding: str) -> tuple:
        """Nominal start state of the next swing: at rest, in the double-support pose (or the
        straight-down rest pose before the first swing)."""
        if self.previous_bar is None:
            return (0.5 * math.pi, 0.0, 0.0, 0.0, 0.0, 0.0)
        offset = self.bars[self.previous_bar] - self.bars[self.bar]
        theta = rest_pose(offset, params_holding(holding, self.params))
        return (theta[0], 0.0, theta[1], 0.0, theta[2], 0.0)

    def _start_swing(self, t: float, plant: PlantStatus) -> Actions:
        params = params_holding(plant.holding, self.params)
        target = tuple(self.bars[self.bar + 1] - self.bars[self.bar])
        start = self._nominal_start(plant.holding)
        plan = self.planner(start, target, params)
        # bend the plan onto the actual pivot: the start pose as it is, the goal exact
        actual_target = self.bars[self.bar + 1] - np.asarray(plant.pivot)
        end_now = np.array(double_support_configuration(actual_target, params))
        end_nominal = np.array(double_support_configuration(target, params))
        start_delta = np.zeros(2)
        if self.previous_bar is not None:
            actual_prev = self.bars[self.previous_bar] - np.asarray(plant.pivot)
            start_delta = (np.array(double_support_configuration(actual_prev, params))
                           - np.array(start[0:4:2]))
        self._plan = blended(plan, start_delta, end_now - end_nominal, t0=t)
        self._grip_closed = False
        self.swings.append(SwingRecord(len(self.swings), self.bar, self.bar + 1, t,
                                       plan.duration))
        self._enter(Phase.SWING, t)
        return Actions(Phase.SWING, reference=self._plan)

    def _enter(self, phase: Phase, t: float) -> None:
        self.phase = phase
        self._since = t

    def _fail(self, t: float, why: str) -> Actions:
        if self.swings and not self.swings[-1].success:
            self.swings[-1].failure = self.swings[-1].failure or why
        self._enter(Phase.FAILED, t)
        return Actions(Phase.FAILED)

    # ---------------------------------------------------------------------------- the tick
    def step(self, t: float, plant: PlantStatus) -> Actions:
        """Advance the machine to time ``t`` [s] given the plant's status; return the actions."""
        cfg = self.config
        if self._since is None:
            self._since = t
        if self.phase in (Phase.DONE, Phase.FAILED):
            return Actions(self.phase)
        if plant.status == 'fall':
            return self._fail(t, 'fall')
        elapsed = t - self._since
        if self.phase is Phase.HANG:
            if elapsed >= cfg.hang_time:
                return self._start_swing(t, plant)
            if elapsed == 0.0:
                start = self._nominal_start(plant.holding)
                return Actions(Phase.HANG, setpoint=np.array(start[0::2]))
            return Actions(Phase.HANG)
        if self.phase is Phase.SWING:
            record = self.swings[-1]
            free = other_gripper(plant.holding)
            if plant.status == 'double_support':
                record.catch_time = t
                record.success = True
                self._enter(Phase.CATCH, t)
                return Actions(Phase.CATCH)
            end = record.start_time + self._plan.duration
            if not self._grip_closed and t >= end - cfg.close_lead:
                self._grip_closed = True
                return Actions(Phase.SWING, grips=[(free, True)])
            if t > end + cfg.catch_timeout:
                record.failure = 'missed the bar'
                self._enter(Phase.FAILED, t)
                return Actions(Phase.FAILED, grips=[(free, False)])
            return Actions(Phase.SWING)
        if self.phase is Phase.CATCH:
            if elapsed < cfg.release_delay:
                return Actions(Phase.CATCH)
            new_holding = other_gripper(plant.holding)
            self.previous_bar, self.bar = self.bar, self.bar + 1
            x_new = handover_state(plant.x_hat)
            params = params_holding(new_holding, self.params)
            offset = self.bars[self.previous_bar] - self.bars[self.bar]
            pose = rest_pose(offset, params)
            pose[:2] = x_new[0:4:2]       # links 1, 2 where the bars hold them
            pose[2] = 0.5 * math.pi - pose[0]
            self._enter(Phase.SETTLE, t)
            if self.bar == len(self.bars) - 1:
                self._enter(Phase.DONE, t)
            return Actions(self.phase, setpoint=pose, grips=[(plant.holding, False)],
                           handover=True)
        if self.phase is Phase.SETTLE:
            x = np.asarray(plant.x_hat, dtype=float)
            hanging = abs(x[0] + x[4] - 0.5 * math.pi) <= cfg.settle_angle
            quiet = abs(x[1] + x[5]) <= cfg.settle_rate
            if elapsed >= cfg.settle_max or (elapsed >= cfg.settle_min and hanging and quiet):
                return self._start_swing(t, plant)
            return Actions(Phase.SETTLE)
        raise AssertionError(f'unhandled phase {self.phase}')   # pragma: no cover
