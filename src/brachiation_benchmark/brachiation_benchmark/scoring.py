"""Scores: per (controller, filter) pair, per criterion, per category and overall, in [0, 1].

Each of the three criteria of :mod:`.evaluate` is scored the same way: ``hold`` (a result's
``success``, the main score), ``strict`` and ``realaigym``.

- A category's score is the fraction of its runs that succeed, except for the noise categories
  (``angle_noise``, ``torque_noise``): there each level (a value of sigma) counts once, and passes
  when more than half of its seeds succeed; the score is the fraction of passing levels.
- With both tasks, a category's score is the mean of its per-task scores.
- ``overall`` is the mean of the category scores (as RealAIGym's robustness score, with our eight
  categories instead of their six).

:func:`curves` gives the success fraction per swept value (the report's plots), and
:func:`breaks` the failed values of each category with their reasons (both by ``hold``).
"""
from __future__ import annotations

from collections import Counter, defaultdict
from typing import Sequence

import numpy as np

from .evaluate import CRITERIA, RESULT_KEYS
from .spec import CATEGORIES, NOISE_CATEGORIES, Case

__all__ = ['passed', 'scores', 'curves', 'breaks', 'quality']


def passed(result: dict, criterion: str = 'hold') -> bool:
    """Whether ``result`` passes ``criterion`` (one of :data:`~.evaluate.CRITERIA`).

    Raises
    ------
    KeyError
        A result without the criterion (written before the three criteria existed).
    """
    return bool(result[RESULT_KEYS[criterion]])


def _category_score(category: str, runs: list[tuple[Case, dict]], criterion: str) -> float:
    if category in NOISE_CATEGORIES:
        by_level = defaultdict(list)
        for case, result in runs:
            by_level[case.value].append(passed(result, criterion))
        return float(np.mean([np.mean(passes) > 0.5 for passes in by_level.values()]))
    return float(np.mean([passed(result, criterion) for _, result in runs]))


def _criterion_scores(categories: dict, criterion: str) -> dict:
    per_category = {}
    for category in CATEGORIES:
        if category in categories:
            per_category[category] = float(np.mean(
                [_category_score(category, runs, criterion)
                 for runs in categories[category].values()]))
    return {'overall': float(np.mean(list(per_category.values()))), 'categories': per_category}


def scores(cases: Sequence[Case], results: Sequence[dict]) -> dict:
    """Per pair the ``hold`` scores, with the ``strict`` and ``realaigym`` ones beside them.

    ``{"pairs": {"<controller>+<filter>": {"overall": s, "categories": {name: s},
    "strict": {"overall": s, "categories": {...}}, "realaigym": {"overall": s,
    "categories": {...}}}}}`` (``overall`` and ``categories`` at the top are ``hold``'s).
    """
    grouped = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for case, result in zip(cases, results):
        grouped[case.pair][case.category][case.task].append((case, result))
    pairs = {}
    for pair, categories in grouped.items():
        pairs[pair] = {**_criterion_scores(categories, 'hold'),
                       **{criterion: _criterion_scores(categories, criterion)
                          for criterion in CRITERIA if criterion != 'hold'}}
    return {'pairs': pairs}


def curves(cases: Sequence[Case], results: Sequence[dict]) -> dict:
    """``{pair: {(category, label-group): [(value, hold fraction), ...]}}``.

    The model category is one curve (the fraction over the swept parameters at each factor);
    the actuator's lag and gain are two.
    """
    table = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for case, result in zip(cases, results):
        label = case.label if case.category == 'actuator' else case.category
        table[case.pair][(case.category, label)][case.value].append(passed(result))
    return {pair: {key: sorted((value, float(np.mean(s))) for value, s in values.items())
                   for key, values in series.items()}
            for pair, series in table.items()}


def breaks(cases: Sequence[Case], results: Sequence[dict], pair: str) -> dict:
    """``{category: [(label, value, task, count failed, count run, reasons), ...]}`` of ``pair``."""
    table = defaultdict(lambda: defaultdict(lambda: [0, 0, Counter()]))
    for case, result in zip(cases, results):
        if case.pair != pair:
            continue
        entry = table[case.category][(case.label, case.value, case.task)]
        entry[1] += 1
        if not passed(result):
            entry[0] += 1
            entry[2].update(result['reasons'])
    out = {}
    for category, entries in table.items():
        failed = [(label, value, task, n_failed, n_run, dict(reasons))
                  for (label, value, task), (n_failed, n_run, reasons) in sorted(entries.items())
                  if n_failed]
        out[category] = failed
    return out


def quality(cases: Sequence[Case], results: Sequence[dict]) -> dict:
    """Medians over a pair's runs that hold of the quality figures (None when none held)."""
    figures = ('steady_rmse', 'settling_time', 'peak_torque', 'control_effort', 'chatter')
    grouped = defaultdict(list)
    for case, result in zip(cases, results):
        if passed(result):
            grouped[case.pair].append(result)
    pairs = {case.pair for case in cases}
    out = {}
    for pair in sorted(pairs):
        runs = grouped.get(pair, [])
        out[pair] = {name: (float(np.median([r[name] for r in runs if r[name] is not None]))
                            if any(r[name] is not None for r in runs) else None)
                     for name in figures}
        out[pair]['successes'] = len(runs)
        out[pair]['runs'] = sum(case.pair == pair for case in cases)
    return out
