"""Console-script entry point of ``brachiation-benchmark`` (light: see
:func:`brachiation_common.cli.interruptible_entry`)."""
from brachiation_common.cli import interruptible_entry

main = interruptible_entry('brachiation-benchmark', 'brachiation_benchmark.cli')
