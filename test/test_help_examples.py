"""Every command's ``--help`` exits 0 and ends with worked examples."""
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
