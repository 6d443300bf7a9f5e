"""The ``main()`` every node executable shares: help, params-file checks, init, construct, spin,
clean shutdown.

Before anything starts, the command line is checked:

- ``-h``/``--help`` (before ``--ros-args``) prints the node's parameters from their declarations
  (name, default, unit, description) and exits 0;
- a ``--params-file`` that is missing or not valid YAML is a one-line error, exit code 2;
- a params file with no section for this node (``<name>:``, ``/<name>:`` or ``/**:``; the name
  after a ``-r __node:=`` remap) is reported on stderr: none of its values would be applied.
"""
from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import Callable, Sequence

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from brachiation_common.cli import interrupted, terminal_text
from brachiation_common.executors import make_executor
from brachiation_common.parameters import NodeParameterError, ParameterSpec, config_from_values
from brachiation_common.realtime import (PREFIX as REALTIME_PREFIX, RealtimeReport,
                                        RealtimeSettings, apply_realtime, combined_settings,
                                        wanted_priority)

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
SPIN_PERIOD = 0.1  # s: the longest a stop request waits for the executor to return


EXIT_USAGE = 2


class CommandLineError(ValueError):
    """A node's command line that cannot be run (a missing or broken params file)."""


def help_text(name: str, summary: str, specs: Sequence[ParameterSpec]) -> str:
    """The ``--help`` of a node: usage, ``summary`` and one entry per declared parameter."""
    lines = [f'usage: {name} [-h] [--ros-args [-p NAME:=VALUE] [--params-file FILE] ...]', '',
             terminal_text(summary, drop_examples=True), '',
             'parameters (NAME (default) description [unit]):']
    for spec in specs:
        lines.append(f'  {spec.name} ({spec.default!r})')
        lines.append(f'      {terminal_text(spec.description, width=None)}')
    package = _PACKAGES.get(name, 'brachiation_' + name.split('_')[0])
    config = name.split('_')[0]
    params_file = f'--params-file config/{config}.yaml ' if config in _CONFIG_FILES else ''
    lines += ['', 'examples:', f'  {name}    # the defaults',
              f'  {name} --ros-args {params_file}-p NAME:=VALUE',
              f'  ros2 run {package} {name}    # on a ROS 2 install']
    return '\n'.join(lines)


# Package of each node executable whose name does not tell it.
_PACKAGES = {'setpoint_player': 'brachiation_experiments', 'controller_node': 'brachiation_control'}
# Nodes with a generated params file config/<name>.yaml.
_CONFIG_FILES = ('sim', 'estimator', 'controller')


def _ros_arguments(argv: Sequence[str]) -> list[str]:
    return list(argv[argv.index('--ros-args') + 1:]) if '--ros-args' in argv else []


def check_params_files(argv: Sequence[str], name: str | Sequence[str]) -> list[str]:
    """Check every ``--params-file`` of ``argv``; return warnings (no section for the node).

    ``name``: the node's name, or the names of the nodes of one process (a file needs a section
    for one of them).

    Raises
    ------
    CommandLineError
        A params file that is missing, unreadable or not a YAML mapping.
    """
    from brachiation_model.bounded_yaml import YamlFileError, load_bounded_yaml

    ros_args = _ros_arguments(argv)
    node_names = (name,) if isinstance(name, str) else tuple(name)
    for i, arg in enumerate(ros_args):
        value = ros_args[i + 1] if arg in ('-r', '--remap') and i + 1 < len(ros_args) else arg
        if value.startswith('__node:='):
            node_names = (value.split(':=', 1)[1],)
    node_name = node_names[0] if len(node_names) == 1 else ', '.join(node_names)
    warnings = []
    for i, arg in enumerate(ros_args):
        if arg != '--params-file':
            continue
        if i + 1 >= len(ros_args):
            raise CommandLineError('--params-file needs a file name')
        path = Path(ros_args[i + 1])
        try:
            content = load_bounded_yaml(path)
        except YamlFileError as error:   # unreadable, not YAML, or beyond the size limits
            raise CommandLineError(f'params file {error}') from None
        if not isinstance(content, dict):
            raise CommandLineError(f'params file {path}: expected a mapping '
                                   '"<node_name>: ros__parameters: ...", got '
                                   f'{type(content).__name__}')
        sections = [str(key) for key in content]
        if not any(key.lstrip('/').split('/')[-1] in (*node_names, '**') or key == '/**'
                   for key in sections):
            warnings.append(f'params file {path} has no section for node {node_name!r} '
                            f'(sections: {sections}); none of its values are applied')
    return warnings


