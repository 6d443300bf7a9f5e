"""Controller node: the nonlinear optimal H∞ controller, re-solving the Riccati equation every tick.

Topics
------
sub ``state_estimate`` (brachiation_msgs/StateEstimate) — or ``estimated_joint_states``
    (sensor_msgs/JointState, positions + velocities) when ``estimate_input: joint_state``.
    Every estimate is checked first (:class:`~brachiation_control.input_guard.EstimateGuard`):
    finite, ``|angle| <= max_abs_angle``, ``|rate| <= max_abs_rate``, stamp after the last
    accepted one and at most ``max_stamp_jump`` ahead (a stream that really jumped is re-anchored
    on after ``reanchor_count`` consistent estimates). A rejected estimate is logged
    (rate-limited, with the reason), counted in the status's ``rejected_inputs`` and not used.
sub ``setpoint`` (sensor_msgs/JointState): joint angles [rad] by name. Transient-local *and*
    volatile publishers are accepted (a latched schedule, or ``ros2 topic pub`` / a default-QoS
    node; :func:`~brachiation_common.qos.subscribe_any_durability`), each sample used once. A setpoint stamped in the
    future is held until the estimate's stamp reaches it (whole schedules can be sent at once);
    stamp 0 or past: applied at once. A stamp on the wall clock while the estimates are on
    simulated time (or behind a slow simulator) is placed by
    :func:`~brachiation_control.setpoint_queue.effect_time` (the same delay from now on the
    estimates' clock). A setpoint that is not an equilibrium of the passive joint
    (θ1 + θ3 ≠ π/2) is accepted with a warning (``setpoint_policy: warn``) or rejected (``reject``).
sub ``reference_trajectory`` (trajectory_msgs/JointTrajectory; transient-local or volatile
    publishers, as ``setpoint``): a reference
    ``x_d(t)`` to track (:mod:`~brachiation_control.reference`): per point positions and
    velocities of joint1..3 (by name, any order), optional accelerations, optional efforts (T1, T2;
    joint3's must be 0; without efforts ``u_d`` is the model's inverse dynamics);
    ``time_from_start`` strictly increasing. The header stamp is the start time on the estimates'
    clock (0: the latest estimate's stamp, i.e. now; a wall-clock stamp is placed like a
    setpoint's, see below). Checked at the edge: finite, angles and rates within the estimate
    bounds, efforts within the torque limits, at most ``MAX_REFERENCE_POINTS`` (10 000) points,
    refused unread beyond ``reference_bytes_max`` bytes; a bad one is rejected (logged, counted)
    and changes nothing. Read from its bytes ``REFERENCE_POINTS_PER_TICK`` (1000) points per
    tick (:mod:`~brachiation_common.trajectory_cdr`; a large reference takes effect a few ticks
    after it arrives, no tick waits for it; a newer one supersedes it). A message without points stops tracking:
    back to the last setpoint. **The latest of setpoint and reference wins**: a reference takes
    effect on receipt and drops the setpoints still queued (sent before it); a setpoint takes
    effect at its stamp and ends the reference.
sub ``gripper_states`` (brachiation_msgs/GripperState), hybrid plant: a state that contradicts
    itself (:func:`~brachiation_common.conversions.gripper_reading`) is rejected (counted). While
    it reports a fall (both grippers open) every tick commands zero torque (``MODE_FAULT``, "the
    robot fell"): believed only in a brachiation run (estimates in a gripper's frame, or a state
    holding a bar received first; otherwise rejected), and only until a state without the fall
    arrives or ``fall_report_timeout`` seconds of the estimates' clock pass without another fall
    report (then control resumes and the status message says why). When the estimates' ``header.frame_id``
    switches between ``gripper_a`` and ``gripper_b`` (a hand-over), the controller's current
    target is mapped to the new frame (:func:`brachiation_model.hybrid.handover_state`) and held
    as a setpoint (a reference in the old frame ends): the same physical pose, until the next
    setpoint or reference arrives. A setpoint or reference whose ``header.frame_id`` names the
    *other* gripper's frame (sent for after the hand-over, e.g. by the state machine) is held
    until the estimates switch to that frame and then applied instead of the mapped target; an
    empty frame_id means the estimates' current frame.
pub ``effort_controller/commands`` (std_msgs/Float64MultiArray): [T1, T2] N·m, always finite and
    within the torque limits. With ``command_readers`` > 0 (lockstep runs) none is published
    before that many subscriptions have matched (:mod:`~brachiation_control.command_gate`).
    None either while another controller commands: with a second writer on this topic the
    later-started controller *yields* (keeps computing and publishing its status, marked
    ``yielding: ...``, sends no command; a WARN line once per episode and a WARN
    ``brachiation_control: command claim`` on ``/diagnostics``) and resumes once the other is
    gone (:mod:`~brachiation_control.command_arbiter`; the start-time claims travel on
    ``/diagnostics``).
pub ``controller_status`` (brachiation_msgs/ControllerStatus): ``status.rate`` times per second of
    the estimates' clock (default 0: every tick, what the analysis reads); a tick that is not a
    plain active one (another mode, a message, a Riccati failure, a change of mode) always
    (:mod:`~brachiation_control.status_rate`).
pub ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): estimates that come at another period
    than ``rate`` (WARN 'brachiation_control: sample period', also logged; once in on-estimate
    mode, at diagnostics.rate in timer mode); a second writer on
    ``effort_controller/commands`` (another controller) or ``joint_states`` (a rogue sensor), seen
    in the ROS graph every 0.5 s of wall time, is an ERROR status naming the writers (and an ERROR
    log line; OK once it ends; :mod:`~brachiation_common.writer_watch`). Timer mode,
    ``diagnostics.rate`` times per second of wall time (default once): the loop's timing (ticks,
    late ticks, degraded mode and its entries, longest period and estimate age;
    :mod:`~brachiation_control.lateness`).

Ticks on a wall timer at ``rate`` Hz (``tick_mode: timer``) or once per new estimate
(``tick_mode: on_estimate``, for lockstep runs). Before the first estimate it publishes its status
only (no command: an idle zero torque must not release a simulator waiting for its first
command). With an estimate older than ``estimate_timeout`` (timer mode) it holds the last command
up to ``hold_timeout``, then commands the setpoint's equilibrium torque only (docs/reliability.md).
"""
from __future__ import annotations

