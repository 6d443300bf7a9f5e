"""Whether the controller's loop is late: its own tick period and the age of its estimate.

The default high-gain loop tolerates about 12-20 ms of delay (the benchmark's delay category);
a loop that cannot keep its period must know it and fail safe (issue 18). At every timer tick the
controller measures, on its own steady clock,

- the **period** since its previous tick, :math:`\\Delta t_k = t_k - t_{k-1}`, and
- the **age** of the estimate it would act on, :math:`a_k = t_k - t_{\\hat x}` (its arrival time),

and the tick is *late* when :math:`\\max(\\Delta t_k, a_k) > T_{late}` (``late_bound``). A late
tick puts the loop in the **degraded** mode at once; it returns to normal after
``on_time_ticks`` consecutive ticks that are not late (hysteresis: one good tick in a train of
late ones is no proof). While degraded, :class:`~brachiation_control.controller_loop.
ControllerLoop` commands a conservative law instead of the high-gain one: the same feedback
scaled by ``degraded_gain`` :math:`\\gamma` about the equilibrium torque,
:math:`u = u_d + \\gamma (u_{H\\infty} - u_d)` (a lower loop gain tolerates more delay; an
LQR-type law keeps its stability down to :math:`\\gamma = 1/2`; the angle error stays wrapped and
limited by ``max_angle_error``, so it cannot wind the robot up).

Counted: ticks, overdue ticks (started more than one period after they were due), late ticks, entries into the degraded mode, the longest period and age seen
(reported on ``/diagnostics``). ROS-free: the standard library only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ['LatenessMonitor', 'LatenessCounts']


@dataclass
class LatenessCounts:
    """What the monitor has seen since the start (or :meth:`LatenessMonitor.reset`)."""

    ticks: int = 0            #: ticks judged
    overdue_ticks: int = 0    #: ticks that started more than one period after they were due
    late_ticks: int = 0       #: ticks with period or age above the bound
    degraded_entries: int = 0  #: times the loop entered the degraded mode
    max_period: float = 0.0   #: [s] longest period between two ticks
    max_age: float = 0.0      #: [s] oldest estimate a tick would have acted on
    last_reason: str = field(default='')  #: why the last late tick was late


class LatenessMonitor:
    """The late / degraded decision of the module docstring.

    Parameters
    ----------
    late_bound : float
        :math:`T_{late}` [s]; 0 or less: never late (the monitor only counts).
    on_time_ticks : int
        Consecutive on-time ticks that end the degraded mode.
    period : float
        Nominal tick period [s]: a tick whose period exceeds two of them started more than one
        period after it was due (``overdue_ticks``, the late-tick figure of the benchmark).
    """

    def __init__(self, late_bound: float, on_time_ticks: int, period: float = math.inf) -> None:
        self.late_bound = late_bound
        self.on_time_ticks = on_time_ticks
        self.period = period
        self.reset()

    def reset(self) -> None:
        """Forget the previous tick (the next one has no period) and leave the degraded mode."""
        self.counts = LatenessCounts()
        self.degraded = False
        self._previous_tick = None
        self._on_time = 0

    def tick(self, now: float, estimate_arrival: float) -> bool:
        """Judge the tick at steady time ``now`` [s] whose estimate arrived at ``estimate_arrival``.

        Returns whether the loop is degraded for this tick.
        """
        period = 0.0 if self._previous_tick is None else now - self._previous_tick
        self._previous_tick = now
        age = now - estimate_arrival if math.isfinite(estimate_arrival) else 0.0
        counts = self.counts
        counts.ticks += 1
        counts.max_period = max(counts.max_period, period)
        counts.max_age = max(counts.max_age, age)
        if period > 2.0 * self.period:
            counts.overdue_ticks += 1
        late = self.late_bound > 0 and max(period, age) > self.late_bound
        if late:
            counts.late_ticks += 1
            counts.last_reason = (f'tick period {period * 1e3:.1f} ms' if period >= age else
                                  f'estimate age {age * 1e3:.1f} ms') + \
                f' > {self.late_bound * 1e3:g} ms'
            self._on_time = 0
            if not self.degraded:
                counts.degraded_entries += 1
            self.degraded = True
        elif self.degraded:
            self._on_time += 1
            if self._on_time >= self.on_time_ticks:
                self.degraded = False
        return self.degraded
