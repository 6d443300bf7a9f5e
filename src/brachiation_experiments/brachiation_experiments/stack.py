"""``brachiation-stack``: the simulator, estimator and controller as three nodes in one process.

The composed deployment (rclpy has no component container: the documented pattern is several
``Node`` objects in one executor, as in ros2/examples' ``composed`` demo). The same three node
classes, parameters, topics and bag contents as the three executables; what changes is that the
loop's messages no longer wake three processes on two cores, and that one process (one
executor thread and the middleware's threads) is put on real-time scheduling instead of three.

Usage::

    brachiation-stack                     # sim + estimator + controller, defaults
    brachiation-stack --ros-args --params-file config/sim.yaml \\
        --params-file config/estimator.yaml --params-file config/controller.yaml
    brachiation-stack --no-sim            # estimator + controller, for a real robot
    brachiation-record joint_states ground_truth/joint_states controller_status --out bag

Parameters are given as for the executables: each ``--params-file`` section names its node
(``sim_node:``, ``estimator_node:``, ``controller_node:``, or ``/**:`` for all). A ``-p
NAME:=VALUE`` is given to every node of the process (rcl has no per-node ``-p``): the nodes that
do not declare it say so in a warning; use a params file to set one node's value.

``--no-sim``: the estimator and the controller only, for a robot whose driver (or the
simulator, ``sim_node``) runs in its own process and speaks ``joint_states`` /
``effort_controller/commands``: the loop between estimate and command stays in one process.

Real time: the process takes the ``realtime.*`` of its nodes (the highest priority, see
:func:`brachiation_common.realtime.combined_settings`); SIGINT/SIGTERM stop it cleanly.
"""
from __future__ import annotations

import sys

from brachiation_common.node_main import help_text, run_nodes

NAME = 'brachiation-stack'
NO_SIM = '--no-sim'


def _node_classes(with_sim: bool) -> list:
    """The node classes in the order they join the executor (that of ``brachiation-run``)."""
    from brachiation_control.controller_node import ControllerNode
    from brachiation_estimator.estimator_node import EstimatorNode

    classes = [EstimatorNode, ControllerNode]
    if with_sim:
        from brachiation_sim.sim_node import SimNode

        classes.append(SimNode)
    return classes


def _help(with_sim: bool) -> str:
    from brachiation_control import controller_node
    from brachiation_estimator import estimator_node
    from brachiation_sim import sim_node

    modules = [('estimator_node', estimator_node), ('controller_node', controller_node)]
    if with_sim:
        modules.append(('sim_node', sim_node))
    parts = [__doc__.strip(), '']
    for name, module in modules:
        parts += [f'=== {name} ===', help_text(name, module.__doc__.splitlines()[0],
                                              module.PARAMETER_SPECS), '']
    return '\n'.join(parts)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``brachiation-stack``."""
    argv = list(sys.argv if argv is None else argv)
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    with_sim = NO_SIM not in own
    if '-h' in own or '--help' in own:
        print(_help(with_sim))
        return 0
    unknown = [arg for arg in own if arg != NO_SIM]
    if unknown:
        print(f'{NAME}: unknown argument(s) {unknown} (see {NAME} --help)', file=sys.stderr)
        return 2
    classes = _node_classes(with_sim)
    names = [cls.__module__.rsplit('.', 1)[1] for cls in classes]   # sim_node, ...
    return run_nodes(lambda: [cls() for cls in classes], NAME, argv, node_names=names)


if __name__ == '__main__':
    sys.exit(main())