import os
import socket
import sys
import time
from typing import Optional, Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from brachiation_common import topics
from brachiation_common.conversions import (MessageError, gripper_reading, joint_positions,
                                            joint_positions_velocities,
                                            stamp_to_seconds)
from brachiation_common.loop_messages import (CdrFormatError, ControllerStatusView,
                                              Float64ArrayView, Header, MultiArrayLayout, Stamp,
                                              message_bytes, read_joint_state,
                                              read_state_estimate, stamp_parts)
from brachiation_common.node_log import NodeLog
from brachiation_common.node_main import run_node
from brachiation_common.parameters import declare_parameters
from brachiation_common.qos import (LATCHED_QOS, LOOP_PUBLISHER_QOS, LOOP_QOS, SETPOINT_QOS,
                                    subscribe_any_durability)
from brachiation_common.trajectory_cdr import (TrajectoryDecoder, TrajectoryFormatError,
                                               max_trajectory_bytes)
from brachiation_common.writer_watch import WriterWatch
from brachiation_control.command_arbiter import CommandArbiter, CommandClaim
from brachiation_control.controller_base import ControlOutput
from brachiation_control.controller_loop import ControllerLoop, TickResult
from brachiation_control.controller_settings import (PARAMETER_SPECS, ControllerNodeSettings,
                                                     configs_from_values)
from brachiation_control.reference import (MAX_REFERENCE_POINTS, REFERENCE_POINTS_PER_TICK,
                                           TrajectoryError)
from brachiation_control.status_rate import StatusSchedule
from brachiation_msgs.msg import ControllerStatus, GripperState, StateEstimate

# Latched (a late joiner gets the last reference) with a history of 10, as the loop topics: a
# burst from a plain (volatile) publisher is processed message by message, not cut to its last.
REFERENCE_QOS = QoSProfile(history=LATCHED_QOS.history, depth=LOOP_QOS.depth,
                           reliability=LATCHED_QOS.reliability, durability=LATCHED_QOS.durability)


_NO_LAYOUT = MultiArrayLayout()   # a command's (JointGroupEffortController's): none

# the /diagnostics status that carries a controller's claim to the command topic
CLAIM_STATUS = 'brachiation_control: command claim'

__all__ = ['ControllerNode', 'ControllerNodeSettings', 'PARAMETER_SPECS', 'configs_from_values',
           'status_view', 'main']


