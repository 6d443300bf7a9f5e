"""The robot as ``visualization_msgs/MarkerArray`` for Foxglove / RViz (no rclpy, no node).

:func:`robot_markers` turns joint angles into markers in the fixed frame ``world`` (z up; the robot's
plane is world x-z, see :func:`brachiation_model.kinematics.planar_to_world`):

====  ===========  =============================================================================
id    type         what
====  ===========  =============================================================================
0     LINE_STRIP   the bar (cable) the robot hangs from, along x at the pivot's height
1     LINE_LIST    the three links: pivot-elbow (link 1), elbow-gripper (2), elbow-tail (3)
2     SPHERE_LIST  joints: pivot (joint 1) and elbow (joints 2 and 3)
3     SPHERE       the free gripper (tip of link 2)
4     LINE_STRIP   the free gripper's recent path, fading out with age (absent when empty)
====  ===========  =============================================================================

:class:`MarkerSampler` decides when the next array is due (every ``1/rate`` of simulated time in a
lockstep run, so that a recorded bag plays back at the true speed) and keeps the trail.
"""
from __future__ import annotations

import collections
import functools
import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from brachiation_common.publish_rate import RateGate
from brachiation_model import RobotParams
from brachiation_model.kinematics import free_gripper_position, link_points, planar_to_world

FRAME_ID = 'world'
NAMESPACE = 'brachiation'
BAR_ID, LINKS_ID, JOINTS_ID, GRIPPER_ID, TRAIL_ID = range(5)
LINK_WIDTH = 0.05      # [m] line width of the links
JOINT_DIAMETER = 0.09  # [m]
LINK_COLOURS = ((0.20, 0.40, 0.80), (0.85, 0.35, 0.10), (0.20, 0.60, 0.30))  # links 1, 2, 3


def _point(xyz) -> Point:
    return Point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def _colour(rgb, alpha: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=float(alpha))


@functools.lru_cache(maxsize=None)
def _colour_cached(rgb, alpha: float) -> ColorRGBA:
    # A ColorRGBA costs ~8 us to build (field checks): build each colour once and share it.
    return _colour(rgb, alpha)


@functools.lru_cache(maxsize=64)
def _trail_colours(n: int) -> tuple:
    return tuple(_colour(LINK_COLOURS[1], 0.8 * (k + 1) / n) for k in range(n))


def _marker(marker_id: int, kind: int, stamp: Time, scale: float) -> Marker:
    marker = Marker(id=marker_id, type=kind, action=Marker.ADD, ns=NAMESPACE)
    marker.header.frame_id = FRAME_ID
    marker.header.stamp = stamp
    marker.pose.orientation.w = 1.0
    marker.scale.x = marker.scale.y = marker.scale.z = float(scale)
    return marker


def robot_markers(theta, params: RobotParams, stamp: Time, trail=(),
                  trail_points=None) -> MarkerArray:
    """Markers of the robot at joint angles ``theta`` (see the module docstring for the ids).

    Parameters
    ----------
    theta : array_like, shape (3,)
        Joint angles ``[th1, th2, th3]`` [rad].
    params : RobotParams
        Link lengths [m] (the plant's).
    stamp : builtin_interfaces/Time
        Header stamp of every marker (simulated time in a lockstep run).
    trail : sequence of (x, y)
        Past free-gripper positions in the model plane [m], oldest first; drawn with an opacity
        that grows linearly from 0 (oldest) to 0.8 (newest).
    trail_points : sequence of geometry_msgs/Point, optional
        The same trail already in frame ``world`` (used instead of ``trail``): a sampler that
        keeps its trail converts each position once, not once per array (60 ``Point`` objects a
        marker array at the defaults, most of its cost).
    """
    pivot, elbow, gripper, tail = planar_to_world(link_points(theta, params))
    span = 1.5 * (params.l1 + params.l2)
    bar = _marker(BAR_ID, Marker.LINE_STRIP, stamp, 0.03)
    bar.points = [_point((-span, 0.0, pivot[2])), _point((span, 0.0, pivot[2]))]
    bar.color = _colour_cached((0.3, 0.3, 0.3), 1.0)

    links = _marker(LINKS_ID, Marker.LINE_LIST, stamp, LINK_WIDTH)
    links.points = [_point(p) for p in (pivot, elbow, elbow, gripper, elbow, tail)]
    links.colors = [_colour_cached(rgb, 1.0) for rgb in LINK_COLOURS for _ in range(2)]
    links.color = _colour_cached(LINK_COLOURS[0], 1.0)

    joints = _marker(JOINTS_ID, Marker.SPHERE_LIST, stamp, JOINT_DIAMETER)
    joints.points = [_point(pivot), _point(elbow)]
    joints.color = _colour_cached((0.1, 0.1, 0.1), 1.0)

    grip = _marker(GRIPPER_ID, Marker.SPHERE, stamp, 1.3 * JOINT_DIAMETER)
    grip.pose.position = _point(gripper)
    grip.color = _colour_cached(LINK_COLOURS[1], 1.0)

    markers = [bar, links, joints, grip]
    if trail_points is None:
        trail = list(trail)
        trail_points = [_point(p) for p in planar_to_world(np.asarray(trail, dtype=float))] \
            if trail else []
    else:
        trail_points = list(trail_points)
    if trail_points:
        path = _marker(TRAIL_ID, Marker.LINE_STRIP, stamp, 0.015)
        path.points = trail_points
        path.colors = list(_trail_colours(len(trail_points)))
        path.color = _colour_cached(LINK_COLOURS[1], 0.8)
        markers.append(path)
    return MarkerArray(markers=markers)


class MarkerSampler:
    """When to publish markers (every ``1/rate`` of a time base), and the gripper's trail.

    Parameters
    ----------
    params : RobotParams
        The plant's parameters (link lengths).
    rate : float
        Marker arrays per second of the time base [Hz], > 0.
    trail_duration : float
        Length of the free gripper's trail [s] of the time base, >= 0 (0: no trail).
    """

    def __init__(self, params: RobotParams, rate: float, trail_duration: float) -> None:
        if not rate > 0.0 or not math.isfinite(rate):
            raise ValueError(f'markers.rate must be a finite number > 0 Hz, got {rate!r}')
        if not trail_duration >= 0.0:
            raise ValueError(f'markers.trail_duration must be >= 0 s, got {trail_duration!r}')
        self.params = params
        self._gate = RateGate(rate)   # the grid k / rate of the time base
        self.period = self._gate.period
        self._trail = collections.deque(maxlen=max(int(round(trail_duration * rate)), 1))
        self._keep_trail = trail_duration > 0.0

    def due(self, t: float) -> bool:
        """True when a marker array is due at time ``t`` [s] (the first call always is)."""
        return self._gate.due(t)

    def advance(self, theta, t: float) -> None:
        """Take the sample due at ``t`` [s] without building it (nobody is listening).

        The gripper is added to the trail and the next sample is due at ``t + period``, so a
        viewer that connects later sees the same trail as one that listened all along.
        """
        if self._keep_trail:
            # Kept in frame world: each position becomes a Point once, not once per array.
            self._trail.append(_point(planar_to_world(free_gripper_position(theta, self.params))))
        self._gate.take(t)

    def sample(self, theta, t: float, stamp: Time) -> MarkerArray:
        """The marker array at ``t`` [s] (adds the gripper to the trail); next due ``t + period``."""
        self.advance(theta, t)
        return robot_markers(theta, self.params, stamp, trail_points=self._trail)

    def reset(self) -> None:
        """Forget the trail and publish at the next call (after a simulation reset)."""
        self._trail.clear()
        self._gate.reset()
