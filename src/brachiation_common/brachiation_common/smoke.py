"""Smoke run: a node publishes ``brachiation_msgs/ControllerStatus`` and another receives it over DDS.

Run with ``python -m brachiation_common.smoke``. Exits 0 when ``--count`` messages made the round
trip through the RMW (rmw_fastrtps_cpp here) within ``--timeout`` seconds, 1 otherwise.
"""
from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from brachiation_msgs.msg import ControllerStatus
from brachiation_common.qos import LOOP_QOS


def main(argv: list[str] | None = None) -> int:
    """Publish ``count`` statuses from one node, receive them in another, report the latency."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--count', type=int, default=20, help='messages to exchange')
    parser.add_argument('--timeout', type=float, default=20.0, help='seconds to wait in all')
    args = parser.parse_args(argv)

    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    talker = rclpy.create_node('smoke_status_talker', context=context)
    listener = rclpy.create_node('smoke_status_listener', context=context)
    received: list[tuple[ControllerStatus, float]] = []
    publisher = talker.create_publisher(ControllerStatus, 'controller_status', LOOP_QOS)
    listener.create_subscription(
        ControllerStatus, 'controller_status',
        lambda msg: received.append((msg, time.perf_counter())), LOOP_QOS)
    executor.add_node(talker)
    executor.add_node(listener)
    sent_at: dict[int, float] = {}
    try:
        deadline = time.monotonic() + args.timeout
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        tick = 0
        while len(received) < args.count and time.monotonic() < deadline:
            if tick < args.count:
                status = ControllerStatus(
                    mode=ControllerStatus.MODE_IDLE, controller_type='hinf', tick=tick,
                    gain=[0.0] * 12, gain_rows=2, gain_cols=6, message='smoke test')
                status.header.stamp = talker.get_clock().now().to_msg()
                sent_at[tick] = time.perf_counter()
                publisher.publish(status)
                tick += 1
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        talker.destroy_node()
        listener.destroy_node()
        context.try_shutdown()
    if len(received) < args.count:
        print(f'smoke: FAILED, received {len(received)} of {args.count} ControllerStatus messages')
        return 1
    latencies = sorted((at - sent_at[msg.tick]) * 1e6 for msg, at in received)
    print(f'smoke: {len(received)} ControllerStatus messages over '
          f'{rclpy.get_rmw_implementation_identifier()}, median latency '
          f'{latencies[len(latencies) // 2]:.0f} us (includes executor wake-up)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
