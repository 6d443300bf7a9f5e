"""Running the cases: serially or on a Dask cluster, each result cached on disk by content hash.

- :class:`ResultCache`: one JSON file per run, named by the SHA-256 of the case (its fields as
  canonical JSON) and of the code that computes it (:func:`code_fingerprint`: every source file of
  the packages in the loop). An interrupted benchmark resumes where it stopped; a repeated one is
  free; a change of the code or of a case is a new key. Files are written whole (temp + rename),
  so a killed run never leaves a half result.
- :func:`run_serial`: in this process, one after the other (the reference).
- :func:`run_dask`: on a ``distributed.Client`` (a ``LocalCluster`` or a remote scheduler). The
  client submits only the cases missing from the cache, writes each result as it arrives, and
  relies on the scheduler to re-run a task whose worker died (``allowed-failures``); a task that
  raised is retried ``retries`` times.
- :class:`Progress`: done / total, runs per second, elapsed and ETA on one line.
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Optional, Sequence, TextIO

from .evaluate import RESULT_KEYS, run_case
from .spec import Case

__all__ = ['CACHE_VERSION', 'code_fingerprint', 'case_key', 'ResultCache', 'Progress',
           'cached_runs', 'run_serial', 'run_dask']

CACHE_VERSION = 2
"""Bumped when the layout of a cached result changes (2: the ``strict`` and ``realaigym``
criteria beside ``success``, which is ``hold``)."""

_LOOP_PACKAGES = ('brachiation_model', 'brachiation_sim', 'brachiation_estimator',
                  'brachiation_control', 'brachiation_experiments', 'brachiation_benchmark')


def code_fingerprint(packages: Sequence[str] = _LOOP_PACKAGES) -> str:
    """SHA-256 of every ``*.py`` file of ``packages`` (path and bytes, in sorted order)."""
    import importlib

    digest = hashlib.sha256()
    for name in packages:
        root = Path(importlib.import_module(name).__file__).parent
        for path in sorted(root.rglob('*.py')):
            digest.update(str(path.relative_to(root.parent)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def case_key(case: Case, fingerprint: str) -> str:
    """Content hash of one run: the case's fields, the code fingerprint and the cache version."""
    text = json.dumps({'case': case.as_dict(), 'code': fingerprint, 'version': CACHE_VERSION},
                      sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()


class ResultCache:
    """Results on disk, ``<root>/<key[:2]>/<key>.json`` (``root=None``: no caching)."""

    def __init__(self, root: Optional[Path | str]) -> None:
        self.root = None if root is None else Path(root)

    def _path(self, key: str) -> Path:
        return self.root / key[:2] / f'{key}.json'

    def get(self, key: str) -> Optional[dict]:
        """The cached result, or None (no cache, missing, or unreadable)."""
        if self.root is None:
            return None
        try:
            return json.loads(self._path(key).read_text())['result']
        except (OSError, ValueError, KeyError):
            return None

    def put(self, key: str, case: Case, result: dict) -> None:
        """Store ``result`` atomically."""
        if self.root is None:
            return
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile('w', dir=path.parent, suffix='.tmp',
                                         delete=False) as handle:
            json.dump({'case': case.as_dict(), 'result': result}, handle)
        os.replace(handle.name, path)


def cached_runs(root: Path | str) -> dict:
    """``{Case: result}`` of every result stored under ``root``, whatever code computed it.

    For writing a report of an interrupted run (``--report-only``) without knowing the code
    fingerprint it ran with. A result of an older layout (judged before the three criteria, its
    ``success`` the old strict criterion) is left out.
    """
    runs = {}
    for path in Path(root).glob('*/*.json'):
        try:
            entry = json.loads(path.read_text())
            if not set(RESULT_KEYS.values()) <= entry['result'].keys():
                continue
            runs[Case(**entry['case'])] = entry['result']
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return runs


class Progress:
    """One status line: done / total, cached, rate, elapsed, ETA (every ``interval`` s)."""

    def __init__(self, total: int, cached: int = 0, stream: Optional[TextIO] = sys.stderr,
                 interval: float = 2.0) -> None:
        self.total, self.done, self.cached = total, cached, cached
        self.stream, self.interval = stream, interval
        self._start = time.monotonic()
        self._last = -interval

    @staticmethod
    def _clock(seconds: float) -> str:
        seconds = int(round(seconds))
        return f'{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}'

    def line(self) -> str:
        elapsed = time.monotonic() - self._start
        ran = self.done - self.cached
        rate = ran / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float('nan')
        percent = 100.0 * self.done / self.total if self.total else 100.0
        eta_text = self._clock(eta) if eta == eta else '?'
        return (f'[benchmark] {self.done}/{self.total} runs ({percent:5.1f} %, {self.cached} '
                f'cached)  {rate:.2f} runs/s  elapsed {self._clock(elapsed)}  ETA {eta_text}')

    def advance(self, count: int = 1) -> None:
        self.done += count
        now = time.monotonic()
        if self.stream is not None and (now - self._last >= self.interval
                                        or self.done == self.total):
            self._last = now
            print(self.line(), file=self.stream, flush=True)


def _split_cached(cases: Sequence[Case], cache: ResultCache, fingerprint: str):
    keys = [case_key(case, fingerprint) for case in cases]
    results: list[Optional[dict]] = [cache.get(key) for key in keys]
    return keys, results


def run_serial(cases: Sequence[Case], cache: ResultCache, fingerprint: Optional[str] = None,
               progress: Optional[TextIO] = sys.stderr) -> list[dict]:
    """Every case's result, computed in this process (cached ones read back)."""
    fingerprint = fingerprint or code_fingerprint()
    keys, results = _split_cached(cases, cache, fingerprint)
    bar = Progress(len(cases), sum(r is not None for r in results), progress)
    for i, case in enumerate(cases):
        if results[i] is None:
            results[i] = run_case(case.as_dict())
            if 'error' not in results[i]:     # a user controller's failure is not cached
                cache.put(keys[i], case, results[i])
            bar.advance()
    return results


def run_dask(cases: Sequence[Case], cache: ResultCache, client, fingerprint: Optional[str] = None,
             progress: Optional[TextIO] = sys.stderr, retries: int = 2,
             on_result: Optional[Callable[[int, dict], None]] = None) -> list[dict]:
    """Every case's result, the missing ones computed on the Dask ``client``'s workers.

    Parameters
    ----------
    on_result : callable, optional
        ``on_result(done_count, result)`` after each computed result (tests use it to kill a
        worker mid-run).
    """
    from distributed import as_completed

    fingerprint = fingerprint or code_fingerprint()
    keys, results = _split_cached(cases, cache, fingerprint)
    todo = [i for i, r in enumerate(results) if r is None]
    bar = Progress(len(cases), len(cases) - len(todo), progress)
    futures = {}
    for i in todo:     # the key is the content hash: equal cases are computed once
        # the longest runs first: they bound the tail of the benchmark
        future = client.submit(run_case, cases[i].as_dict(), key=f'bench-{keys[i]}',
                               pure=False, retries=retries, priority=cases[i].ticks)
        futures.setdefault(future.key, (future, []))[1].append(i)
    done = 0
    if not futures:                          # everything cached: no cluster needed
        return results
    for future, result in as_completed([f for f, _ in futures.values()], with_results=True):
        for i in futures[future.key][1]:
            results[i] = result
            if 'error' not in result:         # a user controller's failure is not cached
                cache.put(keys[i], cases[i], result)
            bar.advance()
        done += 1
        if on_result is not None:
            on_result(done, result)
    return results

