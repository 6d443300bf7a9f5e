"""The ladder of the brachiation experiments: where the bars are (world frame, metres).

Bar 0 is the model's pivot; gripper A starts on it (docs/brachiation.md). The scenarios'
``ladder:`` section, the in-process traverse and the node tests build their bars here.

Imports only numpy.
"""
from __future__ import annotations

import numpy as np

__all__ = ['ladder_bars']


def ladder_bars(swings: int, spacing: float = 1.4, height: float = 2.0, irregular: bool = False,
                seed: int = 0) -> np.ndarray:
    """Bar positions ``(swings + 1, 2)`` [m]: regular ``spacing`` apart at ``height``, or
    irregular (spacing uniform in 1.1..1.7 m, each bar ±0.2 m from the previous, seeded)."""
    if irregular:
        rng = np.random.default_rng(seed)
        dx = rng.uniform(1.1, 1.7, swings)
        dy = rng.uniform(-0.2, 0.2, swings)
    else:
        dx, dy = np.full(swings, float(spacing)), np.zeros(swings)
    x = np.concatenate(([0.0], np.cumsum(dx)))
    y = height + np.concatenate(([0.0], np.cumsum(dy)))
    return np.stack((x, y), axis=1)
