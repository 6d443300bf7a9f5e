"""ROS-free plant simulator: fixed-step RK4 of the nonlinear model with actuator limits.

The simulator owns the *true* plant: its :class:`~brachiation_model.RobotParams` may differ from the
nominal ones the estimator and controller use (``inertia_scale``, ``mass_scale``), which is how the
paper's Table 2 robustness study is run. The node (:mod:`brachiation_sim.sim_node`) only converts
messages and calls this class.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from brachiation_model import INPUT_DIM, JOINT_NAMES, STATE_DIM, RobotParams, rk4_step

ANGLE_SLICE = slice(0, STATE_DIM, 2)  # x1, x3, x5: the joint angles
RATE_SLICE = slice(1, STATE_DIM, 2)   # x2, x4, x6: the joint rates


class SimConfigError(ValueError):
    """A simulator setting that cannot be run; the message names the setting."""


class CommandError(ValueError):
    """An effort command that was rejected (wrong length, NaN/Inf); the applied torque is kept."""


class TimeMode(str, enum.Enum):
    """How simulated time advances."""

    REALTIME = 'realtime'  # a timer steps the plant at ``1 / step_size`` Hz of wall time
    LOCKSTEP = 'lockstep'  # exactly one step per received command (deterministic, fast)


@dataclass(frozen=True)
class SimConfig:
    """Validated simulator settings.

    Attributes
    ----------
    step_size : float
        Simulation / control period Ts [s]; each step integrates the plant over Ts.
    substeps : int
        RK4 sub-steps per step (the torque is held over the step: zero-order hold).
    initial_state : tuple of 6 float
        x(0) = [θ1, θ̇1, θ2, θ̇2, θ3, θ̇3] [rad, rad/s].
    torque_limits : tuple of 2 float
        Actuator limits |T1| ≤ τ1max, |T2| ≤ τ2max [N·m] (paper: 200, 300).
    command_timeout : float
        A command older than this [s] is stale: the plant falls back to zero torque.
    angle_noise_sigma : float
        Standard deviation of the Gaussian noise added to the published angles [rad].
    seed : int
        Seed of the measurement-noise generator (reset restarts the same sequence).
    time_mode : TimeMode
        ``realtime`` or ``lockstep``.
    disturbance_torque : tuple of 2 float
        External torque added to [T1, T2] after the limits [N·m], for
        ``disturbance_start ≤ t < disturbance_end`` [s] (a matched input disturbance).
    plant : RobotParams
        The true plant's parameters (already scaled).
    """

    step_size: float = 0.001
    substeps: int = 1
    initial_state: tuple = (math.pi / 5 + 0.1, 0.0, 2 * math.pi / 5 + 0.1, 0.0,
                            math.pi / 2 - math.pi / 5 + 0.1, 0.0)
    torque_limits: tuple = (200.0, 300.0)
    command_timeout: float = 0.1
    angle_noise_sigma: float = 0.0
    seed: int = 0
    time_mode: TimeMode = TimeMode.REALTIME
    disturbance_torque: tuple = (0.0, 0.0)
    disturbance_start: float = 0.0
    disturbance_end: float = 0.0
    plant: RobotParams = field(default_factory=RobotParams)

    def __post_init__(self) -> None:
        """Check every field; raise :class:`SimConfigError` naming the first bad one."""
        if not (math.isfinite(self.step_size) and 0.0 < self.step_size <= 0.1):
            raise SimConfigError(f'step_size must be in (0, 0.1] s, got {self.step_size!r}')
        if not (isinstance(self.substeps, int) and 1 <= self.substeps <= 1000):
            raise SimConfigError(f'substeps must be an integer in [1, 1000], got {self.substeps!r}')
        state = tuple(float(v) for v in self.initial_state)
        if len(state) != STATE_DIM or not all(math.isfinite(v) for v in state):
            raise SimConfigError(
                f'initial_state must be {STATE_DIM} finite values, got {self.initial_state!r}')
        object.__setattr__(self, 'initial_state', state)
        limits = tuple(float(v) for v in self.torque_limits)
        if len(limits) != INPUT_DIM or not all(math.isfinite(v) and v > 0 for v in limits):
            raise SimConfigError(
                f'torque_limits must be {INPUT_DIM} positive values, got {self.torque_limits!r}')
        object.__setattr__(self, 'torque_limits', limits)
        if not (math.isfinite(self.command_timeout) and self.command_timeout > 0):
            raise SimConfigError(f'command_timeout must be > 0 s, got {self.command_timeout!r}')
        if not (math.isfinite(self.angle_noise_sigma) and self.angle_noise_sigma >= 0):
            raise SimConfigError(
                f'angle_noise_sigma must be >= 0 rad, got {self.angle_noise_sigma!r}')
        try:
            object.__setattr__(self, 'time_mode', TimeMode(self.time_mode))
        except ValueError:
            raise SimConfigError(
                f"time_mode must be 'realtime' or 'lockstep', got {self.time_mode!r}") from None
        disturbance = tuple(float(v) for v in self.disturbance_torque)
        if len(disturbance) != INPUT_DIM or not all(math.isfinite(v) for v in disturbance):
            raise SimConfigError(
                f'disturbance_torque must be {INPUT_DIM} finite values, got {disturbance!r}')
        object.__setattr__(self, 'disturbance_torque', disturbance)
        if not (math.isfinite(self.disturbance_start) and math.isfinite(self.disturbance_end)):
            raise SimConfigError('disturbance_start and disturbance_end must be finite')
        if not isinstance(self.plant, RobotParams):
            raise SimConfigError(f'plant must be a RobotParams, got {type(self.plant).__name__}')


def validate_command(values: Sequence[float]) -> np.ndarray:
    """Return an effort command ``[T1, T2]`` as a float array, or raise :class:`CommandError`.

    A command must hold exactly 2 finite values (the JointGroupEffortController contract for the
    two actuated joints).
    """
    if len(values) != INPUT_DIM:
        raise CommandError(f'expected {INPUT_DIM} efforts [T1, T2], got {len(values)} values')
    command = np.array(values, dtype=float)
    if not np.all(np.isfinite(command)):
        raise CommandError(f'efforts must be finite, got {command.tolist()}')
    return command


class Simulator:
    """The true plant: state, held torque, measurement noise, simulated time.

    Parameters
    ----------
    config : SimConfig
        Validated settings; kept for :meth:`reset`.
    """

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self._limits = np.array(config.torque_limits)
        self._dt = config.step_size
        self._disturbance = np.array(config.disturbance_torque)
        self.reset()

    def reset(self) -> None:
        """Return to ``initial_state`` at t = 0 with zero torque and a fresh noise generator."""
        self.state = np.array(self.config.initial_state, dtype=float)
        self.applied_torque = np.zeros(INPUT_DIM)
        self.saturated = np.zeros(INPUT_DIM, dtype=bool)
        self.steps = 0
        self.rejected_commands = 0
        self._rng = np.random.default_rng(self.config.seed)

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return self.steps * self._dt

    def set_command(self, values: Sequence[float]) -> np.ndarray:
        """Validate, clip to the actuator limits and hold a command; return the applied torque.

        Raises
        ------
        CommandError
            For a wrong-length or non-finite command; the held torque is then unchanged.
        """
        try:
            command = validate_command(values)
        except CommandError:
            self.rejected_commands += 1
            raise
        self.applied_torque = np.clip(command, -self._limits, self._limits)
        self.saturated = self.applied_torque != command
        return self.applied_torque

    def hold_zero_torque(self) -> None:
        """Fall back to zero torque (used when the command is stale)."""
        self.applied_torque = np.zeros(INPUT_DIM)
        self.saturated = np.zeros(INPUT_DIM, dtype=bool)

    def step(self) -> np.ndarray:
        """Integrate the plant over one ``step_size`` with the held torque; return the new state."""
        torque = self.applied_torque
        if self.config.disturbance_start <= self.time < self.config.disturbance_end:
            torque = torque + self._disturbance
        self.state = rk4_step(self.state, torque, self._dt, self.config.plant,
                              self.config.substeps)
        self.steps += 1
        return self.state

    def measure(self) -> np.ndarray:
        """Joint angles [θ1, θ2, θ3] [rad] as a sensor reads them (with the configured noise)."""
        angles = self.state[ANGLE_SLICE].copy()
        if self.config.angle_noise_sigma > 0.0:
            angles += self._rng.normal(0.0, self.config.angle_noise_sigma, size=angles.shape)
        return angles


__all__ = ['ANGLE_SLICE', 'RATE_SLICE', 'CommandError', 'JOINT_NAMES', 'SimConfig',
           'SimConfigError', 'Simulator', 'TimeMode', 'validate_command']
