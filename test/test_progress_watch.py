"""ProgressWatch: a wait fails on the lack of progress (a controllable clock) or on a CPU budget,
never on the wall time a loaded machine stretches."""
import subprocess
import sys

from brachiation_experiments.progress import ProgressWatch, cpu_seconds


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_a_wait_that_moves_never_fails_and_one_that_stops_fails_after_the_patience():
    clock = Clock()
    watch = ProgressWatch(30.0, clock=clock)
    for k in range(100):                  # 1000 s of wall time, but progress every 10 s
        clock.now += 10.0
        watch.update(k)
        assert watch.failure() is None
    clock.now += 29.0
    watch.update(99)                      # the same state: no progress
    assert watch.failure() is None
    clock.now += 2.0
    assert watch.failure() == 'no progress for 31 s'


def test_cpu_use_of_the_watched_processes_is_progress_up_to_the_budget():
    busy = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
    try:
        clock = Clock()
        watch = ProgressWatch(5.0, [busy.pid], cpu_budget=0.5, clock=clock)
        used = cpu_seconds([busy.pid])
        for _ in range(10):          # 40 s on the watch's clock, 8 x its patience: the child
            while cpu_seconds([busy.pid]) <= used:      # works in between, so no failure
                pass
            used = cpu_seconds([busy.pid])
            clock.now += 4.0
            watch.update('starting')                    # the same state: only CPU moved
            if used - watch._cpu_start <= 0.5:
                assert watch.failure() is None, watch.failure()
        while watch.failure() is None:                  # bounded by the child's CPU use
            watch.update('starting')
        assert watch.failure().endswith('of CPU (budget 0.5 s)')
    finally:
        busy.kill()
        busy.wait()
    assert cpu_seconds([busy.pid]) == 0.0, 'a process that is gone counts 0'