def status_view(output: Optional[ControlOutput], tick: int, mode: int, controller_type: str,
                message: str, rejected: int, effort: Sequence[float], stamp: Stamp
                ) -> ControllerStatusView:
    """The ControllerStatus of one tick (NaN fields stay NaN: "not computed this tick").

    ``effort`` [N m] is the command sent; without a control ``output`` (no estimate yet, a held
    or fallback tick) the solver's fields are 0 and its sequences empty, as in a new message.
    """
    header = Header(stamp, '')
    if output is None:
        return ControllerStatusView(header, mode, controller_type, tick, rejected, False, False,
                                    0, 0.0, 0.0, 0, 0.0, 0.0, (), 0, 0, 0.0, (), (),
                                    effort, (), message)
    gain = output.K if output.K is not None else np.zeros((0, len(output.e)))
    rows, cols = gain.shape
    return ControllerStatusView(
        header, mode, controller_type, tick, rejected, bool(output.riccati_ok),
        bool(output.riccati_reused), int(output.failures), float(output.residual),
        float(output.solve_time_us), int(output.nk_iterations), float(output.P_min_eig),
        float(output.rho), gain.ravel().tolist(), rows, cols, float(output.V),
        np.asarray(output.e, float).tolist(), np.asarray(output.u_unclipped, float).tolist(),
        effort, [bool(v) for v in output.saturated], message)


