#!/usr/bin/env python3
"""SIGINT/SIGTERM at random moments to every node executable and to ``brachiation-run``.

Usage: ``ROS_DOMAIN_ID=227 .venv/bin/python bench/bench_signals.py [--trials 3] [--seed 0]``

For each node (``sim_node``, ``estimator_node``, ``controller_node``, ``setpoint_player``): start
it, wait for its start-up log line, wait a random 0-1.5 s, send SIGINT or SIGTERM (random), and
check exit code 0 and no traceback. For ``brachiation-run short_demo`` (lockstep, the three
nodes in one process): send SIGINT at a random 0.5-8 s after start, and check exit code 130
("interrupted", or 0 if it had already finished) and that the bag is readable with every
ground-truth sample up to the stop (one per 1 ms tick, none lost). Counts are printed and merged
into ``bench/results.json`` under ``signals``.
"""
from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from results_io import merge_results

BIN = Path(sys.executable).parent
NODES = ('sim_node', 'estimator_node', 'controller_node', 'setpoint_player')


def node_trial(name: str, rng: random.Random) -> tuple[bool, str]:
    process = subprocess.Popen([str(BIN / name)], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, env=dict(os.environ))
    first = process.stdout.readline()
    delay, sig = rng.uniform(0.0, 1.5), rng.choice((signal.SIGINT, signal.SIGTERM))
    time.sleep(delay)
    process.send_signal(sig)
    output, _ = process.communicate(timeout=30)
    ok = process.returncode == 0 and 'Traceback' not in output
    return ok, f'{name} {sig.name} after {delay:.2f} s: rc {process.returncode}' + \
        ('' if ok else f'\n{first}{output}')


def run_trial(rng: random.Random) -> tuple[bool, str]:
    from brachiation_experiments.bag_analysis import run_data_from_bag
    from brachiation_experiments.bagio import BagError

    out = Path(tempfile.mkdtemp(prefix='bench_signals_')) / 'run'
    process = subprocess.Popen([str(BIN / 'brachiation-run'), 'short_demo', '--out', str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env=dict(os.environ))
    delay = rng.uniform(0.5, 8.0)
    time.sleep(delay)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=120)
    text = f'brachiation-run SIGINT after {delay:.2f} s: rc {process.returncode}'
    if process.returncode not in (0, 130) or 'Traceback' in output:
        return False, f'{text}\n{output}'
    bag = out / 'bag'
    if not (bag / 'metadata.yaml').is_file():
        return process.returncode == 130 and 'bag' not in output, f'{text}, no bag yet'
    try:
        run = run_data_from_bag(bag)
    except BagError as error:   # stopped before the first sample: a readable, empty bag is right
        return process.returncode == 130, f'{text}, bag readable, empty ({error})'
    steps = np.diff(np.round(run.t * 1000).astype(int))
    ok = bool(np.all(steps == 1))
    return ok, f'{text}, bag readable, {run.t.size} samples to t = {run.t[-1]:.3f} s' + \
        ('' if ok else ', samples lost')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=3, help='signals per executable')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    results = {}
    for name in NODES + ('brachiation-run',):
        passed = 0
        for _ in range(args.trials):
            ok, text = run_trial(rng) if name == 'brachiation-run' else node_trial(name, rng)
            passed += ok
            print(('ok    ' if ok else 'FAIL  ') + text, flush=True)
        results[name] = {'trials': args.trials, 'clean': passed}
    merge_results({'signals': {'seed': args.seed, **results}})
    return 0 if all(r['clean'] == r['trials'] for r in results.values()) else 1


if __name__ == '__main__':
    sys.exit(main())