def run_node(make_node: Callable[[], Node], name: str, args: list[str] | None = None,
             parameter_specs: Sequence[ParameterSpec] = (), summary: str = '') -> int:
    """Run one node until Ctrl-C / SIGTERM / shutdown; return the process exit code.

    :func:`run_nodes` with one node.
    """
    return run_nodes(lambda: [make_node()], name, args, parameter_specs, summary)


def run_nodes(make_nodes: Callable[[], list[Node]], name: str, args: list[str] | None = None,
              parameter_specs: Sequence[ParameterSpec] = (), summary: str = '',
              node_names: Sequence[str] | None = None) -> int:
    """Run nodes in one executor until Ctrl-C / SIGTERM / shutdown; return the exit code.

    ``make_nodes`` builds them (after ``rclpy.init``), in the order they join the executor;
    ``node_names`` are their names, for the params-file check (default: ``name``).
    ``-h``/``--help`` prints :func:`help_text` (``summary``, ``parameter_specs``) and returns 0. A
    missing or broken params file, or one rcl cannot parse, is printed as one line
    ``<name>: …`` with exit code 2 (see the module docstring). A :class:`NodeParameterError`
    raised while constructing a node (a bad parameter) is printed as
    ``<name>: bad parameter: …`` and gives exit code 2; a clean stop gives 0.

    Once the nodes and the executor exist, their ``realtime.*`` parameters are applied to the
    process (:func:`apply_realtime_parameters`): what the OS refuses is a warning, not an error.

    rclpy's own signal handler shuts the context down asynchronously, which can cut a callback
    short in the middle of a publish or take (and end the process with a traceback). Here a
    signal only sets a flag; the executor finishes the callback it is in, and the nodes and the
    context are shut down in order.
    """
    argv = list(sys.argv if args is None else args)
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    if '-h' in own or '--help' in own:
        print(help_text(name, summary, parameter_specs))
        return 0
    # before rclpy.init: a signal during the init or the nodes' construction is a clean stop
    # (once the context exists, a KeyboardInterrupt would leave it and its threads behind)
    # (a signal the entry point saw before, e.g. while importing, counts: cli.interrupted)
    stop_requested = [True] if interrupted() else []
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda *_: stop_requested.append(True))
    try:
        for warning in check_params_files(argv, node_names or name):
            print(f'{name}: warning: {warning}', file=sys.stderr)
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except CommandLineError as error:
        print(f'{name}: {error}', file=sys.stderr)
        return EXIT_USAGE
    except RuntimeError as error:   # rclpy's RCLError: arguments rcl cannot parse
        print(f'{name}: bad arguments: {str(error).splitlines()[0]}', file=sys.stderr)
        return EXIT_USAGE
    try:
        nodes = make_nodes()
    except NodeParameterError as error:
        print(f'{name}: bad parameter: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_USAGE
    executor = make_executor()  # EventsExecutor: no wait set rebuilt per message (see its module)
    for node in nodes:
        executor.add_node(node)
    apply_realtime_parameters(nodes)
    try:
        while not stop_requested and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return 0


def apply_realtime_parameters(nodes: Sequence[Node]) -> RealtimeReport:
    """Apply the ``realtime.*`` parameters of ``nodes`` to this process; log what happened.

    Each node asks for its ``realtime.priority`` (0 in lockstep, :func:`wanted_priority`); a node
    that declares no ``realtime.*`` asks for nothing. Several nodes: :func:`combined_settings`.
    The outcome is logged by the first node (info), each refusal as a warning.
    """
    requests = []
    for node in nodes:
        if not node.has_parameter(REALTIME_PREFIX + 'priority'):
            continue
        names = [REALTIME_PREFIX + f for f in ('priority', 'lock_memory', 'cpu')]
        values = {n: node.get_parameter(n).value for n in (*names, 'time_mode', 'tick_mode')
                  if node.has_parameter(n)}
        settings = config_from_values(RealtimeSettings, values, REALTIME_PREFIX)
        requests.append((settings, wanted_priority(settings, values)))
    report = apply_realtime(combined_settings(requests), freeze_gc=bool(requests))
    if nodes and requests:
        logger = nodes[0].get_logger()
        logger.info(report.summary())
        for reason in report.refused:
            logger.warning(f'real-time option refused: {reason}')
    return report
