r"""A brachiation run read back from its bag: per-swing metrics and the stroboscopic picture.

The bag of a ladder scenario (``brachiation-run ladder_10``) holds everything the per-swing
metrics need; :func:`traverse_from_bag` rebuilds what the in-process traverse keeps
(:class:`~brachiation_experiments.traverse.TraverseResult`) and the metrics are computed by the
same function, :func:`~brachiation_experiments.traverse.swing_metrics`:

* a swing starts at the header stamp of each ``reference_trajectory`` message (the state
  machine's plan), its planned length is the last ``time_from_start``; it goes from the bar held
  then to the next one;
* a catch is a ``gripper_states`` sample whose ``catches`` count went up (``last_event_bar``,
  ``last_impact_loss``); the swing succeeded if the bar it went for was caught before the next
  swing started, failed with ``fall`` if ``gripper_states`` reported one, else ``missed the
  bar``;
* ``t, x, u``: ``ground_truth/joint_states`` (in the holding gripper's frame, as ``u``);
  ``theta_d``: the estimate's angles minus the controller's tracking error at the same stamp
  (``controller_status``), i.e. the target the controller had.

:func:`plot_traverse` draws the robot in world coordinates at the bars (a stroboscopic plot:
every ``every`` seconds, and at each catch) over the ladder; :func:`render_traverse_animation`
animates it like every run (GIF and MP4, the bars drawn, the frame of each sample from its holding
gripper and pivot).
"""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace
from typing import Optional

import numpy as np

from brachiation_common import topics
from brachiation_experiments.bagio import read_messages
from brachiation_experiments.traverse import TraverseResult, swing_metrics
from brachiation_model import RobotParams
from brachiation_model.hybrid import params_holding
from brachiation_model.kinematics import link_points

__all__ = ['traverse_from_bag', 'swing_summary', 'plot_traverse', 'render_traverse_animation']

_ns = 1_000_000_000


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * _ns + int(msg.header.stamp.nanosec)


