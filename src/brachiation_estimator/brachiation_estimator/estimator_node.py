"""Estimator node: the H∞ Kalman filter, reconstructing joint rates from joint angles.

Topics
------
sub ``joint_states`` (sensor_msgs/JointState): positions of joint1..joint3 [rad], any order.
    Unknown or missing names are rejected (logged, counted in ``rejected_messages``). Empty
    positions are the sensor's "no value" (sensor_msgs convention; the simulator's dropout fault):
    a missing measurement, predicted through like NaN positions. Everything else is the policy of
    :class:`~brachiation_estimator.estimator.StateEstimator`: NaN/Inf positions are a missing
    measurement (predicted through, ``HEALTH_NO_MEASUREMENT``); a re-sent stamp gets the same
    estimate again (nothing new; it may have been lost on its way); an out-of-order or wildly future stamp is not used: the held estimate is
    published at that stamp (so a lockstep loop goes on; the controller rejects it for its stamp
    and holds its last command); an angle out of range or an innovation beyond the gate is
    rejected: the unchanged estimate is published with ``HEALTH_NO_MEASUREMENT``
    (``HEALTH_GATED`` for the gate: the estimate is suspect) and the reason in ``message``.
    Restarts are logged and their reason is in ``message``.
    Efforts in ``joint_states`` (the simulator's: the torque commanded over the step that ended at
    that sample) are the torque of the prediction to that measurement (clipped to
    ``torque_limits``), so the estimate does not depend on whether the command or the
    measurement arrived first (they come from two processes); without efforts, the last command:
sub ``effort_controller/commands`` (std_msgs/Float64MultiArray): [T1, T2] N·m, held and used
    (clipped to ``torque_limits``, as the actuators do) in the prediction to the next measurement
    when it carries no efforts.
    Hybrid plant: ``header.frame_id`` names the gripper the angles are measured from
    (``gripper_a`` / ``gripper_b``); when it switches between the two (a hand-over), the estimate
    is carried over to the new frame first, and the filter's model becomes the one hanging from
    that gripper (:meth:`StateEstimator.hand_over`: the same robot, exactly, so no restart and
    no lost rates). The estimate is
    stamped with the measurement's header, frame_id included.
pub ``state_estimate`` (brachiation_msgs/StateEstimate): estimate, covariance, innovation, health.
pub ``estimated_joint_states`` (sensor_msgs/JointState): positions + velocities, for any ROS tool,
    ``estimated_joint_states.rate`` times per second of the measurements' clock (0: every step;
    :class:`~brachiation_common.publish_rate.RateGate`).
srv ``~/reset`` (std_srvs/Trigger): restart the filter at the next measurement.
"""
from __future__ import annotations

import sys

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from brachiation_common import topics
from brachiation_common.conversions import (MessageError, efforts_from_msg, joint_efforts,
                                            joint_positions, stamp_to_seconds)
from brachiation_common.loop_messages import (CdrFormatError, Header, JointStateView,
                                              StateEstimateView, message_bytes,
                                              read_float64_array, read_joint_state)
from brachiation_common.node_log import NodeLog
from brachiation_common.node_main import run_node
from brachiation_common.parameters import declare_parameters
from brachiation_common.publish_rate import RateGate
from brachiation_common.qos import LOOP_PUBLISHER_QOS, LOOP_QOS
from brachiation_estimator.estimator import EstimateStep, RejectReason, StateEstimator, StepEvent
from brachiation_estimator.estimator_settings import (PARAMETER_SPECS, configs_from_values,
                                                      node_settings_from_values)
from brachiation_estimator.hinf_filter import HInfinityKalmanFilter
from brachiation_estimator.hinf_recursion import FilterHealth
from brachiation_msgs.msg import StateEstimate

