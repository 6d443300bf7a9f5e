"""The paper's experiment definitions and published results: the one module everything imports.

Setpoints (Sec. 5): ``theta_d(a) = [pi/a, 2 pi/a, pi/2 - pi/a]`` (a passive equilibrium for every
``a``: ``theta1 + theta3 = pi/2``), eight schedules over ``T = 40 s``, some with a step at ``T/2``:

===  =======================================
1-3  a = 5, 4, 3.5 (constant)
4    a = 3 -> 3.8 at T/2
5    a = 2.6 -> 5
6    a = 4.2 -> 2.6
7    a = 3.8 -> 3   (garbled in the paper; our reading)
8    a = 3 -> 5
===  =======================================

A schedule is a tuple of :class:`Setpoint` ``(t, theta)``; the setpoint with time ``T`` holds for
``t >= T`` (:func:`active_setpoint`), the rule the controller node applies to stamped setpoints.
The torque limits are :data:`brachiation_model.params.TORQUE_LIMITS`. Tables 1-3 are the values
as printed, for side-by-side comparison.

ROS-free: the standard library only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

__all__ = ['Setpoint', 'active_setpoint', 'paper_setpoint', 'paper_schedule', 'PAPER_SCHEDULE_A',
           'SETPOINT_1', 'PAPER_DURATION', 'STATES', 'TABLE_1', 'TABLE_2', 'TABLE_3']

PAPER_DURATION = 40.0
"""Length T of every experiment of the paper [s]."""


@dataclass(frozen=True)
class Setpoint:
    """Joint-angle setpoint ``theta`` [rad] that holds from time ``t`` [s] on."""

    t: float
    theta: tuple


def active_setpoint(schedule: Sequence[Setpoint], t: float) -> int:
    """Index of the setpoint active at ``t``: the last one with ``schedule[i].t <= t`` (0 before)."""
    index = 0
    for i, setpoint in enumerate(schedule):
        if setpoint.t <= t:
            index = i
    return index


def paper_setpoint(a: float) -> tuple:
    """Paper setpoint ``(pi/a, 2 pi/a, pi/2 - pi/a)`` [rad]."""
    return (math.pi / a, 2.0 * math.pi / a, math.pi / 2.0 - math.pi / a)


PAPER_SCHEDULE_A = {
    1: (5.0,), 2: (4.0,), 3: (3.5,),
    4: (3.0, 3.8), 5: (2.6, 5.0), 6: (4.2, 2.6), 7: (3.8, 3.0), 8: (3.0, 5.0),
}
"""Values of ``a`` per paper schedule (one value: constant; two: step at T/2)."""

SETPOINT_1 = paper_setpoint(5.0)
"""The paper's setpoint 1, ``a = 5`` [rad]: the default setpoint of the controller node."""


def paper_schedule(k: int, duration: float = PAPER_DURATION) -> tuple:
    """Schedule ``k`` in 1..8 over a run of ``duration`` s, as a tuple of :class:`Setpoint`.

    Raises
    ------
    ValueError
        For ``k`` outside 1..8.
    """
    if k not in PAPER_SCHEDULE_A:
        raise ValueError(f'paper schedule must be 1..8, got {k!r}')
    values = PAPER_SCHEDULE_A[k]
    times = (0.0,) if len(values) == 1 else (0.0, duration / 2.0)
    return tuple(Setpoint(t, paper_setpoint(a)) for t, a in zip(times, values))


STATES = ('x1', 'x2', 'x3', 'x4', 'x5', 'x6')

TABLE_1 = {
    1: (0.0015, 0.0001, 0.0030, 0.0001, 0.0016, 0.0003),
    2: (0.0047, 0.0001, 0.0029, 0.0001, 0.0048, 0.0002),
    3: (0.0033, 0.0001, 0.0034, 0.0001, 0.0035, 0.0002),
    4: (0.0034, 0.0036, 0.0051, 0.0061, 0.0033, 0.0033),
    5: (0.0086, 0.0096, 0.0153, 0.0163, 0.0098, 0.0083),
    6: (0.0074, 0.0067, 0.0096, 0.0076, 0.0098, 0.0055),
    7: (0.0058, 0.0047, 0.0098, 0.0072, 0.0077, 0.0038),
    8: (0.0070, 0.0074, 0.0088, 0.0096, 0.0066, 0.0063),
}
"""Table 1: RMSE per state without disturbances, per setpoint schedule."""

TABLE_2 = {
    0: (0.0039, 0.0001, 0.0034, 0.0001, 0.0035, 0.0001),
    10: (0.0033, 0.0001, 0.0034, 0.0001, 0.0035, 0.0003),
    20: (0.0033, 0.0001, 0.0035, 0.0001, 0.0033, 0.0003),
    30: (0.0033, 0.0002, 0.0035, 0.0001, 0.0033, 0.0004),
    40: (0.0032, 0.0002, 0.0035, 0.0001, 0.0028, 0.0005),
    50: (0.0032, 0.0003, 0.0036, 0.0001, 0.0027, 0.0007),
    60: (0.0031, 0.0003, 0.0036, 0.0001, 0.0026, 0.0008),
}
"""Table 2: RMSE per state under a change of +Δ % of I1, I2, I3."""

TABLE_3 = {
    1: (0.3192e-6, 0.3062e-6, 0.6394e-6, 0.9318e-6, 0.3903e-6, 0.0898e-6),
    2: (0.0364e-4, 0.0466e-4, 0.1071e-4, 0.1401e-4, 0.0130e-4, 0.0156e-4),
    3: (0.1890e-5, 0.2134e-5, 0.4760e-5, 0.6454e-5, 0.0282e-5, 0.0680e-5),
    4: (0.2852e-6, 0.0518e-6, 0.2492e-6, 0.1598e-6, 0.2781e-6, 0.0170e-6),
    5: (0.2245e-5, 0.2544e-5, 0.6185e-5, 0.8010e-5, 0.0691e-5, 0.0870e-5),
    6: (0.1008e-4, 0.1330e-4, 0.2942e-4, 0.3914e-4, 0.0349e-4, 0.0464e-4),
    7: (0.1636e-5, 0.2195e-5, 0.4997e-5, 0.6438e-5, 0.0734e-5, 0.0687e-5),
    8: (0.0248e-4, 0.0355e-4, 0.0756e-4, 0.1069e-4, 0.0109e-4, 0.0128e-4),
}
"""Table 3: RMSE per state of the H-infinity Kalman filter's estimates, per setpoint schedule."""
