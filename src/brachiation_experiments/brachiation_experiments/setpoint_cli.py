"""``brachiation-setpoint``: send the controller one setpoint from the shell and wait until it is
applied (no ros2cli needed).

Publishes ``sensor_msgs/JointState`` on ``setpoint`` once (transient local, stamp 0: "apply at
once") and waits until a ``controller_status`` of an active tick tracks the new setpoint. The
controller has no setpoint acknowledgement message of its own; its status is the acknowledgement:
it carries the tracking error ``e = x_hat - x_d`` and the stamp of the estimate ``x_hat`` it used,
so ``x_d = x_hat - e`` is recovered from the ``state_estimate`` with that stamp (angles compared
modulo 2 pi, as the controller wraps them). When that does not happen in time, the DDS reliable
acknowledgement (``Publisher.wait_for_all_acked``) tells "not delivered" from "delivered but not
applied". (Waiting for that acknowledgement first would cost up to Fast DDS's 3 s heartbeat.)

Exit codes: 0 applied; 2 bad arguments; 3 no ``controller_node`` subscribes to ``setpoint``;
4 not acknowledged or not applied within ``--timeout`` (e.g. rejected by
``setpoint_policy: reject``, or no state estimate, so the controller is idle).

Examples::

    brachiation-setpoint pi/4 pi/2 pi/4        # theta1 theta2 theta3 [rad], numbers or pi expressions
    brachiation-setpoint --paper-a 4.5         # the paper's [pi/a, 2 pi/a, pi/2 - pi/a]
"""
from __future__ import annotations

import collections
import math
import sys
import time

from brachiation_common import topics
from brachiation_common.cli import command_parser
from brachiation_model import JOINT_NAMES, RobotParams, is_passive_equilibrium, wrap_angle

EXIT_OK, EXIT_USAGE, EXIT_NO_CONTROLLER, EXIT_NOT_APPLIED = 0, 2, 3, 4
CONTROLLER_NODE = 'controller_node'
MATCH_TOLERANCE = 1e-9  # [rad] |x_hat - e - x_d| of a status that tracks the setpoint


def paper_setpoint(a: float) -> tuple[float, float, float]:
    """The paper's setpoint family ``[pi/a, 2 pi/a, pi/2 - pi/a]`` [rad] (a passive equilibrium)."""
    return math.pi / a, 2 * math.pi / a, math.pi / 2 - math.pi / a


def tracks(theta, estimate_positions, tracking_error) -> bool:
    """True when ``x_hat - e`` equals the setpoint angles ``theta`` modulo 2 pi.

    Parameters
    ----------
    theta : 3 floats, the setpoint [rad].
    estimate_positions : 3 floats, the estimated angles the status's tick used [rad].
    tracking_error : 6 floats, ``e = x_hat - x_d`` of that tick (angles at 0, 2, 4) [rad, rad/s].
    """
    if len(tracking_error) != 6:
        return False
    for k in range(3):
        difference = estimate_positions[k] - tracking_error[2 * k] - theta[k]
        wrapped = wrap_angle(difference)
        if not abs(wrapped) <= MATCH_TOLERANCE:
            return False
    return True


