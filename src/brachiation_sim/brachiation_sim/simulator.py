"""ROS-free plant simulator: fixed-step RK4 of the nonlinear model with actuator limits.

The simulator owns the *true* plant: its :class:`~brachiation_model.RobotParams` may differ from the
nominal ones the estimator and controller use (``inertia_scale``, ``mass_scale``), which is how the
paper's Table 2 robustness study is run. The node (:mod:`brachiation_sim.sim_node`) only converts
messages and calls this class.
"""
from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from brachiation_model import INPUT_DIM, JOINT_NAMES, STATE_DIM, RobotParams, rk4_step
from brachiation_model.declaration import check_declared, declared
from brachiation_model.paper import SETPOINT_1

ANGLE_SLICE = slice(0, STATE_DIM, 2)  # x1, x3, x5: the joint angles
RATE_SLICE = slice(1, STATE_DIM, 2)   # x2, x4, x6: the joint rates


class SimConfigError(ValueError):
    """A simulator setting that cannot be run; the message names the setting."""


class CommandError(ValueError):
    """An effort command that was rejected (wrong length, NaN/Inf, beyond ``max_command``); the
    applied torque is kept."""


class PlantDivergedError(ArithmeticError):
    """A step gave a non-finite state; the state is left at the last finite one."""


MAX_ABS_STATE = 1e4
"""Bound on every entry of ``initial_state`` [rad, rad/s]."""

MAX_ABS_TORQUE = 1e4
"""Bound on the disturbance torque and on ``max_command`` [N m]."""


class TimeMode(str, enum.Enum):
    """How simulated time advances."""

    REALTIME = 'realtime'  # a timer steps the plant at ``1 / step_size`` Hz of wall time
    LOCKSTEP = 'lockstep'  # exactly one step per received command (deterministic, fast)


_DEFAULT_X0 = (SETPOINT_1[0] + 0.1, 0.0, SETPOINT_1[1] + 0.1, 0.0, SETPOINT_1[2] + 0.1,
               0.0)  # 0.1 rad off the paper's setpoint 1 on every angle, at rest


@dataclass(frozen=True)
class SimConfig:
    """Validated simulator settings (each field's declaration states its meaning, unit and range).

    The true plant is :attr:`plant`: the robot ``model`` (``model.*`` parameters, shared with the
    estimator and the controller, which keep it as their nominal model) with the link masses and
    inertias scaled by ``plant.mass_scale`` and ``plant.inertia_scale`` (see
    :meth:`RobotParams.scaled`), which is how the paper's Table 2 robustness study is run.

    Raises
    ------
    SimConfigError
        Naming the first bad setting.
    """

    time_mode: TimeMode = declared(TimeMode.REALTIME, description="how simulated time advances: "
                                   "'realtime' (a wall timer steps the plant every step_size) or "
                                   "'lockstep' (one step per received command)",
                                   choices=('realtime', 'lockstep'))
    step_size: float = declared(0.001, description='simulation / control period Ts: each step '
                                'integrates the plant over Ts with the held torque', unit='s',
                                low=1e-5, high=0.1)
    substeps: int = declared(1, description='RK4 sub-steps per step (zero-order hold)', low=1,
                             high=1000)
    initial_state: tuple = declared(_DEFAULT_X0, description='x(0) = [th1, th1_dot, th2, '
                                    'th2_dot, th3, th3_dot]', unit='rad, rad/s', length=STATE_DIM,
                                    low=-MAX_ABS_STATE, high=MAX_ABS_STATE)
    command_timeout: float = declared(0.1, description='a command older than this is stale: the '
                                      'plant falls back to zero torque (real time)', unit='s',
                                      low=1e-4, high=60.0)
    angle_noise_sigma: float = declared(0.0, description='standard deviation of the Gaussian '
                                        'noise on the published angles', unit='rad', low=0.0,
                                        high=1.0)
    seed: int = declared(0, description='seed of the measurement noise (reset restarts the same '
                         'sequence)', low=0, high=2**31 - 1)
    disturbance_torque: tuple = declared((0.0, 0.0), description='external torque added to [T1, '
                                         'T2] after the limits (a matched input disturbance)',
                                         unit='N*m', length=INPUT_DIM, low=-MAX_ABS_TORQUE,
                                         high=MAX_ABS_TORQUE, ros_name='disturbance.torque')
    disturbance_start: float = declared(0.0, description='disturbance on from this simulated '
                                        'time', unit='s', low=0.0, high=1e9,
                                        ros_name='disturbance.start')
    disturbance_end: float = declared(0.0, description='disturbance off from this simulated time',
                                      unit='s', low=0.0, high=1e9, ros_name='disturbance.end')
    max_command: float = declared(1000.0, description='a command with a larger |T_i| is '
                                  'rejected as corrupt (up to it, commands are clipped to the '
                                  'torque limits); >= the torque limits', unit='N*m', low=1.0,
                                  high=MAX_ABS_TORQUE)
    model: RobotParams = declared(default_factory=RobotParams, description='the robot',
                                  ros_name='model')
    mass_scale: tuple = declared((1.0, 1.0, 1.0), description='true plant: factors on m1, m2, m3 '
                                 '(the estimator and the controller keep the model)', length=3,
                                 low=0.0, exclusive_low=True, ros_name='plant.mass_scale')
    inertia_scale: tuple = declared((1.0, 1.0, 1.0), description='true plant: factors on I1, I2, '
                                    'I3 (e.g. 1.6 = +60 %)', length=3, low=0.0,
                                    exclusive_low=True, ros_name='plant.inertia_scale')

    def __post_init__(self) -> None:
        """Coerce and check every field; raise :class:`SimConfigError` naming the first bad one."""
        set_ = object.__setattr__
        for name in ('initial_state', 'disturbance_torque', 'mass_scale', 'inertia_scale'):
            try:
                set_(self, name, tuple(float(v) for v in getattr(self, name)))
            except (TypeError, ValueError):
                raise SimConfigError(f'{name} must be a sequence of numbers, '
                                     f'got {getattr(self, name)!r}') from None
        try:
            set_(self, 'time_mode', TimeMode(self.time_mode))
        except ValueError:
            raise SimConfigError(
                f"time_mode must be 'realtime' or 'lockstep', got {self.time_mode!r}") from None
        for name in ('substeps', 'seed'):
            if isinstance(getattr(self, name), bool) or not isinstance(getattr(self, name), int):
                raise SimConfigError(f'{name} must be an integer, got {getattr(self, name)!r}')
        check_declared(self, lambda name, reason: SimConfigError(f'{name} {reason}'))
        if not isinstance(self.model, RobotParams):
            raise SimConfigError(f'model must be a RobotParams, got {type(self.model).__name__}')
        if self.max_command < max(self.model.torque_limits):
            raise SimConfigError(f'max_command must be >= the torque limits '
                                 f'{self.model.torque_limits}, got {self.max_command}')

    @functools.cached_property
    def plant(self) -> RobotParams:
        """The true plant: ``model`` with the masses and inertias scaled."""
        try:
            return self.model.scaled(inertia_scale=self.inertia_scale, mass_scale=self.mass_scale)
        except ValueError as error:
            raise SimConfigError(str(error)) from error


