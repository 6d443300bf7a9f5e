"""``brachiation-benchmark``: run the robustness benchmark and write its report.

Examples::

    brachiation-benchmark --quick                       # one pair, a few values (22 runs)
    brachiation-benchmark                               # everything: 16 pairs x 2 tasks x 827 runs
    brachiation-benchmark --levels 5 --seeds 3 --profiles 5 --pairs ours+hinf,paper+hinf
    brachiation-benchmark --scheduler tcp://10.0.0.1:8786  # on an existing Dask cluster
    brachiation-benchmark --controller mine=my_pkg.my_module:make_controller

A user's controller is the one entry point ``--controller NAME=module:function``:
``function(config: ControllerConfig) -> Controller`` returns an object of the
:class:`~brachiation_control.controller_base.Controller` interface (``set_setpoint``,
``compute(x_hat) -> ControlOutput``, ``reset``); ``config`` carries the nominal model and the
torque limits. ``NAME`` is then benchmarked with our H-infinity filter (``NAME+hinf``) unless
``--pairs`` names other pairs. The module must be importable on every Dask worker.

Results are cached in ``OUT/cache`` (``--cache``): an interrupted run resumes, a repeated one is
free. The exit status is 0 when every run produced a result.
"""
from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from brachiation_common.cli import terminal_text

from .execute import ResultCache, cached_runs, case_key, code_fingerprint, run_dask, run_serial
from .report import write_outputs
from .spec import (CATEGORIES, FILTERS, LEVELS, MODEL_PARAMETERS, PROFILES, QUICK,
                   SEEDS_PER_LEVEL, TASKS, BenchmarkSpec, BenchmarkSpecError, cases)

__all__ = ['main', 'build_spec', 'make_client']


def _names(text: Optional[str]) -> Optional[tuple]:
    return None if text is None else tuple(n.strip() for n in text.split(',') if n.strip())


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='brachiation-benchmark', description=terminal_text(__doc__, drop_examples=True),
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog='\n'.join([
            'examples:',
            '  brachiation-benchmark --quick                      # ours+hinf, 22 runs',
            '  brachiation-benchmark --scheduler tcp://host:8786  # on a running Dask cluster',
            '  brachiation-benchmark --controller mine=my_pkg.my_mod:make --pairs mine+hinf']))
    parser.add_argument('--quick', action='store_true',
                        help='ours+hinf only, 2 values per sweep, 3 model parameters, 1 seed, '
                        '2 pulse profiles, task rest (22 runs)')
    parser.add_argument('--out', type=Path, default=Path('out/benchmark'),
                        help='output folder (default out/benchmark)')
    parser.add_argument('--scheduler', help='address of a running Dask scheduler '
                        '(tcp://host:port); default: a LocalCluster on this machine')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                        help='LocalCluster workers (default: one per core)')
    parser.add_argument('--serial', action='store_true', help='no Dask: run in this process')
    parser.add_argument('--pairs', help='comma list of <controller>+<filter> (controllers: '
                        "ours, paper, lqr, pd, mpc or a --controller name; filters: "
                        f"{', '.join(FILTERS)})")
    parser.add_argument('--controller', action='append', default=[], metavar='NAME=MOD:FUNC',
                        help="a user's controller factory f(ControllerConfig) -> Controller")
    parser.add_argument('--filter', action='append', default=[], metavar='NAME=JSON',
                        help='a tuning variant of our H-infinity filter: estimator-node '
                        'parameter overrides as a JSON mapping (pair it with --pairs)')
    parser.add_argument('--tasks', help=f'comma list of {", ".join(TASKS)} (default both)')
    parser.add_argument('--categories', help=f'comma list of {", ".join(CATEGORIES)}')
    parser.add_argument('--levels', type=int, help=f'values per sweep, evenly picked out of '
                        f'the {LEVELS} (default all)')
    parser.add_argument('--indices', help=f'comma list of sweep indices 0..{LEVELS - 1} '
                        '(instead of --levels)')
    parser.add_argument('--seed-offset', type=int, default=0, help='first noise seed (held-out '
                        'seeds for tuning studies)')
    parser.add_argument('--seeds', type=int, help=f'seeds per noise level (default '
                        f'{SEEDS_PER_LEVEL})')
    parser.add_argument('--profiles', type=int, help=f'pulse profiles (default {PROFILES})')
    parser.add_argument('--model-parameters', help=f'comma list of {", ".join(MODEL_PARAMETERS)}')
    parser.add_argument('--duration', type=float, help='run length [s] (default 15; shorter runs '
                        'only to smoke-test the machinery)')
    parser.add_argument('--cache', type=Path, help='cache folder (default OUT/cache)')
    parser.add_argument('--no-cache', action='store_true', help='compute every run again')
    parser.add_argument('--report-only', action='store_true',
                        help='compute nothing: report the selection from the results in the '
                        'cache (pairs with missing runs are left out and named)')
    return parser


