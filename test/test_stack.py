"""``brachiation-stack``: the three nodes in one process hold setpoint 1, are recorded, stop cleanly.

Started as a user starts it (no arguments; ``brachiation-record`` beside it in its own process),
watched over DDS. Bounded by progress and simulated time, not by wall time (as
test_standalone_nodes). Also: ``--no-sim`` runs the estimator and the controller only, and the
help names the parameters of the three nodes.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from sensor_msgs.msg import JointState

from brachiation_common.conversions import stamp_to_seconds
from brachiation_common.qos import LOOP_QOS
from brachiation_experiments.bagio import read_messages
from brachiation_experiments.progress import ProgressWatch
from brachiation_model.angles import wrap_angle
from brachiation_msgs.msg import ControllerStatus
from conftest import stop_with_sigint

BIN = Path(sys.executable).parent
SETPOINT_1 = np.array([math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5])
PATIENCE = 30.0       # [s] wall without progress
CPU_BUDGET = 300.0    # [s] CPU of the stack until its loop is active
SETTLE_SIM_S = 5.0    # [s] simulated time from the first command to the end of settling
HOLD_SIM_S = 5.0      # [s] simulated time setpoint 1 must then be held for
HOLD_BOUND = 0.05     # [rad]
RECORDED = ('joint_states', 'ground_truth/joint_states', 'state_estimate',
            'effort_controller/commands', 'controller_status')


def _wrapped(error):
    return wrap_angle(np.asarray(error))


@pytest.mark.slow
@pytest.mark.realtime
@pytest.mark.timeout(0)
def test_the_stack_holds_setpoint_1_is_recorded_and_stops_on_sigint(executor, ros_context,
                                                                     tmp_path):
    env = dict(os.environ)
    bag = tmp_path / 'bag'
    recorder = subprocess.Popen([str(BIN / 'brachiation-record'), *RECORDED, '--out', str(bag)],
                                stdout=open(tmp_path / 'recorder.log', 'w'),
                                stderr=subprocess.STDOUT, env=env)
    stack = subprocess.Popen([str(BIN / 'brachiation-stack')], stdout=open(tmp_path / 'stack.log',
                             'w'), stderr=subprocess.STDOUT, env=env)
    try:
        node = rclpy.create_node('stack_watcher', context=ros_context)
        executor.add_node(node)
        truth, statuses = [], []
        node.create_subscription(JointState, 'ground_truth/joint_states', truth.append, LOOP_QOS)
        node.create_subscription(ControllerStatus, 'controller_status', statuses.append, LOOP_QOS)
        watch = ProgressWatch(PATIENCE, [stack.pid], CPU_BUDGET)
        while not (truth and any(s.mode == ControllerStatus.MODE_ACTIVE for s in statuses[-10:])):
            watch.update((bool(truth), len(statuses) > 0))
            assert watch.failure() is None, f'the stack did not start ({watch.failure()}): ' \
                f'{(tmp_path / "stack.log").read_text()}'
            assert stack.poll() is None, (tmp_path / 'stack.log').read_text()
            executor.spin_once(timeout_sec=0.05)
        held_from = stamp_to_seconds(truth[-1].header.stamp) + SETTLE_SIM_S
        clock = ProgressWatch(PATIENCE)
        worst, seen = 0.0, len(truth)
        while stamp_to_seconds(truth[-1].header.stamp) < held_from + HOLD_SIM_S:
            executor.spin_once(timeout_sec=0.05)
            clock.update(stamp_to_seconds(truth[-1].header.stamp))
            assert clock.failure() is None, 'the simulated time stopped'
            for sample in truth[seen:]:
                if stamp_to_seconds(sample.header.stamp) >= held_from:
                    worst = max(worst, float(np.max(np.abs(_wrapped(
                        np.subtract(sample.position, SETPOINT_1))))))
            seen = len(truth)
        assert worst <= HOLD_BOUND, f'setpoint 1 not held: {worst:.3g} rad off'
    finally:
        stack_code = stop_with_sigint(stack)
        recorder_code = stop_with_sigint(recorder)
    log = (tmp_path / 'stack.log').read_text()
    assert stack_code == 0, f'brachiation-stack exit code {stack_code}: {log}'
    assert 'Traceback' not in log, log
    assert recorder_code == 0, (tmp_path / 'recorder.log').read_text()
    for name in ('sim_node', 'estimator_node', 'controller_node'):
        assert f'[{name}]' in log, f'{name} did not start in the stack: {log}'
    recorded = {topic: 0 for topic in RECORDED}
    for topic, _, _ in read_messages(bag, ['/' + t for t in RECORDED]):
        recorded[topic.lstrip('/')] += 1
    assert all(recorded[t] > 100 for t in RECORDED), f'topics missing from the bag: {recorded}'


@pytest.mark.realtime
def test_no_sim_runs_the_estimator_and_the_controller_only(domain_id, tmp_path):
    log = tmp_path / 'stack.log'
    stack = subprocess.Popen([str(BIN / 'brachiation-stack'), '--no-sim'],
                             stdout=open(log, 'w'), stderr=subprocess.STDOUT,
                             env=dict(os.environ))
    try:
        watch = ProgressWatch(PATIENCE, [stack.pid], 60.0)
        while 'real time:' not in log.read_text():
            assert stack.poll() is None, log.read_text()
            watch.update(len(log.read_text()))
            assert watch.failure() is None, log.read_text()
            try:
                stack.wait(timeout=0.05)
            except subprocess.TimeoutExpired:
                pass
    finally:
        assert stop_with_sigint(stack) == 0, log.read_text()
    text = log.read_text()
    assert '[estimator_node]' in text and '[controller_node]' in text
    assert '[sim_node]' not in text


def test_help_lists_the_three_nodes_and_a_bad_argument_is_refused():
    done = subprocess.run([str(BIN / 'brachiation-stack'), '--help'], capture_output=True,
                          text=True, check=True)
    for name in ('sim_node', 'estimator_node', 'controller_node'):
        assert f'=== {name} ===' in done.stdout
    assert 'realtime.priority' in done.stdout and 'late_bound' in done.stdout
    bad = subprocess.run([str(BIN / 'brachiation-stack'), '--frobnicate'], capture_output=True,
                         text=True)
    assert bad.returncode == 2 and 'unknown argument' in bad.stderr
