#!/usr/bin/env python3
"""Typed against raw loop messages: a JointState ping-pong between two rclpy nodes (a figure).

Usage: ``.venv/bin/python bench/bench_messages.py [--round-trips 4000] [--rounds 3]``

Two nodes in one EventsExecutor (the nodes' executor) send a 3-joint ``sensor_msgs/JointState``
back and forth, each answering the other's message with a new one, ``--round-trips`` times:

* ``typed``: rclpy's typed subscription and publish (a Python message object each way);
* ``raw``: the nodes' way since issue 19 (``raw=True`` subscriptions, the message read as a
  view and written as bytes by :mod:`brachiation_common.loop_messages`, values included).

Per variant the CPU time (``time.process_time``, this process) per round trip [us], best of
``--rounds`` alternated rounds (typed, raw, typed, raw ...), and their ratio; with the cost of
the view's read and write alone (``timeit``). Merged into ``bench/results.json`` under
``loop_messages``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import timeit

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', os.environ.get('BENCH_ROS_DOMAIN_ID', '229'))

import rclpy  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from brachiation_common.loop_messages import (Header, JointStateView, Stamp,  # noqa: E402
                                              message_bytes, read_joint_state)
from results_io import merge_results  # noqa: E402

NAMES = ('joint1', 'joint2', 'joint3')


def ping_pong(raw: bool, round_trips: int) -> float:
    """CPU time [us] per round trip of the two-node ping-pong (module docstring)."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        a = rclpy.create_node('ping_a', context=context)
        b = rclpy.create_node('ping_b', context=context)
        pub_ab = a.create_publisher(JointState, 'bench_ab', 10)
        pub_ba = b.create_publisher(JointState, 'bench_ba', 10)
        typed = JointState(name=list(NAMES))
        count = [0]

        def send(publisher, value: float) -> None:
            if raw:
                publisher.publish(message_bytes(JointStateView(
                    Header(Stamp(1, 2), ''), NAMES, (value, 0.2, 0.3), (), (1.0, 2.0, 3.0))))
            else:
                typed.position = [value, 0.2, 0.3]
                typed.effort = [1.0, 2.0, 3.0]
                publisher.publish(typed)

        def first(value) -> float:
            return (read_joint_state(value) if raw else value).position[0]

        def on_b(msg) -> None:
            send(pub_ba, first(msg))

        def on_a(msg) -> None:
            count[0] += 1
            if count[0] < round_trips:
                send(pub_ab, float(count[0]))

        b.create_subscription(JointState, 'bench_ab', on_b, 10, raw=raw)
        a.create_subscription(JointState, 'bench_ba', on_a, 10, raw=raw)
        executor = EventsExecutor(context=context)
        executor.add_node(a)
        executor.add_node(b)
        while pub_ab.get_subscription_count() == 0 or pub_ba.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.05)
        send(pub_ab, 0.0)
        cpu = time.process_time()
        while count[0] < round_trips:
            executor.spin_once(timeout_sec=1.0)
        return (time.process_time() - cpu) / round_trips * 1e6
    finally:
        rclpy.shutdown(context=context)


def codec_us() -> dict:
    """[us] per read and per write of a 3-joint JointState view alone."""
    view = JointStateView(Header(Stamp(1, 2), 'gripper_a'), NAMES, (0.1, 0.2, 0.3), (),
                          (1.0, 2.0, 0.0))
    data = message_bytes(view)
    n = 20000
    return {'write_us': min(timeit.repeat(lambda: message_bytes(view), number=n, repeat=3))
            / n * 1e6,
            'read_us': min(timeit.repeat(lambda: read_joint_state(data), number=n, repeat=3))
            / n * 1e6}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--round-trips', type=int, default=4000)
    parser.add_argument('--rounds', type=int, default=3)
    parser.add_argument('--results', default=None, help='JSON to merge into (default: '
                        'bench/results.json)')
    args = parser.parse_args(argv)
    load = os.getloadavg()[0]
    times: dict[str, list] = {'typed': [], 'raw': []}
    for _ in range(args.rounds):
        for variant in times:
            times[variant].append(ping_pong(variant == 'raw', args.round_trips))
    typed, raw = min(times['typed']), min(times['raw'])
    figures = {'round_trip_us_typed': round(typed, 1), 'round_trip_us_raw': round(raw, 1),
               'typed_over_raw': round(typed / raw, 2), **{k: round(v, 2) for k, v in
                                                            codec_us().items()},
               'load_average_1min': [round(load, 2), round(os.getloadavg()[0], 2)],
               'date': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}
    print(figures)
    merge_results({'loop_messages': figures}, *([args.results] if args.results else []))
    return 0


if __name__ == '__main__':
    sys.exit(main())
