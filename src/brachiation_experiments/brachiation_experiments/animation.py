"""Animations of a run: the robot drawn to scale from the forward kinematics, as an animated GIF.

Every frame shows the three links (:func:`brachiation_model.kinematics.link_points`), the bar the
robot hangs from, the active setpoint pose as a faint ghost, the free gripper's recent path, the
torques as arc arrows around joints 1 and 2 (sweep proportional to ``|T_i| / limit_i``, clockwise
for a positive torque, which drives its angle up, i.e. downward), the time and the active
setpoint. The estimate can be drawn dashed over the ground truth, or alone.

GIF frame delays are whole hundredths of a second, so the delay is ``round(100 / fps)`` cs and the
frames are taken every ``speed x delay`` seconds of the run: the GIF plays at exactly ``speed`` times
real time (the default 12.5 frames/s: 80 ms per frame). They are rendered with matplotlib (Agg) and reduced to one shared
64-colour palette (no dithering), which keeps a 40 s run (501 frames) near 1 MB; Pillow (matplotlib's own image dependency) writes the GIF.

``brachiation-animate BAG [--out FILE] [--start T] [--end T] [--speed X] [--estimate]`` does the
same from any recorded bag (the GIF, and the MP4 of the same frames beside it); ``brachiation-run``
writes ``animation.gif`` and ``animation.mp4`` beside its plots. A brachiation traverse is drawn
the same way over its ladder of bars
(:func:`brachiation_experiments.traverse_analysis.render_traverse_animation`).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from brachiation_experiments.analysis import RunData, setpoint_states
from brachiation_model import RobotParams
from brachiation_model.kinematics import link_points

LINK_COLOURS = ('#3366cc', '#d9591a', '#339955')   # links 1, 2, 3 (as the markers)
PALETTE_COLOURS = 64
TRAIL_SECONDS = 1.5
TORQUE_ARC_RADII = (0.3, 0.22)     # [m] of the arc arrows around joints 1 and 2
FULL_SCALE_SWEEP = 1.75 * math.pi  # [rad] arc of a torque at its limit (the faint circle)


class AnimationError(ValueError):
    """Options that leave nothing to draw (empty time window, no estimate); names the option."""


@dataclass(frozen=True)
class AnimationOptions:
    """What to draw and how fast to play it.

    Attributes
    ----------
    start, end : float or None
        Time window [s] of the run (None: from its start / to its end).
    speed : float
        Playback speed, > 0 (1: real time).
    fps : float
        Frames per second of the GIF, in [1, 50] (rounded to a delay of whole 1/100 s).
    estimate : str
        ``'off'`` (ground truth), ``'overlay'`` (estimate dashed over the truth) or ``'only'``.
    width, height : int
        Frame size [px].
    title : str
        Shown above the robot.
    """

    start: float | None = None
    end: float | None = None
    speed: float = 1.0
    fps: float = 12.5
    estimate: str = 'off'
    width: int = 480
    height: int = 360
    title: str = ''

    @property
    def delay_cs(self) -> int:
        """Display time of a frame [1/100 s]."""
        return int(round(100.0 / self.fps))

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise AnimationError(f'--speed must be > 0, got {self.speed}')
        if not (1 <= self.fps <= 50):
            raise AnimationError(f'--fps must be in [1, 50] (GIF frame delays are whole 1/100 s), '
                                 f'got {self.fps}')
        if self.estimate not in ('off', 'overlay', 'only'):
            raise AnimationError(f"estimate must be 'off', 'overlay' or 'only', got "
                                 f'{self.estimate!r}')


def frame_times(run: RunData, options: AnimationOptions) -> np.ndarray:
    """Times [s] of the run shown by the frames: every ``speed x delay`` s in the window."""
    start = run.t[0] if options.start is None else max(options.start, run.t[0])
    end = run.t[-1] if options.end is None else min(options.end, run.t[-1])
    if end < start:
        raise AnimationError(f'empty time window: --start {options.start} / --end {options.end} '
                             f'lie outside the run ({run.t[0]:g} to {run.t[-1]:g} s)')
    step = options.speed * options.delay_cs / 100.0
    return start + step * np.arange(int(math.floor((end - start) / step + 1e-9)) + 1)


def _at(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the last sample at or before each of ``t`` (exact states, no interpolation)."""
    return np.clip(np.searchsorted(times, t + 1e-9, side='right') - 1, 0, len(times) - 1)


