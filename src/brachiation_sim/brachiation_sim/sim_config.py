"""The simulator's settings: :class:`SimConfig` (one declaration per setting) and its validators.

Every plant option of :mod:`brachiation_sim.simulator` (noise, actuator response, sensor delay,
disturbances, pulses, faults, the hybrid plant's bars) is one declared field here; the node's
ROS parameters, ``config/sim.yaml`` and ``docs/parameters.md`` are derived from it, and
:func:`~brachiation_model.declaration.validate_declared` coerces and range-checks it. The
checks the declaration cannot state (pulse quadruples, bar pairs, cross-field rules) follow.

ROS-free: numpy and :mod:`brachiation_model` only.
"""
from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

from brachiation_model import RobotParams
from brachiation_model.params import PAPER
from brachiation_model.declaration import declared, given_field, is_given, validate_declared
from brachiation_model.paper import SETPOINT_1
from brachiation_model.sampling import declared_period

from .plant_engine import ENGINES

__all__ = ['MAX_ABS_STATE', 'MAX_ABS_TORQUE', 'PULSE_FIELDS', 'SimConfig', 'SimConfigError',
           'TimeMode', 'in_window']


class SimConfigError(ValueError):
    """A simulator setting that cannot be run; the message names the setting."""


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
    step_size: float = declared_period('each step integrates the plant over Ts with the '
                                       'held torque')
    substeps: int = declared(1, description='RK4 sub-steps per step (zero-order hold)', low=1,
                             high=1000)
    initial_state: Tuple[float, ...] = declared(_DEFAULT_X0, description='x(0) = [th1, th1_dot, th2, '
                                    'th2_dot, th3, th3_dot] (another robot: 2N entries; default 0.1 rad off its rest)',
                                    unit='rad, rad/s', length=0,
                                    low=-MAX_ABS_STATE, high=MAX_ABS_STATE)
    command_timeout: float = declared(0.1, description='a command older than this is stale: the '
                                      'actuators fall back to the damping-only torque of '
                                      'stale_damping (real time)', unit='s',
                                      low=1e-4, high=60.0)
    angle_noise_sigma: float = declared(0.0, description='standard deviation of the Gaussian '
                                        'noise on the published angles', unit='rad', low=0.0,
                                        high=1.0)
    seed: int = declared(0, description='seed of the measurement noise (reset restarts the same '
                         'sequence)', low=0, high=2**31 - 1)
    disturbance_torque: Tuple[float, ...] = declared((0.0, 0.0), description='external torque added to [T1, '
                                         'T2] (one per actuator) after the limits (a matched input disturbance)',
                                         unit='N*m', length=0, low=-MAX_ABS_TORQUE,
                                         high=MAX_ABS_TORQUE, ros_name='disturbance.torque')
    disturbance_start: float = declared(0.0, description='disturbance on from this simulated '
                                        'time', unit='s', low=0.0, high=1e9,
                                        ros_name='disturbance.start')
    disturbance_end: float = declared(0.0, description='disturbance off from this simulated time',
                                      unit='s', low=0.0, high=1e9, ros_name='disturbance.end')
    torque_pulses: Optional[tuple] = declared(
        None, description='Gaussian torque pulses, a flat list of [joint (1|2), centre, width '
        '(std. dev.), amplitude] per pulse, added after the limits; [0.0]: none',
        unit='-, s, s, N*m', ros_name='disturbance.pulses', ros_none=[0.0])
    max_command: float = declared(1000.0, description='a command with a larger |T_i| is '
                                  'rejected as corrupt (up to it, commands are clipped to the '
                                  'torque limits); >= the torque limits', unit='N*m', low=1.0,
                                  high=MAX_ABS_TORQUE)
    model: RobotParams = declared(default_factory=RobotParams, description='the robot',
                                  ros_name='model')
    mass_scale: Tuple[float, ...] = declared((1.0, 1.0, 1.0), description='true plant: factors on m1, m2, m3 '
                                 '(the estimator and the controller keep the model)', length=3,
                                 low=0.0, exclusive_low=True, ros_name='plant.mass_scale')
    inertia_scale: Tuple[float, ...] = declared((1.0, 1.0, 1.0), description='true plant: factors on I1, I2, '
                                    'I3 (e.g. 1.6 = +60 %)', length=3, low=0.0,
                                    exclusive_low=True, ros_name='plant.inertia_scale')
    length_scale: Tuple[float, ...] = declared((1.0, 1.0, 1.0), description='true plant: factors on l1, l2, '
                                   'l3 (inertias scale by the square)', length=3, low=0.0,
                                   exclusive_low=True, ros_name='plant.length_scale')
    friction_scale: Tuple[float, ...] = declared((1.0, 1.0, 1.0), description='true plant: factors on b1, b2, '
                                     'b3', length=3, low=0.0, exclusive_low=True,
                                     ros_name='plant.friction_scale')
    torque_limit_scale: Tuple[float, ...] = declared((1.0, 1.0), description='true plant: factors on the '
                                         'actuator limits |T1|, |T2| (the nodes keep the model)',
                                         length=2, low=0.0, exclusive_low=True,
                                         ros_name='plant.torque_limit_scale')
    plant_engine: str = declared('rk4', description="what steps the true plant: 'rk4' (our "
                                 "model, classic RK4) or 'mujoco' (the same robot from the same "
                                 "description, stepped by MuJoCo's RK4; no bars)",
                                 choices=ENGINES, ros_name='plant.engine')
    torque_noise_sigma: float = declared(0.0, description='standard deviation of the Gaussian '
                                         'torque noise on T1, T2, drawn each step (seeded by '
                                         'seed)', unit='N*m', low=0.0, high=1e4,
                                         ros_name='actuator.torque_noise_sigma')
    actuator_time_constant: float = declared(0.0, description='first-order lag of the actuators '
                                             'between command and torque; 0: none', unit='s',
                                             low=0.0, high=10.0, ros_name='actuator.time_constant')
    actuator_response_gain: float = declared(1.0, description='k of u <- u_prev + k (u_cmd - '
                                             'u_prev) each step (1: the command at once)',
                                             low=0.0, exclusive_low=True, high=2.0,
                                             ros_name='actuator.response_gain')
    measurement_delay: float = declared(0.0, description='the sensor returns the angles of t - '
                                        'delay', unit='s', low=0.0, high=10.0,
                                        ros_name='sensor.delay')
    bars: Optional[tuple] = declared(
        None, description='hybrid plant: world positions of the bars, a flat list [x0, y0, x1, '
        'y1, ...]; gripper A starts on bar 0, whose position is the model pivot; [0.0]: no bars '
        '(the one-pivot plant)', unit='m', ros_name='hybrid.bars', ros_none=[0.0])
    capture_radius: float = declared(0.03, description='hybrid plant: a closed free gripper '
                                     'catches a bar within this distance', unit='m', low=0.0,
                                     exclusive_low=True, high=0.5,
                                     ros_name='hybrid.capture_radius')
    stale_damping: Tuple[float, ...] = declared((20.0, 20.0), description='stale command (real time, older '
                                    'than command_timeout): the actuators apply T_i = -c_i '
                                    'dth_i (clipped to the limits); 0: zero torque',
                                    unit='N*m*s/rad', length=0, low=0.0, high=1e4)
    dropout: Tuple[float, ...] = declared((0.0, 0.0), description='fault: [start, duration] of a measurement '
                              'dropout (the sensor has no value: empty positions published)',
                              unit='s', length=2, low=0.0, high=1e9, ros_name='fault.dropout')
    stuck_sensor: Tuple[float, ...] = declared((0.0, 0.0), description='fault: [start, duration] of a stuck '
                                   'sensor (it repeats the window\'s first sample)', unit='s',
                                   length=2, low=0.0, high=1e9, ros_name='fault.stuck_sensor')
    noise_spikes: Tuple[float, ...] = declared((0.0, 0.0, 0.1, 0.0), description='fault: [start, duration, '
                                   'period, amplitude]: every period one sample off by '
                                   '+-amplitude on every angle (alternating sign)',
                                   unit='s, s, s, rad', length=4, low=0.0, high=1e9,
                                   ros_name='fault.noise_spikes')
    actuator2_zero: Tuple[float, ...] = declared((0.0, 0.0), description='fault: [start, duration] of '
                                     'actuator 2 stuck at zero torque', unit='s', length=2,
                                     low=0.0, high=1e9, ros_name='fault.actuator2_zero')
    given: Optional[frozenset] = given_field()   # the fields set explicitly (None: not known)

    def __post_init__(self) -> None:
        """Coerce and check every field; raise :class:`SimConfigError` naming the first bad one."""
        set_ = object.__setattr__
        validate_declared(self, lambda name, reason: SimConfigError(f'{name} {reason}'))
        if self.model.robot != PAPER:
            _size_defaults(self)
        n, m = self.model.state_dim, self.model.input_dim
        for name, size in (('initial_state', n), ('disturbance_torque', m),
                           ('stale_damping', m)):
            if len(getattr(self, name)) != size:
                raise SimConfigError(f'{name} must have {size} entries for robot '
                                     f'{self.model.robot!r}, got {len(getattr(self, name))}')
        set_(self, 'torque_pulses', _checked_pulses(self.torque_pulses))
        set_(self, 'bars', _checked_bars(self.bars))
        if self.noise_spikes[1] > 0.0 and self.noise_spikes[2] <= 0.0:
            raise SimConfigError(f'noise_spikes: the period must be > 0 s, got '
                                 f'{self.noise_spikes[2]}')
        if self.plant_engine == 'mujoco' and self.bars is not None:
            raise SimConfigError("plant.engine 'mujoco' steps the one-pivot plant only (the "
                                 'hybrid plant with bars is ours)')
        if self.max_command < max(self.model.torque_limits):
            raise SimConfigError(f'max_command must be >= the torque limits '
                                 f'{self.model.torque_limits}, got {self.max_command}')

    @functools.cached_property
    def plant(self) -> RobotParams:
        """The true plant: ``model`` with masses, inertias, lengths, friction and limits scaled
        (the paper's robot; another robot's plant is its model)."""
        if self.model.robot != PAPER:
            return self.model
        try:
            return self.model.scaled(inertia_scale=self.inertia_scale, mass_scale=self.mass_scale,
                                     length_scale=self.length_scale,
                                     friction_scale=self.friction_scale,
                                     torque_limit_scale=self.torque_limit_scale)
        except ValueError as error:
            raise SimConfigError(str(error)) from error

    @property
    def actuator_gain(self) -> float:
        """``k_eff = k (1 - exp(-Ts / tau))`` of the actuator response (``k`` for ``tau = 0``)."""
        lag = 1.0 if self.actuator_time_constant == 0.0 else \
            -math.expm1(-self.step_size / self.actuator_time_constant)
        return self.actuator_response_gain * lag


