"""Setpoint player node: publishes a setpoint schedule on ``setpoint`` (sensor_msgs/JointState).

Every setpoint of the schedule is published at start-up, stamped with the time it takes effect
(``start + t_i``); the controller holds future setpoints and switches exactly when its state
estimate reaches the stamp, so a lockstep run switches on the same tick every time. ``start`` is 0
for simulated time (lockstep runs stamp from 0) and the node's clock at start-up otherwise.

Parameters: ``times`` [s] (increasing, first 0), ``thetas`` [rad] (3 per setpoint, flattened),
``sim_time_origin`` (true: stamps from 0), or ``scenario`` (a scenario YAML path that provides both).
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

from rclpy.node import Node
from sensor_msgs.msg import JointState

from brachiation_common import topics
from brachiation_common.conversions import joint_state_msg, seconds_to_stamp
from brachiation_common.node_main import run_node
from brachiation_common.parameters import NodeParameterError, declare_parameters, parameter_specs
from brachiation_common.qos import MAX_SETPOINT_SCHEDULE, SETPOINT_QOS
from brachiation_model.declaration import declared
from brachiation_model.paper import SETPOINT_1, Setpoint
from brachiation_experiments.scenario import ScenarioError, load_scenario
from brachiation_control.setpoint_queue import SetpointError, SetpointQueue
from brachiation_model import JOINT_NAMES, RobotParams

@dataclass(frozen=True)
class SetpointPlayerSettings:
    """Parameters of the setpoint player (one declaration each)."""

    scenario: str = declared('', description='scenario YAML to take the schedule from '
                             '(overrides times/thetas)')
    times: tuple = declared((0.0,), description='setpoint start times, increasing, first 0',
                            unit='s')
    thetas: tuple = declared(SETPOINT_1, description="setpoint angles, 3 per setpoint "
                             "(default: the paper's setpoint 1)", unit='rad')
    sim_time_origin: bool = declared(False, description='stamp from t = 0 (lockstep simulated '
                                     'time)')


PARAMETER_SPECS = parameter_specs(SetpointPlayerSettings)


def schedule_from_parameters(values: dict) -> list[Setpoint]:
    """The schedule from ``scenario`` or ``times``/``thetas``; NodeParameterError when invalid."""
    if values['scenario']:
        try:
            return list(load_scenario(values['scenario']).setpoints)
        except ScenarioError as error:
            raise NodeParameterError(f'scenario: {error}') from error
    times, thetas = list(values['times']), list(values['thetas'])
    if len(thetas) != 3 * len(times):
        raise NodeParameterError(
            f'thetas: expected 3 values per time ({3 * len(times)}), got {len(thetas)}')
    if not times or times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
        raise NodeParameterError(f'times: must start at 0 and increase, got {times}')
    if len(times) > MAX_SETPOINT_SCHEDULE:
        raise NodeParameterError(f'times: at most {MAX_SETPOINT_SCHEDULE} setpoints')
    if not all(math.isfinite(t) for t in times):
        raise NodeParameterError(f'times: must be finite, got {times}')
    check = SetpointQueue(RobotParams()).check   # the controller's own check (policy warn)
    for i in range(len(times)):
        try:
            check(thetas[3 * i:3 * i + 3])
        except SetpointError as error:
            raise NodeParameterError(f'thetas: setpoint {i}: {error}') from error
    return [Setpoint(t, tuple(thetas[3 * i:3 * i + 3])) for i, t in enumerate(times)]


def setpoint_msg(setpoint: Setpoint, origin: float, joint_names=JOINT_NAMES) -> JointState:
    """The JointState of one setpoint, stamped with the time it takes effect (``joint_names``:
    the robot's, default the paper's)."""
    return joint_state_msg(joint_names, seconds_to_stamp(origin + setpoint.t), setpoint.theta)


class SetpointPlayer(Node):
    """Publishes a whole setpoint schedule once, latched."""

    def __init__(self, schedule: list[Setpoint] | None = None, sim_time_origin: bool | None = None,
                 joint_names=JOINT_NAMES, **kwargs) -> None:
        super().__init__('setpoint_player', **kwargs)
        values = declare_parameters(self, PARAMETER_SPECS)
        self.schedule = schedule if schedule is not None else schedule_from_parameters(values)
        use_zero = values['sim_time_origin'] if sim_time_origin is None else sim_time_origin
        origin = 0.0 if use_zero else self.get_clock().now().nanoseconds * 1e-9
        self._pub = self.create_publisher(JointState, topics.SETPOINT, SETPOINT_QOS)
        for setpoint in self.schedule:
            self._pub.publish(setpoint_msg(setpoint, origin, joint_names))
        self.get_logger().info(f'published {len(self.schedule)} setpoints')

    def wait_delivered(self, timeout: float) -> bool:
        """True once every subscriber of the topic the graph knows of (at least one) has
        matched this publisher and acknowledged the whole schedule, within ``timeout`` [s].

        Matched first: ``wait_for_all_acked`` counts only the readers matched so far, and a
        subscriber discovered but not yet matched (the controller's transient-local one, on a
        loaded machine) would get the schedule after the first measurement: the controller then
        ticked once with no setpoint (zero torque) and the run differed from the same run
        elsewhere (test_loop_same_bag, 1 run in 4 at load 5).
        """
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout
        topic = self._pub.topic_name
        while not (0 < self.count_subscribers(topic) <= self._pub.get_subscription_count()):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.005)   # matching runs in the middleware's threads: nothing to spin
        return self._pub.wait_for_all_acked(
            Duration(seconds=max(deadline - time.monotonic(), 0.0)))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``setpoint_player``."""
    return run_node(SetpointPlayer, 'setpoint_player', args, PARAMETER_SPECS, __doc__)


if __name__ == '__main__':
    sys.exit(main())
