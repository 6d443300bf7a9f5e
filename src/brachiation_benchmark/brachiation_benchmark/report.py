"""Outputs of a benchmark: ``scores.json``, ``results.jsonl``, ``report.md`` and two plots.

- ``scores.json``: ``{"pairs": {"<controller>+<filter>": {"overall": s, "categories": {...},
  "strict": {...}, "realaigym": {...}}}}`` (scores in [0, 1], ``overall``/``categories`` by the
  ``hold`` criterion, :func:`~.scoring.scores`), plus ``"quality"`` and ``"runs"``;
- ``results.jsonl``: one line per run, the case and its result;
- ``success.png``: success fraction vs the swept value, one panel per category (per pair a line);
- ``scores.png``: the category scores of every pair as grouped bars;
- ``report.md``: the score table (``hold`` per category, the three criteria overall), the quality
  figures and, per category of each pair, the values where runs do not hold and why.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np

from brachiation_experiments.run_outputs import _pyplot

from . import scoring
from .evaluate import (ANGLE_TOLERANCE, RATE_TOLERANCE, REALAIGYM_ANGLE_TOLERANCE,
                       REALAIGYM_RATE_TOLERANCE, WINDOW)
from .spec import CATEGORIES, SETPOINT, Case

__all__ = ['write_outputs']

_AXIS = {
    ('model', 'model'): ('factor on one model parameter', 'linear'),
    ('angle_noise', 'angle_noise'): ('angle noise σ [rad]', 'linear'),
    ('torque_noise', 'torque_noise'): ('torque noise σ [N·m]', 'linear'),
    ('actuator', 'lag'): ('actuator lag τ [s]', 'linear'),
    ('actuator', 'gain'): ('actuator response gain k', 'linear'),
    ('delay', 'delay'): ('measurement delay [s]', 'linear'),
    ('perturbation', 'perturbation'): ('pulse profile #', 'linear'),
    ('control_rate', 'control_rate'): ('control rate [Hz]', 'log'),
    ('torque_limit', 'torque_limit'): ('torque limit / nominal', 'linear'),
}


def _plot_success(curves: dict, path: Path, title: str = '') -> Path:
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    plt = _pyplot()
    keys = [key for key in _AXIS if any(key in series for series in curves.values())]
    cols = 3
    rows = (len(keys) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(13, 3.2 * rows), squeeze=False)
    for ax, key in zip(axes.ravel(), keys):
        label, scale = _AXIS[key]
        for pair, series in sorted(curves.items()):
            if key in series:
                values, fractions = zip(*series[key])
                ax.plot(values, fractions, 'o-', markersize=3, label=pair)
        ax.set_xscale(scale)
        if scale == 'log':   # plain numbers at 1, 2, 5 x 10^k; no crowded minor labels
            ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            ax.xaxis.set_major_formatter(ScalarFormatter())
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(label)
        ax.set_ylabel('success fraction')
        ax.grid(True, alpha=0.3)
    for ax in axes.ravel()[len(keys):]:
        ax.axis('off')
    axes.ravel()[0].legend(fontsize=7, loc='lower left')
    fig.suptitle(title or 'success fraction vs the swept value, per category')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _plot_scores(table: dict, path: Path, title: str = '') -> Path:
    plt = _pyplot()
    pairs = sorted(table['pairs'])
    categories = [c for c in CATEGORIES if any(c in table['pairs'][p]['categories']
                                                for p in pairs)] + ['overall']
    width = 0.8 / max(1, len(pairs))
    fig, ax = plt.subplots(figsize=(max(8, 1.2 * len(categories) * max(1, len(pairs)) / 3), 4))
    x = np.arange(len(categories))
    for k, pair in enumerate(pairs):
        entry = table['pairs'][pair]
        values = [entry['categories'].get(c, np.nan) for c in categories[:-1]] + \
            [entry['overall']]
        centres = x + (k - (len(pairs) - 1) / 2) * width
        ax.bar(centres, values, width, label=pair)
        for centre, value in zip(centres, values):   # the value on every bar, 0.00 too
            ax.text(centre, (0.0 if np.isnan(value) else value) + 0.01,
                    '—' if np.isnan(value) else f'{value:.2f}', ha='center', va='bottom',
                    fontsize=7 if len(pairs) < 4 else 5, rotation=0 if len(pairs) < 4 else 90)
    ax.set_xticks(x, categories, rotation=20)
    ax.set_ylim(0, 1.12)
    ax.set_ylabel('score')
    ax.set_title(title or 'score per category (mean success fraction) and overall')
    ax.grid(True, axis='y', alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _fmt(value, digits: int = 3) -> str:
    return '—' if value is None else f'{value:.{digits}g}'


def _report(table: dict, quality: dict, cases: Sequence[Case], results: Sequence[dict],
            meta: dict) -> str:
    pairs = sorted(table['pairs'], key=lambda p: -table['pairs'][p]['overall'])
    categories = [c for c in CATEGORIES if any(c in table['pairs'][p]['categories']
                                                for p in pairs)]
    lines = ['# Robustness benchmark', '',
             f'{len(cases)} runs ({meta.get("computed", "?")} computed, '
             f'{meta.get("cached", "?")} from the cache) in {meta.get("wall_s", 0.0):.0f} s '
             f'wall on {meta.get("workers", "?")} worker(s); tasks {", ".join(meta["tasks"])}; '
             f'selection: {meta["selection"]}.', '',
             f'Task: hold θd = [{", ".join(f"{v:.4f}" for v in SETPOINT)}] rad (a = 4) for '
             f'{cases[0].duration:g} s at Ts = 2 ms. Criteria (angle errors wrapped): '
             f'**hold** (the scores by category), over the last {WINDOW:g} s every angle within '
             f'{ANGLE_TOLERANCE:g} rad at every sample, commands within the plant limits, every '
             'Riccati solve good, no divergence; **strict**: hold and every rate below '
             f'{RATE_TOLERANCE:g} rad/s; **realaigym** (RealAIGym robustness_v2): the final state '
             f'only, angles within {REALAIGYM_ANGLE_TOLERANCE:g} rad and rates within '
             f'{REALAIGYM_RATE_TOLERANCE:g} rad/s.', '',
             *([f'Left out, runs missing from the cache: {", ".join(meta["incomplete_pairs"])}.',
                ''] if meta.get('incomplete_pairs') else []),
             '## Scores', '',
             '| pair | overall | strict | realaigym | ' + ' | '.join(categories) + ' |',
             '|---|---|---|---|' + '---|' * len(categories)]
    for pair in pairs:
        entry = table['pairs'][pair]
        lines.append(f'| {pair} | **{entry["overall"]:.2f}** | {entry["strict"]["overall"]:.2f} | '
                     f'{entry["realaigym"]["overall"]:.2f} | ' + ' | '.join(
            f'{entry["categories"].get(c, float("nan")):.2f}' for c in categories) + ' |')
    lines += ['', '![scores](scores.png)', '', '![success](success.png)', '',
              '## Quality of the runs that hold (medians)', '',
              '| pair | successes | steady RMSE [rad] | settling [s] | peak torque [N·m] | '
              'control effort ∫uᵀu dt [N²m²s] | chatter |', '|---|---|---|---|---|---|---|']
    for pair in pairs:
        q = quality[pair]
        lines.append(f'| {pair} | {q["successes"]}/{q["runs"]} | {_fmt(q["steady_rmse"])} | '
                     f'{_fmt(q["settling_time"])} | {_fmt(q["peak_torque"])} | '
                     f'{_fmt(q["control_effort"])} | {_fmt(q["chatter"])} |')
    lines += ['', '## Where each pair breaks', '',
              'Per category, the swept values with runs that do not hold (failed / run) and the '
              'failed conditions (counted over those runs).', '']
    for pair in pairs:
        lines += [f'### {pair}', '']
        for category, failed in scoring.breaks(cases, results, pair).items():
            if not failed:
                lines.append(f'- **{category}**: no failure')
                continue
            items = [f'{label} = {value:g} ({task}, {n_failed}/{n_run}: '
                     f'{", ".join(f"{k} {v}" for k, v in sorted(reasons.items()))})'
                     for label, value, task, n_failed, n_run, reasons in failed]
            lines.append(f'- **{category}**: ' + '; '.join(items))
        lines.append('')
    return '\n'.join(lines)


def write_outputs(out: Path, cases: Sequence[Case], results: Sequence[dict], meta: dict) -> dict:
    """Write every output into ``out``; return the scores table."""
    out.mkdir(parents=True, exist_ok=True)
    table = scoring.scores(cases, results)
    quality = scoring.quality(cases, results)
    with open(out / 'results.jsonl', 'w') as handle:
        for case, result in zip(cases, results):
            handle.write(json.dumps({'case': case.as_dict(), 'result': result}) + '\n')
    (out / 'scores.json').write_text(json.dumps(
        {**table, 'quality': quality, 'runs': len(cases), 'meta': meta}, indent=2) + '\n')
    runs = f'{len(cases)} runs, tasks {", ".join(meta.get("tasks", []))}'
    _plot_success(scoring.curves(cases, results), out / 'success.png',
                  f'success fraction vs the swept value, per category ({runs})')
    _plot_scores(table, out / 'scores.png',
                 f'score per category (mean success fraction) and overall ({runs})')
    (out / 'report.md').write_text(_report(table, quality, cases, results, meta) + '\n')
    return table
