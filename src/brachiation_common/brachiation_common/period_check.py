"""Do the samples come at the period this node was given? (ROS-free)

The simulator, the estimator and the controller of one run share one sample period
(:data:`brachiation_model.sampling.SAMPLE_PERIOD`); started by hand, they may be given different
values (``step_size: 0.002`` to the simulator, ``rate: 1000.0`` to the others). The loop still
runs (the estimator predicts over any gap, the controller's integral action steps by the stamps),
but not as its user meant it, so the estimator (on the measurements' stamps) and the controller
(on the estimates', which are the measurements') check it, and one of them sees any mismatch
among the three.

The simulator's stamps lie on its grid ``k Ts``. In lockstep every step is published, so every
gap is ``Ts``; in real time a late callback publishes one sample after several steps, so a gap
is a multiple of ``Ts``. After ``samples`` gaps between consecutive accepted stamps,
:meth:`PeriodCheck.on_stamp` compares them with the node's period ``T`` once, and reports (one
message):

- a smallest gap below ``T`` (beyond ``tolerance``): the samples come faster than ``T``, which
  no loss or lateness explains;
- a smallest gap above ``T`` when the gaps are regular (all equal within ``tolerance``, as in
  lockstep or an unloaded real-time run): the samples come every ``g != T``.

An irregular stream whose gaps are all above ``T`` (a loaded real-time simulator catching up,
or one at ``2T`` that also loses samples) is not reported: lateness cannot be told from another
period there, and a false warning on a loaded machine would be worse than none.
"""
from __future__ import annotations

import math
from typing import Optional

__all__ = ['PeriodCheck']

STAMP_RESOLUTION = 2e-9
"""[s] two stamps of whole nanoseconds: the gap of a period ``Ts`` is within this of ``Ts``."""


class PeriodCheck:
    """The check of the module docstring.

    Parameters
    ----------
    period : float
        The node's sample period [s] (``step_size``, or ``1 / rate``).
    setting : str
        How the node was given it, for the message (e.g. ``'rate = 1000 Hz'``).
    samples : int
        Gaps between accepted stamps observed before the one comparison.
    tolerance : float
        Relative difference [-] accepted between the smallest gap and ``period``.

    Attributes
    ----------
    mismatch : str
        The message once a mismatch was found ('' otherwise).
    """

    def __init__(self, period: float, setting: str, samples: int = 50,
                 tolerance: float = 0.01) -> None:
        self.period, self.setting = float(period), setting
        self.samples, self.tolerance = int(samples), float(tolerance)
        self.mismatch = ''
        self._done = False
        self._last: Optional[float] = None
        self._gaps = 0
        self._smallest, self._largest = math.inf, 0.0

    def on_stamp(self, t: float) -> Optional[str]:
        """An accepted sample stamped ``t`` [s]; returns the mismatch message the one time it is
        found (None otherwise, and always after the comparison)."""
        if self._done:
            return None
        if self._last is not None and t > self._last:
            gap = t - self._last
            self._smallest, self._largest = min(self._smallest, gap), max(self._largest, gap)
            self._gaps += 1
        self._last = t
        if self._gaps < self.samples:
            return None
        self._done = True
        slack = self.tolerance * self.period + STAMP_RESOLUTION
        faster = self._smallest < self.period - slack
        regular = self._largest - self._smallest <= slack
        if not faster and not (regular and self._smallest > self.period + slack):
            return None
        self.mismatch = (f'the samples come every {self._smallest:.6g} s, but this node runs '
                         f'at Ts = {self.period:.6g} s ({self.setting}): give the simulator '
                         "(step_size), the estimator and the controller (rate) the same period")
        return self.mismatch