_HEALTH_TEXT = {FilterHealth.OK: '', FilterHealth.NO_MEASUREMENT: 'no valid measurement: predicted',
                FilterHealth.THETA_FALLBACK: 'existence condition failed: theta = 0 this step',
                FilterHealth.DIVERGED: 'estimate diverged: filter reset'}
_EVENT_TEXT = {StepEvent.RESTARTED: 'measurement gap too long: filter restarted',
               StepEvent.REANCHORED: 'measurement stamps jumped: filter restarted on the new stream',
               StepEvent.RECOVERED: 'estimate diverged: filter restarted at the measurement',
               StepEvent.DIVERGED: 'estimate diverged: waiting for a valid measurement'}

class EstimateMessages:
    """The serialized StateEstimate and JointState of the filter's estimate.

    Written as bytes (:mod:`brachiation_common.loop_messages`): building and publishing the
    typed messages cost more than the filling (docs/performance.md, "Raw messages").
    """

    def __init__(self, joint_names) -> None:
        self._names = tuple(joint_names)
        self._no_innovation = (0.0,) * len(self._names)

    def estimate(self, flt: HInfinityKalmanFilter, step: EstimateStep, header: Header,
                 health: int, message: str) -> bytes:
        """The StateEstimate of the estimator's step (its estimate ``step.x``, with the
        angle-bias correction, and covariance) and the filter's counters, stamped ``header``."""
        x = step.x
        innovation = step.innovation
        return message_bytes(StateEstimateView(
            header, self._names, x[0::2].tolist(), x[1::2].tolist(),
            np.asarray(step.P, dtype=float).ravel().tolist(),
            self._no_innovation if innovation is None else np.asarray(innovation,
                                                                      dtype=float).tolist(),
            int(health), health == FilterHealth.OK, float(flt.theta), flt.step_count, message))

    def joints(self, step: EstimateStep, header: Header) -> bytes:
        """The JointState (positions and rates) of the step's estimate, stamped ``header``."""
        x = step.x
        return message_bytes(JointStateView(Header(header.stamp, ''), self._names,
                                            x[0::2].tolist(), x[1::2].tolist()))

_GRIPPER_OF_FRAME = {frame: gripper for gripper, frame in topics.GRIPPER_FRAMES.items()}


