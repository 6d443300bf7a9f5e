"""The joint-angle sensor of the simulated plant: delay, noise and the sensor faults (ROS-free).

:class:`AngleSensor` reads the true angles the way the configured sensor does
(:class:`~brachiation_sim.sim_config.SimConfig`):

- **delay** ``d``: the angles of ``t - d``, linear between steps (a history of the last
  ``ceil(d / Ts) + 2`` steps; before ``t = d`` the initial angles);
- **noise**: Gaussian ``N(0, sigma^2)`` on every angle, from its own generator seeded by
  ``seed`` (a reset restarts the same sequence);
- **faults**, each over ``[start, start + duration)``: a *dropout* (no value: ``None``), a *stuck
  sensor* (the window's first sample again and again, noise included), *noise spikes* (every
  ``period`` one sample off by ``±amplitude`` rad, the sign alternating).

The :class:`~brachiation_sim.simulator.Simulator` owns one, feeds it every new state
(:meth:`AngleSensor.record`) and moves its history to the other gripper's frame at a hand-over
(:meth:`AngleSensor.hand_over`).

Imports numpy and :mod:`brachiation_model` only.
"""
from __future__ import annotations

import collections
import math
from typing import Optional

import numpy as np

from brachiation_model import STATE_DIM, hybrid, wrap_angle

from .sim_config import SimConfig, in_window

__all__ = ['AngleSensor']

_ANGLES = slice(0, STATE_DIM, 2)   # x1, x3, x5: the joint angles (hand-over: the paper's robot)


class AngleSensor:
    """Delay line, noise and faults of the angle sensor (module docstring).

    Parameters
    ----------
    config : SimConfig
        ``measurement_delay``, ``angle_noise_sigma``, ``seed``, ``step_size`` and the fault
        windows ``dropout``, ``stuck_sensor``, ``noise_spikes``.
    """

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self._dt = config.step_size
        self._delay_steps = config.measurement_delay / config.step_size

    def reset(self, angles: np.ndarray) -> None:
        """Start over at the true ``angles`` [rad] with a fresh noise generator."""
        self._rng = np.random.default_rng(self.config.seed)
        self._stuck_angles: Optional[np.ndarray] = None
        self._history = None
        if self._delay_steps > 0.0:
            self._history = collections.deque(
                [angles.copy()], maxlen=int(math.ceil(self._delay_steps)) + 2)

    def record(self, angles: np.ndarray) -> None:
        """The true angles after a step [rad] (kept only with a delay)."""
        if self._history is not None:
            self._history.append(angles.copy())

    def hand_over(self, now: np.ndarray) -> None:
        """Map the history to the other gripper's frame (:func:`~brachiation_model.hybrid.
        handover_state`), each reading unwrapped next to the current angles ``now`` [rad] so the
        delayed interpolation never straddles a 2 pi jump."""
        if self._history is None:
            return
        mapped = []
        for angles in self._history:
            x = np.zeros(STATE_DIM)
            x[_ANGLES] = angles
            new = hybrid.handover_state(x)[_ANGLES]
            mapped.append(now + wrap_angle(new - now))
        self._history = collections.deque(mapped, maxlen=self._history.maxlen)

    def true_angles_at_delay(self, now: np.ndarray, steps: int) -> np.ndarray:
        """The true angles of ``t - measurement_delay`` [rad] (linear between steps), given the
        current angles ``now`` and the number of steps since the reset."""
        if self._history is None:
            return now.copy()
        back = min(self._delay_steps, float(steps))   # before t = d: the initial angles
        history = self._history
        whole = int(math.floor(back))
        newer = history[-1 - whole]
        fraction = back - whole
        if fraction == 0.0:
            return newer.copy()
        older = history[-2 - whole]
        return newer + fraction * (older - newer)

    def measure(self, t: float, now: np.ndarray, steps: int) -> Optional[np.ndarray]:
        """The angles [rad] the sensor returns at time ``t`` [s] (``None`` during a dropout).

        Call once per step: the noise draws and the faults' sample counting advance with each
        call.
        """
        config = self.config
        if in_window(config.dropout, t):
            return None
        if in_window(config.stuck_sensor, t):
            if self._stuck_angles is None:
                self._stuck_angles = self._sensed(now, steps)
            return self._stuck_angles.copy()
        self._stuck_angles = None
        angles = self._sensed(now, steps)
        spikes = config.noise_spikes
        if in_window(spikes, t):
            # the sample of each period closest to its start: index = round((t - start) / period)
            phase = (t - spikes[0]) / spikes[2]
            index = round(phase)
            if abs(phase - index) * spikes[2] < 0.5 * self._dt:
                angles += spikes[3] if index % 2 == 0 else -spikes[3]
        return angles

    def _sensed(self, now: np.ndarray, steps: int) -> np.ndarray:
        angles = self.true_angles_at_delay(now, steps)
        if self.config.angle_noise_sigma > 0.0:
            angles += self._rng.normal(0.0, self.config.angle_noise_sigma, size=angles.shape)
        return angles
