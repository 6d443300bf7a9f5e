"""The hybrid plant's contacts as data: who holds which bar, and the discrete events.

:class:`~brachiation_sim.simulator.Simulator` reports its contact status in these types
(:attr:`Simulator.status`, :attr:`Simulator.events`, :meth:`Simulator.hybrid_state`); the
mechanics of a catch, a hand-over and double support are :mod:`brachiation_model.hybrid`'s.

ROS-free: the standard library and :mod:`brachiation_model` only.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple, Optional

from brachiation_model import hybrid

__all__ = ['GripError', 'HybridEvent', 'HybridState', 'HybridStatus']


class GripError(ValueError):
    """A grip command the plant cannot take (no bars configured, or an unknown gripper)."""


class HybridStatus(str, enum.Enum):
    """Contact status of the (hybrid) plant."""

    HANGING = 'hanging'                # one gripper holds (always, without bars)
    DOUBLE_SUPPORT = 'double_support'  # both hold: links 1, 2 fixed, link 3 swings
    FALL = 'fall'                      # no gripper holds: the robot fell, the plant is frozen


@dataclass(frozen=True)
class HybridEvent:
    """One discrete event of the hybrid plant.

    Attributes
    ----------
    kind : str
        ``'catch'`` (a gripper closed on a bar: impact), ``'release'`` (a holding gripper opened;
        with the other holding, a hand-over) or ``'fall'`` (the last holding gripper opened).
    time : float
        Simulated time [s].
    gripper : str
        'A' or 'B'.
    bar : int or None
        The bar caught or released.
    energy_lost_j : float
        Kinetic energy dissipated by a catch [J] (0 for the other kinds).
    """

    kind: str
    time: float
    gripper: str
    bar: Optional[int]
    energy_lost_j: float = 0.0


class HybridState(NamedTuple):
    """What the grippers do now (published as the gripper state).

    ``holding`` is the contact whose frame the state and :meth:`Simulator.measure` are in (the
    model hangs from it); ``other`` the second contact in double support (else None);
    ``closed`` the commanded grip of A and B.
    """

    status: HybridStatus
    holding: Optional[hybrid.Contact]
    other: Optional[hybrid.Contact]
    closed: dict
