#!/usr/bin/env python3
"""A hostile user's minute: the README's three nodes in real time, a recorder beside them, then
bad messages on every input the loop listens to; what the robot and the nodes do.

Starts ``sim_node``, ``estimator_node``, ``controller_node`` (no arguments, as the README says)
and ``brachiation-record`` on a domain of its own, waits until the robot holds the default
setpoint, and then publishes, class after class, with a pause between classes:

- ``setpoint``: NaN, ±inf, 1e308, wrong joint names, too few angles, stamps 10 years ahead and
  at 0, 500 random garbage messages in one burst (plain volatile publisher: what ``ros2 topic
  pub`` sends);
- ``state_estimate`` / ``joint_states`` (a rogue writer): NaN and 1e308 values, stamps years off;
- ``effort_controller/commands`` (a rogue writer): NaN, 1e308, wrong length;
- ``gripper_states``: ``fallen`` with no bars, an unknown holding letter;
- ``reference_trajectory``: NaN points, decreasing times, 100 000 points;
- ``swing_request``: NaN and 1e308 targets.

It watches ``ground_truth/joint_states`` (the true angles) throughout and reports, per class, the
largest wrapped angle error from the setpoint while and after the class was sent, the
controller's modes, whether every node process is still alive, and, from the bag, whether any
non-finite value was published by the nodes (on the topics only they write). Exit 0 when nothing crashed, nothing
non-finite was published and the robot is back within ``--hold`` rad of the setpoint at the end;
else 1. Real time: the figures depend on the machine's load (state it with them).

Usage: ``.venv/bin/python scripts/hostile_probe.py [--domain 228] [--out out/hostile]``
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
BIN = REPO / '.venv' / 'bin'
SETTLE_S = 15.0
RECORDED = ('ground_truth/joint_states', 'joint_states', 'state_estimate',
            'estimated_joint_states', 'effort_controller/commands', 'controller_status', 'setpoint')
PAUSE_S = 3.0


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--domain', type=int, default=228)
    parser.add_argument('--out', type=Path, default=REPO / 'out' / 'hostile')
    parser.add_argument('--hold', type=float, default=1e-3, help='final error bound [rad]')
    parser.add_argument('--watch', type=float, default=20.0, help='watch after the last class [s]')
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', RMW_IMPLEMENTATION='rmw_fastrtps_cpp')
    os.environ.update(env)
    shutil.rmtree(args.out, ignore_errors=True)
    args.out.mkdir(parents=True)
    logs = {}
    processes = {}
    for name, command in (('sim_node', [BIN / 'sim_node']),
                          ('estimator_node', [BIN / 'estimator_node']),
                          ('controller_node', [BIN / 'controller_node']),
                          ('recorder', [BIN / 'brachiation-record', *RECORDED, '--out',
                                        str(args.out / 'bag')])):
        logs[name] = open(args.out / f'{name}.log', 'w')
        processes[name] = subprocess.Popen([str(c) for c in command], env=env,
                                           stdout=logs[name], stderr=subprocess.STDOUT)
    try:
        return _probe(args, processes)
    finally:
        for process in processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in processes.values():
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
        for log in logs.values():
            log.close()


def _probe(args, processes) -> int:
    import rclpy
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from brachiation_common import topics
    from brachiation_model.paper import SETPOINT_1
    from brachiation_msgs.msg import ControllerStatus, GripperState, StateEstimate

    rclpy.init()
    node = rclpy.create_node('hostile_probe')
    truth, modes = [], []
    node.create_subscription(JointState, topics.GROUND_TRUTH,
                             lambda m: truth.append((time.monotonic(), list(m.position))),
                             qos_profile_sensor_data)
    node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS,
                             lambda m: modes.append((time.monotonic(), m.mode)),
                             qos_profile_sensor_data)
    publishers = {}

    def pub(msg_type, topic):
        if topic not in publishers:
            publishers[topic] = node.create_publisher(msg_type, topic, 10)
        return publishers[topic]

    setpoint = np.array(SETPOINT_1, dtype=float)

    def spin(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)

    def error_since(start):
        errors = [np.max(np.abs(_wrap(np.array(p[:3]) - setpoint)))
                  for t, p in truth if t >= start and len(p) >= 3]
        return max(errors) if errors else math.nan

    def js(names, values, sec=0, nanosec=0):
        m = JointState(name=list(names), position=[float(v) for v in values])
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        return m

    names = ['joint1', 'joint2', 'joint3']
    rng = np.random.default_rng(0)
    far = int(time.time()) + 10 * 365 * 86400     # int32 seconds end in 2038
    classes = {
        'setpoint': lambda: [pub(JointState, topics.SETPOINT).publish(m) for m in [
            js(names, [math.nan] * 3), js(names, [math.inf, -math.inf, 0.0]),
            js(names, [1e308] * 3), js(['a', 'b', 'c'], setpoint + 0.3), js(names[:2], [0.1, 0.2]),
            js(names, setpoint + 0.4, sec=far), js(names, [1e308, 0, 0], sec=0)] + [
            js(names[:int(rng.integers(0, 4))], rng.normal(scale=1e6, size=3))
            for _ in range(500)]],
        'state_estimate': lambda: [pub(StateEstimate, topics.STATE_ESTIMATE).publish(m) for m in [
            StateEstimate(name=names, position=[math.nan] * 3, velocity=[0.0] * 3),
            StateEstimate(name=names, position=[1e308] * 3, velocity=[1e308] * 3)] * 20],
        'joint_states': lambda: [pub(JointState, topics.JOINT_STATES).publish(m) for m in [
            js(names, [math.nan] * 3), js(names, [1e308] * 3, sec=far)] * 20],
        'effort_commands': lambda: [pub(Float64MultiArray, topics.EFFORT_COMMANDS).publish(m)
                                    for m in [Float64MultiArray(data=[math.nan, 1.0]),
                                              Float64MultiArray(data=[1e308, -1e308]),
                                              Float64MultiArray(data=[1.0, 2.0, 3.0, 4.0])] * 10],
        'gripper_states': lambda: [pub(GripperState, topics.GRIPPER_STATES).publish(m) for m in [
            GripperState(status=GripperState.STATUS_FALL, fallen=True, holding='A'),
            GripperState(holding='Z', bar_a=-7, bar_b=10**6)] * 5],
        'reference_trajectory': lambda: [pub(JointTrajectory, topics.REFERENCE_TRAJECTORY).publish(m)
                                         for m in _trajectories(JointTrajectory,
                                                                JointTrajectoryPoint, names)],
        'swing_request': lambda: [pub(PointStamped, topics.SWING_REQUEST).publish(m) for m in [
            _point(PointStamped, math.nan), _point(PointStamped, 1e308)] * 5],
    }
    spin(SETTLE_S)
    start = time.monotonic()
    spin(5.0)
    rows = [('(baseline, 5 s)', error_since(start), '')]
    for name, send in classes.items():
        sent = time.monotonic()
        send()
        spin(PAUSE_S)
        seen = sorted({m for t, m in modes if t >= sent})
        rows.append((name, error_since(sent), ','.join(str(m) for m in seen)))
    after = time.monotonic()
    spin(args.watch)
    final = error_since(time.monotonic() - 2.0)
    rows.append((f'(after, {args.watch:g} s)', error_since(after), ''))
    alive = {name: p.poll() is None for name, p in processes.items()}
    node.destroy_node()
    rclpy.try_shutdown()
    print(f'{"class":24s} {"max wrapped error [rad]":>24s}  controller modes seen')
    for name, error, seen in rows:
        print(f'{name:24s} {error:24.3g}  {seen}')
    print(f'final error (last 2 s): {final:.3g} rad; processes alive: {alive}')
    recorder = processes['recorder']
    recorder.send_signal(signal.SIGINT)
    try:
        recorder.wait(timeout=30)
    except subprocess.TimeoutExpired:
        print('the recorder did not stop within 30 s of SIGINT: killed, bag reindexed')
        recorder.kill()
        recorder.wait()
        subprocess.run([str(BIN / 'brachiation-record'), '--reindex', str(args.out / 'bag')],
                       check=False)
    nonfinite = _nonfinite_in_bag(args.out / 'bag')
    print(f'non-finite values published on the loop topics: {nonfinite or "none"}')
    ok = all(alive.values()) and not nonfinite and final <= args.hold
    print('OK' if ok else 'FAILED')
    return 0 if ok else 1


def _trajectories(JointTrajectory, JointTrajectoryPoint, names):
    def point(t, values):
        p = JointTrajectoryPoint(positions=[float(v) for v in values])
        p.time_from_start.sec, p.time_from_start.nanosec = int(t), int((t % 1) * 1e9)
        return p
    nan = JointTrajectory(joint_names=names, points=[point(0.1, [math.nan] * 3),
                                                     point(0.2, [0.5, 1.0, 1.0])])
    backwards = JointTrajectory(joint_names=names, points=[point(0.5, [0.5, 1.0, 1.0]),
                                                           point(0.1, [0.5, 1.0, 1.0])])
    huge = JointTrajectory(joint_names=names, points=[point(k * 1e-3, [1e308, 0.0, 0.0])
                                                      for k in range(100_000)])
    return [nan, backwards, huge]


def _point(PointStamped, value):
    m = PointStamped()
    m.point.x = m.point.y = value
    return m


def _nonfinite_in_bag(bag: Path) -> list[str]:
    sys.path.insert(0, str(REPO / 'src' / 'brachiation_experiments'))
    from brachiation_experiments.bagio import read_messages

    bad = set()
    # topics only the nodes write (the probe's rogue writers publish non-finite values on
    # joint_states, state_estimate and the commands; the bag does not say who wrote what):
    # the controller's status carries every command it sent, estimated_joint_states the estimates
    fields = {'/controller_status': ('effort',),
              '/estimated_joint_states': ('position', 'velocity'),
              '/ground_truth/joint_states': ('position', 'velocity', 'effort')}
    for topic, _, msg in read_messages(bag, list(fields)):
        for field in fields[topic]:
            if not np.all(np.isfinite(np.asarray(getattr(msg, field), dtype=float))):
                bad.add(f'{topic}.{field}')
    return sorted(bad)


if __name__ == '__main__':
    sys.exit(main())