class EstimatorNode(Node):
    """ROS wrapper of :class:`~brachiation_estimator.estimator.StateEstimator`."""

    def __init__(self, **kwargs) -> None:
        super().__init__('estimator_node', **kwargs)
        values = declare_parameters(self, PARAMETER_SPECS)
        self.estimator = StateEstimator(configs_from_values(values),
                                        log=NodeLog(self.get_logger()))
        self._joints_gate = RateGate(node_settings_from_values(values).estimated_joint_states_rate)
        self.config = self.estimator.config.filter
        self.filter = self.estimator.filter
        self._limit_list = [float(v) for v in self.config.params.torque_limits]  # [N m]
        self._joint_names = self.config.params.joint_names   # the URDF's for a URDF robot
        self._actuated = list(self.config.params.actuated_joints)
        self.rejected_messages = 0
        self.reset()
        # The command subscription is created first: within one executor wake-up it is served
        # before a measurement that arrived at the same time.
        # Both raw: read from their bytes (brachiation_common.loop_messages).
        self.create_subscription(Float64MultiArray, topics.EFFORT_COMMANDS,
                                 self._on_command, LOOP_QOS, raw=True)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_joint_states, LOOP_QOS,
                                 raw=True)
        self._estimate_pub = self.create_publisher(StateEstimate, topics.STATE_ESTIMATE,
                                                   LOOP_PUBLISHER_QOS)
        self._joint_pub = self.create_publisher(JointState, topics.ESTIMATED_JOINT_STATES,
                                                LOOP_PUBLISHER_QOS)
        self._messages = EstimateMessages(self._joint_names)
        self._published = None      # (stamp, bytes) of the last estimate published
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.get_logger().info(f'H-infinity Kalman filter, theta={self.config.theta}')

    def reset(self) -> None:
        """Restart: the next measurement re-initialises the filter; the held torque is zero."""
        self.estimator.reset()
        self._joints_gate.reset()
        self._u = np.zeros(len(self._limit_list))
        self._frame = None   # header.frame_id of the last measurement (None before any)

    def _on_reset(self, request, response):
        self.reset()
        response.success = True
        response.message = 'estimator reset: restarts at the next measurement'
        return response

    def _reject(self, what: str, error: Exception) -> None:
        self.rejected_messages += 1
        self.get_logger().warning(f'rejected {what}: {error}', throttle_duration_sec=1.0)

    def _on_command(self, data: bytes) -> None:
        try:
            u = efforts_from_msg(read_float64_array(data), len(self._limit_list))
        except (CdrFormatError, MessageError) as error:
            self._reject('effort command', error)
            return
        self._u = self._clipped(u.tolist())

    def _clipped(self, torques: list) -> np.ndarray:
        """Clipped to the actuator limits like np.clip, in Python (np.clip: ~5 us on 2 values)."""
        return np.array([min(max(v, -limit), limit)
                         for v, limit in zip(torques, self._limit_list)])

    def _on_joint_states(self, data: bytes) -> None:
        y = None                     # empty positions: no value, predicted through
        u = self._u                  # without efforts: the last command
        try:
            msg = read_joint_state(data)
            if len(msg.position):
                y = joint_positions(msg, self._joint_names, allow_nonfinite=True)
            if len(msg.effort):
                efforts = joint_efforts(msg, self._joint_names).tolist()
                u = self._clipped([efforts[j] for j in self._actuated])
        except (CdrFormatError, MessageError) as error:
            self._reject('joint_states', error)
            return
        frame = msg.header.frame_id
        if frame != self._frame:
            gripper = _GRIPPER_OF_FRAME.get(frame)
            if gripper is not None and gripper != self.estimator.gripper:
                self.estimator.hand_over(gripper)
                self.get_logger().info(f'hand-over: estimate carried from {self._frame} to {frame}')
            self._frame = frame
        stamp = stamp_to_seconds(msg.header.stamp)
        step = self.estimator.advance(stamp, y, u)
        if step.rejected is RejectReason.DUPLICATE_STAMP:
            # A re-sent measurement (the lockstep simulator re-sends when no command came): the
            # same estimate again, in case it was lost on its way to the controller (a node still
            # being discovered). The controller ignores an estimate it already has, so this never
            # makes the plant step twice.
            if self._published is not None and self._published[0] == msg.header.stamp:
                self._estimate_pub.publish(self._published[1])
            return
        # Any other stamp rejection is answered too (the held estimate, at the rejected stamp,
        # HEALTH_NO_MEASUREMENT): a lockstep loop steps once per command, so a measurement
        # left unanswered would stall it for good (the controller holds its last command).
        text = _EVENT_TEXT.get(step.event) or _HEALTH_TEXT[step.health]
        if step.rejected is not None:
            text = f'measurement rejected ({step.rejected.value}): estimate held'
        if text:
            self.get_logger().warning(text, throttle_duration_sec=1.0)
        health = StateEstimate.HEALTH_GATED if step.rejected is RejectReason.INNOVATION_GATE \
            else step.health
        estimate = self._messages.estimate(self.filter, step, msg.header, health, text)
        self._estimate_pub.publish(estimate)
        self._published = (msg.header.stamp, estimate)
        # volatile: unheard, it makes no difference
        if self._joints_gate(stamp) and self._joint_pub.get_subscription_count():
            self._joint_pub.publish(self._messages.joints(step, msg.header))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``estimator_node`` (``ros2 run brachiation_estimator estimator_node``)."""
    return run_node(EstimatorNode, 'estimator_node', args, PARAMETER_SPECS, __doc__)


if __name__ == '__main__':
    sys.exit(main())