def _arc(centre, radius: float, start: float, sweep: float):
    """Points of an arc from angle ``start`` turning by ``sweep`` [rad], and its arrowhead."""
    angles = start + np.linspace(0.0, sweep, 24)
    points = np.column_stack((centre[0] + radius * np.cos(angles),
                              centre[1] + radius * np.sin(angles)))
    end = points[-1]
    tangent = np.sign(sweep or 1.0) * np.array((-math.sin(angles[-1]), math.cos(angles[-1])))
    normal = np.array((math.cos(angles[-1]), math.sin(angles[-1])))
    size = 0.09
    head = np.array((end + size * tangent, end - 0.5 * size * tangent + 0.5 * size * normal,
                     end - 0.5 * size * tangent - 0.5 * size * normal))
    return points, head


@dataclass(frozen=True)
class SceneView:
    """The part of the plane a scene shows [m], and the bars: ``bars`` None draws one horizontal
    cable at ``bar_height`` (the robot hanging from one bar); an (n, 2) array draws those bars as
    dots (a ladder)."""

    xlim: tuple
    ylim: tuple
    bar_height: float = 0.0
    bars: Optional[np.ndarray] = None

    @classmethod
    def hanging(cls, params: RobotParams) -> 'SceneView':
        """The robot under its one bar, as :func:`brachiation_model.kinematics.link_points`
        places it (pivot at height l1 + l2)."""
        reach = params.l1 + max(params.l2, params.l3)
        height = params.l1 + params.l2
        return cls((-1.15 * reach, 1.15 * reach), (height - 1.08 * reach, height + 0.12 * reach),
                   bar_height=height)