_PLANT_SCALES = ('mass_scale', 'inertia_scale', 'length_scale', 'friction_scale',
                 'torque_limit_scale')


def _size_defaults(config: 'SimConfig') -> None:
    """Another robot: the paper-sized defaults sized by it, and no plant scaling.

    ``initial_state``: 0.1 rad off the robot's rest (:meth:`~brachiation_model.robots.
    RobotDescription.rest_angles`) on every actuated angle; ``disturbance_torque`` zeros;
    ``stale_damping`` 20 N m s/rad per actuator. The ``plant.*`` scales are for the paper's
    robot's parameters only (they must stay 1).
    """
    from brachiation_model.robots import cached_robot
    set_ = object.__setattr__
    n, m = config.model.state_dim, config.model.input_dim
    if not is_given(config, 'initial_state', _DEFAULT_X0):
        rest = cached_robot(config.model.robot).rest_angles()
        x0 = [0.0] * n
        for j, angle in enumerate(rest.tolist()):
            x0[2 * j] = angle + (0.1 if j in config.model.actuated_joints else 0.0)
        set_(config, 'initial_state', tuple(x0))
    if not is_given(config, 'disturbance_torque', (0.0, 0.0)):
        set_(config, 'disturbance_torque', (0.0,) * m)
    if not is_given(config, 'stale_damping', (20.0, 20.0)):
        set_(config, 'stale_damping', (20.0,) * m)
    for name in _PLANT_SCALES:
        if any(v != 1.0 for v in getattr(config, name)):
            raise SimConfigError(f'{name}: the plant scales apply to the paper robot\'s '
                                 f'parameters only (robot {config.model.robot!r})')