def validate_command(values: Sequence[float], max_command: float = math.inf) -> np.ndarray:
    """Return an effort command ``[T1, T2]`` as a float array, or raise :class:`CommandError`.

    A command must hold exactly 2 finite values (the JointGroupEffortController contract for the
    two actuated joints) with ``|T_i| <= max_command`` [N m].
    """
    if len(values) != INPUT_DIM:
        raise CommandError(f'expected {INPUT_DIM} efforts [T1, T2], got {len(values)} values')
    command = np.array(values, dtype=float)
    if not np.all(np.isfinite(command)):
        raise CommandError(f'efforts must be finite, got {command.tolist()}')
    if np.any(np.abs(command) > max_command):
        raise CommandError(f'efforts beyond ±{max_command:g} N*m, got {command.tolist()}')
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
        self._limits = np.array(config.plant.torque_limits)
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
            command = validate_command(values, self.config.max_command)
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
        """Integrate the plant over one ``step_size`` with the held torque; return the new state.

        Raises
        ------
        PlantDivergedError
            If the step gave a non-finite state (the state and time are left unchanged).
        """
        torque = self.applied_torque
        if self.config.disturbance_start <= self.time < self.config.disturbance_end:
            torque = torque + self._disturbance
        state = rk4_step(self.state, torque, self._dt, self.config.plant, self.config.substeps)
        if not np.isfinite(state).all():
            raise PlantDivergedError(f'the plant state became non-finite at t = {self.time} s '
                                     f'from {self.state.tolist()} with torque {torque.tolist()}')
        self.state = state
        self.steps += 1
        return self.state

    def measure(self) -> np.ndarray:
        """Joint angles [θ1, θ2, θ3] [rad] as a sensor reads them (with the configured noise)."""
        angles = self.state[ANGLE_SLICE].copy()
        if self.config.angle_noise_sigma > 0.0:
            angles += self._rng.normal(0.0, self.config.angle_noise_sigma, size=angles.shape)
        return angles


__all__ = ['ANGLE_SLICE', 'RATE_SLICE', 'CommandError', 'JOINT_NAMES', 'PlantDivergedError',
           'SimConfig',
           'SimConfigError', 'Simulator', 'TimeMode', 'validate_command']
