"""Console-script entry points of this package's executables (light: nothing heavy imported
here). Each is :func:`brachiation_common.cli.interruptible_entry` of its module, so a Ctrl-C
while the node is still importing (numpy, rclpy, the compiled kernels: seconds on a loaded
machine) is exit 130 with one line, not a death by the signal (issue 22)."""
from brachiation_common.cli import interruptible_entry

sim_node = interruptible_entry('sim_node', 'brachiation_sim.sim_node')
urdf = interruptible_entry('brachiation-urdf', 'brachiation_sim.urdf_cli')
