"""Scenario files: a documented YAML schema, validated on load (ROS-free).

Schema (``config/scenarios/*.yaml``; every key but ``name`` and ``setpoints`` is optional)::

    name: setpoint_4                 # str, used for output names
    description: ...                 # str, free text
    duration: 40.0                   # run length [s] (simulated time)
    control_period: 0.001            # Ts of plant step, estimator and controller [s] (default: the paper's 1 ms)
    sim_substeps: 1                  # RK4 sub-steps per period
    time_mode: lockstep              # lockstep | realtime
    model: {robot: paper}            # paper | acromonk | ricmonk | two_link | five_link | <path
                                     # to a .yaml / .urdf>: the robot of all three nodes (N
                                     # joints: theta has N angles, initial_state 2N entries)
    initial_state: [th1, th1d, th2, th2d, th3, th3d]   # [rad, rad/s]; default: 0.1 rad off
                                     # the first setpoint on each angle, at rest
    setpoints:                       # schedule, first at t = 0
      - {t: 0.0, theta: [th1, th2, th3]}     # [s], [rad]
      - {t: 20.0, theta: [...]}
    plant:                           # the TRUE robot: RobotParams fields (m1 … g) and
      inertia_scale: [1.0, 1.0, 1.0] # factors on I1..I3, mass_scale: factors on m1..m3,
                                     # length_scale: l1..l3, friction_scale: b1..b3,
                                     # torque_limit_scale: [s1, s2] on the actuator limits
      engine: rk4                    # rk4 (our model, RK4) | mujoco (the same robot stepped
                                     # by MuJoCo; not with a ladder)
    noise: {angle_sigma: 0.0, torque_sigma: 0.0, seed: 0}   # angle [rad] and torque [N·m] noise
    actuator: {time_constant: 0.0, response_gain: 1.0}       # lag tau [s]; u += k (u_cmd - u)
    sensor: {delay: 0.0}             # the sensor returns the angles of t - delay [s]
    disturbance: {torque: [d1, d2], start: 10.0, end: 12.0}   # added to T1, T2 [N·m], [s]
    pulses:                          # Gaussian torque pulses added to T1 or T2
      - {joint: 1, t: 2.0, width: 0.05, amplitude: 30.0}     # [-], centre [s], std [s], [N·m]
    ladder:                          # brachiation along a line of bars (the hybrid plant and
      swings: 10                     # the state machine node): bar 0 at the pivot (0, l1 + l2),
      spacing: 1.4                   # then `swings` bars `spacing` [m] apart at its height, or
      irregular: false               # irregular: spacing 1.1-1.7 m, ±0.2 m steps (seeded);
      seed: 0                        # gripper A starts on bar 0 (brachiation_model.ladder)
    faults:                          # each over [start, start + duration) of simulated time [s]
      dropout: {start: 2.0, duration: 0.2}            # the sensor has no value
      stuck_sensor: {start: 2.0, duration: 0.2}       # repeats the window's first sample
      noise_spikes: {start: 2.0, duration: 1.0, period: 0.1, amplitude: 2.0}  # [s], [rad]
      actuator2_zero: {start: 2.0, duration: 0.5}     # actuator 2 gives no torque
      estimator_divergence: {t: 2.0, offset: [2, 0, 0, 0, 0, 0]}   # x_hat += offset (offline)
      riccati_failure: {start: 2.0, duration: 1.0}    # every Riccati solve fails (offline)
      stale_commands: {start: 2.0, count: 200, torque: [0.0, 0.0]}  # one per tick (offline)
    controller: {...}                # controller_node parameter overrides (name: value)
    estimator: {...}                 # estimator_node parameter overrides (name: value)

The first four faults are the simulator's (node parameters ``fault.*``, so every run has them);
the last three act inside the estimator, the controller and the command path and are injected
by the offline loop only (:func:`~brachiation_experiments.offline_loop.run_offline`);
``brachiation-run`` refuses a scenario with them. docs/reliability.md: behaviour and recovery.

Angles can be written as numbers or as expressions of ``pi`` (``"pi/5"``, ``"pi/2 - pi/5"``).
Unknown keys and bad values raise :class:`ScenarioError` naming the key.
"""
from __future__ import annotations

