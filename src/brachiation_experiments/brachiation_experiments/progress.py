"""Progress of a run on the terminal: simulated time, real-time factor and ETA."""
from __future__ import annotations

import sys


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
