"""The ``main()`` every node executable shares: init, construct, spin, clean shutdown."""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from brachiation_common.parameters import NodeParameterError


def run_node(make_node: Callable[[], Node], name: str, args: list[str] | None = None) -> int:
    """Run one node until Ctrl-C / shutdown; return the process exit code.

    A :class:`NodeParameterError` raised while constructing the node (a bad parameter) is printed
    as ``<name>: bad parameter: …`` and gives exit code 2; a clean stop gives 0.
    """
    rclpy.init(args=args)
    try:
        node = make_node()
    except NodeParameterError as error:
        print(f'{name}: bad parameter: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
