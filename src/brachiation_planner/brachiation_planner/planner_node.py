"""Planner node: plans one swing on request, from the latest state estimate, and publishes it.

Topics
------
sub ``state_estimate`` (brachiation_msgs/StateEstimate): the latest one is the swing's start, in
    the frame of the holding gripper (its ``header.frame_id``).
sub ``swing_request`` (geometry_msgs/PointStamped): plan a swing to the bar at ``point.x``,
    ``point.y`` [m] relative to the holding bar (``point.z`` ignored). Planned at once
    (:func:`~brachiation_planner.planning.plan_request`; collocation plans are cached by their
    inputs, in memory and, with ``cache_dir``, on disk).
pub ``reference_trajectory`` (trajectory_msgs/JointTrajectory, transient local): the plan, for
    the controller: per point the positions and velocities of joint1..3, efforts ``[T1, T2, 0]``;
    header stamp = the stamp of the estimate it starts from (the swing's ``t = 0`` on the robot's
    clock), frame_id = that estimate's frame.
pub ``planner_status`` (diagnostic_msgs/DiagnosticStatus): one per request: OK with the method,
    duration, largest defect and planning time, or ERROR with the reason (no estimate yet, target
    out of reach, collocation did not converge); nothing is published on
    ``reference_trajectory`` then. A request with a non-finite target, or one beyond
    ``MAX_TARGET_OFFSET`` (100 m), is refused so at once.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory

from brachiation_common import topics
from brachiation_common.conversions import (MessageError, state_vector,
                                            stamp_to_seconds, trajectory_msg)
from brachiation_common.node_main import run_node
from brachiation_common.parameters import (NodeParameterError, config_from_values,
                                           declare_parameters, parameter_specs)
from brachiation_common.qos import LATCHED_QOS, LOOP_QOS
from brachiation_model import JOINT_NAMES
from brachiation_model.declaration import check_declared, declared
from brachiation_msgs.msg import StateEstimate
from brachiation_planner.collocation import PlanningError
from brachiation_planner.planning import PlannerConfig, plan_request
from brachiation_planner.swing_plan import SwingPlan


MAX_TARGET_OFFSET = 100.0
"""Largest |x|, |y| of a swing request [m]: anything beyond is garbage, refused at once (a
reachable bar is within l1 + l2 of the holding one; the planner says so for those)."""


@dataclass(frozen=True)
class PlannerNodeSettings:
    """Settings of the node itself (the plan's are :class:`PlannerConfig`)."""

    cache_dir: str = declared('', description='directory of the disk cache of collocation '
                              "plans; '': in memory only")

    def __post_init__(self) -> None:
        check_declared(self, lambda name, reason: NodeParameterError(f'{name} {reason}'))


PARAMETER_SPECS = parameter_specs(PlannerConfig) + parameter_specs(PlannerNodeSettings)


def plan_trajectory_msg(plan: SwingPlan, start: float, frame_id: str = '') -> JointTrajectory:
    """The JointTrajectory of ``plan`` starting at ``start`` [s] (efforts ``[T1, T2, 0]``)."""
    efforts = np.zeros((plan.times.size, 3))
    efforts[:, :2] = plan.torques
    msg = trajectory_msg(JOINT_NAMES, start, plan.times, plan.states[:, 0::2],
                         plan.states[:, 1::2], efforts=efforts)
    msg.header.frame_id = frame_id
    return msg


class PlannerNode(Node):
    """ROS wrapper of :func:`~brachiation_planner.planning.plan_request` (no numerics here)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('planner_node', **kwargs)
        values = declare_parameters(self, PARAMETER_SPECS)
        self.config = config_from_values(PlannerConfig, values)
        settings = config_from_values(PlannerNodeSettings, values)
        self._cache_dir = Path(settings.cache_dir) if settings.cache_dir else None
        self._estimate = None        # (stamp [s], x (6,), frame_id) of the latest estimate
        self.plans = 0
        self.failures = 0
        self._trajectory_pub = self.create_publisher(JointTrajectory,
                                                     topics.REFERENCE_TRAJECTORY, LATCHED_QOS)
        self._status_pub = self.create_publisher(DiagnosticStatus, topics.PLANNER_STATUS, 10)
        self.create_subscription(StateEstimate, topics.STATE_ESTIMATE, self._on_estimate,
                                 LOOP_QOS)
        self.create_subscription(PointStamped, topics.SWING_REQUEST, self._on_request, 10)
        self.get_logger().info(f'{self.config.method} planner, T = {self.config.duration} s, '
                               f'N = {self.config.nodes}')

    def _on_estimate(self, msg: StateEstimate) -> None:
        try:
            x = state_vector(msg, JOINT_NAMES)
        except MessageError as error:
            self.get_logger().warning(f'rejected state estimate: {error}',
                                      throttle_duration_sec=1.0)
            return
        self._estimate = (stamp_to_seconds(msg.header.stamp), x, msg.header.frame_id)

    def _status(self, level: bytes, message: str, values: dict) -> None:
        self._status_pub.publish(DiagnosticStatus(
            level=level, name='brachiation_planner: swing', hardware_id='planner_node',
            message=message, values=[KeyValue(key=k, value=str(v)) for k, v in values.items()]))

    def _on_request(self, msg: PointStamped) -> None:
        target = (float(msg.point.x), float(msg.point.y))
        if not all(math.isfinite(v) and abs(v) <= MAX_TARGET_OFFSET for v in target):
            self._fail(f'target must be finite and within {MAX_TARGET_OFFSET:g} m', target)
            return
        if self._estimate is None:
            self._fail('no state estimate yet', target)
            return
        stamp, x, frame = self._estimate
        started = time.perf_counter()
        try:
            plan = plan_request(self.config, x, target, self._cache_dir)
        except (PlanningError, ValueError) as error:
            self._fail(str(error), target)
            return
        seconds = time.perf_counter() - started
        self._trajectory_pub.publish(plan_trajectory_msg(plan, stamp, frame))
        self.plans += 1
        self._status(DiagnosticStatus.OK, f'planned a {plan.method} swing to {target}',
                     {'method': plan.method, 'duration_s': plan.duration,
                      'max_defect': plan.max_defect, 'planning_time_s': f'{seconds:.3f}',
                      'start_stamp_s': stamp, 'frame_id': frame})
        self.get_logger().info(f'{plan.method} swing to {target} planned in {seconds:.2f} s '
                               f'({plan.duration:.2f} s long, defect {plan.max_defect:.1e})')

    def _fail(self, reason: str, target) -> None:
        self.failures += 1
        self.get_logger().error(f'swing to {target} not planned: {reason}')
        self._status(DiagnosticStatus.ERROR, f'swing to {target} not planned: {reason}',
                     {'target': target})


def main(args: list[str] | None = None) -> int:
    """Entry point of ``planner_node`` (``ros2 run brachiation_planner planner_node``)."""
    return run_node(PlannerNode, 'planner_node', args, PARAMETER_SPECS, __doc__)


if __name__ == '__main__':
    sys.exit(main())
