"""Progress of a run: on the terminal (simulated time, real-time factor, ETA), and as the bound of
a wait (:class:`ProgressWatch`: no progress for a while, rather than a fixed wall-clock timeout)."""
from __future__ import annotations

import math
import os
import sys
import time
from typing import Callable, Hashable, Optional, Sequence


class Progress:
    """Simulated time, real-time factor and ETA: a tqdm bar on a terminal, else a plain line at
    every tenth of the run (logs and pipes stay readable)."""

    def __init__(self, name: str, duration: float, stream=None) -> None:
        self.name, self.duration = name, duration
        self.stream = stream or sys.stdout
        self._next_line = 0.1
        self._bar = None
        if self.stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=duration, desc=name, unit='s', file=self.stream, leave=True,
                             bar_format='{desc}: {percentage:3.0f}%|{bar}| t = {n:.2f} / '
                                        '{total:g} s [{elapsed} < {remaining}{postfix}]',
                             mininterval=0.2, postfix='x0.00 real time')

    def update(self, sim_time: float, wall: float) -> None:
        """Show the run at ``sim_time`` [s] after ``wall`` [s] of wall time."""
        factor = sim_time / max(wall, 1e-9)
        if self._bar is not None:
            if sim_time > self._bar.n:
                self._bar.set_postfix_str(f'x{factor:.2f} real time', refresh=False)
                self._bar.update(sim_time - self._bar.n)
        elif sim_time >= self._next_line * self.duration:
            eta = (self.duration - sim_time) / factor if factor > 0 else float('inf')
            print(f'  {self.name}: t = {sim_time:6.2f} / {self.duration:g} s '
                  f'({wall:5.1f} s wall, x{factor:.2f} real time, ETA {eta:4.0f} s)',
                  file=self.stream, flush=True)
            self._next_line += 0.1

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def cpu_seconds(pids: Sequence[int]) -> float:
    """CPU time [s] (user + system) the processes ``pids`` have used so far (Linux ``/proc``;
    a process that is gone, or no ``/proc``, counts 0)."""
    total = 0
    for pid in pids:
        try:
            with open(f'/proc/{pid}/stat') as stat:
                # fields after the command name (which may hold spaces): utime is the 12th
                fields = stat.read().rsplit(')', 1)[1].split()
            total += int(fields[11]) + int(fields[12])
        except (OSError, IndexError, ValueError):
            continue
    return total / _CLOCK_TICKS


_CLOCK_TICKS = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100


class ProgressWatch:
    """Bounds a wait by its lack of progress, not by wall time, so a loaded machine only slows it.

    A wait makes progress when the state it watches changes (:meth:`update`) or, while it waits
    for processes to start, when those processes use CPU (they are importing, discovering). It
    has failed when neither happened for ``patience`` s of wall time (blocked: more waiting cannot
    help), or when the processes used more than ``cpu_budget`` s of CPU since the start (they run
    but do not get there). Both bounds hold on any load: a starved process uses no CPU and so
    spends none of the budget, and the patience only runs out when nothing moves at all.

    Parameters
    ----------
    patience : float
        Wall time without any progress [s].
    pids : sequence of int
        Processes whose CPU use counts as progress (none: only state changes count).
    cpu_budget : float
        CPU time [s] of ``pids`` after which the wait has failed (``inf``: none).
    clock : callable
        Wall clock [s] (default ``time.monotonic``; a test passes its own).
    """

    def __init__(self, patience: float, pids: Sequence[int] = (),
                 cpu_budget: float = math.inf, clock: Callable[[], float] = time.monotonic
                 ) -> None:
        self.patience, self.pids, self.cpu_budget = patience, list(pids), cpu_budget
        self._clock = clock
        self._cpu_start = self._cpu = cpu_seconds(self.pids)
        self._state = object()
        self._since = clock()

    def update(self, state: Hashable) -> None:
        """Note the watched state now (progress when it differs from the last one)."""
        now = self._clock()
        cpu = cpu_seconds(self.pids) if self.pids else 0.0
        if state != self._state or cpu > self._cpu:
            self._since = now
        self._state, self._cpu = state, cpu

    def failure(self) -> Optional[str]:
        """Why the wait has failed, or None while it may still succeed."""
        idle = self._clock() - self._since
        if idle > self.patience:
            return f'no progress for {idle:.0f} s'
        used = self._cpu - self._cpu_start
        if used > self.cpu_budget:
            return f'the processes used {used:.0f} s of CPU (budget {self.cpu_budget:g} s)'
        return None