def traverse_from_bag(bag_path: Path, bars: np.ndarray, params: RobotParams
                      ) -> Optional[TraverseResult]:
    """The :class:`TraverseResult` of a ladder run's bag (module docstring); None without any
    ``gripper_states`` (not a hybrid run)."""
    wanted = [topics.GROUND_TRUTH, topics.GRIPPER_STATES, topics.REFERENCE_TRAJECTORY,
              topics.STATE_ESTIMATE, topics.CONTROLLER_STATUS]
    truth, grippers, references, estimates, statuses = {}, {}, [], {}, {}
    for topic, _, msg in read_messages(bag_path, wanted):
        name = topic.lstrip('/')
        if name == topics.GROUND_TRUTH:
            truth[_stamp_ns(msg)] = msg
        elif name == topics.GRIPPER_STATES:
            grippers[_stamp_ns(msg)] = msg
        elif name == topics.REFERENCE_TRAJECTORY:
            references.append(msg)
        elif name == topics.STATE_ESTIMATE:
            estimates[_stamp_ns(msg)] = np.asarray(msg.position, dtype=float)
        elif name == topics.CONTROLLER_STATUS and len(msg.tracking_error) == 6:
            statuses[_stamp_ns(msg)] = np.asarray(msg.tracking_error, dtype=float)[0::2]
    if not grippers or not truth:
        return None
    stamps = np.array(sorted(truth))
    t = stamps * 1e-9
    x = np.array([np.r_[truth[s].position, truth[s].velocity][[0, 3, 1, 4, 2, 5]]
                  for s in stamps])
    u = np.array([np.asarray(truth[s].effort, dtype=float)[:2] for s in stamps])
    theta_d = np.array([estimates[s] - statuses[s] if s in estimates and s in statuses
                        else np.full(3, np.nan) for s in stamps])
    gripper_stamps = sorted(grippers)
    holding, pivots, events, catches = [], [], [], 0
    for s in gripper_stamps:
        msg = grippers[s]
        if msg.catches > catches:
            catches = msg.catches
            events.append(SimpleNamespace(kind='catch', time=s * 1e-9, bar=int(msg.last_event_bar),
                                          energy_lost_j=float(msg.last_impact_loss)))
    index = np.searchsorted(gripper_stamps, stamps, side='right') - 1
    for i in index:
        msg = grippers[gripper_stamps[max(i, 0)]]
        holding.append(msg.holding or 'A')
        pivots.append(tuple(float(v) for v in msg.pivot))
    fall_time = next((s * 1e-9 for s in gripper_stamps if grippers[s].fallen), None)
    records = []
    starts = sorted(_stamp_ns(m) for m in references)
    durations = {_stamp_ns(m): (m.points[-1].time_from_start.sec
                                + m.points[-1].time_from_start.nanosec * 1e-9)
                 for m in references if len(m.points)}
    for k, start in enumerate(starts):
        start_t = start * 1e-9
        end_t = starts[k + 1] * 1e-9 if k + 1 < len(starts) else math.inf
        held = grippers[gripper_stamps[max(np.searchsorted(gripper_stamps, start, 'right') - 1,
                                           0)]]
        from_bar = int(held.bar_a if held.holding == 'A' else held.bar_b)
        caught = next((e for e in events if start_t <= e.time < end_t
                       and e.bar == from_bar + 1), None)
        failure = ''
        if caught is None:
            failure = 'fall' if fall_time is not None and fall_time >= start_t else \
                'missed the bar'
        records.append(SimpleNamespace(
            index=k, from_bar=from_bar, to_bar=from_bar + 1, start_time=start_t,
            plan_duration=durations.get(start, math.nan),
            catch_time=None if caught is None else caught.time, success=caught is not None,
            failure=failure))
    result = TraverseResult(
        t=t, x=x, u=u, theta_d=theta_d, holding=holding, pivot=np.array(pivots),
        phase=[], bars=np.asarray(bars, dtype=float), swings=[], events=events,
        swings_completed=sum(1 for r in records if r.success),
        success=bool(records) and all(r.success for r in records)
        and len(records) == len(bars) - 1, wall_s=math.nan,
        total_weight=(params.m1 + params.m2 + params.m3) * params.g)
    result.swings = swing_metrics(result, records, events)
    return result


def swing_summary(result: TraverseResult) -> dict:
    """``swings``, ``swings_completed`` and the totals (as the in-process traverse reports)."""
    summary = result.summary()
    for key in ('wall_s', 'simulated_s'):
        summary.pop(key, None)
    return summary


def world_points(holding: str, pivot, theta, params: RobotParams) -> np.ndarray:
    """World points ``(pivot, elbow, free gripper, end of link 3)`` [m], shape (4, 2), of the
    angles ``theta`` in the frame of gripper ``holding`` hanging at ``pivot``
    (:func:`brachiation_model.kinematics.link_points`)."""
    return np.asarray(link_points(theta, params_holding(holding, params), pivot), dtype=float)


def robot_points(result: TraverseResult, params: RobotParams, i: int) -> np.ndarray:
    """World points ``(pivot, elbow, free gripper, end of link 3)`` of sample ``i`` [m], from its
    holding gripper's frame and pivot."""
    return world_points(result.holding[i], result.pivot[i], result.x[i, 0::2], params)


def _pyplot():
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def _ladder_axes(plt, result: TraverseResult, title: str):
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * np.ptp(result.bars[:, 0]) + 3.0), 4.2))
    ax.plot(result.bars[:, 0], result.bars[:, 1], 'o', color='black', markersize=7)
    ax.set_title(title)
    ax.set_aspect('equal')
    ax.set_xlim(result.bars[:, 0].min() - 1.2, result.bars[:, 0].max() + 1.2)
    ax.set_ylim(result.bars[:, 1].min() - 2.2, result.bars[:, 1].max() + 0.5)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.grid(alpha=0.3)
    return fig, ax


