"""Console-script entry points of the experiment commands (light: nothing heavy imported here).

Each is :func:`brachiation_common.cli.interruptible_entry` of the command's module, so a Ctrl-C
while the command is still importing is exit 130 with one line, not a death by the signal.
"""
from brachiation_common.cli import interruptible_entry

run = interruptible_entry('brachiation-run', 'brachiation_experiments.run')
record = interruptible_entry('brachiation-record', 'brachiation_experiments.recorder')
stack = interruptible_entry('brachiation-stack', 'brachiation_experiments.stack')
analyze = interruptible_entry('brachiation-analyze', 'brachiation_experiments.analyze_cli')
reproduce = interruptible_entry('brachiation-reproduce', 'brachiation_experiments.reproduce')
traverse = interruptible_entry('brachiation-traverse', 'brachiation_experiments.traverse')
setpoint_player = interruptible_entry('setpoint_player', 'brachiation_experiments.setpoint_player')
animate = interruptible_entry('brachiation-animate', 'brachiation_experiments.animation')
setpoint = interruptible_entry('brachiation-setpoint', 'brachiation_experiments.setpoint_cli')
