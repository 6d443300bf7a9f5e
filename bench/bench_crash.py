#!/usr/bin/env python3
"""kill -9 and SIGINT at random moments of the commands: is the bag recovered / readable?

Usage (one trial at a time, on the machine's slot)::

    ROS_DOMAIN_ID=223 /work/tools/slot .venv/bin/python bench/bench_crash.py \\
        --kills 10 --interrupts 20 --seed 1

**kill -9** (issue 22's goal: 10 of 10 recovered, <= 1 s lost): ``brachiation-run short_demo``
(lockstep, 6 s simulated, about 15 s of wall time on this machine), SIGKILL at a uniform random moment between 1 s and 14 s after start (the
start-up, the run, the analysis). Then ``brachiation-analyze --reindex BAG`` when the bag is
unfinished; *lost* is the wall time from the last message in the recovered bag (its receive
stamp) to the kill. A kill before the recorder existed has nothing to lose (counted apart).

**SIGINT** (goal: 20 of 20 exit 0 or 130, bag readable): in turn ``brachiation-run`` in lockstep
(``short_demo``), in real time (the same, 10 s in real time), ``--processes``,
``brachiation-record``, and each node executable on its own (``sim_node``, ``estimator_node``,
``controller_node``, ``planner_node``, ``state_machine_node``, ``setpoint_player``); SIGINT at
a uniform random moment 0.5-9 s after start; pass = exit 0 or 130, no traceback, stopped within
``--stop-bound`` s (default 10) of the signal, and the bag (if one was started) readable by
``brachiation-analyze`` (exit 0) without reindexing.

Results are printed and, unless ``--no-save``, merged into ``bench/results.json`` under
``crash``. ``--kinds`` picks the SIGINT commands (default all, in turn); run it in batches
through ``/work/tools/slot`` (each trial is one command, about 10-25 s).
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

from results_io import merge_results

BIN = Path(sys.executable).parent
REALTIME_DEMO = """\
name: realtime_demo
description: short_demo in real time (for the crash bench)
duration: 10.0
time_mode: realtime
setpoints:
  - {t: 0.0, theta: [1.2566370614359172, 1.8849555921538759, 0.3141592653589793]}
