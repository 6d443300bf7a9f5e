"""The log function a node hands to its ROS-free loop policy (a node logger behind it).

The loop-policy objects (:class:`brachiation_control.controller_loop.ControllerLoop`,
:class:`brachiation_sim.sim_loop.SimLoop`) log through ``log(level, text, throttle_key)``; this
adapter sends each level to the node's logger from a call site of its own (rclpy keys its logger
state by call site and refuses two severities from one) and passes a message with a throttle key
at most once a second per key (rclpy's own throttle would be one for all messages of a level).
"""
from __future__ import annotations

import math
import time
from typing import Optional

__all__ = ['NodeLog']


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