import ast
import dataclasses
import enum
import math
import operator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from brachiation_model.bounded_yaml import YamlFileError, load_bounded_yaml
from brachiation_model import ModelParameterError, RobotParams
from brachiation_model.declaration import check_field, check_known_keys
from brachiation_model.ladder import ladder_bars
from brachiation_model.paper import Setpoint
from brachiation_model.sampling import SAMPLE_PERIOD
from brachiation_model.state_ranges import MAX_ABS_SETPOINT_ANGLE
from brachiation_sim.plant_engine import ENGINES
from brachiation_sim.sim_config import SimConfig

TIME_MODES = ('lockstep', 'realtime')
MAX_DURATION = 86_400.0
"""Longest run [s] of simulated time (a day: 8.6e7 ticks at 1 kHz; beyond is a typo)."""
MAX_SETPOINTS = 100      # brachiation_common.qos.MAX_SETPOINT_SCHEDULE
MAX_ABS_ANGLE = MAX_ABS_SETPOINT_ANGLE   # [rad] a setpoint's range, as the controller's
"""Largest |setpoint angle| [rad]: the controller's own setpoint check
(``brachiation_control.setpoint_queue``), so a schedule it would reject fails on load."""
_PLANT_SCALES = {'inertia_scale': 3, 'mass_scale': 3, 'length_scale': 3, 'friction_scale': 3,
                 'torque_limit_scale': 2}
"""Plant scale factors (:meth:`RobotParams.scaled`) and their lengths."""
_PLANT_FIELDS = ({f.name for f in dataclasses.fields(RobotParams)} | set(_PLANT_SCALES)
                 | {'engine'})


class ScenarioError(ValueError):
    """A scenario file that does not follow the schema; the message names the key."""


@dataclass(frozen=True)
class Disturbance:
    """External torque ``torque`` [N·m] added to [T1, T2] for ``start ≤ t < end`` [s]."""

    torque: tuple = (0.0, 0.0)
    start: float = 0.0
    end: float = 0.0


@dataclass(frozen=True)
class TorquePulse:
    """Gaussian torque pulse ``amplitude * exp(-(t - t_c)^2 / (2 width^2))`` on ``joint`` (1 | 2).

    ``t`` is the centre [s], ``width`` the standard deviation [s], ``amplitude`` [N·m].
    """

    joint: int
    t: float
    width: float
    amplitude: float


@dataclass(frozen=True)
class Faults:
    """Faults of a scenario (module docstring): windows ``(start, duration)`` [s], or None (off).

    ``noise_spikes`` is ``(start, duration, period, amplitude)`` [s, s, s, rad];
    ``estimator_divergence`` is ``(t, offset)`` with ``offset`` (6,) added to the estimate at
    ``t`` [rad, rad/s]; ``stale_commands`` is ``(start, count, torque)``: ``count`` ticks from
    ``start`` whose command is replaced by the stale ``torque`` [N m].
    """

    dropout: tuple | None = None
    stuck_sensor: tuple | None = None
    noise_spikes: tuple | None = None
    actuator2_zero: tuple | None = None
    estimator_divergence: tuple | None = None
    riccati_failure: tuple | None = None
    stale_commands: tuple | None = None

    @property
    def offline_only(self) -> list[str]:
        """The faults set here that only the offline loop injects."""
        return [name for name in OFFLINE_FAULTS if getattr(self, name) is not None]