"""


def _bag_messages(bag: Path):
    from brachiation_experiments.bagio import read_messages

    return [(topic, stamp) for topic, stamp, _ in read_messages(bag)]


def kill_trial(rng: random.Random, scenario: Path) -> dict:
    from brachiation_experiments.bagio import bag_is_unfinished

    out = Path(tempfile.mkdtemp(prefix='bench_crash_')) / 'run'
    process = subprocess.Popen([str(BIN / 'brachiation-run'), 'short_demo', '--out', str(out),
                                '--quiet', '--no-animation'], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    delay = rng.uniform(1.0, 14.0)
    time.sleep(delay)
    killed_ns = time.time_ns()
    process.send_signal(signal.SIGKILL)
    process.communicate(timeout=60)
    bag = out / 'bag'
    result = {'delay_s': round(delay, 2)}
    if not bag.exists():
        result.update(outcome='no bag yet', recovered=True, lost_s=0.0)
        return result
    if bag_is_unfinished(bag):
        reindex = subprocess.run([str(BIN / 'brachiation-analyze'), str(bag), '--reindex'],
                                 capture_output=True, text=True, timeout=300)
        result['reindex_rc'] = reindex.returncode
        result['reindex'] = (reindex.stdout + reindex.stderr).strip().splitlines()[:1]
        outcome = 'reindexed'
    else:
        outcome = 'finished before the kill'
    try:
        messages = _bag_messages(bag)
    except Exception as error:   # noqa: BLE001 - any failure to read is a failed trial
        result.update(outcome=f'{outcome}, unreadable: {error}', recovered=False)
        return result
    last = max((stamp for _, stamp in messages), default=None)
    lost = 0.0 if outcome != 'reindexed' or last is None else (killed_ns - last) * 1e-9
    result.update(outcome=outcome, recovered=True, messages=len(messages), lost_s=round(lost, 3))
    return result


NODES = ('sim_node', 'estimator_node', 'controller_node', 'planner_node', 'state_machine_node',
         'setpoint_player')
KINDS = ('run', 'run-realtime', 'run-processes', 'record') + NODES


def _command(kind: str, out: Path, scenario: Path) -> list:
    """The command line of an interrupt trial."""
    run = [str(BIN / 'brachiation-run')]
    if kind == 'run':
        return run + ['short_demo', '--out', str(out), '--quiet']
    if kind == 'run-realtime':
        return run + [str(scenario), '--out', str(out), '--quiet', '--no-animation']
    if kind == 'run-processes':
        return run + ['short_demo', '--out', str(out), '--quiet', '--no-animation',
                      '--processes']
    if kind == 'record':
        return [str(BIN / 'brachiation-record'), 'joint_states', 'rosout', '--out',
                str(out / 'bag'), '--duration', '8']
    if kind in NODES:
        return [str(BIN / kind)]
    raise ValueError(kind)


def _analyzable(bag: Path) -> tuple[bool, str]:
    """``brachiation-analyze BAG`` exits 0 (a bag of a loop run), or the bag is at least read
    without error (a recording of other topics: nothing to analyse)."""
    analyze = subprocess.run([str(BIN / 'brachiation-analyze'), str(bag)], capture_output=True,
                             text=True, timeout=300)
    if analyze.returncode == 0:
        return True, 'analyzed'
    try:
        count = len(_bag_messages(bag))
    except Exception as error:   # noqa: BLE001 - any failure to read is a failed trial
        return False, f'unreadable: {error}'
    text = (analyze.stdout + analyze.stderr).strip().splitlines()
    unfinished = any('unfinished' in line for line in text)
    return not unfinished, f'{count} messages, analyze rc {analyze.returncode}: ' + \
        (text[-1] if text else '')


def interrupt_trial(rng: random.Random, scenario: Path, kind: str,
                    stop_bound: float = 10.0, delay_range=(0.5, 9.0)) -> dict:
    """SIGINT ``kind`` (:data:`KINDS`) at a random moment of ``delay_range`` s; the outcome."""
    out = Path(tempfile.mkdtemp(prefix='bench_sigint_')) / 'run'
    if kind == 'record':
        out.mkdir(parents=True)
    # faulthandler: a process that does not stop prints every thread's stack on SIGABRT
    process = subprocess.Popen(_command(kind, out, scenario), stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, 'PYTHONFAULTHANDLER': '1'})
    delay = rng.uniform(*delay_range)
    time.sleep(delay)
    signalled = time.monotonic()
    process.send_signal(signal.SIGINT)
    try:
        output, _ = process.communicate(timeout=max(60.0, 3 * stop_bound))
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGABRT)
        try:
            output, _ = process.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            output, _ = process.communicate()
        return {'kind': kind, 'delay_s': round(delay, 2), 'ok': False, 'why': 'did not stop',
                'output': output[-3000:]}
    stopped = time.monotonic() - signalled
    result = {'kind': kind, 'delay_s': round(delay, 2), 'rc': process.returncode,
              'stop_s': round(stopped, 2)}
    ok = process.returncode in (0, 130) and 'Traceback' not in output and stopped <= stop_bound
    bag = out / 'bag'
    if bag.exists():
        readable, result['bag'] = _analyzable(bag)
        ok = ok and readable
    else:
        result['bag'] = 'none'
    result['ok'] = ok
    if not ok:
        result['output'] = output[-800:]
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--kills', type=int, default=10)
    parser.add_argument('--interrupts', type=int, default=20)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--kinds', nargs='+', choices=KINDS, default=list(KINDS),
                        help='the SIGINT commands, used in turn')
    parser.add_argument('--stop-bound', type=float, default=10.0,
                        help='seconds from SIGINT to exit for a pass')
    parser.add_argument('--no-save', action='store_true',
                        help='print only: do not merge into bench/results.json')
    args = parser.parse_args()
    rng = random.Random(args.seed)
    scenario = Path(tempfile.mkdtemp(prefix='bench_crash_scn_')) / 'realtime_demo.yaml'
    scenario.write_text(REALTIME_DEMO)
    load = os.getloadavg()
    kills = []
    for k in range(args.kills):
        kills.append(kill_trial(rng, scenario))
        print(f'kill {k + 1}: {kills[-1]}', flush=True)
    interrupts = []
    for k in range(args.interrupts):
        interrupts.append(interrupt_trial(rng, scenario, args.kinds[k % len(args.kinds)],
                                          args.stop_bound))
        print(f'sigint {k + 1}: {interrupts[-1]}', flush=True)
    recovered = sum(1 for r in kills if r['recovered'] and r.get('lost_s', 0.0) <= 1.0)
    clean = sum(1 for r in interrupts if r['ok'])
    summary = {'seed': args.seed, 'load_before': [round(v, 1) for v in load],
               'load_after': [round(v, 1) for v in os.getloadavg()],
               'kill9': {'trials': len(kills), 'recovered_within_1s': recovered,
                         'max_lost_s': max((r.get('lost_s', 0.0) for r in kills), default=0.0),
                         'runs': kills},
               'sigint': {'trials': len(interrupts), 'clean': clean, 'runs': interrupts}}
    print(f'kill -9: {recovered}/{len(kills)} recovered with <= 1 s lost; SIGINT: '
          f'{clean}/{len(interrupts)} clean; load {summary["load_before"]} -> '
          f'{summary["load_after"]}')
    if not args.no_save:
        merge_results({'crash': summary})
    return 0 if recovered == len(kills) and clean == len(interrupts) else 1


if __name__ == '__main__':
    sys.exit(main())
