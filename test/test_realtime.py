"""The real-time option (``realtime.*``): applied where the OS allows it, a warning where it refuses.

Each case runs in a child process whose permissions the test sets before it starts
(``RLIMIT_RTPRIO``, and for root the capability bounding set: CAP_SYS_NICE and CAP_IPC_LOCK
dropped), so the refusals are the kernel's own, not simulated. The node cases start the real
``controller_node`` executable and read the scheduling policy of its threads from /proc.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from brachiation_common.realtime import (RealtimeSettings, combined_settings, max_fifo_priority,
                                         thread_policies, wanted_priority)
from brachiation_experiments.progress import ProgressWatch
from conftest import stop_with_sigint

_PR_CAPBSET_DROP = 24
_CAP_IPC_LOCK, _CAP_SYS_NICE = 14, 23
BIN = Path(sys.executable).parent
PATIENCE = 30.0     # [s] wall without progress (CPU used by the child) before a wait fails
CPU_BUDGET = 60.0   # [s] CPU of the child after which a wait fails (it runs, but never gets there)


def _unprivileged(rtprio: int):
    """preexec_fn: RLIMIT_RTPRIO = ``rtprio``, no CAP_SYS_NICE / CAP_IPC_LOCK after the exec."""
    def prepare() -> None:
        resource.setrlimit(resource.RLIMIT_RTPRIO, (rtprio, rtprio))
        if os.geteuid() == 0:
            libc = ctypes.CDLL(ctypes.util.find_library('c'), use_errno=True)
            for cap in (_CAP_SYS_NICE, _CAP_IPC_LOCK):
                if libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
                    raise OSError(ctypes.get_errno(), 'PR_CAPBSET_DROP')
    return prepare


_CHILD = '''
import json, os, sys, threading
from brachiation_common.realtime import RealtimeSettings, apply_realtime, thread_policies
worker = threading.Thread(target=threading.Event().wait, daemon=True)   # a thread that exists
worker.start()
report = apply_realtime(RealtimeSettings(**json.loads(sys.argv[1])))
late = threading.Thread(target=lambda: None)   # created after: inherits the policy
late.start(); late.join()
print(json.dumps({'priority': report.priority, 'locked': report.memory_locked,
                  'cpu': report.cpu, 'refused': report.refused,
                  'policies': sorted(set(thread_policies().values())),
                  'affinity': sorted(os.sched_getaffinity(0)), 'frozen': report.gc_frozen}))
'''


def _apply_in_child(settings: dict, preexec=None) -> dict:
    done = subprocess.run([sys.executable, '-c', _CHILD, json.dumps(settings)],
                          capture_output=True, text=True, preexec_fn=preexec, check=False)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_the_settings_of_a_node_in_lockstep_and_of_several_nodes():
    settings = RealtimeSettings()
    assert wanted_priority(settings, {'time_mode': 'realtime'}) == 50
    assert wanted_priority(settings, {'time_mode': 'lockstep'}) == 0
    assert wanted_priority(settings, {'tick_mode': 'on_estimate'}) == 0
    assert wanted_priority(settings, {}) == 50
    combined = combined_settings([(RealtimeSettings(priority=30, lock_memory=False), 30),
                                  (RealtimeSettings(priority=60, cpu=1), 0),
                                  (RealtimeSettings(cpu=0), 45)])
    assert combined == RealtimeSettings(priority=45, lock_memory=True, cpu=1)
    assert combined_settings([]).priority == 0


@pytest.mark.skipif(max_fifo_priority() < 50, reason='this machine allows no SCHED_FIFO 50 '
                    '(not root, RLIMIT_RTPRIO < 50): the refused cases below still run')
def test_applied_when_allowed_every_thread_on_sched_fifo():
    result = _apply_in_child({'priority': 50, 'lock_memory': True})
    assert result['priority'] == 50 and result['refused'] == []
    assert result['policies'] == [os.SCHED_FIFO], 'a thread was left on normal scheduling'
    assert result['frozen'] > 1000


def test_refused_without_permission_normal_scheduling_and_the_reasons():
    result = _apply_in_child({'priority': 50, 'lock_memory': True}, _unprivileged(0))
    assert result['priority'] == 0 and not result['locked']
    assert result['policies'] == [os.SCHED_OTHER]
    assert any('SCHED_FIFO not permitted' in r and 'RLIMIT_RTPRIO 0' in r for r in result['refused'])
    assert any('lock_memory' in r for r in result['refused'])


def _rtprio_settable(limit: int) -> bool:
    """Whether a child may be given RLIMIT_RTPRIO ``limit`` (raising the hard limit needs
    CAP_SYS_RESOURCE, which a container may withhold even from root)."""
    return limit <= resource.getrlimit(resource.RLIMIT_RTPRIO)[1] or (
        shutil.which('prlimit') is not None and subprocess.run(
            ['prlimit', f'--rtprio={limit}', 'true'], capture_output=True).returncode == 0)


@pytest.mark.skipif(not _rtprio_settable(20), reason='RLIMIT_RTPRIO cannot be raised to 20 here')
def test_an_rtprio_limit_lowers_the_priority_to_it():
    result = _apply_in_child({'priority': 50, 'lock_memory': False}, _unprivileged(20))
    assert result['priority'] == 20
    assert result['policies'] == [os.SCHED_FIFO]
    assert result['refused'] == ['realtime.priority 50 lowered to 20 (RLIMIT_RTPRIO 20)']


def test_cpu_pinning():
    cpu = max(os.sched_getaffinity(0))
    result = _apply_in_child({'priority': 0, 'lock_memory': False, 'cpu': cpu})
    assert result['cpu'] == cpu and result['affinity'] == [cpu]
    assert result['policies'] == [os.SCHED_OTHER]   # priority 0: scheduling untouched


# --- the node executables ------------------------------------------------------------------------
def _start_controller(tmp_path: Path, args=(), preexec=None) -> tuple[subprocess.Popen, Path]:
    log = tmp_path / 'controller_node.log'
    process = subprocess.Popen([str(BIN / 'controller_node'), '--ros-args', *args],
                               stdout=open(log, 'w'), stderr=subprocess.STDOUT,
                               preexec_fn=preexec, env=dict(os.environ))
    return process, log


def _wait_for_log(process: subprocess.Popen, log: Path, text: str) -> str:
    watch = ProgressWatch(PATIENCE, [process.pid], CPU_BUDGET)
    while text not in log.read_text():
        assert process.poll() is None, f'controller_node exited: {log.read_text()}'
        watch.update(len(log.read_text()))
        assert watch.failure() is None, f'no {text!r} in the log ({watch.failure()}): ' \
            f'{log.read_text()}'
        try:
            process.wait(timeout=0.05)
        except subprocess.TimeoutExpired:
            pass
    return log.read_text()


@pytest.mark.realtime
@pytest.mark.skipif(max_fifo_priority() < 50, reason='this machine allows no SCHED_FIFO 50')
def test_the_node_runs_its_threads_on_sched_fifo_by_default(domain_id, tmp_path):
    process, log = _start_controller(tmp_path)
    try:
        text = _wait_for_log(process, log, 'real time:')
        assert 'real time: SCHED_FIFO 50, memory locked' in text, text
        assert set(thread_policies(process.pid).values()) == {os.SCHED_FIFO}
    finally:
        assert stop_with_sigint(process) == 0


@pytest.mark.realtime
def test_the_node_warns_and_runs_when_refused(domain_id, tmp_path, ros_context, executor):
    import rclpy
    from brachiation_common.qos import LOOP_QOS
    from brachiation_msgs.msg import ControllerStatus

    process, log = _start_controller(tmp_path, preexec=_unprivileged(0))
    try:
        text = _wait_for_log(process, log, 'real-time option refused')
        assert 'SCHED_FIFO not permitted' in text and 'WARN' in text, text
        assert set(thread_policies(process.pid).values()) == {os.SCHED_OTHER}
        node = rclpy.create_node('status_watcher', context=ros_context)
        executor.add_node(node)
        statuses = []
        node.create_subscription(ControllerStatus, 'controller_status', statuses.append, LOOP_QOS)
        watch = ProgressWatch(PATIENCE, [process.pid], CPU_BUDGET)
        while len(statuses) < 10:   # still ticking at normal priority
            assert process.poll() is None, log.read_text()
            watch.update(len(statuses))
            assert watch.failure() is None, f'no controller_status ({watch.failure()})'
            executor.spin_once(timeout_sec=0.05)
    finally:
        assert stop_with_sigint(process) == 0


@pytest.mark.realtime
def test_no_real_time_scheduling_in_lockstep(domain_id, tmp_path):
    process, log = _start_controller(tmp_path, ['-p', 'tick_mode:=on_estimate'])
    try:
        text = _wait_for_log(process, log, 'real time:')
        assert 'real time: normal scheduling' in text, text
        assert set(thread_policies(process.pid).values()) == {os.SCHED_OTHER}
    finally:
        assert stop_with_sigint(process) == 0