SIM_FAULTS = ('dropout', 'stuck_sensor', 'noise_spikes', 'actuator2_zero')
"""Faults of the simulator (its ``fault.*`` parameters)."""
OFFLINE_FAULTS = ('estimator_divergence', 'riccati_failure', 'stale_commands')
"""Faults injected by the offline loop only."""
_FAULT_KEYS = {'dropout': ('start', 'duration'), 'stuck_sensor': ('start', 'duration'),
               'noise_spikes': ('start', 'duration', 'period', 'amplitude'),
               'actuator2_zero': ('start', 'duration'), 'riccati_failure': ('start', 'duration'),
               'estimator_divergence': ('t', 'offset'),
               'stale_commands': ('start', 'count', 'torque')}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the meaning of each field)."""

    name: str
    setpoints: tuple
    description: str = ''
    duration: float = 40.0
    control_period: float = SAMPLE_PERIOD.paper   # the paper's Ts (brachiation_model.sampling)
    sim_substeps: int = 1
    time_mode: str = 'lockstep'
    initial_state: tuple = ()
    plant: Mapping[str, Any] = field(default_factory=dict)
    angle_sigma: float = 0.0
    seed: int = 0
    disturbance: Disturbance | None = None
    controller: Mapping[str, Any] = field(default_factory=dict)
    estimator: Mapping[str, Any] = field(default_factory=dict)
    torque_sigma: float = 0.0
    actuator_time_constant: float = 0.0
    actuator_response_gain: float = 1.0
    measurement_delay: float = 0.0
    pulses: tuple = ()
    ladder: Mapping[str, Any] = field(default_factory=dict)
    model: Mapping[str, Any] = field(default_factory=dict)

    @property
    def robot(self) -> str:
        """``model.robot``: the robot of all three nodes (``'paper'`` by default)."""
        return self.model.get('robot', 'paper')

    def bars(self):
        """Bar positions ``(K, 2)`` [m] of the ``ladder`` (None without one)."""
        if not self.ladder:
            return None
        return ladder_bars(self.ladder['swings'], self.ladder['spacing'],
                           height=self.plant_params().l1 + self.plant_params().l2,
                           irregular=self.ladder['irregular'], seed=self.ladder['seed'])
    faults: Faults = field(default_factory=Faults)

    def plant_params(self) -> RobotParams:
        """The true plant's :class:`RobotParams` (overrides and scales applied)."""
        fields = {k: v for k, v in self.plant.items() if k not in _PLANT_SCALES and k != 'engine'}
        if self.robot != 'paper':        # another robot is its own plant (no scales)
            return RobotParams(**fields, robot=self.robot)
        return RobotParams(**fields).scaled(**{k: v for k, v in self.plant.items()
                                               if k in _PLANT_SCALES})

    @property
    def plant_engine(self) -> str:
        """``plant.engine``: what steps the true plant, ``'rk4'`` (ours, default) or
        ``'mujoco'`` (:mod:`brachiation_sim.plant_engine`)."""
        return self.plant.get('engine', 'rk4')

    def with_changes(self, **changes) -> 'Scenario':
        """A copy with some fields replaced (re-validated)."""
        return validate_scenario({**_as_mapping(self), **changes})


_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.USub: operator.neg, ast.UAdd: operator.pos}


def _eval(node: ast.AST) -> float:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id == 'pi':
        return math.pi
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_eval(node.left), _eval(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_eval(node.operand))
    raise ValueError('only numbers, pi, + - * / are allowed')


def number(value: Any, key: str) -> float:
    """A finite float from a number or a ``pi`` expression string; ScenarioError names ``key``."""
    try:
        if isinstance(value, bool):
            raise ValueError('a boolean is not a number')
        result = _eval(ast.parse(value, mode='eval').body) if isinstance(value, str) \
            else float(value)
    except (ValueError, TypeError, SyntaxError, ZeroDivisionError) as error:
        raise ScenarioError(f'{key}: not a number: {value!r} ({error})') from None
    if not math.isfinite(result):
        raise ScenarioError(f'{key}: must be finite, got {value!r}')
    return result


def _vector(value: Any, length: int, key: str) -> tuple:
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise ScenarioError(f'{key}: expected a list of {length} numbers, got {value!r}')
    return tuple(number(v, f'{key}[{i}]') for i, v in enumerate(value))


def _check_keys(mapping: Any, allowed: set, key: str) -> Mapping:
    if not isinstance(mapping, Mapping):
        raise ScenarioError(f'{key}: expected a mapping, got {mapping!r}')
    check_known_keys(mapping, allowed, lambda name, reason: ScenarioError(f'{name}: {reason}'),
                     where=f'{key}.' if key != 'scenario' else '')
    return mapping


_NESTED_FIELDS = {'angle_sigma': 'noise', 'torque_sigma': 'noise', 'seed': 'noise',
                  'actuator_time_constant': 'actuator', 'actuator_response_gain': 'actuator',
                  'measurement_delay': 'sensor'}
