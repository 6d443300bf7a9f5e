r"""URDF robot description generated from :class:`~brachiation_model.params.RobotParams`.

Frames (REP 103, z up): the robot's plane is the x-z plane of the fixed frame ``world``
(:func:`~brachiation_model.kinematics.planar_to_world`). ``joint1`` (the grasping pivot) sits at
``(0, 0, H)``, ``H = l1 + l2``. Every link frame has its x axis along the link; every joint turns
about ``+y``, so its URDF angle is exactly the model's angle (``theta1`` from the horizontal,
``theta2``, ``theta3`` relative to link 1, positive downward). ``joint2`` and ``joint3`` are both at
the distal end of link 1, ``(l1, 0, 0)`` in ``link1``'s frame.

Links carry the model's mass ``m_i``, centre of mass at ``(l_i/2, 0, 0)`` and inertia: a slender
rod along x, ``iyy = izz = I_i`` (the planar inertia about the CoM), ``ixx = 0``. Joints are URDF
``continuous`` joints (revolute without position limits: the model has none) with
``<limit effort>`` = the actuator limit (joint 3, the passive joint: ``effort="0"``, and a
``<!-- passive -->`` comment) and ``<dynamics damping>`` = the viscous friction ``b_i``.
URDF requires a velocity limit; the model has none, so :data:`VELOCITY_LIMIT` is written.
Strings only (no XML library needed to write it); ROS-free.
"""
from __future__ import annotations


from .params import RobotParams

__all__ = ['ROBOT_NAME', 'VELOCITY_LIMIT', 'LINK_RADIUS', 'robot_urdf', 'link_lengths_from_urdf']

ROBOT_NAME = 'brachiation_robot'
VELOCITY_LIMIT = 100.0
"""[rad/s] written in every ``<limit velocity>``: URDF requires one, the model has none (the
fastest joint rate in the paper's runs is below 10 rad/s)."""
LINK_RADIUS = 0.025
"""[m] radius of the cylinders that draw the links (visual only; the model's links are lines)."""
_COLOURS = {'link1': (0.20, 0.40, 0.80), 'link2': (0.85, 0.35, 0.10), 'link3': (0.20, 0.60, 0.30)}


def _num(value: float) -> str:
    """Shortest text that reads back as exactly ``value`` (so a parser sees RobotParams' floats)."""
    return repr(float(value))


def _link(name: str, mass: float, length: float, inertia: float) -> str:
    r, g, b = _COLOURS[name]
    half = _num(length / 2.0)
    # Cylinders are along z: turn them onto the link's x axis (pitch pi/2).
    geometry = (f'      <origin xyz="{half} 0 0" rpy="0 1.5707963267948966 0"/>\n'
                f'      <geometry><cylinder radius="{_num(LINK_RADIUS)}" '
                f'length="{_num(length)}"/></geometry>\n')
    return (f'  <link name="{name}">\n'
            f'    <inertial>\n'
            f'      <origin xyz="{half} 0 0" rpy="0 0 0"/>\n'
            f'      <mass value="{_num(mass)}"/>\n'
            f'      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="{_num(inertia)}" iyz="0.0" '
            f'izz="{_num(inertia)}"/>\n'
            f'    </inertial>\n'
            f'    <visual>\n{geometry}'
            f'      <material name="{name}_colour"><color rgba="{r} {g} {b} 1.0"/></material>\n'
            f'    </visual>\n'
            f'    <collision>\n{geometry}    </collision>\n'
            f'  </link>\n')


def _joint(name: str, parent: str, child: str, xyz: tuple, effort: float, damping: float,
           comment: str) -> str:
    x, y, z = (_num(v) for v in xyz)
    return (f'  <!-- {comment} -->\n'
            f'  <joint name="{name}" type="continuous">\n'
            f'    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n'
            f'    <origin xyz="{x} {y} {z}" rpy="0 0 0"/>\n'
            f'    <axis xyz="0 1 0"/>\n'
            f'    <limit effort="{_num(effort)}" velocity="{_num(VELOCITY_LIMIT)}"/>\n'
            f'    <dynamics damping="{_num(damping)}" friction="0.0"/>\n'
            f'  </joint>\n')


def robot_urdf(params: RobotParams) -> str:
    """The URDF (XML text) of the robot with ``params``.

    Parameters
    ----------
    params : RobotParams
        Masses [kg], lengths [m], inertias about the CoM [kg m^2], friction [N m s] and the
        effort limits of joints 1 and 2 (``torque_limits`` [N m]; joint 3 is passive: 0).

    Returns
    -------
    str
        A complete URDF document; deterministic (same inputs, same bytes).
    """
    limits = params.torque_limits
    p = params
    height = p.l1 + p.l2
    return ''.join([
        '<?xml version="1.0"?>\n',
        '<!-- Generated from brachiation_model.RobotParams by brachiation_model.urdf.robot_urdf\n',
        '     (brachiation-urdf); do not edit by hand. Planar robot in the x-z plane of world. -->\n',
        f'<robot name="{ROBOT_NAME}">\n',
        '  <link name="world"/>\n',
        _link('link1', p.m1, p.l1, p.I1),
        _link('link2', p.m2, p.l2, p.I2),
        _link('link3', p.m3, p.l3, p.I3),
        _joint('joint1', 'world', 'link1', (0.0, 0.0, height), limits[0], p.b1,
               'actuated: the grasping gripper on the bar, theta1 from the horizontal'),
        _joint('joint2', 'link1', 'link2', (p.l1, 0.0, 0.0), limits[1], p.b2,
               'actuated: link 2 (free gripper at its tip), theta2 relative to link 1'),
        _joint('joint3', 'link1', 'link3', (p.l1, 0.0, 0.0), 0.0, p.b3,
               'passive: link 3, no actuator (effort 0), theta3 relative to link 1'),
        '</robot>\n',
    ])


def link_lengths_from_urdf(text: str) -> tuple:
    """``(l1, l2, l3)`` [m] of a URDF written by :func:`robot_urdf` (e.g. from a bag).

    ``l1`` is joint 2's offset on link 1, ``l2`` the pivot height minus ``l1``, ``l3`` link 3's
    cylinder length. Parsed with :mod:`xml.etree` (standard library: readers of a bag need no
    URDF package).

    Raises
    ------
    ValueError
        If the text is not XML or lacks ``joint1``, ``joint2`` or ``link3``'s cylinder.
    """
    import xml.etree.ElementTree as ElementTree

    try:
        root = ElementTree.fromstring(text)
        joints = {j.get('name'): j for j in root.iter('joint')}
        pivot_z = float(joints['joint1'].find('origin').get('xyz').split()[2])
        l1 = float(joints['joint2'].find('origin').get('xyz').split()[0])
        link3 = next(link for link in root.iter('link') if link.get('name') == 'link3')
        l3 = float(link3.find('visual/geometry/cylinder').get('length'))
    except (ElementTree.ParseError, KeyError, AttributeError, StopIteration, IndexError,
            TypeError, ValueError) as error:
        raise ValueError(f'not a URDF of brachiation_model.urdf.robot_urdf: {error!r}') from None
    return l1, pivot_z - l1, l3
