"""Which ticks' ``controller_status`` goes out at ``status.rate`` (ROS-free).

A plain active tick (mode ACTIVE as the last published status, no message, the Riccati solve ok)
goes out on the grid ``k / status.rate`` of the estimates' clock
(:class:`~brachiation_common.publish_rate.RateGate`; rate 0: every tick). Every other tick goes
out always: a change of mode, a fallback, a degraded or faulted tick, a failed solve is never
lost from a bag, so the counts of failures and modes read from it stay exact.
"""
from __future__ import annotations

from brachiation_common.publish_rate import RateGate
from brachiation_control.controller_loop import ControlMode, TickResult

__all__ = ['StatusSchedule']


class StatusSchedule:
    """The decision of the module docstring.

    Parameters
    ----------
    rate : float
        ``status.rate`` [Hz] of the estimates' clock; 0: every tick.
    """

    def __init__(self, rate: float) -> None:
        self._gate = RateGate(rate)
        self._mode = None   # mode of the last published status

    def reset(self) -> None:
        """After a reset of the loop: the next tick goes out."""
        self._gate.reset()
        self._mode = None

    def due(self, result: TickResult, stamp: float) -> bool:
        """Whether the status of the tick ``result`` at ``stamp`` [s] goes out."""
        output = result.output
        plain = (result.mode is ControlMode.ACTIVE and result.mode == self._mode
                 and not result.message and output is not None and output.riccati_ok)
        if plain and not self._gate.due(stamp):
            return False
        self._gate.take(stamp)   # any status sent: the next plain one on the next grid point
        self._mode = result.mode
        return True
