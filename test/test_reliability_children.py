"""``brachiation-run --processes``: a ``kill -9`` of the runner leaves no node process behind
(issue 22; ``brachiation_experiments.child_process``: parent-death signal, own process group).

Waits are bounded by a deadline on a condition (the children exist, the children are gone),
never a sleep taken as the timing.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from brachiation_experiments.child_process import die_with_parent

NODE_MODULES = ('brachiation_sim.sim_node', 'brachiation_estimator.estimator_node',
                'brachiation_control.controller_node')


def _processes_running(modules) -> dict:
    """pid -> module of the live (not zombie) processes whose command line runs a module."""
    found = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / 'cmdline').read_bytes().split(b'\0')
            state = (entry / 'stat').read_text().rsplit(')', 1)[1].split()[0]
        except OSError:
            continue
        words = [a.decode(errors='replace') for a in argv]
        for module in modules:
            if module in words and state != 'Z':
                found[int(entry.name)] = module
    return found


def _past_start(pid: int) -> bool:
    """The child has loaded rcl: it is past child_process's own parent check (a child whose
    parent dies before that check exits by itself, so a kill that early tests nothing)."""
    try:
        return 'librcl.so' in Path(f'/proc/{pid}/maps').read_text()
    except OSError:
        return False


def _wait_for(condition, seconds: float, what: str):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f'timed out waiting for {what}')


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='PR_SET_PDEATHSIG is Linux')
def test_the_parent_death_signal_is_set():
    code = ('from brachiation_experiments.child_process import die_with_parent; import ctypes, '
            'sys; assert die_with_parent(); libc = ctypes.CDLL("libc.so.6"); '
            'v = ctypes.c_int(); libc.prctl(2, ctypes.byref(v), 0, 0, 0); print(v.value)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) == signal.SIGKILL   # PR_GET_PDEATHSIG
    assert die_with_parent.__module__ == 'brachiation_experiments.child_process'


@pytest.mark.slow
@pytest.mark.realtime
@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='PR_SET_PDEATHSIG is Linux')
def test_kill_9_of_the_runner_leaves_no_node_process(tmp_path, domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    runner = subprocess.Popen(
        [sys.executable, '-m', 'brachiation_experiments.run', 'short_demo', '--out',
         str(tmp_path / 'run'), '--processes', '--quiet', '--no-animation'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        def children():
            mine = {pid: m for pid, m in _processes_running(NODE_MODULES).items()
                    if str(runner.pid) in (Path(f'/proc/{pid}/cmdline').read_bytes()
                                           .decode(errors='replace').split('\0'))}
            return mine if len(mine) == len(NODE_MODULES) and all(map(_past_start, mine)) \
                else None

        started = _wait_for(children, 120.0, 'the three node processes of the runner')
        # each child runs in a process group of its own (a terminal Ctrl-C reaches the runner)
        assert all(os.getpgid(pid) == pid for pid in started), started
        runner.send_signal(signal.SIGKILL)
        runner.wait(timeout=30)

        def all_gone():
            alive = set(started) & set(_processes_running(NODE_MODULES))
            return not alive

        _wait_for(all_gone, 30.0, f'the node processes {started} to die with the runner')
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()
        for pid in _processes_running(NODE_MODULES):   # never leave one behind, even on failure
            try:
                if str(runner.pid) in Path(f'/proc/{pid}/cmdline').read_text().split('\0'):
                    os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
