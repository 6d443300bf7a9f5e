"""Every command's ``--help`` exits 0, ends with worked examples and reads as plain text."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

COMMANDS = ['sim_node', 'estimator_node', 'controller_node', 'setpoint_player', 'brachiation-run',
            'brachiation-record', 'brachiation-analyze', 'brachiation-reproduce',
            'brachiation-animate', 'brachiation-setpoint', 'brachiation-urdf',
            'brachiation-benchmark', 'brachiation-traverse', 'planner_node',
            'state_machine_node']


@pytest.mark.parametrize('command', COMMANDS)
def test_help_has_examples(command):
    script = Path(sys.executable).parent / command
    result = subprocess.run([str(script), '--help'], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert 'examples:' in result.stdout, result.stdout[-500:]
    examples = result.stdout.split('examples:', 1)[1]
    assert command in examples, 'an example runs the command itself'
    assert result.stdout.count('examples:') == 1, 'one examples section'
    markup = re.findall(r'``|:(?:class|func|meth|mod|attr|data|math):`|::$', result.stdout,
                        flags=re.M)
    assert not markup, f'reST markup in --help: {sorted(set(markup))}'


def test_terminal_text_renders_rest_for_a_terminal():
    from brachiation_common.cli import terminal_text

    doc = '''Title with ``code`` and :class:`~pkg.mod.Name`, :func:`pkg.f`, :mod:`.bag_analysis`.

    A **strong** word and :meth:`text <Cls.m>`. A literal block::

        indented

    Examples::

        cmd --flag   # comment

    After.
    '''
    assert terminal_text(doc) == (
        'Title with code and Name, pkg.f(), bag_analysis.\n\nA strong word and text. A literal '
        'block:\n\n    indented\n\nExamples:\n\n    cmd --flag   # comment\n\nAfter.')
    assert 'cmd --flag' not in terminal_text(doc, drop_examples=True)
    assert terminal_text(doc, drop_examples=True).endswith('indented\n\nAfter.')
