#!/usr/bin/env python3
"""Measure the wall times the README states, with the machine and its load beside each figure.

Usage (from the repository root, venv in place)::

    .venv/bin/python scripts/time_readme.py                 # make run, short_demo, ladder_10, --quick
    .venv/bin/python scripts/time_readme.py --only make_run --repeat 2
    .venv/bin/python scripts/time_readme.py --fresh-clone   # also: git clone + make run (venv set-up)

Each figure is one wall-clock measurement of the README's command, run exactly as written
(outputs into a temporary directory; ``make run`` into a scratch copy of the repository whose
files are symlinks to this one, so ``out/demo`` here is left alone). The 1-minute load average
before and after is printed with it: on a shared machine the figure is only as good as that load.
``--fresh-clone`` clones the committed ``HEAD`` into a temporary directory and times ``make run``
there, the virtualenv set-up included (needs the network for pip, several minutes).
"""
from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIN = REPO / '.venv' / 'bin'


def machine() -> str:
    """CPU model and core count (from /proc/cpuinfo where there is one)."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return f'{os.cpu_count()} cores, {model}'


def scratch_copy(target: Path) -> Path:
    """``target`` made to look like the repository: a symlink per top-level entry but ``out``."""
    target.mkdir(parents=True, exist_ok=True)
    for entry in REPO.iterdir():
        if entry.name not in ('out', '.git'):
            (target / entry.name).symlink_to(entry)
    return target


def timed(command: list[str] | str, cwd: Path, env: dict) -> tuple[float, float, float, int]:
    """Run ``command``; return (wall seconds, load before, load after, exit code)."""
    before = os.getloadavg()[0]
    started = time.monotonic()
    result = subprocess.run(command, cwd=cwd, env=env, shell=isinstance(command, str),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.monotonic() - started
    if result.returncode != 0:
        print(result.stderr[-2000:], file=sys.stderr)
    return wall, before, os.getloadavg()[0], result.returncode


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--only', nargs='*', default=None,
                        help='measure only these: make_run short_demo ladder_10 benchmark_quick')
    parser.add_argument('--repeat', type=int, default=1, help='measurements of each (default 1)')
    parser.add_argument('--fresh-clone', action='store_true',
                        help='also time make run in a fresh clone of HEAD (venv set-up included)')
    parser.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 230)),
                        help='ROS_DOMAIN_ID of the runs (default: $ROS_DOMAIN_ID, else 230)')
    args = parser.parse_args(argv)
    env = {**os.environ, 'ROS_DOMAIN_ID': str(args.domain),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env.pop('MAKEFLAGS', None)
    print(f'machine: {machine()}; {time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}')
    with tempfile.TemporaryDirectory(prefix='time_readme_') as scratch:
        scratch = Path(scratch)
        repo = scratch_copy(scratch / 'repo')
        commands = {
            'make_run': ('make run', 'make run'),
            'short_demo': ('brachiation-run short_demo',
                           [str(BIN / 'brachiation-run'), 'short_demo', '--out', 'OUT', '--quiet']),
            'ladder_10': ('brachiation-run ladder_10',
                          [str(BIN / 'brachiation-run'), 'ladder_10', '--out', 'OUT', '--quiet']),
            'benchmark_quick': ('brachiation-benchmark --quick (a fresh cache)',
                                [str(BIN / 'brachiation-benchmark'), '--quick', '--out', 'OUT']),
        }
        for name, (label, command) in commands.items():
            if args.only is not None and name not in args.only:
                continue
            for k in range(args.repeat):
                out = scratch / f'{name}_{k}'
                line = [str(out) if part == 'OUT' else part for part in command] \
                    if isinstance(command, list) else command
                if name == 'make_run':
                    shutil.rmtree(repo / 'out', ignore_errors=True)
                wall, before, after, code = timed(line, repo, env)
                print(f'{label}: {wall:.1f} s (exit {code}; load {before:.1f} -> {after:.1f})',
                      flush=True)
        if args.fresh_clone:
            clone = scratch / 'clone'
            subprocess.run(['git', 'clone', '--quiet', str(REPO), str(clone)], check=True)
            wall, before, after, code = timed('make run', clone, env)
            print(f'fresh clone, make run (venv set-up included): {wall:.1f} s (exit {code}; '
                  f'load {before:.1f} -> {after:.1f})', flush=True)
            wall, before, after, code = timed('make run', clone, env)
            print(f'the same clone, make run again (venv in place): {wall:.1f} s (exit {code}; '
                  f'load {before:.1f} -> {after:.1f})', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
