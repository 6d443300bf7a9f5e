"""Outputs of a run: ``metrics.json``, ``report.md``, PNG plots and ``animation.gif`` (from the bag)."""
from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np

from brachiation_experiments.analysis import RunData, compute_metrics, target_states
from brachiation_experiments.scenario import Scenario

ANGLE_LABELS = ('θ1', 'θ2', 'θ3')
RATE_LABELS = ('θ̇1', 'θ̇2', 'θ̇3')


def _pyplot():
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


#: Samples per line kept by :func:`envelope` (two per bucket): several per pixel column of the
#: plots (about 500 px wide each at 90 dpi).
ENVELOPE_BUCKETS = 1500


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = ENVELOPE_BUCKETS
             ) -> tuple[np.ndarray, np.ndarray]:
    """The samples of ``y(t)`` a plot shows: in each of ``buckets`` runs of consecutive samples,
    its smallest and its largest (in time order); all of them when there are few.

    A line through these points covers the same pixels as the line through all samples (the
    extremes of every pixel column are kept), at a fraction of the drawing time. NaN samples
    (gaps) are kept as NaN buckets.
    """
    n = len(t)
    if n <= 4 * buckets:
        return t, y
    size = -(-n // buckets)
    pad = size * buckets - n
    values = np.concatenate([y, np.full(pad, np.nan)]).reshape(buckets, size)
    finite = np.isfinite(values)
    low = np.where(finite, values, np.inf).argmin(axis=1)
    high = np.where(finite, values, -np.inf).argmax(axis=1)
    start = np.arange(buckets) * size
    picks = np.unique(np.concatenate([start + low, start + high]))   # sorted, once each
    picks = picks[picks < n]
    return t[picks], y[picks]


def plot_run(run: RunData, title: str, path: Path) -> Path:
    """Figure like the paper's: angles and rates vs their targets, angle errors, torques.

    The target is the setpoint schedule, or the reference trajectory of a run that tracks one
    (``run.reference``: a brachiation traverse, whose angles are in the holding gripper's frame).
    """
    plt = _pyplot()
    x_d = target_states(run)
    target = 'reference' if run.reference is not None else 'setpoint'
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for k, (i, label) in enumerate(zip((0, 2, 4), ANGLE_LABELS)):
        line, = axes[0, 0].plot(*envelope(run.t, run.x[:, i]), label=label)
        axes[0, 0].plot(*envelope(run.t, x_d[:, i]), '--', color=line.get_color(),
                        linewidth=0.8)
        error = np.abs(run.x[:, i] - x_d[:, i])
        axes[1, 0].semilogy(*envelope(run.t, np.where(np.isfinite(error),
                                                      np.maximum(error, 1e-12), np.nan)),
                            label=label)
        axes[0, 1].plot(*envelope(run.t, run.x[:, i + 1]), label=RATE_LABELS[k])
    frame = ' (holding frame)' if run.reference is not None else ''
    axes[0, 0].set_ylabel(f'angle [rad]{frame} (dashed: {target})')
    axes[0, 1].set_ylabel('rate [rad/s]')
    axes[1, 0].set_ylabel(f'|angle − {target}| [rad]')
    axes[1, 1].plot(*envelope(run.t, run.u[:, 0]), label='T1')
    axes[1, 1].plot(*envelope(run.t, run.u[:, 1]), label='T2')
    axes[1, 1].set_ylabel('torque [N·m]')
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=8, framealpha=0.8)
    for ax in axes[1]:
        ax.set_xlabel('t [s]')
    fig.suptitle(title)
    # fixed margins (the figure's size is fixed): tight_layout drew the figure twice, 40 % of
    # the plot's time for 40 000 samples
    fig.subplots_adjust(left=0.075, right=0.99, bottom=0.08, top=0.93, wspace=0.17, hspace=0.06)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_estimation(run: RunData, title: str, path: Path) -> Path | None:
    """Estimation error (estimate − truth) of all six states; the legends beside the axes, so
    that they never cover the data."""
    if run.t_est is None or not len(run.t_est):
        return None
    plt = _pyplot()
    truth = np.column_stack([np.interp(run.t_est, run.t, run.x[:, i]) for i in range(6)])
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharex=True)
    error = np.maximum(np.abs(run.x_est - truth), 1e-16)
    for i in range(3):
        axes[0].semilogy(*envelope(run.t_est, error[:, 2 * i]), label=ANGLE_LABELS[i])
        axes[1].semilogy(*envelope(run.t_est, error[:, 2 * i + 1]), label=RATE_LABELS[i])
    axes[0].set_ylabel('|angle estimation error| [rad]')
    axes[1].set_ylabel('|rate estimation error| [rad/s]')
    for ax in axes:
        ax.set_xlabel('t [s]')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc='lower center', bbox_to_anchor=(0.5, 1.0), ncol=3,
                  frameon=False)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.075, right=0.99, bottom=0.13, top=0.80, wspace=0.17)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def run_title(scenario: Scenario, width_px: int = 480) -> str:
    """``name: description`` of a run, shortened at a word boundary to fit an animation's title."""
    from brachiation_experiments.animation import fitted_title

    return fitted_title(f'{scenario.name}: {" ".join(scenario.description.split())}', width_px)


