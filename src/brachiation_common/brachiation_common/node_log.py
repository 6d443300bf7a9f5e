"""The log function a node hands to its ROS-free loop policy (a node logger behind it).

The loop-policy objects (:class:`brachiation_control.controller_loop.ControllerLoop`,
:class:`brachiation_sim.sim_loop.SimLoop`) log through ``log(level, text, throttle_key)``; this
adapter sends each level to the node's logger from a call site of its own (rclpy keys its logger
state by call site and refuses two severities from one) and passes a message with a throttle key
at most once a second per key (rclpy's own throttle would be one for all messages of a level).
"""
from __future__ import annotations

import logging
import math
import time
from typing import Callable, Optional

__all__ = ['LogFunction', 'python_log', 'NodeLog']

LogFunction = Callable[[str, str, Optional[str]], None]
"""``log(level, text, throttle_key)``: ``level`` 'info' / 'warning' / 'error'; messages with the
same non-None ``throttle_key`` may be rate-limited by the caller (:class:`NodeLog`: once a second).
"""


def python_log(level: str, text: str, key: Optional[str] = None) -> None:
    """The default :data:`LogFunction` of a loop policy used without a node: Python logging."""
    getattr(logging.getLogger('brachiation'), level)(text)


class NodeLog:
    """``NodeLog(node.get_logger())(level, text, key)``: 'info', 'warning' or 'error'."""

    THROTTLE_S = 1.0   # [s] least interval between two messages of one key

    def __init__(self, logger) -> None:
        self._logger = logger
        self._last: dict = {}

    def __call__(self, level: str, text: str, key: Optional[str] = None) -> None:
        if key is not None:
            now = time.monotonic()
            if now - self._last.get((level, key), -math.inf) < self.THROTTLE_S:
                return
            self._last[(level, key)] = now
        if level == 'info':
            self._logger.info(text)
        elif level == 'warning':
            self._logger.warning(text)
        else:
            self._logger.error(text)