"""Scenario fields written inside a YAML section (``noise.angle_sigma``, ``sensor.delay``, ...)."""
_TOP_KEYS = ({f.name for f in dataclasses.fields(Scenario)} - set(_NESTED_FIELDS)
             | set(_NESTED_FIELDS.values()))


def _non_negative(section: Mapping, key: str, where: str, default: float = 0.0) -> float:
    value = number(section.get(key, default), f'{where}.{key}')
    if value < 0:
        raise ScenarioError(f'{where}.{key}: must be >= 0, got {value}')
    return value


def _sim_setting(section: Mapping, key: str, where: str, field_name: str, default: Any) -> Any:
    """``section[key]`` checked as the simulator's declared ``field_name`` (its one range).

    A float setting may be a ``pi`` expression (:func:`number`); ``ScenarioError`` names the
    scenario key (``where.key``).
    """
    name = f'{where}.{key}' if where else key
    value = section.get(key, default)
    if isinstance(default, float):
        value = number(value, name)
    value = check_field(SimConfig, field_name, value,
                        lambda _, reason: ScenarioError(f'{name}: {reason}'))
    return value.value if isinstance(value, enum.Enum) else value


def _pulses(raw: Any) -> tuple:
    if not isinstance(raw, list):
        raise ScenarioError(f'pulses: a list of {{joint, t, width, amplitude}}, got {raw!r}')
    pulses = []
    for i, item in enumerate(raw):
        key = f'pulses[{i}]'
        _check_keys(item, {'joint', 't', 'width', 'amplitude'}, key)
        if item.get('joint') not in (1, 2) or isinstance(item.get('joint'), bool):
            raise ScenarioError(f'{key}.joint: 1 or 2 (the actuated joints), got '
                                f'{item.get("joint")!r}')
        width = number(item.get('width', 0.0), f'{key}.width')
        if width <= 0:
            raise ScenarioError(f'{key}.width: must be > 0 s, got {width}')
        pulses.append(TorquePulse(joint=item['joint'], t=number(item.get('t', 0.0), f'{key}.t'),
                                  width=width,
                                  amplitude=number(item.get('amplitude', 0.0),
                                                   f'{key}.amplitude')))
    return tuple(pulses)


def _faults(raw: Any) -> Faults:
    """The ``faults`` section: every window ``start >= 0``, ``duration > 0`` (module docstring)."""
    section = _check_keys(raw, set(_FAULT_KEYS), 'faults')
    faults = {}
    for name, item in section.items():
        key = f'faults.{name}'
        _check_keys(item, set(_FAULT_KEYS[name]), key)
        missing = [k for k in _FAULT_KEYS[name] if k not in item]
        if missing:
            raise ScenarioError(f'{key}.{missing[0]}: required (keys: {list(_FAULT_KEYS[name])})')
        if name == 'estimator_divergence':
            faults[name] = (_non_negative(item, 't', key), _vector(item['offset'], 6,
                                                                  f'{key}.offset'))
            continue
        start = _non_negative(item, 'start', key)
        if name == 'stale_commands':
            count = item['count']
            if not isinstance(count, int) or isinstance(count, bool) or count < 1:
                raise ScenarioError(f'{key}.count: an integer >= 1, got {count!r}')
            faults[name] = (start, count, _vector(item['torque'], 2, f'{key}.torque'))
            continue
        values = [start] + [_non_negative(item, k, key) for k in _FAULT_KEYS[name][1:]]
        if values[1] <= 0.0:
            raise ScenarioError(f'{key}.duration: must be > 0 s, got {values[1]}')
        if name == 'noise_spikes' and values[2] <= 0.0:
            raise ScenarioError(f'{key}.period: must be > 0 s, got {values[2]}')
        faults[name] = tuple(values)
    return Faults(**faults)


