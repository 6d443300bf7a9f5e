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
sub ``setpoint`` (sensor_msgs/JointState): joint angles [rad] by name. A setpoint stamped in the
    future is held until the estimate's stamp reaches it (whole schedules can be sent at once);
    stamp 0 or past: applied at once. A stamp on the wall clock while the estimates are on
    simulated time (or behind a slow simulator) is placed by
    :func:`~brachiation_control.setpoint_queue.effect_time` (the same delay from now on the
    estimates' clock). A setpoint that is not an equilibrium of the passive joint
    (θ1 + θ3 ≠ π/2) is accepted with a warning (``setpoint_policy: warn``) or rejected (``reject``).
sub ``reference_trajectory`` (trajectory_msgs/JointTrajectory, transient local): a reference
    ``x_d(t)`` to track (:mod:`~brachiation_control.reference`): per point positions and
    velocities of joint1..3 (by name, any order), optional accelerations, optional efforts (T1, T2;
    joint3's must be 0; without efforts ``u_d`` is the model's inverse dynamics);
    ``time_from_start`` strictly increasing. The header stamp is the start time on the estimates'
    clock (0: the latest estimate's stamp, i.e. now; a wall-clock stamp is placed like a
    setpoint's, see below). Checked at the edge: finite, angles and rates within the estimate
    bounds, efforts within the torque limits, at most ``MAX_REFERENCE_POINTS`` points; a bad one
    is rejected (logged, counted) and changes nothing. A message without points stops tracking:
    back to the last setpoint. **The latest of setpoint and reference wins**: a reference takes
    effect on receipt and drops the setpoints still queued (sent before it); a setpoint takes
    effect at its stamp and ends the reference.
sub ``gripper_states`` (brachiation_msgs/GripperState), hybrid plant: once it reports a fall
    (both grippers open) every tick commands zero torque (``MODE_FAULT``, "the robot fell") until
    a state without the fall arrives (a reset simulator). When the estimates' ``header.frame_id``
    switches between ``gripper_a`` and ``gripper_b`` (a hand-over), the controller's current
    target is mapped to the new frame (:func:`brachiation_model.hybrid.handover_state`) and held
    as a setpoint (a reference in the old frame ends): the same physical pose, until the next
    setpoint or reference arrives. A setpoint or reference whose ``header.frame_id`` names the
    *other* gripper's frame (sent for after the hand-over, e.g. by the state machine) is held
    until the estimates switch to that frame and then applied instead of the mapped target; an
    empty frame_id means the estimates' current frame.
pub ``effort_controller/commands`` (std_msgs/Float64MultiArray): [T1, T2] N·m, always finite and
    within the torque limits.
pub ``controller_status`` (brachiation_msgs/ControllerStatus): every tick.

Ticks on a wall timer at ``rate`` Hz (``tick_mode: timer``) or once per new estimate
(``tick_mode: on_estimate``, for lockstep runs). Before the first estimate it publishes its status
only (no command: an idle zero torque must not release a simulator waiting for its first
command). With an estimate older than ``estimate_timeout`` (timer mode) it holds the last command
up to ``hold_timeout``, then commands the setpoint's equilibrium torque only (docs/reliability.md).
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from brachiation_common import topics
from brachiation_common.conversions import (MessageError, efforts_msg, joint_positions,
                                            joint_positions_velocities, set_stamp,
                                            stamp_to_seconds, trajectory_points)
from brachiation_common.node_main import REALTIME_SPECS, run_node
from brachiation_common.parameters import (NodeParameterError, config_from_values,
                                           declare_parameters, parameter_specs)
from brachiation_common.qos import LATCHED_QOS, LOOP_PUBLISHER_QOS, LOOP_QOS, SETPOINT_QOS
from brachiation_control.controller_base import ControlOutput
from brachiation_control.controller_factory import make_controller
from brachiation_control.controller_config import ControllerConfig, ControllerInputError
from brachiation_control.reference import (ReferenceTrajectory, TrajectoryError,
                                           reference_from_points)
from brachiation_control.input_guard import (EstimateGuard, EstimateLimits, FallbackMode,
                                             fallback_mode, fallback_torque, finite_command)
from brachiation_control.setpoint_queue import (MAX_SETPOINT_ANGLE, SetpointError, SetpointPolicy,
                                                SetpointQueue, effect_time, on_wall_clock)
from brachiation_model import JOINT_NAMES
from brachiation_model.hybrid import handover_state
from brachiation_model.declaration import check_declared, declared
from brachiation_model.paper import SETPOINT_1
from brachiation_msgs.msg import ControllerStatus, GripperState, StateEstimate

_GRIPPER_FRAMES = frozenset(topics.GRIPPER_FRAMES.values())

@dataclass(frozen=True)
class ControllerNodeSettings:
    """Settings of the node itself (the controller's are :class:`ControllerConfig`)."""

    tick_mode: str = declared('timer', description="'timer' (real time at rate) or "
                              "'on_estimate' (one tick per new estimate: lockstep)",
                              choices=('timer', 'on_estimate'))
    # 1 kHz, the paper's Ts = 1 ms, in real time too (docs/performance.md: CPU per node and late
    # ticks at 1 kHz and 500 Hz, measured).
    rate: float = declared(1000.0, description='tick rate in timer mode, and 1/Ts of the integral '
                           'action (set it to the estimate rate in on_estimate mode)', unit='Hz',
                           low=1.0, high=10000.0)
    estimate_timeout: float = declared(0.05, description='older estimate: hold the last command '
                                       '(timer mode)', unit='s', low=1e-4, high=60.0)
    hold_timeout: float = declared(0.25, description='older estimate: the setpoint\'s '
                                   'equilibrium torque only (timer mode; >= estimate_timeout)',
                                   unit='s', low=1e-4, high=60.0)
    max_abs_angle: float = declared(100.0, description='estimates with a larger |angle| are '
                                    'rejected', unit='rad', low=1.0, high=1e6)
    max_abs_rate: float = declared(500.0, description='estimates with a larger |rate| are '
                                   'rejected', unit='rad/s', low=1.0, high=1e6)
    max_stamp_jump: float = declared(10.0, description='estimates stamped further ahead of the '
                                     'last accepted one are rejected', unit='s', low=1e-3,
                                     high=1e6)
    reanchor_count: int = declared(5, description='this many consistent estimates in a row off '
                                   'the last accepted stamp re-anchor on the new stream', low=1,
                                   high=1000)
    estimate_input: str = declared('state_estimate', description="'state_estimate' "
                                   "(brachiation_msgs) or 'joint_state' (sensor_msgs)",
                                   choices=('state_estimate', 'joint_state'))
    setpoint_policy: str = declared('warn', description="setpoint off the passive equilibrium: "
                                    "'warn' (accept) or 'reject'",
                                    choices=tuple(p.value for p in SetpointPolicy))
    use_default_setpoint: bool = declared(True, description='track default_setpoint until a '
                                          'setpoint is received (false: zero torque)')
    default_setpoint: tuple = declared(SETPOINT_1, description='setpoint until one is received '
                                       "(default: the paper's setpoint 1)", unit='rad', length=3,
                                       low=-MAX_SETPOINT_ANGLE, high=MAX_SETPOINT_ANGLE)

    def __post_init__(self) -> None:
        check_declared(self, lambda name, reason: NodeParameterError(f'{name} {reason}'))
        if self.hold_timeout < self.estimate_timeout:
            raise NodeParameterError(f'hold_timeout must be >= estimate_timeout '
                                     f'({self.estimate_timeout} s), got {self.hold_timeout}')

    @property
    def estimate_limits(self) -> EstimateLimits:
        """The ranges of an acceptable estimate."""
        return EstimateLimits(self.max_abs_angle, self.max_abs_rate, self.max_stamp_jump,
                              self.reanchor_count)


PARAMETER_SPECS = (parameter_specs(ControllerConfig) + parameter_specs(ControllerNodeSettings)
                   + REALTIME_SPECS)


def configs_from_values(values: dict) -> tuple[ControllerConfig, ControllerNodeSettings]:
    """The controller's and the node's settings from declared parameter values."""
    settings = config_from_values(ControllerNodeSettings, values)
    config = config_from_values(ControllerConfig, values, control_period=1.0 / settings.rate)
    return config, settings


def status_msg(output: ControlOutput, tick: int, mode: int, controller_type: str,
               message: str, into: ControllerStatus | None = None,
               rejected: int = 0) -> ControllerStatus:
    """The ControllerStatus of one tick (NaN fields stay NaN: "not computed this tick").

    ``into``: a message to fill in place (every field but the header), instead of a new one.
    """
    gain = output.K if output.K is not None else np.zeros((0, 6))
    status = ControllerStatus() if into is None else into
    status.mode = mode
    status.controller_type = controller_type
    status.tick = tick
    status.rejected_inputs = rejected
    status.riccati_ok = bool(output.riccati_ok)
    status.gain_reused = bool(output.riccati_reused)
    status.riccati_failures = int(output.failures)
    status.riccati_residual = float(output.residual)
    status.solve_time_us = float(output.solve_time_us)
    status.solver_iterations = int(output.nk_iterations)
    status.p_min_eigenvalue = float(output.P_min_eig)
    status.rho = float(output.rho)
    status.gain = gain.ravel().tolist()
    status.gain_rows, status.gain_cols = gain.shape
    status.lyapunov_value = float(output.V)
    status.tracking_error = np.asarray(output.e, float).tolist()
    status.effort_unclipped = np.asarray(output.u_unclipped, float).tolist()
    status.effort = np.asarray(output.u, float).tolist()
    status.saturated = [bool(v) for v in output.saturated]
    status.message = message
    return status


class ControllerNode(Node):
    """ROS wrapper of the controllers of :mod:`brachiation_control` (no numerics here)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('controller_node', **kwargs)
        self.config, settings = configs_from_values(declare_parameters(self, PARAMETER_SPECS))
        self.controller = make_controller(self.config)
        self._type = self.config.controller_type.value
        self._tick_on_estimate = settings.tick_mode == 'on_estimate'
        self._timeout = settings.estimate_timeout
        self._hold_timeout = settings.hold_timeout
        self._guard = EstimateGuard(settings.estimate_limits)
        self._limits = np.array(self.config.torque_limits, dtype=float)
        self._setpoints = SetpointQueue(self.config.model, settings.setpoint_policy)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._system = Clock(clock_type=ClockType.SYSTEM_TIME)  # the clock of wall stamps
        self._settings = settings
        self.rejected_messages = 0
        self.replaced_commands = 0
        self.reset()

        self._cmd_pub = self.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS,
                                              LOOP_PUBLISHER_QOS)
        self._status_pub = self.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS,
                                                 LOOP_PUBLISHER_QOS)
        # Preallocated messages of an active tick, refilled in place (see status_msg).
        self._command = Float64MultiArray()
        self._status = ControllerStatus()
        if settings.estimate_input == 'state_estimate':
            self.create_subscription(StateEstimate, topics.STATE_ESTIMATE, self._on_estimate, LOOP_QOS)
        else:
            self.create_subscription(JointState, topics.ESTIMATED_JOINT_STATES, self._on_estimate,
                                     LOOP_QOS)
        self.create_subscription(JointState, topics.SETPOINT, self._on_setpoint, SETPOINT_QOS)
        self.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY, self._on_reference,
                                 LATCHED_QOS)
        self.create_subscription(GripperState, topics.GRIPPER_STATES, self._on_gripper_state,
                                 LOOP_QOS)
        if settings.use_default_setpoint:
            self._apply_setpoint(np.array(settings.default_setpoint, dtype=float))
        if not self._tick_on_estimate:
            self.create_timer(1.0 / settings.rate, self._tick, clock=self._wall)
        self.get_logger().info(
            f'{self._type} controller, {settings.tick_mode} ticks, Q={self.config.q_diag}, '
            f'r={self.config.r}, rho={self.config.rho}, linearize_at={self.config.linearize_at.value}')

    def reset(self) -> None:
        """Forget estimates, pending setpoints and the controller's warm start (keep the setpoint)."""
        self.controller.reset()
        self._x_hat: np.ndarray | None = None
        self._estimate_stamp = -np.inf       # [s] stamp of the last estimate used
        self._estimate_wall = -np.inf        # [s] wall time it arrived
        self._last_command = np.zeros(2)     # [N m] last command of an active tick
        self._guard.reset()
        self._setpoints.clear()
        self._unplaced: list = []            # wall-stamped setpoints before the first estimate
        self._unplaced_reference = None      # (stamp, reference) received before any estimate
        self._fallen = False                 # gripper_states reported a fall
        self._frame = None                   # header.frame_id of the last estimate used
        self._frame_pending: dict = {}       # frame -> target sent for it, before the switch
        self.ticks = 0

    # --- inputs ----------------------------------------------------------------------------
    def _reject(self, what: str, error: Exception | str) -> None:
        self.rejected_messages += 1
        self.get_logger().warning(f'rejected {what}: {error}', throttle_duration_sec=1.0)

    def _on_estimate(self, msg) -> None:
        if getattr(msg, 'health', None) == StateEstimate.HEALTH_GATED:
            self._on_gated_estimate()
            return
        try:
            positions, velocities = joint_positions_velocities(msg, JOINT_NAMES)
        except MessageError as error:
            self._reject('state estimate', error)
            self._hold_tick('state estimate rejected')
            return
        x_hat = np.empty(6)
        x_hat[0::2], x_hat[1::2] = positions, velocities
        stamp = stamp_to_seconds(msg.header.stamp)
        accepted, reason = self._guard.check(stamp, x_hat)
        if not accepted:
            if reason is not None:  # None: re-sent, nothing new
                self._reject('state estimate', f'{reason.value} (stamp {stamp:.9g} s, last '
                             f'accepted {self._guard.last_stamp}, x {x_hat.tolist()})')
                self._hold_tick(f'state estimate rejected ({reason.value})')
            return
        first = self._x_hat is None
        frame = msg.header.frame_id
        if frame != self._frame:
            previous, self._frame = self._frame, frame
            if previous in _GRIPPER_FRAMES and frame in _GRIPPER_FRAMES:
                pending = self._frame_pending.pop(frame, None)
                self._frame_pending.clear()
                if pending is None:
                    self._hand_over(frame)
                else:
                    pending()
        self._x_hat = x_hat
        self._estimate_stamp = stamp
        self._estimate_wall = time.monotonic()  # the timer's steady clock (CLOCK_MONOTONIC)
        if first:
            for setpoint_stamp, theta in self._unplaced:
                self._queue_setpoint(setpoint_stamp, theta)
            self._unplaced.clear()
            if self._unplaced_reference is not None:
                self._apply_reference(*self._unplaced_reference)
                self._unplaced_reference = None
        if self._tick_on_estimate:
            self._tick()

    def _on_gated_estimate(self) -> None:
        """The estimator gated its measurement: its held estimate is suspect and is not used.

        Timer ticks go on with the last accepted estimate, whose age the stale rules watch; the
        estimator restarts from the measurements after ``gate_reset_count`` of these.
        """
        self._hold_tick('state estimate gated by the estimator (innovation gate)')

    def _hold_tick(self, why: str) -> None:
        """On-estimate ticks: answer an estimate that is not used with the last command held.

        ``MODE_HOLD``, so that a lockstep loop never stalls on one bad message (the simulator
        steps once per command); with no setpoint yet, the idle zero torque of a normal tick.
        Nothing before the first accepted estimate (as a normal tick).
        """
        if not self._tick_on_estimate or self._x_hat is None:
            return
        if self.controller.setpoint is None:
            self._publish_idle('no setpoint yet: zero torque')
        else:
            self._publish_fallback(FallbackMode.HOLD, why)

    def _on_setpoint(self, msg: JointState) -> None:
        try:
            theta = joint_positions(msg, JOINT_NAMES)
            stamp = stamp_to_seconds(msg.header.stamp)
            self._setpoints.check(theta)  # fail now, not when placed
        except (MessageError, SetpointError) as error:
            self._reject('setpoint', error)
            return
        if self._for_other_frame(msg.header.frame_id):
            self._frame_pending[msg.header.frame_id] = lambda: self._switch_setpoint(theta)
            return
        if self._x_hat is None and on_wall_clock(stamp):
            self._unplaced.append((stamp, theta))  # placed on the estimates' clock later
            return
        self._queue_setpoint(stamp, theta)

    def _for_other_frame(self, frame: str) -> bool:
        """Whether a target in ``frame`` is for after a hand-over the estimates have not made."""
        return frame in _GRIPPER_FRAMES and self._frame in _GRIPPER_FRAMES and frame != self._frame

    def _switch_setpoint(self, theta: np.ndarray) -> None:
        """At a hand-over: the setpoint sent for the new frame replaces everything queued."""
        self._setpoints.clear()
        self._apply_setpoint(theta)

    def _queue_setpoint(self, stamp: float, theta: np.ndarray) -> None:
        """Queue a checked setpoint at its time on the estimates' clock (see effect_time)."""
        t = stamp
        if on_wall_clock(stamp) and self._x_hat is not None:
            t = effect_time(stamp, self._estimate_stamp, self._system.now().nanoseconds * 1e-9)
            if t != stamp:
                self.get_logger().info(
                    f'setpoint stamped {stamp:.3f} s on the wall clock: takes effect at '
                    f'{t:.3f} s on the estimates\' clock', throttle_duration_sec=1.0)
        try:
            warning = self._setpoints.push(t, theta)
        except SetpointError as error:
            self._reject('setpoint', error)
            return
        if warning:
            self.get_logger().warning(warning, throttle_duration_sec=1.0)

    def _on_gripper_state(self, msg: GripperState) -> None:
        if msg.fallen and not self._fallen:
            self.get_logger().error('gripper_states: the robot fell (no gripper holds): zero '
                                    'torque from now on')
        self._fallen = bool(msg.fallen)

    def _hand_over(self, frame: str) -> None:
        """Hold the current target, mapped to the new gripper's frame (see the module doc)."""
        x_d = self.controller.setpoint
        if x_d is None:
            return
        self._setpoints.clear()   # queued in the old frame
        self._apply_setpoint(handover_state(x_d)[0::2])
        self.get_logger().info(f'hand-over to {frame}: holding the mapped target '
                               f'{self.controller.setpoint[0::2].round(4).tolist()} rad')

    def _on_reference(self, msg: JointTrajectory) -> None:
        try:
            points = trajectory_points(msg, JOINT_NAMES)
            if points.times.size == 0:
                reference = None
            else:
                # checked now, placed on the estimates' clock in _apply_reference
                reference = reference_from_points(
                    0.0, points.times, points.positions, points.velocities,
                    points.accelerations, points.efforts,
                    max_abs_angle=self._settings.max_abs_angle,
                    max_abs_rate=self._settings.max_abs_rate,
                    torque_limits=self.config.torque_limits)
        except (MessageError, TrajectoryError) as error:
            self._reject('reference trajectory', error)
            return
        if reference is None:
            self._unplaced_reference = None
            self.controller.set_reference(None)
            self.get_logger().info('empty reference trajectory: back to the last setpoint')
            return
        if self._for_other_frame(msg.header.frame_id):
            start = points.start
            self._frame_pending[msg.header.frame_id] = \
                lambda: self._apply_reference(start, reference)
            return
        if self._x_hat is None:
            self._unplaced_reference = (points.start, reference)
            return
        self._apply_reference(points.start, reference)

    def _apply_reference(self, stamp: float, reference: ReferenceTrajectory) -> None:
        """Track ``reference`` (times from 0) from ``stamp`` on (0: from the latest estimate)."""
        if stamp == 0.0:
            start = self._estimate_stamp
        elif on_wall_clock(stamp):
            start = effect_time(stamp, self._estimate_stamp,
                                self._system.now().nanoseconds * 1e-9)
        else:
            start = stamp
        self._setpoints.clear()   # sent before this reference: superseded (the latest wins)
        self.controller.set_reference(reference.shifted(start))
        self.get_logger().info(f'tracking a reference of {reference.times.size} points, '
                               f'{start:.3f} s to {start + reference.end_time:.3f} s',
                               throttle_duration_sec=1.0)

    def _apply_setpoint(self, theta: np.ndarray) -> None:
        try:
            self.controller.set_setpoint(theta)
        except ControllerInputError as error:
            self._reject('setpoint', error)

    # --- tick ------------------------------------------------------------------------------
    def _tick(self) -> None:
        due = self._setpoints.pop_due(self._estimate_stamp)
        if due is not None:
            self._apply_setpoint(due)
        if self._x_hat is None:
            # Status only: an idle zero-torque command would release a simulator that holds
            # the robot until its first command (hold_until_first_command).
            self._publish_idle('no state estimate yet: no command', command=False)
            return
        if self.controller.setpoint is None:
            self._publish_idle('no setpoint yet: zero torque')
            return
        if self._fallen:
            self._cmd_pub.publish(efforts_msg((0.0, 0.0)))
            self._publish_status(ControllerStatus.MODE_FAULT, (0.0, 0.0),
                                 'the robot fell (gripper_states): zero torque')
            return
        if not self._tick_on_estimate:
            age = time.monotonic() - self._estimate_wall
            fallback = fallback_mode(age, self._timeout, self._hold_timeout)
            if fallback is not FallbackMode.ACTIVE:
                self._publish_fallback(fallback, f'state estimate stale ({age:.3f} s > '
                                       f'{self._timeout} s)')
                return
        output = self.controller.compute(self._x_hat, self._estimate_stamp)
        self.ticks += 1
        if output.K is None and not output.riccati_ok:
            mode = ControllerStatus.MODE_FAULT
        else:
            mode = ControllerStatus.MODE_ACTIVE
        message = output.message
        u, finite = finite_command(output.u, self._limits, self.controller.u_d)
        if not finite:
            self.replaced_commands += 1
            mode = ControllerStatus.MODE_FAULT
            message = (f'controller produced {np.asarray(output.u).tolist()} N*m: replaced by '
                       f'the equilibrium torque {u.tolist()}')
        if message:
            self.get_logger().warning(message, throttle_duration_sec=1.0)
        self._last_command = u
        self._command.data = u.tolist()
        self._cmd_pub.publish(self._command)
        status = status_msg(output, self.ticks, mode, self._type, message, self._status,
                            self.rejected_messages)
        if not finite:
            status.effort = u.tolist()
        self._set_status_stamp(status)
        self._status_pub.publish(status)

    def _set_status_stamp(self, status: ControllerStatus) -> None:
        """Status stamp: the stamp of the estimate the tick used (0 before any)."""
        set_stamp(status.header.stamp, max(self._estimate_stamp, 0.0))

    def _publish_idle(self, message: str, command: bool = True) -> None:
        if command:
            self._cmd_pub.publish(efforts_msg((0.0, 0.0)))
        self._publish_status(ControllerStatus.MODE_IDLE, (0.0, 0.0), message)

    def _publish_fallback(self, fallback: FallbackMode, why: str) -> None:
        """Command the torque of ``fallback`` (input_guard) and say ``why``."""
        u = fallback_torque(fallback, self._last_command, self.controller.u_d)
        u, _ = finite_command(u, self._limits, np.zeros(2))
        if fallback is FallbackMode.HOLD:
            mode, what = ControllerStatus.MODE_HOLD, 'last command held'
        else:
            mode, what = ControllerStatus.MODE_FALLBACK, "setpoint's equilibrium torque only"
        message = f'{why}: {what}'
        self.get_logger().warning(message, throttle_duration_sec=1.0)
        self._cmd_pub.publish(efforts_msg(u))
        self._publish_status(mode, u, message)

    def _publish_status(self, mode: int, effort, message: str) -> None:
        status = ControllerStatus(mode=mode, controller_type=self._type, tick=self.ticks,
                                  rejected_inputs=self.rejected_messages,
                                  effort=[float(v) for v in effort], message=message)
        self._set_status_stamp(status)
        self._status_pub.publish(status)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``controller_node`` (``ros2 run brachiation_control controller_node``)."""
    return run_node(ControllerNode, 'controller_node', args, PARAMETER_SPECS, __doc__)


if __name__ == '__main__':
    sys.exit(main())
