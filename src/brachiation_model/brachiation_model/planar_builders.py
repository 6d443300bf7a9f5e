"""Planar trees built from parameters: the paper's robot and serial chains of uniform rods."""
from __future__ import annotations

from typing import Optional, Sequence

from .errors import ModelParameterError
from .params import RobotParams
from .planar_tree import PlanarLink, PlanarTree

__all__ = ['paper_tree', 'serial_chain']


def paper_tree(params: RobotParams = RobotParams()) -> PlanarTree:
    """The paper's 3-link tree (:mod:`brachiation_model.dynamics`) as a :class:`PlanarTree`.

    Joint 1 at the pivot ``(0, -H)`` (``H = l1 + l2`` above the planar origin, the paper's
    potential-energy reference), joints 2 (actuated) and 3 (passive) at the distal end of link 1;
    CoMs at half length. Sites: ``pivot``, ``elbow``, ``gripper`` (tip of link 2), ``tail``.
    """
    p = params
    height = p.l1 + p.l2
    links = (
        PlanarLink('joint1', -1, (0.0, -height), (0.5 * p.l1, 0.0), p.m1, p.I1, p.b1,
                   True, p.torque_limits[0]),
        PlanarLink('joint2', 0, (p.l1, 0.0), (0.5 * p.l2, 0.0), p.m2, p.I2, p.b2,
                   True, p.torque_limits[1]),
        PlanarLink('joint3', 0, (p.l1, 0.0), (0.5 * p.l3, 0.0), p.m3, p.I3, p.b3, False, 0.0),
    )
    sites = {'pivot': (-1, (0.0, -height)), 'elbow': (0, (p.l1, 0.0)),
             'gripper': (1, (p.l2, 0.0)), 'tail': (2, (p.l3, 0.0))}
    return PlanarTree(links, gravity=p.g, sites=sites, name='paper')


def serial_chain(lengths: Sequence[float], masses: Sequence[float],
                 damping: Sequence[float], actuated: Sequence[bool],
                 effort_limits: Optional[Sequence[float]] = None, gravity: float = 9.81,
                 inertias: Optional[Sequence[float]] = None, name: str = 'chain') -> PlanarTree:
    """A serial chain of uniform rods (``I = m l^2 / 12`` unless given) hanging from the origin.

    Joint ``i`` at the tip of link ``i - 1``; sites ``tip`` (end of the last link) and
    ``pivot``. ``effort_limits`` (one per joint, passive ones ignored) default to ``inf``.
    """
    n = len(lengths)
    if not (len(masses) == len(damping) == len(actuated) == n):
        raise ModelParameterError('lengths, masses, damping and actuated need one entry per link')
    limits = effort_limits if effort_limits is not None else [float('inf')] * n
    inertias = inertias if inertias is not None else [m * l * l / 12.0
                                                      for m, l in zip(masses, lengths)]
    links = tuple(PlanarLink(f'joint{i + 1}', i - 1, (0.0, 0.0) if i == 0
                             else (float(lengths[i - 1]), 0.0),
                             (0.5 * float(lengths[i]), 0.0), float(masses[i]), float(inertias[i]),
                             float(damping[i]), bool(actuated[i]), float(limits[i]))
                  for i in range(n))
    sites = {'pivot': (-1, (0.0, 0.0)), 'tip': (n - 1, (float(lengths[-1]), 0.0))}
    return PlanarTree(links, gravity=gravity, sites=sites, name=name)
