"""State-machine node: hang → swing → catch → release → settle → next bar, through the ROS graph.

Wraps the pure core :class:`~brachiation_planner.state_machine.BrachiationMachine` (brach's), ticked
once per state estimate with the latest gripper state; its swings are planned in this process
(:func:`~brachiation_planner.planning.plan_request`, collocation plans cached by their inputs, so a
ladder of equal spacing plans once).

Topics
------
sub ``state_estimate`` (brachiation_msgs/StateEstimate): the estimate, in the holding gripper's
    frame; each one ticks the machine at its stamp.
sub ``gripper_states`` (brachiation_msgs/GripperState): contact status, holding gripper, pivot;
    one that contradicts itself (``conversions.gripper_reading``) is rejected, logged and counted.
pub ``reference_trajectory`` (trajectory_msgs/JointTrajectory): each planned swing (positions,
    velocities, efforts ``[T1, T2, 0]``), stamped with its start, frame_id the holding gripper's.
pub ``setpoint`` (sensor_msgs/JointState): poses to hold (hang, settle), stamp 0 (at once),
    frame_id the frame they are in: at a hand-over the new gripper's, published *before* the grip
    command, so the controller holds it ready for the frame switch (controller_node).
pub ``gripper_commands`` (brachiation_msgs/GripperCommand): close the free gripper before the
    swing ends, open the old one after the catch.
pub ``brachiation_state`` (diagnostic_msgs/DiagnosticStatus): the phase (message), the bar held,
    swings attempted / completed, the last failure; on every change of phase.
"""
from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from brachiation_common import topics
from brachiation_common.conversions import (GRIPPER_DOUBLE_SUPPORT, GRIPPER_FALL,
                                            GRIPPER_HANGING, GripperReading, MessageError,
                                            gripper_reading, joint_state_msg, seconds_to_stamp,
                                            stamp_to_seconds, state_vector)
from brachiation_common.node_main import run_node
from brachiation_common.parameters import (NodeParameterError, config_from_values,
                                           declare_parameters, parameter_specs)
from brachiation_common.qos import LATCHED_QOS, LOOP_PUBLISHER_QOS, LOOP_QOS, SETPOINT_QOS
from brachiation_model import JOINT_NAMES
from brachiation_model.declaration import check_declared, declared
from brachiation_msgs.msg import GripperCommand, GripperState, StateEstimate
from brachiation_planner.planner_node import plan_trajectory_msg
from brachiation_planner.planning import PlannerConfig, plan_request
from brachiation_planner.state_machine import BrachiationMachine, Phase, PlantStatus

__all__ = ['StateMachineNode', 'StateMachineNodeSettings', 'main']

_STATUS = {GRIPPER_HANGING: 'hanging', GRIPPER_DOUBLE_SUPPORT: 'double_support',
           GRIPPER_FALL: 'fall'}


@dataclass(frozen=True)
class StateMachineNodeSettings:
    """Settings of the node (the plans' are :class:`PlannerConfig`, group ``planner``)."""

    bars: Optional[tuple] = declared(
        None, description='world positions of the bars, a flat list [x0, y0, x1, y1, ...] '
        '(the simulator\'s hybrid.bars); gripper A starts on bar 0; [0.0]: none, the node '
        'idles', unit='m',
        ros_name='hybrid.bars', ros_none=[0.0])
    cache_dir: str = declared('', description='directory of the disk cache of collocation '
                              "plans; '': in memory only")

    def __post_init__(self) -> None:
        check_declared(self, lambda name, reason: NodeParameterError(f'{name} {reason}'))
        if self.bars is not None and (len(self.bars) < 4 or len(self.bars) % 2):
            raise NodeParameterError(f'hybrid.bars must list >= 2 bars as x, y pairs, got '
                                     f'{list(self.bars)}')


PARAMETER_SPECS = (parameter_specs(StateMachineNodeSettings)
                   + parameter_specs(PlannerConfig, prefix='planner.'))


