r"""A :class:`~brachiation_model.planar_tree.PlanarTree` from any planar URDF.

Reads ours (``config/brachiation.urdf``), AcroMonk's and RicMonk's (SolidWorks exports with
fixed joints, ``rpy`` origins, off-axis centres of mass and full inertia tensors). Standard library
XML only (no URDF package needed).

Reduction to the plane
----------------------
1. Every link's world pose at ``q = 0``: ``T_child = T_parent T_origin`` (URDF ``rpy`` =
   ``Rz(yaw) Ry(pitch) Rx(roll)``).
2. ``revolute`` / ``continuous`` joints are the degrees of freedom; ``fixed`` joints weld their
   child to the parent's body (links welded to the root are the base: bars, frames); any other
   joint type is refused.
3. Every joint axis (in the world at ``q = 0``) must be parallel to the first one, ``n``
   (``axis_sign = -1`` where it is ``-n``), and ``n`` must be horizontal (gravity ``-z``
   perpendicular to it): otherwise the robot is not planar and :class:`URDFError` is raised.
4. Planar basis ``e2 = -z`` (down), ``e1 = e2 x n``; a world point ``p`` maps to
   ``(p.e1, p.e2)``. Offsets along ``n`` do not enter planar dynamics and are dropped.
5. A body's mass is the sum over its welded links, its CoM their mass-weighted mean, its inertia
   about ``n`` through that CoM
   :math:`\sum_L n^T R_L I_L R_L^T n + m_L |(c_L - c)_\perp|^2` (products of inertia with ``n``
   only load the bearings: the angular velocity is always along ``n``).
6. Actuated joints: the ones named in ``<transmission>`` elements if the file has any, else those
   with ``<limit effort>`` > 0; ``<dynamics damping>`` is the viscous friction (default 0).
   Every URDF link becomes a site (its frame origin), e.g. grippers and bars.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import Mapping, Optional, Sequence, Union

import numpy as np

from .errors import ModelParameterError
from .planar_tree import PlanarLink, PlanarTree

__all__ = ['URDFError', 'tree_from_urdf', 'load_urdf']

_MOVABLE = ('revolute', 'continuous')
_PARALLEL_TOL = 1e-6   # |a x n| allowed between joint axes (SolidWorks writes pi as 3.14159...)


class URDFError(ModelParameterError):
    """The URDF cannot be read, or does not describe a planar tree of revolute joints."""


def _floats(text: Optional[str], default: Sequence[float]) -> np.ndarray:
    return np.array([float(v) for v in text.split()]) if text else np.array(default, float)


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    rz = np.array(((cy, -sy, 0.0), (sy, cy, 0.0), (0.0, 0.0, 1.0)))
    ry = np.array(((cp, 0.0, sp), (0.0, 1.0, 0.0), (-sp, 0.0, cp)))
    rx = np.array(((1.0, 0.0, 0.0), (0.0, cr, -sr), (0.0, sr, cr)))
    return rz @ ry @ rx


def _origin(element) -> tuple:
    """``(R, t)`` of an ``<origin>`` child (identity if absent)."""
    origin = element.find('origin') if element is not None else None
    if origin is None:
        return np.eye(3), np.zeros(3)
    return (_rpy(*_floats(origin.get('rpy'), (0, 0, 0))), _floats(origin.get('xyz'), (0, 0, 0)))


def _inertial(link) -> tuple:
    """``(mass, R, com, I)`` of a link's ``<inertial>`` in the link frame (zeros if absent)."""
    inertial = link.find('inertial') if link is not None else None
    if inertial is None:
        return 0.0, np.eye(3), np.zeros(3), np.zeros((3, 3))
    rot, com = _origin(inertial)
    mass_el = inertial.find('mass')
    mass = float(mass_el.get('value')) if mass_el is not None else 0.0
    el = inertial.find('inertia')
    get = (lambda key: float(el.get(key, 0.0))) if el is not None else (lambda key: 0.0)
    tensor = np.array(((get('ixx'), get('ixy'), get('ixz')), (get('ixy'), get('iyy'), get('iyz')),
                       (get('ixz'), get('iyz'), get('izz'))))
    return mass, rot, com, tensor


