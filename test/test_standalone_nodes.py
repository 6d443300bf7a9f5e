"""The three executables started with no arguments (as `ros2 run` users would, each in its own
process) form a working real-time loop that holds the paper's setpoint 1, and a setpoint
published on `setpoint` is then tracked.

Never skipped: a machine that cannot give the loop real time (loaded CI, no real-time
scheduling allowed) must still see the robot held, because the controller notices its late ticks
and switches to its conservative law (``MODE_DEGRADED``, brachiation_control.lateness).

No wall-clock timeout: the start-up wait is bounded by progress (the processes using CPU, the
loop's milestones) and a CPU budget, the tracking by simulated time (``TRACK_SIM_S`` of it, and a
simulator clock that stops for ``PATIENCE`` s fails), so a loaded machine makes the test slower,
not red. (pytest-timeout is off for it: every wait here is bounded without it.)"""
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from brachiation_common import topics
from brachiation_common.conversions import joint_state_msg, seconds_to_stamp, stamp_to_seconds
from brachiation_common.qos import LOOP_QOS, SETPOINT_QOS
from brachiation_common.realtime import (RECORDER_PRIORITY, RealtimeSettings, apply_realtime,
                                         thread_policies)
from brachiation_experiments.progress import ProgressWatch
from brachiation_model.angles import wrap_angle
from brachiation_msgs.msg import ControllerStatus

EXECUTABLES = ('sim_node', 'estimator_node', 'controller_node')
MONITOR_PRIORITY = RECORDER_PRIORITY - 10   # below the loop (50) and the recorder (40)
TARGET = [math.pi / 4, 2 * math.pi / 4, math.pi / 2 - math.pi / 4]   # the paper's a = 4
SETPOINT_1 = [math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5]
SETTLE_SIM_S = 5.0    # [s] simulated time from the first command to the end of settling
HOLD_SIM_S = 5.0      # [s] simulated time setpoint 1 must then be held for
HOLD_BOUND = 0.05     # [rad] no joint further off setpoint 1 than this while held
PATIENCE = 30.0       # [s] wall without any progress
CPU_BUDGET = 300.0    # [s] CPU of the three nodes until the loop is active
TRACK_SIM_S = 30.0    # [s] simulated time the setpoint has to be tracked in
SETTLED_SIM_S = 1.0   # [s] simulated time within 0.01 rad that counts as tracked


def _wrapped(error):
    return wrap_angle(np.asarray(error))


@pytest.mark.slow
@pytest.mark.timeout(0)
@pytest.mark.realtime
def test_nodes_without_arguments_track_a_published_setpoint(executor, ros_context, tmp_path):
    bin_dir = Path(sys.executable).parent
    # This watcher is a monitor: on SCHED_FIFO below the nodes (where allowed), so that nodes on
    # real-time scheduling taking most of a loaded machine do not starve it (restored after).
    policies = {tid: (os.sched_getscheduler(tid), os.sched_getparam(tid))
                for tid in thread_policies()}
    apply_realtime(RealtimeSettings(priority=MONITOR_PRIORITY, lock_memory=False),
                   freeze_gc=False)
    processes = [subprocess.Popen([str(bin_dir / name)], env=dict(os.environ),
                                  stdout=open(tmp_path / f'{name}.log', 'w'),
                                  stderr=subprocess.STDOUT) for name in EXECUTABLES]
    try:
        node = rclpy.create_node('standalone_watcher', context=ros_context)
        executor.add_node(node)
        truth, statuses = [], []
        node.create_subscription(JointState, topics.GROUND_TRUTH, truth.append, LOOP_QOS)
        node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS, statuses.append,
                                 LOOP_QOS)
        factors = []   # the simulator's achieved real-time factor, once per second
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, lambda msg: factors.extend(
            float(v.value) for s in msg.status for v in s.values
            if v.key == 'real_time_factor' and v.value != 'nan'), 10)
        setpoints = node.create_publisher(JointState, topics.SETPOINT, SETPOINT_QOS)
        def active():
            return any(s.mode == ControllerStatus.MODE_ACTIVE for s in statuses[-10:])
        watch = ProgressWatch(PATIENCE, [p.pid for p in processes], CPU_BUDGET)
        while not (active() and truth):     # and the ground truth reaches this watcher
            watch.update((bool(truth), bool(statuses), active()))
            failure = watch.failure()
            assert failure is None, f'the loop did not become active ({failure}; see the node ' \
                f'logs in {tmp_path})'
            assert all(p.poll() is None for p in processes), 'a node exited'
            executor.spin_once(timeout_sec=0.05)
        # Setpoint 1 (the default) is held: settled after SETTLE_SIM_S, then never HOLD_BOUND off.
        first = stamp_to_seconds(truth[-1].header.stamp)
        clock = ProgressWatch(PATIENCE)     # the simulator's clock must keep moving
        worst, held_from, seen = 0.0, first + SETTLE_SIM_S, len(truth)
        while stamp_to_seconds(truth[-1].header.stamp) < held_from + HOLD_SIM_S:
            executor.spin_once(timeout_sec=0.05)
            now = stamp_to_seconds(truth[-1].header.stamp)
            clock.update(now)
            assert clock.failure() is None, f'the simulated time stopped at {now} s'
            for sample in truth[seen:]:     # every sample received, not only the latest
                if stamp_to_seconds(sample.header.stamp) >= held_from:
                    worst = max(worst, float(np.max(np.abs(
                        _wrapped(np.subtract(sample.position, SETPOINT_1))))))
            seen = len(truth)
        assert worst <= HOLD_BOUND, f'setpoint 1 not held: {worst:.3g} rad off (> {HOLD_BOUND}); ' \
            f'real-time factors {factors}; modes {sorted({s.mode for s in statuses})}'
        setpoints.publish(joint_state_msg(['joint1', 'joint2', 'joint3'], seconds_to_stamp(0.0),
                                          TARGET))
        sent = len(truth)
        start = stamp_to_seconds(truth[-1].header.stamp)
        clock = ProgressWatch(PATIENCE)     # the simulator's clock must keep moving
        settled_since = None
        tracked = False
        while not tracked:
            executor.spin_once(timeout_sec=0.05)
            now = stamp_to_seconds(truth[-1].header.stamp)
            clock.update(now)
            assert clock.failure() is None, f'the simulated time stopped at {now} s'
            if now - start > TRACK_SIM_S:
                break
            if len(truth) <= sent:
                continue
            error = _wrapped(np.subtract(truth[-1].position, TARGET))
            if np.max(np.abs(error)) < 0.01:
                settled_since = now if settled_since is None else settled_since
                tracked = now - settled_since >= SETTLED_SIM_S
            else:
                settled_since = None
        assert tracked, f'setpoint not tracked: last angles {list(truth[-1].position)}; ' \
            f'real-time factors {factors}'
        assert all(p.poll() is None for p in processes), 'a node exited'
        active = [s for s in statuses if s.mode == ControllerStatus.MODE_ACTIVE]
        assert active[-1].riccati_ok
        assert len(truth[-1].velocity) == 3
    finally:
        for tid, (policy, param) in policies.items():
            try:
                os.sched_setscheduler(tid, policy, param)
            except OSError:   # a thread that ended
                pass
        for process in processes:
            process.send_signal(signal.SIGINT)
        for process in processes:
            try:
                assert process.wait(timeout=10) == 0, f'{process.args[0]} did not exit cleanly'
            except subprocess.TimeoutExpired:
                process.kill()
                raise
