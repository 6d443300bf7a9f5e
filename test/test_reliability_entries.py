"""Every console-script entry point stops on SIGINT, never dies from it (issue 22).

Each entry point of every package's ``setup.py`` is an
:func:`~brachiation_common.cli.interruptible_entry`, so a Ctrl-C while it is still importing
(seconds on a loaded machine) is exit 130 with one line. A plain ``module:main`` entry dies
*from* the signal (exit -2, a ``KeyboardInterrupt`` traceback): what ``controller_node`` did.
"""
import ast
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