class StateMachineNode(Node):
    """ROS wrapper of :class:`BrachiationMachine` (no numerics here)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('state_machine_node', **kwargs)
        values = declare_parameters(self, PARAMETER_SPECS)
        settings = config_from_values(StateMachineNodeSettings, values)
        self.planner_config = config_from_values(PlannerConfig, values, prefix='planner.')
        cache_dir = Path(settings.cache_dir) if settings.cache_dir else None
        config = self.planner_config

        def planner(start, target, params):
            return plan_request(dataclasses.replace(config, model=params), start, target,
                                cache_dir)

        self.machine = None    # without bars: nothing to traverse, the node idles
        if settings.bars is not None:
            self.machine = BrachiationMachine(np.reshape(settings.bars, (-1, 2)), config.model,
                                              planner)
        self._gripper: Optional[GripperReading] = None
        self.rejected_gripper_states = 0
        self.rejected_estimates = 0
        self._phase: Optional[Phase] = None
        self._trajectory_pub = self.create_publisher(JointTrajectory,
                                                     topics.REFERENCE_TRAJECTORY, LATCHED_QOS)
        self._setpoint_pub = self.create_publisher(JointState, topics.SETPOINT, SETPOINT_QOS)
        self._grip_pub = self.create_publisher(GripperCommand, topics.GRIPPER_COMMANDS,
                                               LOOP_PUBLISHER_QOS)
        self._state_pub = self.create_publisher(DiagnosticStatus, topics.BRACHIATION_STATE,
                                                LATCHED_QOS)
        self.create_subscription(GripperState, topics.GRIPPER_STATES, self._on_gripper_state,
                                 LOOP_QOS)
        self.create_subscription(StateEstimate, topics.STATE_ESTIMATE, self._on_estimate,
                                 LOOP_QOS)
        if self.machine is None:
            self.get_logger().warning('no hybrid.bars: nothing to traverse, idle')
        else:
            self.get_logger().info(f'{len(self.machine.bars)} bars, {config.method} swings')

    @property
    def phase(self) -> Optional[Phase]:
        """The machine's phase (None without bars)."""
        return None if self.machine is None else self.machine.phase

    def _on_gripper_state(self, msg: GripperState) -> None:
        bar_count = None if self.machine is None else len(self.machine.bars)
        try:
            self._gripper = gripper_reading(msg, bar_count)
        except MessageError as error:      # kept: the last consistent one
            self.rejected_gripper_states += 1
            self.get_logger().warning(f'rejected gripper state: {error}',
                                      throttle_duration_sec=1.0)

    def _on_estimate(self, msg: StateEstimate) -> None:
        gripper = self._gripper
        if gripper is None or self.machine is None:
            return
        try:
            x_hat = state_vector(msg, JOINT_NAMES)
        except MessageError as error:
            self.rejected_estimates += 1
            self.get_logger().warning(f'rejected state estimate: {error}',
                                      throttle_duration_sec=1.0)
            return
        t = stamp_to_seconds(msg.header.stamp)
        holding = gripper.holding or 'A'     # '' only after a fall (the machine fails then)
        status = PlantStatus(_STATUS[gripper.status], holding, gripper.pivot, x_hat)
        actions = self.machine.step(t, status)
        frame = topics.GRIPPER_FRAMES[holding]
        if actions.reference is not None:
            plan = actions.reference
            start = float(plan.times[0])
            shifted = dataclasses.replace(plan, times=plan.times - start)
            self._trajectory_pub.publish(plan_trajectory_msg(shifted, start, frame))
        if actions.setpoint is not None:
            setpoint_frame = topics.GRIPPER_FRAMES[_other(holding)] if actions.handover \
                else frame
            setpoint = joint_state_msg(JOINT_NAMES, seconds_to_stamp(0.0), actions.setpoint)
            setpoint.header.frame_id = setpoint_frame
            self._setpoint_pub.publish(setpoint)
        for name, closed in actions.grips:
            self._grip_pub.publish(GripperCommand(gripper=name, closed=bool(closed)))
        if actions.phase is not self._phase:
            self._phase = actions.phase
            self._publish_state(t)

    def _publish_state(self, t: float) -> None:
        machine = self.machine
        swings = machine.swings
        completed = sum(1 for swing in swings if swing.success)
        failure = next((swing.failure for swing in reversed(swings) if swing.failure), '')
        level = DiagnosticStatus.ERROR if machine.phase is Phase.FAILED else DiagnosticStatus.OK
        self._state_pub.publish(DiagnosticStatus(
            level=level, name='brachiation_planner: state machine',
            hardware_id='state_machine_node', message=machine.phase.value,
            values=[KeyValue(key='time_s', value=f'{t:.6f}'),
                    KeyValue(key='bar', value=str(machine.bar)),
                    KeyValue(key='swings', value=str(len(swings))),
                    KeyValue(key='swings_completed', value=str(completed)),
                    KeyValue(key='failure', value=failure)]))
        self.get_logger().info(f'{machine.phase.value} at t = {t:.3f} s (bar {machine.bar}, '
                               f'{completed}/{len(swings)} swings)')


def _other(gripper: str) -> str:
    return 'B' if gripper == 'A' else 'A'


def main(args: list[str] | None = None) -> int:
    """Entry point of ``state_machine_node``."""
    return run_node(StateMachineNode, 'state_machine_node', args, PARAMETER_SPECS, __doc__)


if __name__ == '__main__':
    sys.exit(main())