def _parse(argv):
    parser = command_parser('brachiation-setpoint', __doc__, [
        ('brachiation-setpoint pi/4 pi/2 pi/4', 'theta1 theta2 theta3 [rad] (numbers or pi '
         'expressions; a passive equilibrium: theta1 + theta3 = pi/2)'),
        ('brachiation-setpoint --paper-a 4.5', '[pi/a, 2 pi/a, pi/2 - pi/a]')],
        note='ROS arguments go after --ros-args (e.g. -r setpoint:=/robot1/setpoint).')
    parser.add_argument('theta', nargs='*', metavar='THETA',
                        help='three joint angles theta1 theta2 theta3 [rad]: numbers or '
                        'expressions of pi such as pi/4 or "pi/2 - pi/5"')
    parser.add_argument('--paper-a', type=float, metavar='A',
                        help="the paper's setpoint for a: [pi/a, 2 pi/a, pi/2 - pi/a]")
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds to wait for the controller (default: 10)')
    argv = list(argv)
    split = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    args, ros_args = parser.parse_args(argv[:split]), argv[split:]
    if (args.paper_a is None) == (len(args.theta) == 0):
        parser.error('give three angles THETA1 THETA2 THETA3 or --paper-a A (one of the two), '
                     'e.g. brachiation-setpoint --paper-a 4.5')
    if args.paper_a is not None:
        if not (math.isfinite(args.paper_a) and args.paper_a >= 2.0):
            parser.error(f'--paper-a must be >= 2 (theta3 = pi/2 - pi/a >= 0), '
                         f'got {args.paper_a}')
        theta = paper_setpoint(args.paper_a)
    elif len(args.theta) != 3:
        parser.error(f'expected 3 angles THETA1 THETA2 THETA3 [rad], got {len(args.theta)}')
    else:
        from brachiation_experiments.scenario import ScenarioError, number

        def angle(value: str, key: str) -> float:
            try:
                return float(value)   # also nan / inf: refused below as not finite
            except ValueError:
                return number(value, key)

        try:
            theta = tuple(angle(value, f'THETA{k}') for k, value in enumerate(args.theta, 1))
        except ScenarioError as error:
            parser.error(str(error))
    if not all(math.isfinite(v) for v in theta):
        parser.error(f'angles must be finite, got {list(theta)}')
    if not args.timeout > 0:
        parser.error(f'--timeout must be > 0 s, got {args.timeout}')
    return theta, args.timeout, ros_args


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``brachiation-setpoint`` (exit codes in the module docstring)."""
    theta, timeout, ros_args = _parse(sys.argv[1:] if argv is None else argv)
    if not is_passive_equilibrium(theta, RobotParams(), tol=1e-6):
        print(f'brachiation-setpoint: warning: {list(theta)} is not an equilibrium of the passive '
              'joint (theta1 + theta3 != pi/2): the error cannot converge to zero there, and a '
              'controller with setpoint_policy: reject will not apply it', file=sys.stderr)
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from brachiation_common.conversions import joint_state_msg, seconds_to_stamp, stamp_to_seconds
    from brachiation_common.qos import LOOP_QOS, SETPOINT_QOS
    from brachiation_msgs.msg import ControllerStatus, StateEstimate

    rclpy.init(args=['brachiation_setpoint', *ros_args],
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node('brachiation_setpoint')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    estimates = collections.OrderedDict()   # stamp -> positions, of the last few seconds
    statuses = collections.deque(maxlen=2000)
    last_status = []

    def on_estimate(msg) -> None:
        estimates[stamp_to_seconds(msg.header.stamp)] = list(msg.position)
        while len(estimates) > 5000:
            estimates.popitem(last=False)

    def on_status(msg) -> None:
        last_status[:] = [msg]
        if msg.mode == ControllerStatus.MODE_ACTIVE:
            statuses.append((stamp_to_seconds(msg.header.stamp), list(msg.tracking_error)))

    node.create_subscription(StateEstimate, topics.STATE_ESTIMATE, on_estimate, LOOP_QOS)
    node.create_subscription(JointState, topics.ESTIMATED_JOINT_STATES, on_estimate, LOOP_QOS)
    node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS, on_status, LOOP_QOS)
    publisher = node.create_publisher(JointState, topics.SETPOINT, SETPOINT_QOS)
    topic = publisher.topic_name
    deadline = time.monotonic() + timeout
    try:
        while not any(info.node_name == CONTROLLER_NODE
                      for info in node.get_subscriptions_info_by_topic(topic)):
            if time.monotonic() > deadline:
                print(f'brachiation-setpoint: no {CONTROLLER_NODE} subscribes to {topic} within '
                      f'{timeout:g} s: start controller_node (same ROS_DOMAIN_ID, '
                      'ROS_AUTOMATIC_DISCOVERY_RANGE) or raise --timeout', file=sys.stderr)
                return EXIT_NO_CONTROLLER
            executor.spin_once(timeout_sec=0.05)
        publisher.publish(joint_state_msg(JOINT_NAMES, seconds_to_stamp(0.0), theta))
        sent = time.monotonic()
        statuses.clear()   # ticks before the publish cannot show the new setpoint
        while True:
            while statuses:
                stamp, error = statuses.popleft()
                positions = estimates.get(stamp)
                if positions is not None and tracks(theta, positions, error):
                    print(f'setpoint {[round(v, 6) for v in theta]} rad applied by '
                          f'{CONTROLLER_NODE}: its controller_status of the estimate stamped '
                          f'{stamp:.3f} s tracks it ({1e3 * (time.monotonic() - sent):.0f} ms '
                          'after sending)')
                    return EXIT_OK
                if positions is None and estimates and stamp > next(reversed(estimates)):
                    statuses.appendleft((stamp, error))   # its estimate has not arrived yet
                    break
            if time.monotonic() > deadline:
                break
            executor.spin_once(timeout_sec=0.02)
        if not publisher.wait_for_all_acked(Duration(seconds=0.5)):
            print(f'brachiation-setpoint: {CONTROLLER_NODE} did not acknowledge the setpoint '
                  f'within {timeout:g} s (raise --timeout)', file=sys.stderr)
        else:
            state = (f'last status: mode {last_status[0].mode}, "{last_status[0].message}"'
                     if last_status else 'no controller_status received')
            print(f'brachiation-setpoint: delivered to {CONTROLLER_NODE}, but no '
                  f'controller_status tracked it within {timeout:g} s ({state}); check the '
                  'controller log (a rejected setpoint is logged there) and that an estimator '
                  'runs', file=sys.stderr)
        return EXIT_NOT_APPLIED
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