def in_window(window: Sequence[float], t: float) -> bool:
    """Whether ``t`` [s] is in ``[start, start + duration)`` of ``window = (start, duration, ...)``."""
    return window[1] > 0.0 and window[0] <= t < window[0] + window[1]


PULSE_FIELDS = 4
"""Entries per pulse in ``SimConfig.torque_pulses``: joint, centre [s], width [s], amplitude."""


def _checked_pulses(pulses) -> Optional[tuple]:
    """``torque_pulses`` as a tuple of ``(joint index 0|1, centre, width, amplitude)`` or None."""
    if pulses is None:
        return None
    if len(pulses) and isinstance(pulses[0], tuple):    # already checked (dataclasses.replace)
        return tuple(pulses)
    try:
        flat = [float(v) for v in pulses]
    except (TypeError, ValueError):
        raise SimConfigError(f'torque_pulses must be a list of numbers, got {pulses!r}') from None
    if len(flat) % PULSE_FIELDS or not all(math.isfinite(v) for v in flat):
        raise SimConfigError(f'torque_pulses must be finite [joint, centre, width, amplitude] '
                             f'quadruples, got {len(flat)} values')
    checked = []
    for i in range(0, len(flat), PULSE_FIELDS):
        joint, centre, width, amplitude = flat[i:i + PULSE_FIELDS]
        if joint not in (1.0, 2.0):
            raise SimConfigError(f'torque_pulses[{i}]: joint must be 1 or 2, got {joint:g}')
        if width <= 0.0:
            raise SimConfigError(f'torque_pulses[{i + 2}]: width must be > 0 s, got {width:g}')
        checked.append((int(joint) - 1, centre, width, amplitude))
    return tuple(checked) or None


def _checked_bars(bars) -> Optional[tuple]:
    """``bars`` as a tuple of ``(x, y)`` pairs [m] (at least 2 bars), or None for no bars."""
    if bars is None:
        return None
    if len(bars) and isinstance(bars[0], tuple):        # already checked (dataclasses.replace)
        return tuple(bars)
    try:
        flat = [float(v) for v in bars]
    except (TypeError, ValueError):
        raise SimConfigError(f'bars must be a list of numbers, got {bars!r}') from None
    if flat == [0.0]:
        return None
    if len(flat) % 2 or len(flat) < 4 or not all(math.isfinite(v) for v in flat):
        raise SimConfigError(f'bars must be finite [x, y] pairs of at least 2 bars, got '
                             f'{len(flat)} values')
    return tuple((flat[i], flat[i + 1]) for i in range(0, len(flat), 2))