class _Scene:
    """The matplotlib artists of one frame, updated in place frame after frame.

    The static part (bar, scale, title) is drawn once and restored for every frame (blitting);
    the changing texts are drawn by Pillow with matplotlib's own DejaVu fonts, because
    matplotlib's text layout takes most of a full redraw (about 45 ms of 60 ms per frame here).
    Poses are given as world points ``(pivot, elbow, free gripper, end of link 3)`` [m].
    """

    def __init__(self, params: RobotParams, torque_limits, options: AnimationOptions,
                 view: Optional[SceneView] = None) -> None:
        import matplotlib

        matplotlib.use('Agg')
        from matplotlib.figure import Figure
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.patches import Polygon

        view = view or SceneView.hanging(params)
        self.params = params
        self.limits = tuple(float(v) for v in torque_limits)
        dpi = 80
        self.fig = Figure(figsize=(options.width / dpi, options.height / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.add_axes((0.02, 0.02, 0.96, 0.86))
        ax.set_xlim(*view.xlim)
        ax.set_ylim(*view.ylim)
        ax.set_aspect('equal')
        ax.set_axis_off()
        span = view.xlim[1] - view.xlim[0]
        if view.bars is None:
            ax.plot([view.xlim[0] - span, view.xlim[1] + span], [view.bar_height] * 2,
                    color='#555555', lw=3, solid_capstyle='butt')   # the bar (cable)
        else:
            ax.plot(view.bars[:, 0], view.bars[:, 1], 'o', color='#555555', ms=7)
        scale_x = view.xlim[1] - 0.05 * span - 0.5
        scale_y = view.ylim[0] + 0.03 * (view.ylim[1] - view.ylim[0])
        ax.plot([scale_x, scale_x + 0.5], [scale_y, scale_y], color='k', lw=1.5)
        ax.text(scale_x + 0.25, scale_y + 0.04, '0.5 m', ha='center', va='bottom', fontsize=7)
        self.ghost = [ax.plot([], [], color='#999999', lw=5, alpha=0.3, solid_capstyle='round')[0]
                      for _ in range(3)]
        self.trail, = ax.plot([], [], color=LINK_COLOURS[1], lw=1, alpha=0.5)
        self.links = [ax.plot([], [], color=c, lw=5, solid_capstyle='round')[0]
                      for c in LINK_COLOURS]
        self.joints, = ax.plot([], [], 'o', color='#222222', ms=6)
        self.gripper, = ax.plot([], [], 'o', color=LINK_COLOURS[1], ms=8)
        self.estimate = [ax.plot([], [], color='k', lw=1.2, ls='--')[0] for _ in range(3)]
        self.gauges = [ax.plot([], [], color=c, lw=1, alpha=0.25)[0] for c in LINK_COLOURS[:2]]
        self.arcs = [ax.plot([], [], color=c, lw=3)[0] for c in LINK_COLOURS[:2]]
        self.heads = [ax.add_patch(Polygon(np.zeros((3, 2)), closed=True, color=c))
                      for c in LINK_COLOURS[:2]]
        self.fig.text(0.02, 0.975, options.title, fontsize=9, va='top', weight='bold')
        self.ax = ax
        self.dynamic = [*self.ghost, self.trail, *self.links, self.joints, self.gripper,
                        *self.estimate, *self.gauges, *self.arcs, *self.heads]
        for artist in self.dynamic:
            artist.set_animated(True)   # left out of the full draw: drawn per frame
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.size = (options.width, options.height)
        from matplotlib import font_manager
        from PIL import ImageFont

        self.font = ImageFont.truetype(font_manager.findfont('DejaVu Sans'), 11)
        self.mono = ImageFont.truetype(font_manager.findfont('DejaVu Sans Mono'), 11)
        self.speed = options.speed
        self.legend = {'off': '', 'overlay': 'dashed: the state estimate',
                       'only': 'solid: the state estimate, dashed: the ground truth'
                       }[options.estimate]

    @staticmethod
    def _draw_pose(lines, points) -> None:
        if points is None or not np.all(np.isfinite(points)):
            for line in lines:
                line.set_data([], [])
            return
        pivot, elbow, gripper, tail = points
        for line, (a, b) in zip(lines, ((pivot, elbow), (elbow, gripper), (elbow, tail))):
            line.set_data([a[0], b[0]], [a[1], b[1]])

    def draw(self, t: float, points, ghost_points, estimate_points, torque, trail,
             caption: str):
        """Render one frame; return it as an RGB ``PIL.Image`` of the options' size.

        ``points``, ``ghost_points``, ``estimate_points``: (4, 2) world points of the pose shown,
        the target pose (faint) and the dashed pose (None: none); ``torque``: [T1, T2] [N·m] at
        the pivot and the elbow; ``trail``: (k, 2) recent free-gripper positions; ``caption``:
        the line under the title (the target).
        """
        from PIL import Image, ImageDraw

        self._draw_pose(self.links, points)
        self._draw_pose(self.ghost, ghost_points)
        self._draw_pose(self.estimate, estimate_points)
        self.joints.set_data(points[:2, 0], points[:2, 1])
        self.gripper.set_data([points[2, 0]], [points[2, 1]])
        self.trail.set_data(trail[:, 0], trail[:, 1])
        for k, (centre, tip, radius) in enumerate((
                (points[0], points[1], TORQUE_ARC_RADII[0]),
                (points[1], points[2], TORQUE_ARC_RADII[1]))):
            link_angle = math.atan2(tip[1] - centre[1], tip[0] - centre[0])
            fraction = min(abs(torque[k]) / self.limits[k], 1.0)
            # positive torque drives its angle up: clockwise in this x-right / y-up view
            sweep = -math.copysign(fraction * FULL_SCALE_SWEEP, torque[k])
            arc, head = _arc(centre, radius, link_angle, sweep)
            track, _ = _arc(centre, radius, link_angle, FULL_SCALE_SWEEP)   # 100 % of the limit
            self.gauges[k].set_data(track[:, 0], track[:, 1])
            self.arcs[k].set_data(arc[:, 0], arc[:, 1])
            self.heads[k].set_xy(head)
            self.heads[k].set_visible(fraction > 0.01)
        self.canvas.restore_region(self.background)
        for artist in self.dynamic:
            self.ax.draw_artist(artist)
        image = Image.fromarray(np.asarray(self.canvas.buffer_rgba())[:, :, :3])
        pen = ImageDraw.Draw(image)
        width, height = self.size
        clock = f't = {t:6.2f} s' + (f'  (x{self.speed:g})' if self.speed != 1 else '')
        pen.text((width - 8, 8), clock, font=self.mono, fill=(0, 0, 0), anchor='ra')
        pen.text((8, 28), caption, font=self.font, fill=(85, 85, 85))
        if self.legend:
            pen.text((8, 44), self.legend, font=self.font, fill=(0, 0, 0))
        for row, (name, value, limit, colour) in enumerate((
                ('T1', torque[0], self.limits[0], LINK_COLOURS[0]),
                ('T2', torque[1], self.limits[1], LINK_COLOURS[1]))):
            pen.text((8, height - 36 + 16 * row),
                     f'{name} = {value:7.1f} N·m ({100 * abs(value) / limit:3.0f} % of {limit:g})',
                     font=self.mono, fill=colour)
        return image


def setpoint_caption(theta) -> str:
    """The line under the title: the active setpoint (drawn as the ghost)."""
    return 'setpoint (ghost) θ = [' + ', '.join(f'{v:.3f}' for v in theta) + '] rad'


def fitted_title(text: str, width_px: int, font_px: float = 12.0) -> str:
    """``text`` shortened at a word boundary (with "…") to fit ``width_px`` in the title font
    (9 pt bold at 80 dpi: about 0.62 em a character)."""
    limit = max(10, int(width_px / (0.62 * font_px)))
    if len(text) <= limit:
        return text
    cut = text[:limit - 1].rsplit(' ', 1)[0].rstrip(' ,;:(')
    return cut + '…'


def render_gif(run: RunData, params: RobotParams, path: Path,
               options: AnimationOptions = AnimationOptions()) -> int:
    """Write the animation of ``run`` to ``path`` (GIF); return the number of frames.

    Parameters
    ----------
    run : RunData
        Ground truth (angles, applied torque), setpoints and optionally the estimate.
    params : RobotParams
        The plant's parameters (link lengths [m]).
    path : Path
        Output file (``.gif``).
    options : AnimationOptions
        Window, speed, frame rate, estimate drawing.

    Raises
    ------
    AnimationError
        Empty time window, or an estimate was asked for and the run has none.

    The MP4 is written beside the GIF (:func:`save_animation`). A robot other than the paper's
    is drawn by :func:`brachiation_experiments.tree_animation.render_tree_gif` (N links).
    """
    if params.robot != 'paper':       # another robot: its N links (tree_animation)
        from brachiation_experiments.tree_animation import render_tree_gif
        return render_tree_gif(run, params, path, options)
    if options.estimate != 'off' and (run.t_est is None or not len(run.t_est)):
        raise AnimationError('--estimate: the run has no state_estimate messages to draw')
    times = frame_times(run, options)
    truth = run.x[_at(run.t, times)][:, 0::2]
    torque = run.u[_at(run.t, times)]
    ghost = setpoint_states(times, run.setpoints)[:, 0::2]
    estimate = run.x_est[_at(run.t_est, times)][:, 0::2] if options.estimate != 'off' else None
    shown = estimate if options.estimate == 'only' else truth
    dashed = truth if options.estimate == 'only' else estimate
    gripper = link_points(run.x[:, 0::2], params)[:, 2]
    scene = _Scene(params, run.torque_limits, options)

    def frames():
        for k, t in enumerate(times):
            recent = (run.t >= t - TRAIL_SECONDS) & (run.t <= t + 1e-9)
            trail = gripper[recent][::max(1, int(recent.sum() // 60))]
            yield scene.draw(t, link_points(shown[k], params), link_points(ghost[k], params),
                             None if dashed is None else link_points(dashed[k], params),
                             torque[k], trail, setpoint_caption(ghost[k]))

    save_animation(frames(), Path(path), options.delay_cs)
    return len(times)


def save_animation(frames, path: Path, delay_cs: int) -> list[Path]:
    """Write the RGB ``frames`` (any iterable) as the GIF ``path`` (one shared 64-colour palette, no dithering: small
    files, no colour flicker; ``delay_cs`` hundredths of a second a frame) and, with
    imageio-ffmpeg, the MP4 beside it (same name, ``.mp4``); return the files written."""
    from PIL import Image

    indexed, palette = [], None
    for frame in frames:   # an iterable: only the small indexed frames are kept
        if palette is None:
            palette = frame.quantize(colors=PALETTE_COLOURS, method=Image.Quantize.MEDIANCUT)
        indexed.append(frame.quantize(palette=palette, dither=Image.Dither.NONE))
    indexed[0].save(path, save_all=True, append_images=indexed[1:], duration=10 * delay_cs,
                    loop=0)
    mp4 = write_mp4(indexed, Path(path).with_suffix('.mp4'), 100.0 / delay_cs)
    return [Path(path)] + ([mp4] if mp4 is not None else [])


def write_mp4(frames, path: Path, fps: float) -> Optional[Path]:
    """Also write the frames as an H.264 MP4 when imageio-ffmpeg is installed (pinned in
    requirements.txt; its wheel carries ffmpeg); return the path, or None without it."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    writer = imageio_ffmpeg.write_frames(str(path), frames[0].size, fps=fps, codec='libx264',
                                         pix_fmt_in='rgb24', macro_block_size=8,
                                         ffmpeg_log_level='error')
    writer.send(None)   # start ffmpeg
    for frame in frames:
        writer.send(frame.convert('RGB').tobytes())
    writer.close()
    return path


def plant_params_from_bag(bag_path: Path) -> tuple[RobotParams, str]:
    """The link lengths from the bag's ``robot_description`` (else the defaults), and whence."""
    from brachiation_experiments.bagio import BagError, read_messages
    from brachiation_model.urdf import link_lengths_from_urdf

    try:
        for _, _, msg in read_messages(bag_path, ['robot_description']):
            l1, l2, l3 = link_lengths_from_urdf(msg.data)
            return RobotParams(l1=l1, l2=l2, l3=l3), 'robot_description'
    except (BagError, ValueError):
        pass
    return RobotParams(), 'default RobotParams (no robot_description in the bag)'


def _title(bag_path: Path) -> str:
    """The scenario name from ``scenario.json`` beside a run's bag, else the run directory's name."""
    import json

    run_dir = Path(bag_path).resolve().parent
    try:
        return str(json.loads((run_dir / 'scenario.json').read_text())['scenario'])
    except (OSError, ValueError, KeyError, TypeError):
        return run_dir.name


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``brachiation-animate``; exit 0, or 2 with a message naming the problem."""
    from brachiation_common.cli import command_parser

    parser = command_parser('brachiation-animate', __doc__, [
        ('brachiation-animate out/demo/bag', 'writes out/demo/animation.gif'),
        ('brachiation-animate out/demo/bag --out step.gif --start 18 --end 26 --speed 0.5',
         'the step, slowed down'),
        ('brachiation-animate out/demo/bag --estimate', 'the estimate dashed over the truth')])
    parser.add_argument('bag', type=Path, help='rosbag2 bag directory (MCAP or sqlite3), or the '
                        'run directory that holds it as bag/')
    parser.add_argument('--out', type=Path,
                        help='GIF to write (default: animation.gif beside the bag directory); '
                        'the MP4 of the same frames is written beside it (same name, .mp4)')
    parser.add_argument('--start', type=float, help='first time shown [s] (default: run start)')
    parser.add_argument('--end', type=float, help='last time shown [s] (default: run end)')
    parser.add_argument('--speed', type=float, default=1.0,
                        help='playback speed, 1 = real time (default: 1)')
    parser.add_argument('--fps', type=float, default=AnimationOptions.fps,
                        help=f'frames per second (default: {AnimationOptions.fps:g})')
    show = parser.add_mutually_exclusive_group()
    show.add_argument('--estimate', action='store_true',
                      help='draw the state estimate dashed over the ground truth')
    show.add_argument('--estimate-only', action='store_true',
                      help='draw the estimate (the truth dashed)')
    args = parser.parse_args(argv)
    from brachiation_experiments.bag_analysis import run_data_from_bag
    from brachiation_experiments.bagio import BagError, bag_directory

    try:
        args.bag = bag_directory(args.bag)
    except BagError as error:
        print(f'brachiation-animate: {error}', file=sys.stderr)
        return 2
    out = args.out or args.bag.resolve().parent / 'animation.gif'
    try:
        options = AnimationOptions(
            start=args.start, end=args.end, speed=args.speed, fps=args.fps,
            estimate='overlay' if args.estimate else ('only' if args.estimate_only else 'off'),
            title=_title(args.bag))
        run = run_data_from_bag(args.bag)
        params, source = plant_params_from_bag(args.bag)
        frames = render_gif(run, params, out, options)
    except BagError as error:
        print(f'brachiation-animate: {error} (give the bag directory, the one with '
              'metadata.yaml)', file=sys.stderr)
        return 2
    except AnimationError as error:
        print(f'brachiation-animate: {error}', file=sys.stderr)
        return 2
    except OSError as error:
        print(f'brachiation-animate: cannot write {out}: {error.strerror}; check --out',
              file=sys.stderr)
        return 2
    mp4 = out.with_suffix('.mp4')
    also = f' and {mp4} ({mp4.stat().st_size / 1e6:.2f} MB)' if mp4.is_file() else ''
    print(f'wrote {out} ({frames} frames, {out.stat().st_size / 1e6:.2f} MB){also}; lengths from '
          f'{source}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
