#!/usr/bin/env python3
"""Benchmark the run animation (``brachiation_experiments.animation.render_gif``) against matplotlib's
standard animation path run beside it.

Usage: ``.venv/bin/python bench/bench_animation.py [--quick]``

Both draw the same frames of the same synthetic 40 s run (10 s with ``--quick``), 12.5 frames/s,
480 x 360 px:

- ours: the static scene drawn once and restored per frame (blitting), the changing texts drawn
  by Pillow, every frame mapped to one shared 64-colour palette, Pillow's GIF writer;
- baseline: every frame a full ``canvas.draw()`` of the same figure with matplotlib texts, written
  by ``matplotlib.animation.PillowWriter`` (per-frame adaptive palette), as a
  ``FuncAnimation.save(..., writer='pillow')`` would.

Prints wall time, time per frame and file size of each, and the ratio baseline / ours; merges the
numbers into ``bench/results.json`` under ``animation`` (read-modify-write, other keys kept).
"""
import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from brachiation_experiments.analysis import RunData, Setpoint
from brachiation_experiments.animation import AnimationOptions, _at, frame_times, render_gif
from brachiation_model import TORQUE_LIMITS, RobotParams
from brachiation_model.kinematics import link_points

RESULTS = Path(__file__).resolve().parent / 'results.json'


def synthetic_run(duration: float) -> RunData:
    """A damped swing to setpoint 4 of the paper and a step at half time, at 1 kHz."""
    t = np.arange(0.0, duration + 1e-9, 0.001)
    a = np.where(t < duration / 2, 3.0, 3.8)
    decay = np.exp(-np.mod(t, duration / 2))
    x = np.zeros((len(t), 6))
    x[:, 0] = np.pi / a + 0.1 * decay * np.cos(3 * t)
    x[:, 2] = 2 * np.pi / a + 0.1 * decay * np.sin(2 * t)
    x[:, 4] = np.pi / 2 - np.pi / a + 0.2 * decay
    u = np.column_stack((40 * decay * np.sin(5 * t), -20 * decay * np.cos(4 * t)))
    setpoints = [Setpoint(0.0, (np.pi / 3, 2 * np.pi / 3, np.pi / 6)),
                 Setpoint(duration / 2, (np.pi / 3.8, 2 * np.pi / 3.8, np.pi / 2 - np.pi / 3.8))]
    return RunData(t=t, x=x, u=u, setpoints=setpoints)


def baseline_gif(run: RunData, params: RobotParams, path: Path, options: AnimationOptions) -> int:
    """The same frames through a full redraw per frame and matplotlib's PillowWriter."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.animation import PillowWriter

    from brachiation_experiments.analysis import setpoint_states

    times = frame_times(run, options)
    theta = run.x[_at(run.t, times)][:, 0::2]
    torque = run.u[_at(run.t, times)]
    ghost = setpoint_states(times, run.setpoints)[:, 0::2]
    fig = plt.figure(figsize=(options.width / 80, options.height / 80), dpi=80)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.86))
    ax.set_xlim(-2.3, 2.3)
    ax.set_ylim(-0.16, 2.24)
    ax.set_aspect('equal')
    ax.set_axis_off()
    ax.plot([-4, 4], [2, 2], color='#555555', lw=3)
    links = [ax.plot([], [], lw=5)[0] for _ in range(3)]
    ghosts = [ax.plot([], [], lw=5, color='#999999', alpha=0.3)[0] for _ in range(3)]
    arcs = [ax.plot([], [], lw=3)[0] for _ in range(2)]
    clock = fig.text(0.98, 0.975, '', ha='right', va='top', family='monospace')
    label = fig.text(0.02, 0.915, '', va='top', fontsize=8)
    torques = fig.text(0.02, 0.03, '', family='monospace', fontsize=8)
    writer = PillowWriter(fps=100 / options.delay_cs)
    with writer.saving(fig, str(path), dpi=80):
        for k, t in enumerate(times):
            for lines, angles in ((links, theta[k]), (ghosts, ghost[k])):
                p = link_points(angles, params)
                for line, (i, j) in zip(lines, ((0, 1), (1, 2), (1, 3))):
                    line.set_data(p[[i, j], 0], p[[i, j], 1])
            p = link_points(theta[k], params)
            for arc, centre, value, limit in ((arcs[0], p[0], torque[k, 0], TORQUE_LIMITS[0]),
                                              (arcs[1], p[1], torque[k, 1], TORQUE_LIMITS[1])):
                sweep = np.linspace(0, -math.copysign(1.75 * math.pi * abs(value) / limit, value))
                arc.set_data(centre[0] + 0.3 * np.cos(sweep), centre[1] + 0.3 * np.sin(sweep))
            clock.set_text(f't = {t:6.2f} s')
            label.set_text('setpoint (ghost) θ = [' + ', '.join(f'{v:.3f}' for v in ghost[k]) + ']')
            torques.set_text(f'T1 = {torque[k, 0]:7.1f} N·m   T2 = {torque[k, 1]:7.1f} N·m')
            writer.grab_frame()
    plt.close(fig)
    return len(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='10 s run instead of 40 s')
    args = parser.parse_args()
    duration = 10.0 if args.quick else 40.0
    run, params, options = synthetic_run(duration), RobotParams(), AnimationOptions(title='bench')
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, render in (('ours', render_gif), ('baseline', baseline_gif)):
            path = Path(tmp) / f'{name}.gif'
            started = time.perf_counter()
            frames = render(run, params, path, options)
            wall = time.perf_counter() - started
            results[name] = {'wall_s': wall, 'frames': frames, 'ms_per_frame': 1e3 * wall / frames,
                             'size_mb': path.stat().st_size / 1e6}
            print(f'{name:>8}: {frames} frames in {wall:6.2f} s ({1e3 * wall / frames:5.1f} ms a '
                  f'frame), {path.stat().st_size / 1e6:.2f} MB')
    ratio = results['baseline']['wall_s'] / results['ours']['wall_s']
    print(f'baseline / ours: x{ratio:.2f} faster, for a {duration:g} s run')
    stored = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    stored['animation'] = {'run_s': duration, **results, 'speedup': ratio}
    RESULTS.write_text(json.dumps(stored, indent=2) + '\n')


if __name__ == '__main__':
    main()