def _render_animation(run: RunData, params, path: Path, title: str) -> int:
    """:func:`~brachiation_experiments.animation.render_gif` (+ MP4) with the run's title."""
    from brachiation_experiments.animation import AnimationOptions, render_gif

    return render_gif(run, params, path, AnimationOptions(title=title))


class AnimationWorker:
    """The animation rendered in a child process, beside the plots (two cores or more).

    The GIF and MP4 take longer to render than the metrics and both plots together (docs/
    performance.md, ``make run``); used when :func:`a_core_is_free`. The child starts at once and
    loads the renderer while the parent reads the bag; :meth:`submit` hands it the run through a
    pickle file (a pipe would block the parent until the child reads), :meth:`wait` waits and
    raises its error. A plain child interpreter (``python -c``), not ``multiprocessing``: the
    parent has run DDS threads (no fork) and may be any script (``spawn`` re-imports the caller's
    main module).
    """

    def __init__(self, scratch: Path) -> None:
        self._scratch = scratch
        self._process = subprocess.Popen(
            [sys.executable, '-c', 'from brachiation_experiments.run_outputs import '
             'animation_worker_main; animation_worker_main()'],
            stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def submit(self, *render_args) -> None:
        """Start rendering ``_render_animation(*render_args)`` in the child."""
        job = self._scratch / 'animation_job.pickle'
        job.write_bytes(pickle.dumps(render_args, protocol=pickle.HIGHEST_PROTOCOL))
        try:
            self._process.stdin.write(f'{job}\n'.encode())
        except BrokenPipeError:
            pass  # the child died starting up: wait() raises with its stderr
        finally:
            self._process.stdin.close()
            self._process.stdin = None   # so that communicate() does not flush it again

    def wait(self) -> None:
        """Wait for the child; raise :class:`RuntimeError` with its stderr if it failed."""
        _, error = self._process.communicate()
        (self._scratch / 'animation_job.pickle').unlink(missing_ok=True)
        if self._process.returncode != 0:
            raise RuntimeError(f'animation worker failed (exit {self._process.returncode}): '
                               f'{error.decode(errors="replace").strip()}')

    def cancel(self) -> None:
        """Stop the child (an error in the parent before :meth:`wait`); remove the job file."""
        if self._process.poll() is None:
            self._process.kill()
        self._process.communicate()
        (self._scratch / 'animation_job.pickle').unlink(missing_ok=True)


def a_core_is_free() -> bool:
    """Two cores or more and a 1-minute load average below their number (the run's own loop
    counts about one): a worker process then renders beside the parent instead of competing with
    other work for the same cores (measured slower at load 6-7 on two cores)."""
    cores = os.cpu_count() or 1
    return cores >= 2 and os.getloadavg()[0] < cores


def animation_worker_main() -> None:
    """The child of :class:`AnimationWorker`: import, read the job's path on stdin, render."""
    import brachiation_experiments.animation  # noqa: F401  (while the parent reads the bag)
    _pyplot()
    line = sys.stdin.readline().strip()
    if line:  # empty: the parent gave up before submitting
        _render_animation(*pickle.loads(Path(line).read_bytes()))


def write_run_outputs(scenario: Scenario, bag_path: Path, out_dir: Path,
                      wall_time_s: float | None = None, animate: bool = True) -> dict:
    """Analyse the bag of a run; write ``metrics.json``, ``report.md``, the plots and (with
    ``animate``) ``animation.gif`` and ``animation.mp4``
    (:mod:`brachiation_experiments.animation`; rendered in a worker process beside the plots when
    :func:`a_core_is_free`).

    A ladder scenario is judged and drawn against the controller's reference trajectory and its
    swings (:mod:`brachiation_experiments.traverse_analysis`): the tracking RMSE, one line per
    swing, ``traverse.png`` and the animation over the bars.
    """
    from brachiation_experiments.analyze_cli import format_metrics_table
    from brachiation_experiments.bag_analysis import run_data_from_bag

    worker = (AnimationWorker(out_dir)
              if animate and not scenario.ladder and a_core_is_free() else None)
    try:
        run = run_data_from_bag(bag_path, params=scenario.plant_params())
        traverse = None
        if scenario.ladder:
            from brachiation_experiments.traverse_analysis import (plot_traverse, swing_summary,
                                                                   traverse_from_bag)

            traverse = traverse_from_bag(bag_path, scenario.bars(), scenario.plant_params())
            if traverse is not None:
                run.reference = _reference_at(run.t, traverse)
        metrics = compute_metrics(run)
        metrics['scenario'] = scenario.name
        if wall_time_s is not None:
            metrics['wall_time_s'] = wall_time_s
        if traverse is not None:
            metrics.update(swing_summary(traverse))
        (out_dir / 'metrics.json').write_text(json.dumps(metrics, indent=2))
        animation = out_dir / 'animation.gif'
        render_args = (run, scenario.plant_params(), animation, run_title(scenario))
        if worker is not None:
            worker.submit(*render_args)
        full_title = f'{scenario.name}: {" ".join(scenario.description.split())}'
        figure = plot_run(run, _wrapped(full_title), out_dir / 'states.png')
        estimation = plot_estimation(run, f'{scenario.name}: estimation error',
                                     out_dir / 'estimation.png')
        lines = [f'# Run {scenario.name}', '', scenario.description, '',
                 f'Bag: `{bag_path.name}/`. Regenerate: `brachiation-run {scenario.name} --out DIR`.',
                 '', '```', format_metrics_table(metrics), '```', '']
        robot_at = len(lines)   # the animation goes first, after the table
        if traverse is not None:
            strobe = plot_traverse(traverse, scenario.plant_params(), out_dir / 'traverse.png',
                                   f'{scenario.name}: {traverse.swings_completed} of '
                                   f'{len(traverse.bars) - 1} swings caught')
            lines += [f'![traverse]({strobe.name})', '']
        lines.append(f'![states]({figure.name})')
        if estimation is not None:
            lines += ['', f'![estimation]({estimation.name})']
        if animate:
            if traverse is not None:  # the robot changes frames and pivots: drawn so
                from brachiation_experiments.traverse_analysis import render_traverse_animation

                render_traverse_animation(traverse, scenario.plant_params(), animation,
                                          full_title, run.torque_limits)
            elif worker is not None:
                worker.wait()
                worker = None
            else:
                _render_animation(*render_args)
            lines[robot_at:robot_at] = [f'![robot]({animation.name})', '']
        (out_dir / 'report.md').write_text('\n'.join(lines) + '\n')
    finally:
        if worker is not None:  # an error before the animation was waited for
            worker.cancel()
    return metrics


def _reference_at(t: np.ndarray, traverse) -> np.ndarray:
    """The traverse's target angles (the controller's, from its status) at the run's times."""
    if len(traverse.t) == len(t) and np.allclose(traverse.t - traverse.t[0], t - t[0]):
        return np.asarray(traverse.theta_d, dtype=float)
    rows = np.clip(np.searchsorted(traverse.t - traverse.t[0], t - t[0] + 1e-9, side='right') - 1,
                   0, len(traverse.t) - 1)
    return np.asarray(traverse.theta_d, dtype=float)[rows]


def _wrapped(title: str, width: int = 110) -> str:
    """A figure title on at most two lines, broken at a word."""
    import textwrap

    lines = textwrap.wrap(title, width)
    return '\n'.join(lines[:2]) + ('…' if len(lines) > 2 else '')
