"""Angle wrapping: the one convention of the suite, ``[-pi, pi)``.

Every joint angle the suite wraps (the controller's angle errors, the hand-over map, the
quasi-static planner, the delayed sensor's history, the swing and benchmark metrics) goes
through :func:`wrap_angle`, so "the same angle" means the same number everywhere.

Imports only the standard library (works on floats and numpy arrays alike).
"""
from __future__ import annotations

import math

__all__ = ['wrap_angle']

_PI = math.pi
_TWO_PI = 2.0 * math.pi


def wrap_angle(angle):
    """``angle`` [rad] wrapped to ``[-pi, pi)``: ``(angle + pi) mod 2 pi - pi``.

    A float gives a float, a numpy array an array (elementwise, the same floating-point
    operations). ``pi`` itself maps to ``-pi``.
    """
    return (angle + _PI) % _TWO_PI - _PI
