"""The start-up gate of the controller's commands, ROS-free: no command before its readers match.

A lockstep loop steps the plant once per command, and the command topic is volatile: a command
published before a reader's subscription has matched the controller's writer (DDS discovery still
under way, which a loaded machine makes slow) is never delivered to that reader. Lost for the
simulator, the loop waits for good: the simulator re-sends its measurement, the estimator its
estimate, but the controller must not answer an estimate it already used (that would step the
plant twice for one estimate). Lost for the estimator, its prediction uses the wrong torque.

:class:`CommandGate` closes that window at its source. Until the writer has matched
``readers_required`` readers (the simulator, the estimator and a recorder), every command is
withheld: the newest one is kept. The node feeds it the writer's matched count
(``Publisher.get_subscription_count()``) on every estimate, the re-sent ones included, so the
first call with enough readers publishes the withheld command, once. Every reader then receives
every command exactly once (reliable), so the plant never steps twice and no reader misses one.
The gate opens once: a reader leaving later (a recorder closed at the end) withholds nothing.

Core module: numpy only (no rclpy).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = ['CommandGate']


class CommandGate:
    """Withholds the commands until ``readers_required`` readers have matched (module docstring).

    Parameters
    ----------
    readers_required : int
        Matched readers of the command topic before the first command goes out (0: open).

    Attributes
    ----------
    open : bool
        The readers have matched once: every command goes out at once from now on.
    withheld : ndarray (2,) or None
        The newest command withheld [N m] (None: none).
    """

    def __init__(self, readers_required: int) -> None:
        if readers_required < 0:
            raise ValueError(f'readers_required must be >= 0, got {readers_required}')
        self.readers_required = int(readers_required)
        self.open = self.readers_required == 0
        self.withheld: Optional[np.ndarray] = None

    def release(self, command: Optional[np.ndarray], readers: int) -> Optional[np.ndarray]:
        """The command to publish now, given a new ``command`` (None: none) and the writer's
        ``readers`` matched now: ``command`` when open; else None (``command`` is withheld)
        until ``readers >= readers_required``, then the newest withheld command, once."""
        if self.open:
            return command
        if command is not None:
            self.withheld = command
        if readers < self.readers_required:
            return None
        self.open = True
        released, self.withheld = self.withheld, None
        return released