def validate_scenario(raw: Mapping[str, Any]) -> Scenario:
    """Check a scenario mapping against the schema and return the :class:`Scenario`."""
    raw = _check_keys(raw, _TOP_KEYS, 'scenario')
    if 'name' not in raw or not isinstance(raw['name'], str) or not raw['name']:
        raise ScenarioError('name: a non-empty string is required')
    duration = number(raw.get('duration', 40.0), 'duration')
    if not 0 < duration <= MAX_DURATION:
        raise ScenarioError(f'duration: must be in (0, {MAX_DURATION:g}] s, got {duration}')
    # The keys that become simulator settings are checked by SimConfig's declarations.
    period = _sim_setting(raw, 'control_period', '', 'step_size', SAMPLE_PERIOD.paper)
    substeps = _sim_setting(raw, 'sim_substeps', '', 'substeps', 1)
    mode = _sim_setting(raw, 'time_mode', '', 'time_mode', 'lockstep')

    model = dict(_check_keys(raw.get('model', {}), {'robot'}, 'model'))
    if not isinstance(model.get('robot', 'paper'), str):
        raise ScenarioError(f"model.robot: a robot name or path, got {model['robot']!r}")
    try:
        joints = RobotParams(robot=model.get('robot', 'paper')).state_dim // 2
    except ModelParameterError as error:
        raise ScenarioError(f'model.robot: {error}') from None

    schedule = raw.get('setpoints')
    if not isinstance(schedule, list) or not schedule:
        raise ScenarioError('setpoints: a non-empty list of {t, theta} is required')
    setpoints = []
    for i, item in enumerate(schedule):
        key = f'setpoints[{i}]'
        _check_keys(item, {'t', 'theta'}, key)
        if 't' not in item or 'theta' not in item:
            raise ScenarioError(f'{key}: needs both t and theta')
        theta = _vector(item['theta'], joints, f'{key}.theta')
        if not all(abs(v) <= MAX_ABS_ANGLE for v in theta):
            raise ScenarioError(f'{key}.theta: every angle within ±2π rad, got {list(theta)}')
        setpoints.append(Setpoint(t=number(item['t'], f'{key}.t'), theta=theta))
    times = [s.t for s in setpoints]
    if times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
        raise ScenarioError(f'setpoints: times must start at 0 and increase, got {times}')
    if len(setpoints) > MAX_SETPOINTS:
        raise ScenarioError(f'setpoints: at most {MAX_SETPOINTS} (the schedule is published '
                            f'latched, with room for that many), got {len(setpoints)}')

    if 'initial_state' in raw:
        initial = _vector(raw['initial_state'], 2 * joints, 'initial_state')
    else:                                  # 0.1 rad off the first setpoint, at rest
        initial = tuple(v for angle in setpoints[0].theta for v in (angle + 0.1, 0.0))

    plant = dict(_check_keys(raw.get('plant', {}), _PLANT_FIELDS, 'plant'))
    for key, length in _PLANT_SCALES.items():
        if key in plant:
            plant[key] = _vector(plant[key], length, f'plant.{key}')
    if plant.get('engine', 'rk4') not in ENGINES:
        raise ScenarioError(f"plant.engine: one of {', '.join(ENGINES)}, got {plant['engine']!r}")
    for key in set(plant) - set(_PLANT_SCALES) - {'engine'}:
        plant[key] = number(plant[key], f'plant.{key}')

    noise = _check_keys(raw.get('noise', {}), {'angle_sigma', 'torque_sigma', 'seed'}, 'noise')
    sigma = _sim_setting(noise, 'angle_sigma', 'noise', 'angle_noise_sigma', 0.0)
    torque_sigma = _sim_setting(noise, 'torque_sigma', 'noise', 'torque_noise_sigma', 0.0)
    seed = _sim_setting(noise, 'seed', 'noise', 'seed', 0)
    actuator = _check_keys(raw.get('actuator', {}), {'time_constant', 'response_gain'},
                           'actuator')
    time_constant = _sim_setting(actuator, 'time_constant', 'actuator',
                                 'actuator_time_constant', 0.0)
    response_gain = _sim_setting(actuator, 'response_gain', 'actuator', 'actuator_response_gain',
                                 1.0)
    sensor = _check_keys(raw.get('sensor', {}), {'delay'}, 'sensor')
    delay = _sim_setting(sensor, 'delay', 'sensor', 'measurement_delay', 0.0)
    pulses = _pulses(raw.get('pulses', []))
    faults = _faults(raw.get('faults', {}))

    disturbance = None
    if raw.get('disturbance') is not None:
        d = _check_keys(raw['disturbance'], {'torque', 'start', 'end'}, 'disturbance')
        disturbance = Disturbance(torque=_vector(d.get('torque', [0, 0]), 2, 'disturbance.torque'),
                                  start=number(d.get('start', 0.0), 'disturbance.start'),
                                  end=number(d.get('end', duration), 'disturbance.end'))
    for key in ('controller', 'estimator'):   # names checked against the nodes' parameters later
        section = raw.get(key, {})
        _check_keys(section, set(section) if isinstance(section, Mapping) else set(), key)
    ladder = {}
    if raw.get('ladder'):
        section = _check_keys(raw['ladder'], {'swings', 'spacing', 'irregular', 'seed'}, 'ladder')
        swings, ladder_seed = section.get('swings', 10), section.get('seed', 0)
        for key, value in (('swings', swings), ('seed', ladder_seed)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ScenarioError(f'ladder.{key}: a non-negative integer, got {value!r}')
        if swings < 1:
            raise ScenarioError(f'ladder.swings: at least 1, got {swings}')
        spacing = number(section.get('spacing', 1.4), 'ladder.spacing')
        if not 0.0 < spacing < 2.0:
            raise ScenarioError(f'ladder.spacing: in (0, 2) m (below l1 + l2), got {spacing}')
        if not isinstance(section.get('irregular', False), bool):
            raise ScenarioError(f"ladder.irregular: true or false, got {section['irregular']!r}")
        ladder = {'swings': swings, 'spacing': spacing,
                  'irregular': section.get('irregular', False), 'seed': ladder_seed}
        if plant.get('engine', 'rk4') != 'rk4':
            raise ScenarioError('plant.engine: a ladder runs on our hybrid plant only (rk4)')

    scenario = Scenario(
        name=raw['name'], description=str(raw.get('description', '')), duration=duration,
        control_period=period, sim_substeps=substeps, time_mode=mode, initial_state=initial,
        setpoints=tuple(setpoints), plant=plant, angle_sigma=sigma, seed=seed,
        disturbance=disturbance, controller=dict(raw.get('controller', {})),
        estimator=dict(raw.get('estimator', {})), torque_sigma=torque_sigma,
        actuator_time_constant=time_constant, actuator_response_gain=response_gain,
        measurement_delay=delay, pulses=pulses, ladder=ladder,
        faults=faults, model=model)
    try:
        scenario.plant_params()
    except ModelParameterError as error:
        raise ScenarioError(f'plant: {error}') from None
    return scenario


def _as_mapping(scenario: Scenario) -> dict:
    raw = {k: v for k, v in dataclasses.asdict(scenario).items()
           if k not in _NESTED_FIELDS and k not in ('disturbance', 'faults')}
    raw['faults'] = {name: dict(zip(_FAULT_KEYS[name], value))
                     for name, value in dataclasses.asdict(scenario.faults).items()
                     if value is not None}
    raw['setpoints'] = [{'t': s.t, 'theta': list(s.theta)} for s in scenario.setpoints]
    raw['pulses'] = [dataclasses.asdict(p) for p in scenario.pulses]
    raw['noise'] = {'angle_sigma': scenario.angle_sigma, 'torque_sigma': scenario.torque_sigma,
                    'seed': scenario.seed}
    raw['actuator'] = {'time_constant': scenario.actuator_time_constant,
                       'response_gain': scenario.actuator_response_gain}
    raw['sensor'] = {'delay': scenario.measurement_delay}
    if scenario.disturbance is not None:
        raw['disturbance'] = dataclasses.asdict(scenario.disturbance)
    return raw


def load_scenario(path: Path | str) -> Scenario:
    """Read and validate a scenario YAML file."""
    path = Path(path)
    try:
        raw = load_bounded_yaml(path)
    except YamlFileError as error:
        raise ScenarioError(str(error)) from None
    try:
        return validate_scenario(raw)
    except ScenarioError as error:
        raise ScenarioError(f'{path.name}: {error}') from None
