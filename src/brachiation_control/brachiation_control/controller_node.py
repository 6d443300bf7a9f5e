"""Controller node: the nonlinear optimal H∞ controller, re-solving the Riccati equation every tick.

Topics
------
sub ``state_estimate`` (brachiation_msgs/StateEstimate) — or ``estimated_joint_states``
    (sensor_msgs/JointState, positions + velocities) when ``estimate_input: joint_state``.
sub ``setpoint`` (sensor_msgs/JointState): joint angles [rad] by name. A setpoint stamped in the
    future is held until the estimate's stamp reaches it (whole schedules can be sent at once);
    stamp 0 or past: applied at once. A setpoint that is not an equilibrium of the passive joint
    (θ1 + θ3 ≠ π/2) is accepted with a warning (``setpoint_policy: warn``) or rejected (``reject``).
pub ``effort_controller/commands`` (std_msgs/Float64MultiArray): [T1, T2] N·m.
pub ``controller_status`` (brachiation_msgs/ControllerStatus): every tick.

Ticks on a wall timer at ``rate`` Hz (``tick_mode: timer``) or once per new estimate
(``tick_mode: on_estimate``, for lockstep runs). With no estimate yet, or one older than
``estimate_timeout`` (timer mode), it commands zero torque and says so in the status.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from brachiation_common.conversions import (MessageError, joint_positions,
                                            joint_positions_velocities, set_stamp,
                                            stamp_to_seconds)
from brachiation_common.model_parameters import model_parameter_specs, robot_params_from
from brachiation_common.node_main import run_node
from brachiation_common.parameters import (NodeParameterError, ParameterSpec, declare_parameters,
                                           float_list)
from brachiation_common.qos import LOOP_PUBLISHER_QOS, LOOP_QOS, SETPOINT_QOS
from brachiation_control.controllers import (ControlOutput, ControllerConfig,
                                             ControllerConfigError, ControllerInputError,
                                             make_controller)
from brachiation_model import JOINT_NAMES, is_passive_equilibrium
from brachiation_msgs.msg import ControllerStatus, StateEstimate

DEFAULTS = ControllerConfig()
PAPER_SETPOINT_1 = [float(np.pi / 5), float(2 * np.pi / 5), float(np.pi / 2 - np.pi / 5)]
TICK_MODES = ('timer', 'on_estimate')

PARAMETER_SPECS = [
    ParameterSpec('controller_type', DEFAULTS.controller_type.value,
                  "'hinf' (the paper), 'lqr' (fixed gain at the setpoint) or 'pd' (PD + gravity)"),
    ParameterSpec('q_diag', list(DEFAULTS.q_diag),
                  'diagonal of Q, state order [th1, th1_dot, th2, th2_dot, th3, th3_dot]'),
    ParameterSpec('r', DEFAULTS.r, 'control weight r of the Riccati equation [-]', 1e-9, 1e9),
    ParameterSpec('rho', DEFAULTS.rho, 'attenuation level rho [-]', 1e-6, 1e9),
    ParameterSpec('torque_limits', list(DEFAULTS.torque_limits), 'limits |T1|, |T2| [N*m]'),
    ParameterSpec('use_feedforward', DEFAULTS.use_feedforward,
                  'add u_d, the torque that holds the setpoint at rest'),
    ParameterSpec('linearize_at', DEFAULTS.linearize_at.value,
                  "u* of the linearization: 'last_control' (paper) or 'setpoint_torque'"),
    ParameterSpec('pd_kp', list(DEFAULTS.pd_kp), 'PD controller: Kp of joints 1, 2 [N*m/rad]'),
    ParameterSpec('pd_kd', list(DEFAULTS.pd_kd), 'PD controller: Kd of joints 1, 2 [N*m*s/rad]'),
    ParameterSpec('rho_raise_factor', DEFAULTS.rho_raise_factor,
                  'failed solve: retry this tick with rho * factor^k [-]', 1.0, 1e3),
    ParameterSpec('rho_max_raises', DEFAULTS.rho_max_raises, 'retries per tick [-]', 0, 50),
    ParameterSpec('nk_max_iter', DEFAULTS.nk_max_iter,
                  'Newton-Kleinman iterations before the Schur fallback [-]', 1, 100),
    ParameterSpec('warm_start', DEFAULTS.warm_start,
                  'Newton-Kleinman fast path warm-started from the last P (false: Schur)'),
    ParameterSpec('check_stabilizing', DEFAULTS.check_stabilizing,
                  'also require A - S P Hurwitz (the stabilizing ARE solution) when verifying P'),
    ParameterSpec('max_angle_error', DEFAULTS.max_angle_error,
                  'feedback sees the angle error scaled to at most this norm; 0: no limit '
                  '(the paper) [rad]', 0.0, 100.0),
    ParameterSpec('integral_gain', list(DEFAULTS.integral_gain),
                  'integral action on the errors of joints 1, 2 (our addition; [0, 0]: the paper) '
                  '[N*m/(rad*s)]'),
    ParameterSpec('integral_limit', list(DEFAULTS.integral_limit),
                  'anti-windup bound on the integral torque of joints 1, 2 [N*m]'),
    ParameterSpec('wrap_angles', DEFAULTS.wrap_angles,
                  'wrap angle errors to [-pi, pi) (false: x - x_d literally, as the paper)'),
    ParameterSpec('tick_mode', 'timer', "'timer' (real time at rate) or 'on_estimate' (lockstep)"),
    # 1 kHz, the paper's Ts = 1 ms, in real time too (docs/performance.md: CPU per node and late
    # ticks at 1 kHz and 500 Hz, measured).
    ParameterSpec('rate', 1000.0, 'tick rate in timer mode, and 1/Ts of the integral action '
                  '(set it to the estimate rate in on_estimate mode) [Hz]', 1.0, 10000.0),
    ParameterSpec('estimate_timeout', 0.05, 'older estimate: zero torque (timer mode) [s]',
                  1e-4, 60.0),
    ParameterSpec('estimate_input', 'state_estimate',
                  "'state_estimate' (brachiation_msgs) or 'joint_state' (sensor_msgs)"),
    ParameterSpec('setpoint_policy', 'warn',
                  "setpoint off the passive equilibrium: 'warn' (accept) or 'reject'"),
    ParameterSpec('use_default_setpoint', True,
                  'track default_setpoint until a setpoint is received (false: zero torque)'),
    ParameterSpec('default_setpoint', PAPER_SETPOINT_1,
                  'setpoint until one is received [rad] (default: the paper setpoint 1)'),
    *model_parameter_specs('model'),
]


def config_from_parameters(values: dict) -> ControllerConfig:
    """Convert declared parameter values into a validated :class:`ControllerConfig`."""
    for name, allowed in (('tick_mode', TICK_MODES),
                          ('estimate_input', ('state_estimate', 'joint_state')),
                          ('setpoint_policy', ('warn', 'reject'))):
        if values[name] not in allowed:
            raise NodeParameterError(f'{name}: one of {allowed}, got {values[name]!r}')
    float_list(values, 'default_setpoint', 3)
    try:
        return ControllerConfig(
            q_diag=float_list(values, 'q_diag', 6), r=values['r'], rho=values['rho'],
            torque_limits=float_list(values, 'torque_limits', 2),
            use_feedforward=values['use_feedforward'], linearize_at=values['linearize_at'],
            controller_type=values['controller_type'], pd_kp=float_list(values, 'pd_kp', 2),
            pd_kd=float_list(values, 'pd_kd', 2), rho_raise_factor=values['rho_raise_factor'],
            rho_max_raises=values['rho_max_raises'], nk_max_iter=values['nk_max_iter'],
            warm_start=values['warm_start'], check_stabilizing=values['check_stabilizing'],
            max_angle_error=values['max_angle_error'] or float('inf'),
            wrap_angles=values['wrap_angles'],
            integral_gain=float_list(values, 'integral_gain', 2),
            integral_limit=float_list(values, 'integral_limit', 2),
            control_period=1.0 / values['rate'],
            model=robot_params_from(values, 'model'))
    except ControllerConfigError as error:
        raise NodeParameterError(str(error)) from error


def status_msg(output: ControlOutput, tick: int, mode: int, controller_type: str,
               message: str, into: ControllerStatus | None = None) -> ControllerStatus:
    """The ControllerStatus of one tick (NaN fields stay NaN: "not computed this tick").

    ``into``: a message to fill in place (every field but the header), instead of a new one.
    """
    gain = output.K if output.K is not None else np.zeros((0, 6))
    status = ControllerStatus() if into is None else into
    status.mode = mode
    status.controller_type = controller_type
    status.tick = tick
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
    """ROS wrapper of :mod:`brachiation_control.controllers` (no numerics here)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('controller_node', **kwargs)
        values = declare_parameters(self, PARAMETER_SPECS)
        self.config = config_from_parameters(values)
        self.controller = make_controller(self.config)
        self._type = self.config.controller_type.value
        self._tick_on_estimate = values['tick_mode'] == 'on_estimate'
        self._timeout = values['estimate_timeout']
        self._reject_off_equilibrium = values['setpoint_policy'] == 'reject'
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.reset()

        self._cmd_pub = self.create_publisher(Float64MultiArray, 'effort_controller/commands',
                                              LOOP_PUBLISHER_QOS)
        self._status_pub = self.create_publisher(ControllerStatus, 'controller_status',
                                                 LOOP_PUBLISHER_QOS)
        # Preallocated messages of an active tick, refilled in place (see status_msg).
        self._command = Float64MultiArray()
        self._status = ControllerStatus()
        self._idle_command = Float64MultiArray()
        self._idle_status = ControllerStatus(mode=ControllerStatus.MODE_IDLE,
                                             controller_type=self._type, effort=[0.0, 0.0])
        if values['estimate_input'] == 'state_estimate':
            self.create_subscription(StateEstimate, 'state_estimate', self._on_estimate, LOOP_QOS)
        else:
            self.create_subscription(JointState, 'estimated_joint_states', self._on_estimate,
                                     LOOP_QOS)
        self.create_subscription(JointState, 'setpoint', self._on_setpoint, SETPOINT_QOS)
        if values['use_default_setpoint']:
            self._apply_setpoint(np.array(values['default_setpoint'], dtype=float))
        if not self._tick_on_estimate:
            self.create_timer(1.0 / values['rate'], self._tick, clock=self._wall)
        self.get_logger().info(
            f'{self._type} controller, {values["tick_mode"]} ticks, Q={self.config.q_diag}, '
            f'r={self.config.r}, rho={self.config.rho}, linearize_at={self.config.linearize_at.value}')

    def reset(self) -> None:
        """Forget estimates, pending setpoints and the controller's warm start (keep the setpoint)."""
        self.controller.reset()
        self._x_hat: np.ndarray | None = None
        self._estimate_stamp = -np.inf       # [s] stamp of the last estimate used
        self._estimate_wall = -np.inf        # [s] wall time it arrived
        self._pending: list[tuple[float, np.ndarray]] = []
        self.ticks = 0
        self.rejected_messages = 0

    # --- inputs ----------------------------------------------------------------------------
    def _reject(self, what: str, error: Exception) -> None:
        self.rejected_messages += 1
        self.get_logger().warning(f'rejected {what}: {error}', throttle_duration_sec=1.0)

    def _on_estimate(self, msg) -> None:
        try:
            positions, velocities = joint_positions_velocities(msg, JOINT_NAMES)
        except MessageError as error:
            self._reject('state estimate', error)
            return
        stamp = stamp_to_seconds(msg.header.stamp)
        if stamp <= self._estimate_stamp:
            return  # a re-sent or out-of-order estimate carries nothing new
        self._x_hat = np.empty(6)
        self._x_hat[0::2], self._x_hat[1::2] = positions, velocities
        self._estimate_stamp = stamp
        self._estimate_wall = time.monotonic()  # the timer's steady clock (CLOCK_MONOTONIC)
        if self._tick_on_estimate:
            self._tick()

    def _on_setpoint(self, msg: JointState) -> None:
        try:
            theta = joint_positions(msg, JOINT_NAMES)
        except MessageError as error:
            self._reject('setpoint', error)
            return
        if not is_passive_equilibrium(theta, self.config.model, tol=1e-6):
            if self._reject_off_equilibrium:
                self._reject('setpoint', ValueError(
                    f'{theta.tolist()} is not an equilibrium of the passive joint '
                    '(theta1 + theta3 != pi/2)'))
                return
            self.get_logger().warning(
                f'setpoint {theta.tolist()} is not an equilibrium of the passive joint: the '
                'error cannot converge to zero there')
        self._pending.append((stamp_to_seconds(msg.header.stamp), theta))
        self._pending.sort(key=lambda item: item[0])

    def _apply_setpoint(self, theta: np.ndarray) -> None:
        try:
            self.controller.set_setpoint(theta)
        except ControllerInputError as error:
            self._reject('setpoint', error)

    # --- tick ------------------------------------------------------------------------------
    def _tick(self) -> None:
        while self._pending and self._pending[0][0] <= self._estimate_stamp:
            self._apply_setpoint(self._pending.pop(0)[1])
        now = time.monotonic()
        if self._x_hat is None or (not self._tick_on_estimate
                                   and now - self._estimate_wall > self._timeout):
            reason = 'no state estimate yet' if self._x_hat is None else \
                f'state estimate stale (> {self._timeout} s)'
            self._publish_idle(f'{reason}: zero torque')
            return
        if self.controller.setpoint is None:
            self._publish_idle('no setpoint yet: zero torque')
            return
        output = self.controller.compute(self._x_hat)
        self.ticks += 1
        if output.K is None and not output.riccati_ok:
            mode = ControllerStatus.MODE_FAULT
        else:
            mode = ControllerStatus.MODE_ACTIVE
        if output.message:
            self.get_logger().warning(output.message, throttle_duration_sec=1.0)
        self._command.data = np.asarray(output.u, float).tolist()
        self._cmd_pub.publish(self._command)
        status = status_msg(output, self.ticks, mode, self._type, output.message, self._status)
        self._set_status_stamp(status)
        self._status_pub.publish(status)

    def _set_status_stamp(self, status: ControllerStatus) -> None:
        """Status stamp: the stamp of the estimate the tick used (0 before any)."""
        set_stamp(status.header.stamp, max(self._estimate_stamp, 0.0))

    def _publish_idle(self, message: str) -> None:
        self._idle_command.data = [0.0, 0.0]
        self._cmd_pub.publish(self._idle_command)
        status = self._idle_status
        status.tick = self.ticks
        status.message = message
        self._set_status_stamp(status)
        self._status_pub.publish(status)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``controller_node`` (``ros2 run brachiation_control controller_node``)."""
    return run_node(ControllerNode, 'controller_node', args)


if __name__ == '__main__':
    sys.exit(main())
