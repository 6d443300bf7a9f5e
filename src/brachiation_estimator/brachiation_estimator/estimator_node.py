"""Estimator node: the H∞ Kalman filter, reconstructing joint rates from joint angles.

Topics
------
sub ``joint_states`` (sensor_msgs/JointState): positions of joint1..joint3 [rad], any order.
    Unknown or missing names are rejected (logged, counted). NaN/Inf positions count as a missing
    measurement: the filter predicts through it and reports ``HEALTH_NO_MEASUREMENT``. A stamp not
    newer than the last one (re-sent or out of order) is ignored.
sub ``effort_controller/commands`` (std_msgs/Float64MultiArray): [T1, T2] N·m, held and used
    (clipped to ``torque_limits``, as the actuators do) in the prediction to the next measurement.
pub ``state_estimate`` (brachiation_msgs/StateEstimate): estimate, covariance, innovation, health.
pub ``estimated_joint_states`` (sensor_msgs/JointState): positions + velocities, for any ROS tool.
srv ``~/reset`` (std_srvs/Trigger): restart the filter at the next measurement.
"""
from __future__ import annotations

import sys

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from brachiation_common.conversions import (MessageError, efforts_from_msg, joint_positions,
                                            stamp_to_seconds)
from brachiation_common.model_parameters import model_parameter_specs, robot_params_from
from brachiation_common.node_main import run_node
from brachiation_common.parameters import (NodeParameterError, ParameterSpec, declare_parameters,
                                           float_list)
from brachiation_common.qos import LOOP_PUBLISHER_QOS, LOOP_QOS
from brachiation_estimator.filter_config import FilterConfig, FilterConfigError
from brachiation_estimator.hinf_filter import FilterHealth, HInfinityKalmanFilter
from brachiation_model import INPUT_DIM, JOINT_NAMES
from brachiation_msgs.msg import StateEstimate

DEFAULTS = FilterConfig()
_HEALTH_TEXT = {FilterHealth.OK: '', FilterHealth.NO_MEASUREMENT: 'no valid measurement: predicted',
                FilterHealth.THETA_FALLBACK: 'existence condition failed: theta = 0 this step',
                FilterHealth.DIVERGED: 'estimate diverged: filter reset'}

PARAMETER_SPECS = [
    ParameterSpec('theta', DEFAULTS.theta, 'H-infinity level theta (0: Kalman filter)', 0.0, 1e9),
    ParameterSpec('W', np.diag(DEFAULTS.W).tolist(), 'diagonal of the error weight W (6)'),
    ParameterSpec('Q', np.diag(DEFAULTS.Q).tolist(),
                  'diagonal of the continuous process-noise intensity Q (6) [rad^2/s, rad^2/s^3]'),
    ParameterSpec('R', np.diag(DEFAULTS.R).tolist(), 'diagonal of the angle-noise covariance R (3) [rad^2]'),
    ParameterSpec('P0', np.diag(DEFAULTS.P0).tolist(), 'diagonal of the initial covariance (6)'),
    ParameterSpec('x0', DEFAULTS.x0.tolist(), 'initial estimate [rad, rad/s] (see init_from_first_measurement)'),
    ParameterSpec('init_from_first_measurement', True,
                  'start from the first measured angles with zero rates instead of x0'),
    ParameterSpec('rate', 1000.0, 'nominal measurement rate: a longer gap is predicted in steps '
                  'of 1/rate [Hz]', 1.0, 100000.0),
    ParameterSpec('max_gap', 1.0, 'a longer gap between measurements restarts the filter [s]',
                  1e-3, 3600.0),
    ParameterSpec('torque_limits', [200.0, 300.0], 'actuator limits |T1|, |T2| [N*m]'),
    ParameterSpec('phi_method', DEFAULTS.phi_method, "'taylor2' or 'expm' discretization"),
    ParameterSpec('substeps', DEFAULTS.substeps, 'RK4 substeps of the prediction [-]', 1, 1000),
    ParameterSpec('existence_margin', DEFAULTS.existence_margin,
                  'margin of the existence condition check [-]', 0.0, 0.999),
    *model_parameter_specs('model'),
]


def config_from_parameters(values: dict) -> FilterConfig:
    """Convert declared parameter values into a validated :class:`FilterConfig`."""
    try:
        return FilterConfig(
            theta=values['theta'], W=float_list(values, 'W', 6), Q=float_list(values, 'Q', 6),
            R=float_list(values, 'R', 3), P0=float_list(values, 'P0', 6),
            x0=float_list(values, 'x0', 6), params=robot_params_from(values, 'model'),
            phi_method=values['phi_method'], substeps=values['substeps'],
            existence_margin=values['existence_margin'])
    except FilterConfigError as error:
        raise NodeParameterError(str(error)) from error