def _file_order(order, body_of, joints):
    """Renumber the bodies in the URDF's joint order, parents still first (stable topological)."""
    rank = {id(joint): k for k, joint in enumerate(joints)}
    pending = sorted(range(len(order)), key=lambda i: rank[id(order[i][0])])
    new_index = {-1: -1}
    while pending:
        i = next(i for i in pending if order[i][1] in new_index)
        new_index[i] = len(new_index) - 1
        pending.remove(i)
    renumbered = [None] * len(order)
    for i, (joint, parent, child) in enumerate(order):
        renumbered[new_index[i]] = (joint, new_index[parent], child)
    return renumbered, {name: new_index[b] for name, b in body_of.items()}


def tree_from_urdf(text: str, gravity: float = 9.81, actuated: Optional[Sequence[str]] = None,
                   damping: Optional[Mapping[str, float]] = None,
                   effort_limits: Optional[Mapping[str, float]] = None) -> PlanarTree:
    """Build the planar tree of a URDF document (see the module docstring for the reduction).

    Parameters
    ----------
    text : str
        URDF XML.
    gravity : float
        [m/s^2] along world ``-z`` (URDF has no gravity).
    actuated : sequence of str, optional
        Joint names that carry an actuator, overriding the transmissions / effort rule.
    damping, effort_limits : mapping joint name -> float, optional
        Override ``<dynamics damping>`` [N m s] / ``<limit effort>`` [N m] per joint (e.g. a
        robot's published friction identification or the torque limit its planner used).

    Raises
    ------
    URDFError
        On malformed XML, a cycle or a second root, a joint type other than revolute, continuous
        or fixed, non-parallel or vertical axes, or an unknown joint in the overrides.
    """
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise URDFError(f'URDF is not XML: {error}') from None
    links = {el.get('name'): el for el in root.findall('link')}
    joints = root.findall('joint')
    children = {}
    for joint in joints:
        parent, child = joint.find('parent'), joint.find('child')
        if parent is None or child is None:
            raise URDFError(f'joint {joint.get("name")!r} lacks <parent> or <child>')
        if joint.get('type') not in _MOVABLE + ('fixed',):
            raise URDFError(f'joint {joint.get("name")!r}: type {joint.get("type")!r} is not '
                            'planar-revolute (revolute, continuous or fixed)')
        children.setdefault(parent.get('link'), []).append(joint)
    child_links = {j.find('child').get('link') for j in joints}
    roots = ({j.find('parent').get('link') for j in joints} | set(links)) - child_links
    if len(roots) != 1:
        raise URDFError(f'URDF must have exactly one root link, found {sorted(roots)}')
    base = roots.pop()

    # World poses at q = 0 and the body (index of the nearest movable joint, -1: base) per link.
    pose = {base: (np.eye(3), np.zeros(3))}
    body_of = {base: -1}
    order = []                                    # movable joints, parents first
    stack = [base]
    while stack:
        name = stack.pop()
        rot, pos = pose[name]
        for joint in reversed(children.get(name, [])):
            child = joint.find('child').get('link')
            if child in pose:
                raise URDFError(f'link {child!r} is reached twice (the URDF has a cycle)')
            r_o, t_o = _origin(joint)
            pose[child] = (rot @ r_o, pos + rot @ t_o)
            if joint.get('type') in _MOVABLE:
                body_of[child] = len(order)
                order.append((joint, body_of[name], child))
            else:
                body_of[child] = body_of[name]
            stack.append(child)
    if not order:
        raise URDFError('URDF has no revolute or continuous joint')
    order, body_of = _file_order(order, body_of, joints)

    axes = []
    for joint, _parent, child in order:
        axis_el = joint.find('axis')
        axis = _floats(axis_el.get('xyz') if axis_el is not None else None, (1, 0, 0))
        world_axis = pose[child][0] @ axis
        axes.append(world_axis / np.linalg.norm(world_axis))
    normal = axes[0]
    if abs(normal[2]) > _PARALLEL_TOL:
        raise URDFError(f'joint axis {normal.tolist()} is not horizontal: gravity (-z) is not '
                        'in the plane of motion')
    signs = []
    for (joint, _parent, _child), axis in zip(order, axes):
        if np.linalg.norm(np.cross(axis, normal)) > _PARALLEL_TOL:
            raise URDFError(f'joint {joint.get("name")!r}: axis {axis.tolist()} is not parallel '
                            f'to {normal.tolist()}: not a planar robot')
        signs.append(1 if axis @ normal > 0.0 else -1)
    e2 = np.array((0.0, 0.0, -1.0))
    e1 = np.cross(e2, normal)
    e1 /= np.linalg.norm(e1)

    def planar(v):
        return (float(v @ e1), float(v @ e2))

    names = [j.get('name') for j, _p, _c in order]
    for label, override in (('actuated', actuated), ('damping', damping),
                            ('effort_limits', effort_limits)):
        unknown = set(override or ()) - set(names)
        if unknown:
            raise URDFError(f'{label}: unknown joint(s) {sorted(unknown)}; joints are {names}')
    if actuated is None:
        transmitted = {el.get('name') for t in root.findall('transmission')
                       for el in t.findall('joint')}
        actuated = transmitted if transmitted else {
            j.get('name') for j, _p, _c in order
            if j.find('limit') is not None and float(j.find('limit').get('effort', 0.0)) > 0.0}

    origin_of = [pose[child][1] for _j, _p, child in order]
    out = []
    for i, (joint, parent, child) in enumerate(order):
        members = [name for name, b in body_of.items() if b == i]
        masses, coms, inertias = [], [], []
        for name in members:
            mass, r_in, com, tensor = _inertial(links.get(name))
            rot, pos = pose[name]
            masses.append(mass)
            coms.append(pos + rot @ com)
            r_world = rot @ r_in
            inertias.append(float(normal @ r_world @ tensor @ r_world.T @ normal))
        total = float(sum(masses))
        com = (sum(m * c for m, c in zip(masses, coms)) / total if total > 0.0
               else origin_of[i].copy())
        inertia = sum(inertias) + sum(m * (((c - com) @ e1) ** 2 + ((c - com) @ e2) ** 2)
                                      for m, c in zip(masses, coms))
        anchor = origin_of[parent] if parent >= 0 else np.zeros(3)
        limit = joint.find('limit')
        effort = float(limit.get('effort', 'inf')) if limit is not None else float('inf')
        dyn = joint.find('dynamics')
        friction = float(dyn.get('damping', 0.0)) if dyn is not None else 0.0
        name = joint.get('name')
        out.append(PlanarLink(
            name=name, parent=parent, joint_position=planar(origin_of[i] - anchor),
            com=planar(com - origin_of[i]), mass=total, inertia=float(inertia),
            damping=float((damping or {}).get(name, friction)), actuated=name in actuated,
            effort_limit=float((effort_limits or {}).get(name, effort)), axis_sign=signs[i]))
    sites = {}
    for name, (_rot, pos) in pose.items():
        b = body_of[name]
        sites[name] = (b, planar(pos - origin_of[b]) if b >= 0 else planar(pos))
    return PlanarTree(out, gravity=gravity, sites=sites, name=root.get('name', 'urdf'))


def load_urdf(path: Union[str, Path], **options) -> PlanarTree:
    """:func:`tree_from_urdf` of the file at ``path`` (keyword options passed through)."""
    try:
        text = Path(path).read_text(encoding='utf-8')
    except OSError as error:
        raise URDFError(f'cannot read URDF {path}: {error}') from None
    return tree_from_urdf(text, **options)
