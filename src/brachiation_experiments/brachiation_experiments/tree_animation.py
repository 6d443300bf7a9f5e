"""Animation of a robot other than the paper's: N links drawn from the planar tree's kinematics.

:func:`brachiation_experiments.animation.render_gif` draws the paper's 3-link robot (its
torque arcs, gripper trail and texts are for two actuators); for any other ``model.robot`` it
calls :func:`render_tree_gif` here, which draws every link of the
:class:`~brachiation_model.planar_tree.PlanarTree` as one segment (:func:`link_segments`), the
setpoint pose as a faint ghost, the bar, the time and the actuators' torques.

Frame: the tree's planar ``(e1, e2)`` with ``e2`` down is drawn as ``(x, y) = (e1, -e2)``
(the pivot at the origin, the robot hanging below it).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from brachiation_experiments.analysis import RunData, setpoint_states
from brachiation_model import RobotParams

__all__ = ['link_segments', 'render_tree_gif']

COLOURS = ('#3366cc', '#d9591a', '#339955', '#8e44ad', '#c0392b', '#16a085', '#7f8c8d')


def _link_ends(tree) -> list:
    """Per link, the points fixed to it that may end its segment: ``(body, offset)`` of its
    children's joints and its sites, and always twice its CoM offset (used only when those all
    lie on its joint)."""
    ends = [[] for _ in range(tree.n)]
    for i in range(tree.n):
        parent = tree.parents[i]
        if parent >= 0:
            ends[parent].append((parent, tree.links[i].joint_position))
    for body, offset in tree.sites.values():
        if body >= 0:
            ends[body].append((body, offset))
    return [points + [(i, 2.0 * np.asarray(tree.links[i].com, dtype=float))]
            for i, points in enumerate(ends)]


def link_segments(theta, tree) -> np.ndarray:
    """The drawn segment of every link [m], shape ``(N, 2, 2)``: ``[joint, far end]`` in the
    drawing frame ``(e1, -e2)``.

    The far end of link ``i`` is, of the points fixed to it (its children's joints, its sites),
    the one farthest from its joint, or twice its CoM offset when all of them lie on the joint:
    a serial chain is drawn joint to joint and its last link to its tip; two coaxial links
    (RicMonk's tail and arm 2) each to their own far end.
    """
    q = np.asarray(theta, dtype=float)
    joints = tree.joint_positions(q)
    segments = np.empty((tree.n, 2, 2))
    for i, candidates in enumerate(_link_ends(tree)):
        points = np.array([tree.point_position(q, body, offset) for body, offset in candidates])
        reach = np.linalg.norm(points - joints[i], axis=1)
        far = points[-1] if np.max(reach[:-1], initial=0.0) < 1e-9 else points[np.argmax(
            reach[:-1])]
        segments[i] = (joints[i], far)
    segments[..., 1] *= -1.0
    return segments


def render_tree_gif(run: RunData, params: RobotParams, path: Path, options) -> int:
    """Write the animation of ``run`` of the robot ``params.robot`` to ``path`` (GIF, plus MP4
    with imageio-ffmpeg); return the number of frames. ``options``:
    :class:`~brachiation_experiments.animation.AnimationOptions` (window, speed, size, title)."""
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    from brachiation_experiments.animation import _at, frame_times, save_animation

    tree = params.tree
    times = frame_times(run, options)
    truth = run.x[_at(run.t, times)][:, 0::2]
    ghost = setpoint_states(times, run.setpoints)[:, 0::2]
    torque = run.u[_at(run.t, times)]
    reach = 1.1 * float(np.max(np.abs(link_segments(truth[0], tree)))) + 0.05
    dpi = 80
    fig = Figure(figsize=(options.width / dpi, options.height / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.86))
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-1.1 * reach, 0.15 * reach)
    ax.set_aspect('equal')
    ax.set_axis_off()
    ax.plot([-2 * reach, 2 * reach], [0.0, 0.0], color='#555555', lw=3)   # the bar
    fig.text(0.02, 0.975, options.title or params.robot, fontsize=9, va='top', weight='bold')
    ghosts = [ax.plot([], [], color='#999999', lw=5, alpha=0.3)[0] for _ in range(tree.n)]
    links = [ax.plot([], [], color=COLOURS[i % len(COLOURS)], lw=5, solid_capstyle='round')[0]
             for i in range(tree.n)]
    joints, = ax.plot([], [], 'o', color='#222222', ms=5)
    clock = fig.text(0.98, 0.975, '', fontsize=9, va='top', ha='right', family='monospace')
    torques = fig.text(0.02, 0.02, '', fontsize=8, family='monospace')
    names = [tree.joint_names[j] for j in tree.actuated]

    def frames():
        for k, t in enumerate(times):
            for lines, theta in ((links, truth[k]), (ghosts, ghost[k])):
                for line, (a, b) in zip(lines, link_segments(theta, tree)):
                    line.set_data([a[0], b[0]], [a[1], b[1]])
            points = link_segments(truth[k], tree)[:, 0]
            joints.set_data(points[:, 0], points[:, 1])
            clock.set_text(f't = {t:6.2f} s')
            torques.set_text('  '.join(f'{n} {v:+6.2f} N·m' for n, v in zip(names, torque[k])))
            canvas.draw()
            yield Image.fromarray(np.asarray(canvas.buffer_rgba())[:, :, :3].copy())

    save_animation(frames(), Path(path), options.delay_cs)
    return len(times)
