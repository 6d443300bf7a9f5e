"""Simulator node: integrates the brachiation robot and publishes its joint angles.

Topics
------
sub ``effort_controller/commands`` (std_msgs/Float64MultiArray): [T1, T2] N·m, the
    JointGroupEffortController contract; clipped to the limits and held. A command of the wrong
    length, non-finite or beyond ``max_command`` is rejected (logged, rate-limited, counted in
    ``/diagnostics`` as ``rejected_commands``); the held torque is kept.
pub ``joint_states`` (sensor_msgs/JointState): joint1..joint3 positions [rad], with optional
    Gaussian noise, and efforts [N·m]: the torque commanded over the step that ended at this
    sample, after the limits (joint3: 0; as ros2_control's mock hardware echoes its command);
    velocity empty; stamped with simulated time. During a dropout
    fault (``fault.dropout``) the positions are empty: the sensor has no value (the sensor_msgs
    convention), and the estimator predicts through it.
pub ``ground_truth/joint_states`` (sensor_msgs/JointState): true positions [rad], velocities
    [rad/s] and applied efforts [N·m] (joint3: 0). For evaluation only; ``ground_truth.rate``
    times per second of simulated time (default 0: every step, what the analysis reads).
pub ``/clock`` (rosgraph_msgs/Clock): simulated time.
pub ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): command health and, in real time, the
    achieved real-time factor (simulated over wall time while stepping), ``diagnostics.rate``
    times per second of wall time (default once; the factor over the time between two); a factor
    below ``realtime_warn_factor`` is also logged as a warning. A step that would give a
    non-finite state stops the simulation (ERROR, logged): no non-finite number is published.
pub ``robot_markers`` (visualization_msgs/MarkerArray): the robot in frame ``world``
    (:mod:`brachiation_sim.markers`), ``markers.rate`` times per second of simulated time
    (lockstep: on the step that reaches the next 1/rate; real time: on a wall timer of its own).
pub ``robot_description`` (std_msgs/String, transient local): the plant's URDF
    (:func:`brachiation_model.urdf.robot_urdf`), once at start-up.
sub ``gripper_commands`` (brachiation_msgs/GripperCommand): open / close gripper A or B of the
    hybrid plant (``hybrid.bars`` set), applied on receipt (:meth:`Simulator.grip`); without bars
    a command is rejected (logged).
pub ``gripper_states`` (brachiation_msgs/GripperState), hybrid plant only: which gripper holds
    which bar, the commanded grips, the fall flag, the last event and the impact losses, published
    before each ``joint_states`` sample with the same stamp. On the hybrid plant
    ``joint_states`` (and ground truth) are in the frame of the holding gripper, named in their
    ``header.frame_id`` (``gripper_a`` / ``gripper_b``, :data:`brachiation_common.topics.
    GRIPPER_FRAMES`); without bars the frame_id stays empty (the paper's frame).
srv ``~/reset`` (std_srvs/Trigger): back to the initial state at t = 0.
srv ``~/start`` (std_srvs/Trigger): start stepping (with ``autostart: false``, so that a recorder
    and the other nodes can be connected before the first measurement goes out).

Time modes: ``realtime`` steps the plant on a wall timer every ``step_size``; ``lockstep`` steps it
exactly once per received command (deterministic, faster than real time) and re-sends the last
measurement every ``lockstep_resend_period`` s of wall time while it waits for the first command.
"""
from __future__ import annotations

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from brachiation_common import topics
from brachiation_common.conversions import seconds_to_stamp, set_stamp
from brachiation_common.loop_messages import (CdrFormatError, Header, JointStateView,
                                              message_bytes, read_float64_array, stamp_parts)