def plot_traverse(result: TraverseResult, params: RobotParams, path: Path, title: str = '',
                  every: float = 0.25) -> Path:
    """A stroboscopic plot of the traverse: the robot every ``every`` s and at each catch, in
    world coordinates, over the bars; links 1, 2 dark, the passive link 3 light."""
    plt = _pyplot()
    t = result.t
    picks = set(np.searchsorted(t, np.arange(t[0], t[-1], every)).tolist())
    picks |= {int(np.searchsorted(t, e.time)) for e in result.events}
    picks = sorted(i for i in picks if i < len(t))
    done = sum(1 for s in result.swings if s['success'])
    fig, ax = _ladder_axes(plt, result, title or
                           f'traverse: {done} of {len(result.bars) - 1} swings')
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(picks)))
    for colour, i in zip(colours, picks):
        pivot, elbow, tip, tail = robot_points(result, params, i)
        ax.plot(*np.array((pivot, elbow, tip)).T, '-', color=colour, linewidth=1.6, alpha=0.8)
        ax.plot(*np.array((elbow, tail)).T, '-', color=colour, linewidth=1.0, alpha=0.45)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def render_traverse_animation(result: TraverseResult, params: RobotParams, path: Path,
                              title: str = '', torque_limits=None) -> int:
    """The animation of the traverse, drawn like every run's
    (:mod:`brachiation_experiments.animation`: links to scale in their colours, the controller's
    target pose as a ghost, the free gripper's trail, torques as arc arrows with their readout)
    over the ladder of bars, in real time; GIF at ``path`` and the MP4 beside it. Returns the
    number of frames."""
    from brachiation_experiments.animation import (TRAIL_SECONDS, AnimationOptions, SceneView,
                                                   _Scene, fitted_title, save_animation)
    from brachiation_model import TORQUE_LIMITS

    width, height = 960, 320
    options = AnimationOptions(width=width, height=height, title=fitted_title(title, width))
    bars = np.asarray(result.bars, dtype=float)
    view = SceneView((bars[:, 0].min() - 1.2, bars[:, 0].max() + 1.2),
                     (bars[:, 1].min() - 2.2, bars[:, 1].max() + 0.5), bars=bars)
    scene = _Scene(params, TORQUE_LIMITS if torque_limits is None else torque_limits, options,
                   view)
    step = options.delay_cs / 100.0
    times = result.t[0] + step * np.arange(int(math.floor((result.t[-1] - result.t[0]) / step
                                                          + 1e-9)) + 1)
    rows = np.clip(np.searchsorted(result.t, times + 1e-9, side='right') - 1, 0, len(result.t) - 1)
    points = np.array([robot_points(result, params, i) for i in range(len(result.t))])
    catch_times = np.array([e.time for e in result.events if e.kind == 'catch'])
    swings = len(bars) - 1

    def frames():
        for t, i in zip(times, rows):
            recent = np.nonzero((result.t >= t - TRAIL_SECONDS) & (result.t <= t + 1e-9))[0]
            trail = points[recent[::max(1, len(recent) // 60)], 2]
            target = result.theta_d[i]
            ghost = (world_points(result.holding[i], result.pivot[i], target, params)
                     if np.all(np.isfinite(target)) else None)
            bar = int(np.argmin(np.linalg.norm(bars - result.pivot[i], axis=1)))
            caught = int(np.sum(catch_times <= t + 1e-9))
            caption = (f'holding bar {bar} (gripper {result.holding[i]}), {caught} of {swings} '
                       'swings caught; target (ghost) θ = ['
                       + (', '.join(f'{v:.2f}' for v in target) if ghost is not None else '-')
                       + '] rad')
            yield scene.draw(t, points[i], ghost, None, result.u[i], trail, caption)

    save_animation(frames(), Path(path), options.delay_cs)
    return len(times)
