"""The ``main()`` every node executable shares: init, construct, spin, clean shutdown."""
from __future__ import annotations

import signal
import sys
from typing import Callable

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from brachiation_common.executors import make_executor
from brachiation_common.parameters import NodeParameterError

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
SPIN_PERIOD = 0.1  # s: the longest a stop request waits for the executor to return


def run_node(make_node: Callable[[], Node], name: str, args: list[str] | None = None) -> int:
    """Run one node until Ctrl-C / SIGTERM / shutdown; return the process exit code.

    A :class:`NodeParameterError` raised while constructing the node (a bad parameter) is printed
    as ``<name>: bad parameter: …`` and gives exit code 2; a clean stop gives 0.

    rclpy's own signal handler shuts the context down asynchronously, which can cut a callback
    short in the middle of a publish or take (and end the process with a traceback). Here a
    signal only sets a flag; the executor finishes the callback it is in, and the node and the
    context are shut down in order.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop_requested = []
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda *_: stop_requested.append(True))
    try:
        node = make_node()
    except NodeParameterError as error:
        print(f'{name}: bad parameter: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = make_executor()  # EventsExecutor: no wait set rebuilt per message (see its module)
    executor.add_node(node)
    try:
        while not stop_requested and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return 0