from brachiation_common.node_log import NodeLog
from brachiation_common.node_main import run_node
from brachiation_common.parameters import declare_parameters
from brachiation_common.publish_rate import RateGate
from brachiation_common.qos import LATCHED_QOS, LOOP_PUBLISHER_QOS, LOOP_QOS
from brachiation_model.robots import robot_description_text
from brachiation_model.urdf import robot_urdf
from brachiation_msgs.msg import GripperCommand, GripperState
from brachiation_sim.gripper_messages import GripperStateMessage
from brachiation_sim.markers import MarkerSampler
from brachiation_sim.contact import GripError
from brachiation_sim.sim_config import TimeMode
from brachiation_sim.sim_loop import SimLoop
from brachiation_sim.sim_settings import PARAMETER_SPECS, SimNodeSettings, configs_from_values
from brachiation_sim.simulator import RATE_SLICE, Simulator

__all__ = ['SimNode', 'SimNodeSettings', 'PARAMETER_SPECS', 'configs_from_values', 'main']


class SimNode(Node):
    """ROS wrapper of :class:`~brachiation_sim.simulator.Simulator` (no numerics here)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_node', **kwargs)
        self.config, settings = configs_from_values(declare_parameters(self, PARAMETER_SPECS))
        self.sim = Simulator(self.config)
        self._publish_truth = settings.publish_ground_truth
        self._truth_gate = RateGate(settings.ground_truth_rate)   # on simulated time
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        lockstep = self.config.time_mode is TimeMode.LOCKSTEP
        # Stamps: lockstep runs on its own time from 0; real time starts at the node's clock.
        self.loop = SimLoop(self.sim, settings,
                            0.0 if lockstep else self.get_clock().now().nanoseconds * 1e-9,
                            log=NodeLog(self.get_logger()), monotonic=lambda: self._now_wall())

        self._state_pub = self.create_publisher(JointState, topics.JOINT_STATES, LOOP_PUBLISHER_QOS)
        self._truth_pub = self.create_publisher(JointState, topics.GROUND_TRUTH,
                                                LOOP_PUBLISHER_QOS)
        self._clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_subscription(Float64MultiArray, topics.EFFORT_COMMANDS,
                                 self._on_command, LOOP_QOS, raw=True)   # (loop_messages)
        # Subscribed with or without bars: the graph looks the same to a runner either way.
        self.create_subscription(GripperCommand, topics.GRIPPER_COMMANDS, self._on_grip,
                                 LOOP_QOS)
        self._gripper_state = None
        if self.config.bars is not None:
            self._gripper_state = GripperStateMessage()
            self._gripper_pub = self.create_publisher(GripperState, topics.GRIPPER_STATES,
                                                      LOOP_PUBLISHER_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(Trigger, '~/start', self._on_start)
        self._rtf_warn = settings.realtime_warn_factor
        self._rtf_window: tuple | None = None  # (wall time, steps, stepped before) at its start
        self.real_time_factor = float('nan')  # of the last complete window (real time)
        # The loop's messages are written as bytes (brachiation_common.loop_messages).
        self._joint_names = tuple(self.config.model.joint_names)   # the URDF's for a URDF robot
        self._frame = ''        # header.frame_id: the holding gripper's frame with bars
        self._measurement = None   # the serialized measurement of the current step, once made
        self._actuated = self.config.model.actuated_joints
        self._clock_msg = ClockMsg()
        if lockstep:
            self.create_timer(settings.lockstep_resend_period, self._resend, clock=self._wall)
        else:
            self.create_timer(self.config.step_size, self._realtime_step, clock=self._wall)
        self.create_timer(1.0 / settings.diagnostics_rate, self._publish_diagnostics,
                          clock=self._wall)
        self._description_pub = self.create_publisher(String, topics.ROBOT_DESCRIPTION, LATCHED_QOS)
        paper = self.config.model.robot == 'paper'
        self._description_pub.publish(String(data=robot_urdf(self.config.plant) if paper
                                             else robot_description_text(self.config.model)))
        self._markers = None
        if settings.markers_enabled and paper:   # the markers draw the paper's 3-link tree
            self._markers = MarkerSampler(self.config.plant, settings.markers_rate,
                                          settings.markers_trail_duration)
            self._marker_pub = self.create_publisher(MarkerArray, topics.ROBOT_MARKERS, 10)
            if not lockstep:  # a timer of its own: never inside the control step
                self.create_timer(self._markers.period, self._publish_markers, clock=self._wall)
        if self.running:
            self._publish()
        self.get_logger().info(
            f'{self.config.time_mode.value} simulation, Ts={self.config.step_size} s x '
            f'{self.config.substeps} RK4 substeps, limits {self.config.plant.torque_limits} N*m, '
            f'noise {self.config.angle_noise_sigma} rad')

    # --- state of the loop -------------------------------------------------------------------
    @property
    def running(self) -> bool:
        """Stepping (see :class:`~brachiation_sim.sim_loop.SimLoop`)."""
        return self.loop.running

    @property
    def diverged(self) -> str:
        """Why the plant stopped ('' while it has not diverged)."""
        return self.loop.diverged

    @property
    def command_stale(self) -> bool:
        """True while the plant runs on the stale-command fallback (damping-only torque)."""
        return self.loop.stale

    # --- callbacks: convert, call the loop, publish ------------------------------------------
    def _on_command(self, data: bytes) -> None:
        try:
            values = read_float64_array(data).data
        except CdrFormatError as error:
            self.loop.reject_command(error)
            return
        if self.loop.on_command(values):
            self._publish()

    def _on_grip(self, msg: GripperCommand) -> None:
        try:
            self.sim.grip(msg.gripper, bool(msg.closed))
        except GripError as error:
            self.get_logger().warning(f'rejected gripper command: {error}',
                                      throttle_duration_sec=1.0)
            return
        event = self.sim.events[-1] if self.sim.events else None
        if event is not None and event.time == self.sim.time:
            self.get_logger().info(f'{event.kind} of gripper {event.gripper} at bar {event.bar}, '
                                   f't = {event.time:.3f} s')

    def _realtime_step(self) -> None:
        if self.loop.realtime_tick():
            self._publish()

    def _resend(self) -> None:
        if self.loop.resend_due():
            self._publish(resend=True)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        publish = self.loop.reset()
        if self._gripper_state is not None:
            self._gripper_state.reset()
        if self._markers is not None:
            self._markers.reset()
        self._truth_gate.reset()
        if publish:
            self._publish()
        response.success = True
        response.message = 'simulation reset to the initial state at t = 0'
        return response

    def start(self) -> None:
        """Start stepping (and publish the current measurement)."""
        if self.loop.start():
            self._publish()

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.start()
        response.success = True
        response.message = 'simulation running'
        return response

    # --- publishing ------------------------------------------------------------------------
    @staticmethod
    def _now_wall() -> float:
        # The steady clock of the timers (CLOCK_MONOTONIC), without rclpy's Time objects.
        return time.monotonic()

    def _publish(self, resend: bool = False) -> None:
        """Publish the measurement, /clock and ground truth of the current step.

        ``resend`` re-publishes the last measurement unchanged (same noise draw, same stamp), so a
        lockstep run does not depend on how often the first measurement had to be re-sent.
        """
        stamp_seconds = self.loop.stamp
        stamp = stamp_parts(stamp_seconds)
        if self._gripper_state is not None:
            # first: a consumer of both has the contact state before the angles in its frame
            self._gripper_pub.publish(self._gripper_state.fill(self.sim, stamp_seconds))
            self._frame = topics.GRIPPER_FRAMES[self.sim.contact.gripper]
        if not resend or self._measurement is None:
            angles = self.sim.measure()
            # The torque the actuators were commanded over the step that ended here (after the
            # limits; 0 on the passive joints), as ros2_control's mock hardware echoes its
            # command: the estimator predicts with exactly it, whichever of the command and
            # this sample reaches it first.
            self._measurement = message_bytes(JointStateView(
                Header(stamp, self._frame), self._joint_names,
                () if angles is None else angles.tolist(), (),
                self._by_joint(self.sim.commanded_torque)))
        self._state_pub.publish(self._measurement)
        # Topics nobody subscribes to are not published: nothing can tell the difference (they
        # are volatile), and each publish costs tens of microseconds of the 1 ms period.
        if self._clock_pub.get_subscription_count():
            set_stamp(self._clock_msg.clock, stamp_seconds)
            self._clock_pub.publish(self._clock_msg)
        if self._publish_truth and self._truth_gate(self.sim.time) \
                and self._truth_pub.get_subscription_count():
            state = self.sim.state
            self._truth_pub.publish(message_bytes(JointStateView(
                Header(stamp, self._frame), self._joint_names, state[0::2].tolist(),
                state[RATE_SLICE].tolist(), self._by_joint(self.sim.applied_torque))))
        if self._markers is not None and self.config.time_mode is TimeMode.LOCKSTEP \
                and self._markers.due(self.sim.time):
            self._publish_markers()  # after the loop's messages: off the critical path

    def _by_joint(self, torque) -> list:
        """Actuator torques [N m] as a JointState's efforts: joint order, 0 on passive joints."""
        effort = [0.0] * len(self._joint_names)
        for joint, value in zip(self._actuated, torque.tolist()):
            effort[joint] = value
        return effort

    def _publish_markers(self) -> None:
        theta = self.sim.state[0::2]
        if not self._marker_pub.get_subscription_count():
            # Building a MarkerArray costs milliseconds in Python: none when nobody listens
            # (volatile topic); the trail is kept, so a late viewer sees the same markers.
            self._markers.advance(theta, self.sim.time)
            return
        stamp = seconds_to_stamp(self.loop.stamp)
        self._marker_pub.publish(self._markers.sample(theta, self.sim.time, stamp))

    def _measure_real_time_factor(self) -> None:
        """Real time: simulated over wall time since the last call, while the plant stepped."""
        now, steps = self._now_wall(), self.sim.steps
        window = self._rtf_window
        stepping = window is not None and steps > window[1] and self.running
        self._rtf_window = (now, steps, stepping)
        if self.config.time_mode is not TimeMode.REALTIME or not (stepping and window[2]):
            return   # not stepping the whole window (held on its stand, stopped, just released)
        self.real_time_factor = (steps - window[1]) * self.config.step_size / (now - window[0])
        if self.real_time_factor < self._rtf_warn:
            self.get_logger().warning(
                f'simulation runs at {self.real_time_factor:.2f} x real time (< '
                f'{self._rtf_warn}): the machine cannot keep up with step_size '
                f'{self.config.step_size} s', throttle_duration_sec=5.0)

    def _publish_diagnostics(self) -> None:
        self._measure_real_time_factor()
        stale = self.loop.stale
        level = DiagnosticStatus.WARN if stale else DiagnosticStatus.OK
        message = 'no fresh effort command: damping-only torque' if stale else 'running'
        if self.diverged:
            level, message = DiagnosticStatus.ERROR, f'stopped: {self.diverged}'
        status = DiagnosticStatus(
            level=level, name='brachiation_sim: plant', hardware_id='sim_node',
            message=message,
            values=[KeyValue(key='sim_time_s', value=f'{self.sim.time:.6f}'),
                    KeyValue(key='applied_torque', value=str(self.sim.applied_torque.tolist())),
                    KeyValue(key='saturated', value=str(self.sim.saturated.tolist())),
                    KeyValue(key='rejected_commands', value=str(self.sim.rejected_commands)),
                    KeyValue(key='real_time_factor', value=f'{self.real_time_factor:.3f}'),
                    KeyValue(key='late_steps', value=str(self.loop.late_steps)),
                    KeyValue(key='dropped_steps', value=str(self.loop.dropped_steps))])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``sim_node`` (``ros2 run brachiation_sim sim_node``)."""
    return run_node(SimNode, 'sim_node', args, PARAMETER_SPECS, __doc__)


if __name__ == '__main__':
    sys.exit(main())
