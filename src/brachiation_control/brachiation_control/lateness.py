"""Whether the controller's loop is late: its own tick period and the age of its estimate.

The default high-gain loop tolerates about 12-20 ms of delay (the benchmark's delay category);
a loop that cannot keep its period must know it and fail safe (issue 18). At every timer tick the
controller measures, on its own steady clock,

- the **period** since its previous tick, :math:`\\Delta t_k = t_k - t_{k-1}`, and
- the **age** of the estimate it would act on, :math:`a_k = t_k - t_{\\hat x} + \\lambda`: the
  time since it arrived plus its **lag on arrival** :math:`\\lambda`. A starved estimator (or a
  queue) delivers estimates that are old when they arrive; the stamps tell it: the offset
  :math:`o = t_{arrival} - s` (arrival on the steady clock minus stamp) of an estimate is the
  transport delay plus a constant; its smallest recent value :math:`b` is the constant plus the
  shortest delay, so :math:`\\lambda = o - b`. The baseline follows a slower stamp clock (a
  simulator that dropped steps) by rising ``BASELINE_DRIFT`` seconds per second at most,
  :math:`b \\leftarrow \\min(o, b + \\text{drift}\\,\\Delta t)`; a lag above ``MAX_LAG`` is a
  new stream (the stamps jumped back: a simulator reset), the baseline starts again. No clock is
  compared with another one; only the offset's changes count.

and the tick is *late* when :math:`\\max(\\Delta t_k, a_k) > T_{late}` (``late_bound``). A late
tick puts the loop in the **degraded** mode at once; it returns to normal after
``on_time_ticks`` consecutive ticks that are not late (hysteresis: one good tick in a train of
late ones is no proof). **The loop starts degraded**: the high-gain law is used only once
``on_time_ticks`` ticks in a row were on time (a high-gain command that the actuators then hold
through a starved controller's silence can wind the robot up; measured with a tick every 60 ms:
one such first command took the robot 0.2 rad off). While degraded, :class:`~brachiation_control.controller_loop.
ControllerLoop` commands a law that cannot wind the robot up however old its estimate:
the setpoint's equilibrium torque with damping on the rates of the actuated joints only,

.. math:: u = u_d - c \\odot (\\dot\\theta_{1,2} - \\dot\\theta_{d;1,2})

(``degraded_damping`` :math:`c`). No angle feedback: the equilibrium of setpoint 1 under
:math:`u_d` alone is stable (linearized: slowest poles :math:`-0.041 \\pm 2.45j`), so the law
needs no fresh information to keep the robot near it, and a damper on delayed rates stays stable
while :math:`c \\tau` is small (linearized at setpoint 1, a delay :math:`\\tau` on the rates:
:math:`c = 2` N m s/rad holds 0.1 s, :math:`c = 1` 0.2 s, the default :math:`c = 0.5` 0.3 s, with
its slowest poles at :math:`-0.19 \\pm 2.50j`). Measured (issue 18, three processes, two busy
loops, real-time option off): the former law, the H-infinity feedback halved about :math:`u_d`, saturated on estimates
50-250 ms old (commands :math:`u_d + \\frac12(\\pm u_{max} - u_d)`) and lost the robot (3.14 rad).

Counted: ticks, overdue ticks (started more than one period after they were due), late ticks,
entries into the degraded mode, the longest period and age seen (reported on ``/diagnostics``). ROS-free: the standard library only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ['LatenessMonitor', 'LatenessCounts', 'BASELINE_DRIFT', 'MAX_LAG']

MAX_LAG = 1.0
"""[s] A larger lag on arrival is a new stream of stamps, not a lag (the baseline restarts)."""

BASELINE_DRIFT = 0.25
"""[s/s] How fast the baseline of the estimates' offset may rise: a stamp clock down to 0.75x the
wall clock is followed (a simulator that cannot keep up drops steps, and its plant runs slow with
its stamps: measured 0.81-0.83x with the three nodes at 1 kHz on an idle 2-core guest, where
0.01 s/s kept the loop degraded for good and the README's setpoint was never tracked). A stall
is still seen at once: an estimate that arrives ``j`` seconds late after a ``j``-second gap has
a lag of ``0.75 j`` (late beyond a 10 ms bound from ``j`` = 13 ms)."""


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
        """Forget the previous tick (the next one has no period) and the estimates' offsets;
        degraded until ``on_time_ticks`` on-time ticks (the start is no proof either)."""
        self.counts = LatenessCounts()
        self.degraded = self.late_bound > 0
        self.counts.last_reason = 'start: not yet on time'
        self._previous_tick = None
        self._on_time = 0
        self._baseline = None   # (offset, steady time) of the estimates' smallest recent offset
        self.lag = 0.0          # [s] lag on arrival of the last estimate

    def estimate_arrived(self, arrival: float, stamp: float) -> float:
        """An estimate stamped ``stamp`` [s] arrived at steady time ``arrival`` [s]; returns its
        lag on arrival [s] (module docstring), also kept in :attr:`lag`."""
        offset = arrival - stamp
        if self._baseline is None:
            baseline = offset
        else:
            previous, since = self._baseline
            baseline = min(offset, previous + BASELINE_DRIFT * max(arrival - since, 0.0))
        if offset - baseline > MAX_LAG:
            baseline = offset   # a new stream of stamps
        self._baseline = (baseline, arrival)
        self.lag = offset - baseline
        return self.lag

    def tick(self, now: float, estimate_arrival: float) -> bool:
        """Judge the tick at steady time ``now`` [s] whose estimate arrived at ``estimate_arrival``
        (with the lag of the last :meth:`estimate_arrived`).

        Returns whether the loop is degraded for this tick.
        """
        period = 0.0 if self._previous_tick is None else now - self._previous_tick
        self._previous_tick = now
        age = now - estimate_arrival + self.lag if math.isfinite(estimate_arrival) else 0.0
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
