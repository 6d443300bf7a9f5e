"""Every console-script entry point stops on SIGINT, never dies from it (issue 22).

Each entry point of every package's ``setup.py`` is an
:func:`~brachiation_common.cli.interruptible_entry`, so a Ctrl-C while it is still importing
(seconds on a loaded machine) is exit 130 with one line. A plain ``module:main`` entry dies
*from* the signal (exit -2, a ``KeyboardInterrupt`` traceback): what ``controller_node`` did.
"""
import ast
import os
import importlib
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO_ROOT


def _console_scripts():
    """``(package, 'name = module:attr')`` of every console_scripts entry of every setup.py."""
    entries = []
    for setup in sorted((REPO_ROOT / 'src').glob('*/setup.py')):
        tree = ast.parse(setup.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Dict):
                for key, value in zip(node.keys, node.values):
                    if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                        entries += [(setup.parent.name, item.value) for item in value.elts]
    return entries


ENTRIES = _console_scripts()


def test_the_entries_are_found():
    names = {entry.split('=')[0].strip() for _, entry in ENTRIES}
    assert {'controller_node', 'sim_node', 'estimator_node', 'planner_node', 'state_machine_node',
            'setpoint_player', 'brachiation-run', 'brachiation-benchmark'} <= names, names


@pytest.mark.parametrize('package, entry', ENTRIES, ids=[e.split('=')[0].strip()
                                                         for _, e in ENTRIES])
def test_every_console_script_is_interruptible(package, entry):
    name, target = (part.strip() for part in entry.split('='))
    module, attribute = target.split(':')
    function = getattr(importlib.import_module(module), attribute)
    assert getattr(function, 'interruptible_target', None), \
        f'{package}: {name} = {target} is not an interruptible_entry (a Ctrl-C while it imports ' \
        'kills it with a traceback)'
    wrapped_module = function.interruptible_target.split(':')[0]
    assert importlib.util.find_spec(wrapped_module) is not None, function.interruptible_target


def test_sigint_while_controller_node_imports_is_a_clean_stop():
    """The signal comes while the node still imports (before rclpy exists): exit 130, one line,
    no traceback (the entry itself is light: the signal lands in the node module's import)."""
    process = subprocess.Popen(
        [sys.executable, '-c', 'import sys; from brachiation_control.commands import '
         'controller_node; print("started", flush=True); sys.exit(controller_node())'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == 'started'
    time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode in (0, 130), (process.returncode, err[-2000:])
    assert 'Traceback' not in err, err[-2000:]


SLOW_IMPORT = '''
import time
print('importing', flush=True)
end = time.monotonic() + 40.0
while time.monotonic() < end:     # a library's import with a bare except: it swallows a
    try:                          # KeyboardInterrupt raised into it
        time.sleep(0.01)
    except BaseException:
        pass


def main(argv=None):
    time.sleep(60)                # the command's work: must not start after a Ctrl-C
    return 0
'''


def test_sigint_during_an_import_that_swallows_keyboard_interrupt_still_stops(tmp_path):
    """A signal during the import ends the process at once, exit 130 (nothing raised into
    library code, which may swallow it and run on: a lockstep run went to its end, exit 0,
    27 s after Ctrl-C), without running the command."""
    (tmp_path / 'slow_import_command.py').write_text(SLOW_IMPORT)
    process = subprocess.Popen(
        [sys.executable, '-c', 'import sys; from brachiation_common.cli import '
         'interruptible_entry; sys.exit(interruptible_entry("slow", "slow_import_command")())'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        env={**os.environ, 'PYTHONPATH': str(tmp_path)})
    assert process.stdout.readline().strip() == 'importing'
    process.send_signal(signal.SIGINT)
    started = time.monotonic()
    try:
        _, err = process.communicate(timeout=25)
    finally:
        process.kill()
    assert process.returncode == 130, (process.returncode, err)
    assert time.monotonic() - started < 20, 'it waited for the import (40 s) or ran on'
    assert err.strip() == 'slow: interrupted', err


def test_a_signal_before_the_nodes_spin_stops_them_at_once(monkeypatch):
    """run_nodes starts from cli.interrupted(): a Ctrl-C the entry saw (and library code
    swallowed) before the nodes' own handlers existed stops them before their first spin."""
    from brachiation_common import cli, node_main

    monkeypatch.setattr(cli, '_SIGNALLED', [signal.SIGINT])
    spun = []

    class Executor:
        def add_node(self, node):
            pass

        def remove_node(self, node):
            pass

        def spin_once(self, timeout_sec=None):
            spun.append(timeout_sec)

        def shutdown(self):
            pass
    monkeypatch.setattr(node_main, 'make_executor', Executor)
    import rclpy
    monkeypatch.setattr(rclpy, 'init', lambda **_: None)
    monkeypatch.setattr(node_main, 'apply_realtime_parameters', lambda nodes: None)
    assert node_main.run_nodes(lambda: [], 'x', ['x']) == 0
    assert spun == [], 'spun although a stop was requested before'