class ControllerNode(Node):
    """ROS wrapper of :class:`~brachiation_control.controller_loop.ControllerLoop`: converts the
    messages, calls the loop, publishes what it decides (no policy, no numerics here)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('controller_node', **kwargs)
        self.config, settings = configs_from_values(declare_parameters(self, PARAMETER_SPECS))
        system = Clock(clock_type=ClockType.SYSTEM_TIME)  # the clock of wall stamps
        self.loop = ControllerLoop(self.config, settings, log=NodeLog(self.get_logger()),
                                   monotonic=time.monotonic,  # the timer's steady clock
                                   wall_clock=lambda: system.now().nanoseconds * 1e-9)
        self._type = self.config.controller_type.value
        self._joint_names = self.config.model.joint_names     # the URDF's for a URDF robot
        # a message larger than this cannot be a reference of MAX_REFERENCE_POINTS points of
        # this robot's joints: refused unread
        self.reference_bytes_max = max_trajectory_bytes(MAX_REFERENCE_POINTS,
                                                        len(self._joint_names))
        self._settings = settings
        self._cmd_pub = self.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS,
                                              LOOP_PUBLISHER_QOS)
        self._status_pub = self.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS,
                                                 LOOP_PUBLISHER_QOS)
        self._status_schedule = StatusSchedule(settings.status_rate)   # status_rate.py
        if settings.estimate_input == 'state_estimate':
            self._read_estimate = read_state_estimate
            self.create_subscription(StateEstimate, topics.STATE_ESTIMATE, self._on_estimate,
                                     LOOP_QOS, raw=True)   # read from its bytes (loop_messages)
        else:
            self._read_estimate = read_joint_state
            self.create_subscription(JointState, topics.ESTIMATED_JOINT_STATES, self._on_estimate,
                                     LOOP_QOS, raw=True)
        # latched schedules and plain (default-QoS, volatile) publishers alike, each sample once
        subscribe_any_durability(self, JointState, topics.SETPOINT, self._on_setpoint,
                                 SETPOINT_QOS)
        # read from its bytes, a bounded number of points per tick (trajectory_cdr.py)
        self._pending_reference: Optional[TrajectoryDecoder] = None
        subscribe_any_durability(self, JointTrajectory, topics.REFERENCE_TRAJECTORY,
                                 self._on_reference, REFERENCE_QOS, raw=True)
        self.create_subscription(GripperState, topics.GRIPPER_STATES, self._on_gripper_state,
                                 LOOP_QOS)
        # a second writer on a loop topic that must have one (topics.single_writer_topics: our
        # commands -- another controller --, joint_states -- a rogue sensor --, the estimate, the
        # gripper states): ERROR in the log and on /diagnostics (writer_watch.py)
        self.writer_watch = WriterWatch(self, topics.single_writer_topics(),
                                        own=[topics.EFFORT_COMMANDS], on_poll=self._arbitrate)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        # another controller on our command topic: the later-started one yields
        # (command_arbiter.py); the claims travel on /diagnostics
        self.arbiter = CommandArbiter(CommandClaim(
            time.time(), f'{socket.gethostname()}/{os.getpid()}/'
            f'{self.get_fully_qualified_name()}/{id(self):x}'))
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, 10)
        self._period_reported = False   # on-estimate mode: a period mismatch is sent once
        if not settings.tick_on_estimate:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(1.0 / settings.rate, self._tick, clock=steady)
            self.create_timer(1.0 / settings.diagnostics_rate, self._publish_diagnostics,
                              clock=steady)
        self.get_logger().info(
            f'{self._type} controller, {settings.tick_mode} ticks, Q={self.config.q_diag}, '
            f'r={self.config.r}, rho={self.config.rho}, linearize_at={self.config.linearize_at.value}')

    @property
    def controller(self):
        """The controller the loop drives."""
        return self.loop.controller

    @property
    def rejected_messages(self) -> int:
        """Inputs rejected since start."""
        return self.loop.rejected_messages

    @property
    def replaced_commands(self) -> int:
        """Non-finite commands replaced by the equilibrium torque."""
        return self.loop.replaced_commands

    @property
    def ticks(self) -> int:
        """Computed ticks since the last reset."""
        return self.loop.ticks

    def reset(self) -> None:
        """Forget estimates, pending setpoints and the controller's warm start (keep the setpoint)."""
        self.loop.reset()
        self._status_schedule.reset()

    # --- inputs: convert, call the loop ----------------------------------------------------
    def _on_estimate(self, data: bytes) -> None:
        self._advance_reference()
        try:
            msg = self._read_estimate(data)
        except CdrFormatError as error:
            self._publish(self.loop.on_bad_estimate(error))
            return
        if getattr(msg, 'health', None) == StateEstimate.HEALTH_GATED:
            self._publish(self.loop.on_gated_estimate())
            return
        try:
            positions, velocities = joint_positions_velocities(msg, self._joint_names)
        except MessageError as error:
            self._publish(self.loop.on_bad_estimate(error))
            return
        x_hat = np.empty(2 * len(self._joint_names))
        x_hat[0::2], x_hat[1::2] = positions, velocities
        self._publish(self.loop.on_estimate(stamp_to_seconds(msg.header.stamp), x_hat,
                                            msg.header.frame_id))
        if self.loop.period_check.mismatch and not self._period_reported \
                and self.loop.tick_on_estimate:   # (timer mode: in the diagnostics each second)
            self._period_reported = True
            self._send_diagnostics([self._period_status()])

    def _on_setpoint(self, msg: JointState) -> None:
        try:
            theta = joint_positions(msg, self._joint_names)
        except MessageError as error:
            self.loop.reject('setpoint', error)
            return
        self.loop.on_setpoint(stamp_to_seconds(msg.header.stamp), theta, msg.header.frame_id)

    def _on_reference(self, data: bytes) -> None:
        """A serialized reference: refused by its size alone if too large, else its header read
        now and its points over the next ticks (:meth:`_advance_reference`; a small one at
        once). A newer reference supersedes one still being read (the latest wins anyway)."""
        if len(data) > self.reference_bytes_max:
            self.loop.reject('reference trajectory', MessageError(
                f'{len(data)} bytes, more than a {MAX_REFERENCE_POINTS}-point reference can '
                f'take ({self.reference_bytes_max} bytes); not read'))
            return
        try:
            decoder = TrajectoryDecoder(data, MAX_REFERENCE_POINTS)
        except TrajectoryFormatError as error:
            self.loop.reject('reference trajectory', error)
            return
        if self._pending_reference is not None:
            self.get_logger().warning('a reference still being read is superseded by a newer one')
        self._pending_reference = decoder
        self._advance_reference()

    def _advance_reference(self) -> None:
        """Read ``REFERENCE_POINTS_PER_TICK`` more points of the pending reference; once all
        are read, check it and hand it to the loop (bounded work per tick: issue 22)."""
        decoder = self._pending_reference
        if decoder is None or not decoder.advance(REFERENCE_POINTS_PER_TICK):
            return
        self._pending_reference = None
        try:
            points = decoder.points(self._joint_names)
            reference = None if points.times.size == 0 else self.loop.checked_reference(
                points.times, points.positions, points.velocities, points.accelerations,
                points.efforts)
        except (TrajectoryFormatError, TrajectoryError) as error:
            self.loop.reject('reference trajectory', error)
            return
        self.loop.on_reference(points.start, reference, decoder.frame_id)

    def _on_gripper_state(self, msg: GripperState) -> None:
        try:
            reading = gripper_reading(msg)
        except MessageError as error:
            self.loop.reject('gripper state', error)
            return
        self.loop.on_gripper_state(reading.fallen)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """Hear other controllers' command claims (a malformed one is ignored)."""
        for status in msg.status:
            if status.name != CLAIM_STATUS:
                continue
            values = {kv.key: kv.value for kv in status.values}
            try:
                claim = CommandClaim(float(values['since']), str(values['ident']))
            except (KeyError, ValueError):
                continue
            if np.isfinite(claim.since):
                self.arbiter.on_claim(time.monotonic(), claim)

    def _arbitrate(self) -> None:
        """After each graph look: command or yield (command_arbiter.py); say so loudly."""
        others = self.writer_watch.writers(topics.EFFORT_COMMANDS)
        change = self.arbiter.on_writers(time.monotonic(), len(others))
        if change is not None:
            if self.arbiter.yielding:
                self.get_logger().warning(f'{change}; writers: {", ".join(others)}')
            else:
                self.get_logger().info(change)
        if others or change is not None:
            arbiter = self.arbiter
            self._send_diagnostics([DiagnosticStatus(
                name=CLAIM_STATUS, hardware_id=self.get_name(),
                level=DiagnosticStatus.WARN if arbiter.yielding else DiagnosticStatus.OK,
                message=(f'yielding: {arbiter.reason}' if arbiter.yielding else
                         'commanding' + (' (a later-started controller yields)' if others
                                         else '')),
                values=[KeyValue(key='since', value=repr(arbiter.own.since)),
                        KeyValue(key='ident', value=arbiter.own.ident),
                        KeyValue(key='yielding', value=str(arbiter.yielding)),
                        KeyValue(key='other_writers', value=', '.join(others))])])

    # --- output ----------------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        """Timer mode, at diagnostics.rate: the loop's lateness (lateness.py) on /diagnostics."""
        lateness = self.loop.lateness
        counts = lateness.counts
        level = DiagnosticStatus.WARN if lateness.degraded else DiagnosticStatus.OK
        message = f'degraded: {counts.last_reason}' if lateness.degraded else 'on time'
        values = {'degraded': str(lateness.degraded), 'ticks': str(counts.ticks),
                  'overdue_ticks': str(counts.overdue_ticks),
                  'late_ticks': str(counts.late_ticks),
                  'degraded_entries': str(counts.degraded_entries),
                  'max_period_ms': f'{counts.max_period * 1e3:.3f}',
                  'max_estimate_age_ms': f'{counts.max_age * 1e3:.3f}',
                  'late_bound_ms': f'{lateness.late_bound * 1e3:g}'}
        status = DiagnosticStatus(level=level, name='brachiation_control: loop timing',
                                  hardware_id='controller_node', message=message,
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        self._send_diagnostics([status, self._period_status()])

    def _period_status(self) -> DiagnosticStatus:
        """The estimates' period against this node's (brachiation_common.period_check)."""
        mismatch = self.loop.period_check.mismatch
        return DiagnosticStatus(
            level=DiagnosticStatus.WARN if mismatch else DiagnosticStatus.OK,
            name='brachiation_control: sample period', hardware_id='controller_node',
            message=mismatch or 'the estimates come at the rate this node runs at',
            values=[KeyValue(key='period_s', value=f'{self.loop.period_check.period:.9g}')])

    def _send_diagnostics(self, statuses: list) -> None:
        array = DiagnosticArray(status=statuses)
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)

    def _tick(self) -> None:
        self._advance_reference()
        self._publish(self.loop.tick())

    def _publish(self, result: Optional[TickResult]) -> None:
        """Publish a tick's command (if any; through the loop's start-up gate) and status.

        Called on every estimate, a re-sent one too (``result`` None): the gate may release a
        command it withheld (:class:`~brachiation_control.command_gate.CommandGate`).
        """
        command = None if result is None else result.command
        gate = self.loop.command_gate
        if not gate.open:   # the count query only while it matters (a few us per call)
            readers = self._cmd_pub.get_subscription_count()
            command = gate.release(command, readers)
        if command is not None and not self.arbiter.yielding:
            self._cmd_pub.publish(message_bytes(Float64ArrayView(_NO_LAYOUT, command.tolist())))
        if result is None or not self._status_schedule.due(result, self.loop.status_stamp):
            return
        if not self._status_pub.get_subscription_count():
            # volatile: unheard, it makes no difference; a publish costs ~70 us without a
            # reader, 3.5 % of a core at 500 Hz (docs/performance.md, "The floor of a node")
            return
        effort = ((0.0,) * self.config.model.input_dim if result.effort is None
                  else result.effort.tolist())
        message = result.message
        if self.arbiter.yielding:
            message = f'yielding: {self.arbiter.reason}' + (f'; {message}' if message else '')
        self._status_pub.publish(message_bytes(status_view(
            result.output, self.loop.ticks, int(result.mode), self._type, message,
            self.loop.rejected_messages, effort, stamp_parts(self.loop.status_stamp))))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``controller_node`` (``ros2 run brachiation_control controller_node``)."""
    return run_node(ControllerNode, 'controller_node', args, PARAMETER_SPECS, __doc__)


if __name__ == '__main__':
    sys.exit(main())
