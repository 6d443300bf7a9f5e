"""Metrics of a torque history (pure numpy, no controller state).

This module imports only numpy and does no I/O.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ['chatter_fraction']


def chatter_fraction(u, torque_limits: Sequence[float] = (200.0, 300.0),
                     threshold: float = 0.1) -> float:
    """Fraction of ticks where some torque jumps by more than ``threshold`` of its range.

    ``range_i = 2 * torque_limits[i]``; a tick ``k >= 1`` chatters when
    ``max_i |u[k, i] - u[k-1, i]| / range_i > threshold``.  The fraction is over the
    ``N - 1`` consecutive pairs.

    Parameters
    ----------
    u : (N, m) array_like
        Torque history [N m].
    torque_limits : m floats
        Symmetric limits [N m].
    threshold : float
        Jump size as a fraction of the range (default 10 %).

    Returns
    -------
    float
        In [0, 1]; 0 for fewer than 2 samples.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[0] < 2:
        return 0.0
    rng = 2.0 * np.asarray(torque_limits, dtype=float)
    jumps = np.abs(np.diff(u, axis=0)) > threshold * rng
    return float(np.count_nonzero(jumps.any(axis=1))) / (u.shape[0] - 1)
