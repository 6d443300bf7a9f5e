"""Simulator node: integrates the brachiation robot and publishes its joint angles.

Topics
------
sub ``effort_controller/commands`` (std_msgs/Float64MultiArray): [T1, T2] N·m, the
    JointGroupEffortController contract; clipped to the limits and held.
pub ``joint_states`` (sensor_msgs/JointState): joint1..joint3 positions only [rad] (velocity and
    effort empty), with optional Gaussian noise; stamped with simulated time.
pub ``ground_truth/joint_states`` (sensor_msgs/JointState): true positions [rad], velocities
    [rad/s] and applied efforts [N·m] (joint3: 0). For evaluation only.
pub ``/clock`` (rosgraph_msgs/Clock): simulated time.
pub ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): command health, once per second.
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
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from brachiation_common.conversions import set_stamp
from brachiation_common.model_parameters import model_parameter_specs, robot_params_from
from brachiation_common.node_main import run_node
from brachiation_common.parameters import (NodeParameterError, ParameterSpec, declare_parameters,
                                           float_list)
from brachiation_common.qos import LOOP_PUBLISHER_QOS, LOOP_QOS
from brachiation_sim.simulator import (JOINT_NAMES, RATE_SLICE, CommandError, SimConfig,
                                       SimConfigError, Simulator, TimeMode)

DEFAULTS = SimConfig()

PARAMETER_SPECS = [
    ParameterSpec('time_mode', DEFAULTS.time_mode.value, "'realtime' or 'lockstep'"),
    ParameterSpec('step_size', DEFAULTS.step_size, 'simulation step Ts [s]', 1e-5, 0.1),
    ParameterSpec('substeps', DEFAULTS.substeps, 'RK4 sub-steps per step [-]', 1, 1000),
    ParameterSpec('initial_state', list(DEFAULTS.initial_state),
                  'x(0) = [th1, th1_dot, th2, th2_dot, th3, th3_dot] [rad, rad/s]'),
    ParameterSpec('torque_limits', list(DEFAULTS.torque_limits),
                  'actuator limits |T1|, |T2| [N*m]'),
    ParameterSpec('command_timeout', DEFAULTS.command_timeout,
                  'a command older than this is stale: zero torque [s]', 1e-4, 60.0),
    ParameterSpec('angle_noise_sigma', DEFAULTS.angle_noise_sigma,
                  'std of Gaussian noise on published angles [rad]', 0.0, 1.0),
    ParameterSpec('seed', DEFAULTS.seed, 'seed of the measurement noise [-]', 0, 2**31 - 1),
    ParameterSpec('publish_ground_truth', True, 'publish ground_truth/joint_states'),
    ParameterSpec('hold_until_first_command', True,
                  'realtime: keep the plant at its initial state (published, not integrated) '
                  'until the first command arrives, like a robot on its stand'),
    ParameterSpec('autostart', True,
                  'start stepping at once (false: wait for the ~/start service)'),
    ParameterSpec('end_time', 0.0, 'stop stepping at this simulated time; 0: never [s]',
                  0.0, 1e9),
    ParameterSpec('lockstep_resend_period', 0.2,
                  'lockstep: re-send the last measurement while no command came [s]', 0.01, 10.0),
    ParameterSpec('disturbance.torque', list(DEFAULTS.disturbance_torque),
                  'external torque added to [T1, T2] after the limits [N*m]'),
    ParameterSpec('disturbance.start', DEFAULTS.disturbance_start,
                  'disturbance on from this simulated time [s]'),
    ParameterSpec('disturbance.end', DEFAULTS.disturbance_end,
                  'disturbance off from this simulated time [s]'),
    *model_parameter_specs('plant'),
]


def config_from_parameters(values: dict) -> SimConfig:
    """Convert declared parameter values into a validated :class:`SimConfig`."""
    try:
        return SimConfig(
            step_size=values['step_size'], substeps=values['substeps'],
            initial_state=float_list(values, 'initial_state', 6),
            torque_limits=float_list(values, 'torque_limits', 2),
            command_timeout=values['command_timeout'],
            angle_noise_sigma=values['angle_noise_sigma'], seed=values['seed'],
            time_mode=values['time_mode'],
            disturbance_torque=float_list(values, 'disturbance.torque', 2),
            disturbance_start=values['disturbance.start'], disturbance_end=values['disturbance.end'],
            plant=robot_params_from(values, 'plant'))
    except SimConfigError as error:
        raise NodeParameterError(str(error)) from error


class SimNode(Node):
    """ROS wrapper of :class:`~brachiation_sim.simulator.Simulator` (no numerics here)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_node', **kwargs)
        values = declare_parameters(self, PARAMETER_SPECS)
        self.config = config_from_parameters(values)
        self.sim = Simulator(self.config)
        self._publish_truth = bool(values['publish_ground_truth'])
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        lockstep = self.config.time_mode is TimeMode.LOCKSTEP
        # Stamps: lockstep runs on its own time from 0; real time starts at the node's clock.
        self._time_origin = 0.0 if lockstep else self.get_clock().now().nanoseconds * 1e-9

        self._state_pub = self.create_publisher(JointState, 'joint_states', LOOP_PUBLISHER_QOS)
        self._truth_pub = self.create_publisher(JointState, 'ground_truth/joint_states',
                                                LOOP_PUBLISHER_QOS)
        self._clock_pub = self.create_publisher(ClockMsg, '/clock', 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(Float64MultiArray, 'effort_controller/commands',
                                 self._on_command, LOOP_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(Trigger, '~/start', self._on_start)
        self._end_time = values['end_time'] if values['end_time'] > 0 else float('inf')
        self._hold = bool(values['hold_until_first_command'])
        self.running = bool(values['autostart'])

        self._last_command_wall: float | None = None
        self._stale = True
        self._awaiting_command = True
        # Preallocated messages, refilled every step (no message construction on the hot path).
        self._measurement = JointState(name=list(JOINT_NAMES))
        self._measured = False  # _measurement holds a measurement of the current run
        self._truth = JointState(name=list(JOINT_NAMES))
        self._clock_msg = ClockMsg()
        if lockstep:
            self.create_timer(values['lockstep_resend_period'], self._resend, clock=self._wall)
        else:
            self.create_timer(self.config.step_size, self._realtime_step, clock=self._wall)
        self.create_timer(1.0, self._publish_diagnostics, clock=self._wall)
        if self.running:
            self._publish()
        self.get_logger().info(
            f'{self.config.time_mode.value} simulation, Ts={self.config.step_size} s x '
            f'{self.config.substeps} RK4 substeps, limits {self.config.torque_limits} N*m, '
            f'noise {self.config.angle_noise_sigma} rad')

    # --- callbacks -------------------------------------------------------------------------
    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            self.sim.set_command(msg.data)
        except CommandError as error:
            self.get_logger().warning(
                f'rejected effort command: {error}; keeping {self.sim.applied_torque.tolist()}',
                throttle_duration_sec=1.0)
            return
        self._last_command_wall = self._now_wall()
        if not self.running:
            return
        if self._stale:
            self.get_logger().info('receiving effort commands')
        self._stale = False
        if self.config.time_mode is TimeMode.LOCKSTEP:
            self._awaiting_command = False
            self._step()

    def _step(self) -> None:
        """Advance one step and publish it, unless the end time has been reached."""
        if self.sim.time >= self._end_time - 0.5 * self.config.step_size:
            if self.running:
                self.get_logger().info(f'end time {self._end_time} s reached: stopped')
            self.running = False
            return
        self.sim.step()
        self._publish()

    def _realtime_step(self) -> None:
        if not self.running:
            return
        if self._hold and self._last_command_wall is None:
            self._publish(resend=True)  # on its stand: same state, same stamp, until commanded
            return
        if self._last_command_wall is not None and not self._stale and \
                self._now_wall() - self._last_command_wall > self.config.command_timeout:
            self._stale = True
            self.get_logger().warning(
                f'effort command stale (> {self.config.command_timeout} s): zero torque')
        if self._stale:
            self.sim.hold_zero_torque()
        self._step()

    def _resend(self) -> None:
        if self._awaiting_command and self.running:
            self._publish(resend=True)
        self._awaiting_command = True

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.sim.reset()
        self._stale = True
        self._last_command_wall = None
        if self.running:
            self._publish()
        response.success = True
        response.message = 'simulation reset to the initial state at t = 0'
        return response

    def start(self) -> None:
        """Start stepping (and publish the current measurement)."""
        if not self.running:
            self.running = True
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
        stamp_seconds = self._time_origin + self.sim.time
        if not resend or not self._measured:
            set_stamp(self._measurement.header.stamp, stamp_seconds)
            self._measurement.position = self.sim.measure().tolist()
            self._measured = True
        self._state_pub.publish(self._measurement)
        # Topics nobody subscribes to are not published: nothing can tell the difference (they
        # are volatile), and each publish costs tens of microseconds of the 1 ms period.
        if self._clock_pub.get_subscription_count():
            set_stamp(self._clock_msg.clock, stamp_seconds)
            self._clock_pub.publish(self._clock_msg)
        if self._publish_truth and self._truth_pub.get_subscription_count():
            state = self.sim.state
            truth = self._truth
            set_stamp(truth.header.stamp, stamp_seconds)
            truth.position = state[0::2].tolist()
            truth.velocity = state[RATE_SLICE].tolist()
            truth.effort = [*self.sim.applied_torque.tolist(), 0.0]
            self._truth_pub.publish(truth)

    def _publish_diagnostics(self) -> None:
        level = DiagnosticStatus.WARN if self._stale else DiagnosticStatus.OK
        status = DiagnosticStatus(
            level=level, name='brachiation_sim: plant', hardware_id='sim_node',
            message='no fresh effort command: zero torque' if self._stale else 'running',
            values=[KeyValue(key='sim_time_s', value=f'{self.sim.time:.6f}'),
                    KeyValue(key='applied_torque', value=str(self.sim.applied_torque.tolist())),
                    KeyValue(key='saturated', value=str(self.sim.saturated.tolist())),
                    KeyValue(key='rejected_commands', value=str(self.sim.rejected_commands))])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)

    @property
    def command_stale(self) -> bool:
        """True while the plant runs on the zero-torque fallback."""
        return self._stale


def main(args: list[str] | None = None) -> int:
    """Entry point of ``sim_node`` (``ros2 run brachiation_sim sim_node``)."""
    return run_node(SimNode, 'sim_node', args)


if __name__ == '__main__':
    sys.exit(main())