class EstimateMessages:
    """The StateEstimate and JointState of the filter's estimate, preallocated and refilled.

    One pair of messages per node, refilled in place each step: constructing two messages per
    step cost more than the filling (measured in docs/performance.md).
    """

    def __init__(self) -> None:
        self.estimate = StateEstimate(name=list(JOINT_NAMES))
        self.joints = JointState(name=list(JOINT_NAMES))

    def fill(self, flt: HInfinityKalmanFilter, header, health: FilterHealth, innovation,
             message: str) -> tuple[StateEstimate, JointState]:
        """Fill both messages from the filter's current estimate; return them."""
        x = flt.x
        estimate, joints = self.estimate, self.joints
        estimate.header = header
        estimate.position = x[0::2].tolist()
        estimate.velocity = x[1::2].tolist()
        estimate.covariance = np.array(flt.P, dtype=float).ravel()
        estimate.innovation = np.zeros(3) if innovation is None else \
            np.array(innovation, dtype=float)
        estimate.health = int(health)
        estimate.healthy = health == FilterHealth.OK
        estimate.theta = float(flt.theta)
        estimate.step = flt.step_count
        estimate.message = message
        joints.header.stamp = header.stamp
        joints.position, joints.velocity = estimate.position, estimate.velocity
        return estimate, joints


class EstimatorNode(Node):
    """ROS wrapper of :class:`~brachiation_estimator.hinf_filter.HInfinityKalmanFilter`."""

    def __init__(self, **kwargs) -> None:
        super().__init__('estimator_node', **kwargs)
        values = declare_parameters(self, PARAMETER_SPECS)
        self.config = config_from_parameters(values)
        self.filter = HInfinityKalmanFilter(self.config)
        self._init_from_measurement = bool(values['init_from_first_measurement'])
        self._max_step = 1.0 / values['rate']
        self._max_gap = values['max_gap']
        self._limits = np.array(float_list(values, 'torque_limits', 2))
        self.rejected_messages = 0
        self.reset()
        # The command subscription is created first: within one executor wake-up it is served
        # before a measurement that arrived at the same time.
        self.create_subscription(Float64MultiArray, 'effort_controller/commands',
                                 self._on_command, LOOP_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, LOOP_QOS)
        self._estimate_pub = self.create_publisher(StateEstimate, 'state_estimate',
                                                   LOOP_PUBLISHER_QOS)
        self._joint_pub = self.create_publisher(JointState, 'estimated_joint_states',
                                                LOOP_PUBLISHER_QOS)
        self._messages = EstimateMessages()
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.get_logger().info(f'H-infinity Kalman filter, theta={self.config.theta}')

    def reset(self) -> None:
        """Restart: the next measurement re-initialises the filter; the held torque is zero."""
        self.filter.reset()
        self._last_stamp: float | None = None
        self._u = np.zeros(INPUT_DIM)

    def _on_reset(self, request, response):
        self.reset()
        response.success = True
        response.message = 'estimator reset: restarts at the next measurement'
        return response

    def _reject(self, what: str, error: Exception) -> None:
        self.rejected_messages += 1
        self.get_logger().warning(f'rejected {what}: {error}', throttle_duration_sec=1.0)

    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            self._u = np.clip(efforts_from_msg(msg, INPUT_DIM), -self._limits, self._limits)
        except MessageError as error:
            self._reject('effort command', error)

    def _on_joint_states(self, msg: JointState) -> None:
        try:
            y = joint_positions(msg, JOINT_NAMES, allow_nonfinite=True)
        except MessageError as error:
            self._reject('joint_states', error)
            return
        stamp = stamp_to_seconds(msg.header.stamp)
        if self._last_stamp is not None and stamp <= self._last_stamp:
            return  # re-sent or out of order: nothing new
        health = FilterHealth.OK
        if self._last_stamp is None or stamp - self._last_stamp > self._max_gap:
            if self._last_stamp is not None:
                self.get_logger().warning('measurement gap too long: filter restarted')
            self.filter.reset()
            if self._init_from_measurement and np.all(np.isfinite(y)):
                x0 = np.zeros(6)
                x0[0::2] = y
                self.filter.reset(x0)
        else:
            gap = stamp - self._last_stamp
            steps = max(1, int(np.ceil(gap / self._max_step - 1e-9)))
            for _ in range(steps):
                health = self.filter.predict(self._u, gap / steps)
        self._last_stamp = stamp
        if health == FilterHealth.OK:
            health = self.filter.update(None if not np.all(np.isfinite(y)) else y)
        info = self.filter.last_info
        innovation = info.innovation if info is not None and health != FilterHealth.NO_MEASUREMENT \
            else None
        text = _HEALTH_TEXT[health]
        if text:
            self.get_logger().warning(text, throttle_duration_sec=1.0)
        estimate, joints = self._messages.fill(self.filter, msg.header, health, innovation, text)
        self._estimate_pub.publish(estimate)
        if self._joint_pub.get_subscription_count():  # volatile: unheard, it makes no difference
            self._joint_pub.publish(joints)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``estimator_node`` (``ros2 run brachiation_estimator estimator_node``)."""
    return run_node(EstimatorNode, 'estimator_node', args)


if __name__ == '__main__':
    sys.exit(main())