def build_spec(args: argparse.Namespace) -> BenchmarkSpec:
    """The :class:`BenchmarkSpec` the command-line options select."""
    base = QUICK if args.quick else BenchmarkSpec()
    factories = []
    for item in args.controller:
        name, _, path = item.partition('=')
        if not name or ':' not in path or '+' in name:
            raise BenchmarkSpecError(f"--controller {item!r}: expected NAME=module:function")
        factories.append((name, path))
    variants = []
    for item in args.filter:
        name, _, text = item.partition('=')
        if not name or '+' in name or not text:
            raise BenchmarkSpecError(f"--filter {item!r}: expected NAME=JSON")
        variants.append((name, text))
    changes: dict = {'factories': tuple(factories), 'filter_variants': tuple(variants)}
    if args.pairs:
        changes['pairs'] = _names(args.pairs)
    elif factories:
        changes['pairs'] = tuple(f'{name}+hinf' for name, _ in factories)
    for option, key in (('tasks', 'tasks'), ('categories', 'categories'),
                        ('model_parameters', 'model_parameters')):
        if getattr(args, option):
            changes[key] = _names(getattr(args, option))
    if args.levels is not None:
        if not 1 <= args.levels <= LEVELS:
            raise BenchmarkSpecError(f'--levels must be in 1..{LEVELS}')
        changes['indices'] = tuple(sorted({int(round(i)) for i in
                                           np.linspace(0, LEVELS - 1, args.levels)}))
    if args.indices:
        try:
            changes['indices'] = tuple(int(i) for i in _names(args.indices))
        except ValueError:
            raise BenchmarkSpecError(f'--indices: a comma list of integers, got '
                                     f'{args.indices!r}') from None
    changes['seed_offset'] = args.seed_offset
    for option in ('seeds', 'profiles', 'duration'):
        if getattr(args, option) is not None:
            changes[option] = getattr(args, option)
    return dataclasses.replace(base, **changes)


def make_client(scheduler: Optional[str], workers: int):
    """A Dask client: connected to ``scheduler``, or to a new LocalCluster of ``workers``."""
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler)
    # Each worker is one single-threaded process: the 6x6 LAPACK calls gain nothing from threads.
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    return Client(cluster)


def _selection(args: argparse.Namespace, spec: BenchmarkSpec) -> str:
    return 'quick' if args.quick else ('full' if spec == BenchmarkSpec() else 'partial')


def _print_scores(table: dict) -> None:
    for pair, entry in sorted(table['pairs'].items(), key=lambda kv: -kv[1]['overall']):
        cats = ' '.join(f'{k}={v:.2f}' for k, v in entry['categories'].items())
        print(f'{pair:14s} overall {entry["overall"]:.2f}  {cats}')


def _report_only(args: argparse.Namespace, spec: BenchmarkSpec, todo: list) -> int:
    stored = cached_runs(args.cache or args.out / 'cache')
    complete = [p for p in spec.pairs if all(c in stored for c in todo if c.pair == p)]
    missing = [p for p in spec.pairs if p not in complete]
    chosen = [c for c in todo if c.pair in complete]
    if not chosen:
        print('brachiation-benchmark: no pair has all its results in the cache', file=sys.stderr)
        return 1
    results = [stored[c] for c in chosen]
    meta = {'wall_s': 0.0, 'workers': '?', 'tasks': list(spec.tasks),
            'selection': _selection(args, spec), 'computed': 0, 'cached': len(chosen),
            'incomplete_pairs': missing, 'cpu_s': float(sum(r['wall_s'] for r in results))}
    _print_scores(write_outputs(args.out, chosen, results, meta))
    if missing:
        print(f'[benchmark] left out (runs missing): {", ".join(missing)}', file=sys.stderr)
    return 0


MAX_WORKERS = 256


def _failed_pairs(cases: Sequence, results: Sequence[dict]) -> dict:
    """``{pair: first error}`` of the pairs with a run whose user controller failed."""
    failed: dict = {}
    for case, result in zip(cases, results):
        if 'error' in result:
            failed.setdefault(case.pair, result['error'])
    return failed


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``brachiation-benchmark``: 0, or 2 with one line per problem (a bad
    option; a user controller that could not be loaded, raised or returned NaN: its pair is
    recorded as failing in the report, the other pairs are run)."""
    args = _parser().parse_args(argv)
    try:
        if not 1 <= args.workers <= MAX_WORKERS:
            raise BenchmarkSpecError(f'--workers must be in 1..{MAX_WORKERS}, got {args.workers}')
        spec = build_spec(args)
    except BenchmarkSpecError as error:
        print(f'brachiation-benchmark: {error}', file=sys.stderr)
        return 2
    todo = cases(spec)
    if args.report_only:
        return _report_only(args, spec, todo)
    cache = ResultCache(None if args.no_cache else (args.cache or args.out / 'cache'))
    fingerprint = code_fingerprint()
    cached = sum(cache.get(case_key(case, fingerprint)) is not None for case in todo)
    start = time.perf_counter()
    print(f'[benchmark] {len(todo)} runs ({cached} cached), pairs {", ".join(spec.pairs)}',
          file=sys.stderr)
    if args.serial:
        workers = 1
        results = run_serial(todo, cache, fingerprint)
    else:
        client = make_client(args.scheduler, args.workers)
        try:
            workers = len(client.scheduler_info()['workers'])
            results = run_dask(todo, cache, client, fingerprint)
        finally:
            cluster = client.cluster
            client.close()
            if cluster is not None:
                cluster.close()
    wall = time.perf_counter() - start
    meta = {'wall_s': wall, 'workers': workers, 'tasks': list(spec.tasks),
            'selection': _selection(args, spec),
            'computed': len(results) - cached, 'cached': cached,
            'cpu_s': float(sum(r['wall_s'] for r in results))}
    _print_scores(write_outputs(args.out, todo, results, meta))
    print(f'[benchmark] {wall:.1f} s wall; report: {args.out / "report.md"}', file=sys.stderr)
    failed = _failed_pairs(todo, results)
    for pair, error in failed.items():
        print(f'brachiation-benchmark: pair {pair} failed (its runs are recorded as failing): '
              f'{error}', file=sys.stderr)
    return 2 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
