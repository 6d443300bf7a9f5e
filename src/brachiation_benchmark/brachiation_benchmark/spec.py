r"""What the robustness benchmark runs: the task, the categories and their values, the pairs.

**Task.** From hanging at rest (``x0 = [pi/2, 0, 0, 0, 0, 0]``, task ``rest``) or from 0.2 rad off
the setpoint on every angle at rest (task ``offset``), reach and hold a setpoint of the
passive-equilibrium family ``theta_d(a) = [pi/a, 2 pi/a, pi/2 - pi/a]`` (``theta1 + theta3 =
pi/2``) for ``DURATION`` = 15 s at ``Ts`` = 2 ms. The benchmark's member is ``a = 4``
(``[pi/4, pi/2, pi/4]``), whose holding torque (about -10.4 and 3.5 N m) is reachable within the
nominal limits (200, 300 N m) and, in category 8, down to 10 % of them.

**Categories** (each swept over 21 values; the plant changes, the controller and the filter keep
the nominal model):

====================  ======================================================================
``model``             each of m1-m3, I1-I3, b1-b3, l1-l3 times 0.5 ... 1.5, one at a time
``angle_noise``       sigma 0 ... 2e-2 rad, 10 seeds per level
``torque_noise``      sigma 0 ... 20 N m, 10 seeds per level
``actuator``          first-order lag tau 0 ... 50 ms, and response gain k 0.1 ... 2
``delay``             measurement delay 0 ... 40 ms
``perturbation``      50 random profiles of 3 Gaussian torque pulses per joint
                      (widths 50-100 ms, |amplitude| <= 60 N m, centres in 0.5 ... 10 s)
``control_rate``      50 Hz ... 2 kHz (log-spaced; the plant integrates in steps <= 2 ms)
``torque_limit``      10 ... 100 % of the nominal limits
====================  ======================================================================

A :class:`Case` is one run: a pure function of its fields (the seed included), so its result can
be cached by a hash of them. ROS-free: the standard library and numpy only.
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

__all__ = ['DURATION', 'CONTROL_PERIOD', 'SETPOINT_A', 'SETPOINT', 'TASKS', 'CATEGORIES',
           'MODEL_PARAMETERS', 'LEVELS', 'SEEDS_PER_LEVEL', 'PROFILES', 'CONTROLLERS', 'FILTERS',
           'NOISE_TUNING', 'ISSUE_PAIRS',
           'Case', 'BenchmarkSpec', 'QUICK', 'FULL', 'task_state', 'pulse_profile', 'levels',
           'cases', 'BenchmarkSpecError']

DURATION = 15.0
MAX_DURATION = 3600.0
"""Longest run of a benchmark selection [s] (an absurd ``--duration`` is refused, not run)."""
MAX_SEEDS = 1000
MAX_PROFILES = 1000
"""Length of every run [s]."""
CONTROL_PERIOD = 0.002
"""Nominal Ts of plant step, filter and controller [s] (500 Hz)."""
PLANT_STEP_MAX = 0.002
"""Longest RK4 step of the plant [s]: slower control rates integrate in sub-steps."""
SETPOINT_A = 4.0
"""The member ``a`` of the setpoint family the benchmark holds."""
SETPOINT = (math.pi / SETPOINT_A, 2.0 * math.pi / SETPOINT_A, math.pi / 2.0 - math.pi / SETPOINT_A)
"""``theta_d = [pi/a, 2 pi/a, pi/2 - pi/a]`` [rad] (a passive equilibrium)."""
OFFSET = 0.2
"""Initial angle offset of the ``offset`` task on every joint [rad]."""
TASKS = ('rest', 'offset')
CATEGORIES = ('model', 'angle_noise', 'torque_noise', 'actuator', 'delay', 'perturbation',
              'control_rate', 'torque_limit')
MODEL_PARAMETERS = ('m1', 'm2', 'm3', 'I1', 'I2', 'I3', 'b1', 'b2', 'b3', 'l1', 'l2', 'l3')
LEVELS = 21
"""Values per swept category."""
SEEDS_PER_LEVEL = 10
"""Noise seeds per level of the noise categories (a level passes when > 50 % of them do)."""
PROFILES = 50
"""Random pulse profiles of the perturbation category."""
PULSES_PER_JOINT = 3
NOISE_CATEGORIES = ('angle_noise', 'torque_noise')

_SCALE_OF = {'m': 'mass_scale', 'I': 'inertia_scale', 'b': 'friction_scale', 'l': 'length_scale'}

CONTROLLERS = {
    'ours': {},
    'paper': {'use_feedforward': False, 'integral_gain': [0.0, 0.0],
              'linearize_at': 'last_control', 'max_angle_error': 0.0, 'wrap_angles': False},
    'lqr': {'controller_type': 'lqr'},
    'pd': {'controller_type': 'pd'},
    'mpc': {'controller_type': 'mpc'},
}
"""Built-in controllers: controller-node parameter overrides. ``ours``: our defaults; ``paper``:
the paper's law exactly (``u = -K e``: no feedforward, no integral, linearised at the last
control, no error limit, no angle wrapping); ``lqr``: fixed LQR gain at the setpoint; ``pd``:
PD + gravity; ``mpc``: the nonlinear MPC baseline (``brachiation_control.mpc_controller``). Their other settings are our defaults."""

NOISE_TUNING = {'Q': [1e-8, 1e-2, 1e-8, 1e-2, 1e-8, 1e-2], 'R': [1e-3, 1e-3, 1e-3],
                'theta': 0.0, 'bias_time_constant': 1.0}
"""The estimator tuned for angle noise and plant mismatch together (docs/benchmark.md, "Tuning
for noise"): process-noise intensity 1e-2 rad^2/s^3 on the rates (100x below the default),
``R`` for sigma ~ 0.03 rad, ``theta = 0`` (with this low ``Q`` the H-infinity term at theta = 10
makes the estimation error grow ten-fold every 3 ms on the paper's setpoint 1, noise-free) and
the angle-bias correction (tau_b = 1 s) that keeps a wrong model from biasing the
low-bandwidth filter's angles. Not the suite's default (the paper reproduction keeps its
tuning)."""

FILTERS = {
    'hinf': {},
    'ekf': {'theta': 0.0},
    'fd': None,
    'tuned': NOISE_TUNING,
}
"""Built-in filters: estimator-node overrides; ``fd`` (None) is
:class:`~brachiation_estimator.finite_difference.FiniteDifferenceEstimator`; ``tuned`` is our
H-infinity filter with :data:`NOISE_TUNING`."""

ISSUE_PAIRS = tuple(f'{c}+{f}' for c in CONTROLLERS for f in ('hinf', 'ekf', 'fd'))
"""The issue's table: every built-in controller with our filter, the EKF and finite
differences."""


class BenchmarkSpecError(ValueError):
    """A benchmark selection that cannot be run; the message names the setting."""


def _sweep(category: str, count: int = LEVELS) -> np.ndarray:
    """The 21 values of a swept category (or of one of its two actuator sweeps)."""
    return {
        'model': lambda: np.linspace(0.5, 1.5, count),
        'angle_noise': lambda: np.linspace(0.0, 2e-2, count),
        'torque_noise': lambda: np.linspace(0.0, 20.0, count),
        'actuator_lag': lambda: np.linspace(0.0, 0.05, count),
        'actuator_gain': lambda: np.linspace(0.1, 2.0, count),
        'delay': lambda: np.linspace(0.0, 0.04, count),
        'control_rate': lambda: np.geomspace(50.0, 2000.0, count),
        'torque_limit': lambda: np.linspace(0.1, 1.0, count),
    }[category]()


def levels(category: str, indices: Optional[Sequence[int]] = None) -> list[float]:
    """Values of a sweep (``indices`` into the 21, default all), as plain floats."""
    values = _sweep(category)
    chosen = range(LEVELS) if indices is None else indices
    return [float(values[i]) for i in chosen]


def task_state(task: str) -> tuple:
    """Initial state of ``task`` [rad, rad/s]."""
    if task == 'rest':
        return (math.pi / 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if task == 'offset':
        th = SETPOINT
        return (th[0] + OFFSET, 0.0, th[1] + OFFSET, 0.0, th[2] + OFFSET, 0.0)
    raise BenchmarkSpecError(f'task: one of {TASKS}, got {task!r}')


def pulse_profile(profile: int) -> list[dict]:
    """Perturbation profile ``profile``: 3 Gaussian pulses per joint (scenario ``pulses`` items).

    Drawn from a generator seeded by the profile number: centres uniform in [0.5, 10] s, widths
    (standard deviations) uniform in [50, 100] ms, amplitudes uniform in [-60, 60] N m.
    """
    rng = np.random.default_rng((2026, profile))
    pulses = []
    for joint in (1, 2):
        for _ in range(PULSES_PER_JOINT):
            pulses.append({'joint': joint, 't': float(rng.uniform(0.5, 10.0)),
                           'width': float(rng.uniform(0.05, 0.1)),
                           'amplitude': float(rng.uniform(-60.0, 60.0))})
    return pulses


@dataclass(frozen=True)
class Case:
    """One benchmark run (all fields JSON-able; the run is a pure function of them).

    Attributes
    ----------
    category : str
        One of :data:`CATEGORIES`.
    label : str
        What is swept: a model parameter (``'m1'``), ``'lag'`` / ``'gain'`` (actuator), or the
        category name.
    value : float
        The swept value (a factor, sigma, tau, k, delay [s], rate [Hz], limit fraction or the
        profile number).
    seed : int
        Seed of the plant's noise.
    task : str
        ``'rest'`` or ``'offset'``.
    controller, filter : str
        Names of the pair (:data:`CONTROLLERS` or a user's, :data:`FILTERS`).
    controller_factory : str
        ``'module:function'`` of a user's controller (``''``: a built-in one).
    filter_params : str
        JSON of estimator-node overrides of a tuning variant of our filter (``''``: a built-in
        filter), e.g. ``'{"Q": [1e-8, 0.1, 1e-8, 0.1, 1e-8, 0.1]}'``.
    duration : float
        Run length [s] (:data:`DURATION`; shorter only in tests).
    """

    category: str
    label: str
    value: float
    seed: int
    task: str
    controller: str
    filter: str
    controller_factory: str = ''
    duration: float = DURATION
    filter_params: str = ''

    @property
    def pair(self) -> str:
        """``'<controller>+<filter>'``."""
        return f'{self.controller}+{self.filter}'

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def ticks(self) -> int:
        """Control ticks of the run (its cost, up to the pair's cost per tick)."""
        rate = self.value if self.category == 'control_rate' else 1.0 / CONTROL_PERIOD
        return int(round(self.duration * rate))

    def scenario(self) -> dict:
        """The scenario mapping of this run (for ``validate_scenario``)."""
        period = CONTROL_PERIOD
        raw: dict = {'name': f'bench_{self.category}_{self.label}_{self.value:g}_{self.seed}',
                     'duration': self.duration, 'initial_state': list(task_state(self.task)),
                     'setpoints': [{'t': 0.0, 'theta': list(SETPOINT)}],
                     'noise': {'seed': self.seed}}
        category, value = self.category, self.value
        if category == 'model':
            scale = [1.0, 1.0, 1.0]
            scale[int(self.label[1]) - 1] = value
            raw['plant'] = {_SCALE_OF[self.label[0]]: scale}
        elif category == 'angle_noise':
            raw['noise']['angle_sigma'] = value
        elif category == 'torque_noise':
            raw['noise']['torque_sigma'] = value
        elif category == 'actuator':
            key = 'time_constant' if self.label == 'lag' else 'response_gain'
            raw['actuator'] = {key: value}
        elif category == 'delay':
            raw['sensor'] = {'delay': value}
        elif category == 'perturbation':
            raw['pulses'] = pulse_profile(int(value))
        elif category == 'control_rate':
            period = 1.0 / value
        elif category == 'torque_limit':
            raw['plant'] = {'torque_limit_scale': [value, value]}
        else:
            raise BenchmarkSpecError(f'category: one of {CATEGORIES}, got {category!r}')
        raw['control_period'] = period
        raw['sim_substeps'] = max(1, int(math.ceil(period / PLANT_STEP_MAX - 1e-9)))
        raw['controller'] = dict(CONTROLLERS.get(self.controller, {}))
        raw['estimator'] = {**(FILTERS.get(self.filter) or {}),
                            **(json.loads(self.filter_params) if self.filter_params else {})}
        return raw


@dataclass(frozen=True)
class BenchmarkSpec:
    """A selection of the benchmark: which values, seeds, tasks and pairs.

    ``indices`` picks values out of each 21-value sweep (None: all 21); ``model_parameters`` the
    swept model parameters; ``seeds`` the seeds per noise level (from ``seed_offset`` on:
    held-out seeds for a tuning study); ``profiles`` the number of pulse
    profiles; ``pairs`` ``'<controller>+<filter>'`` names.
    """

    pairs: tuple = ISSUE_PAIRS + ('ours+tuned',)
    tasks: tuple = TASKS
    categories: tuple = CATEGORIES
    indices: Optional[tuple] = None
    model_parameters: tuple = MODEL_PARAMETERS
    seeds: int = SEEDS_PER_LEVEL
    seed_offset: int = 0
    profiles: int = PROFILES
    duration: float = DURATION
    factories: tuple = ()      # ((controller name, 'module:function'), ...) of users' controllers
    filter_variants: tuple = ()  # ((filter name, JSON of estimator overrides), ...)

    def __post_init__(self) -> None:
        known = set(CONTROLLERS) | {name for name, _ in self.factories}
        filters = set(FILTERS) | {name for name, _ in self.filter_variants}
        for name, text in self.filter_variants:
            try:
                if not isinstance(json.loads(text), dict):
                    raise ValueError('not a mapping')
            except ValueError as error:
                raise BenchmarkSpecError(f'filter {name!r}: a JSON mapping of estimator '
                                         f'parameters is needed ({error})') from None
        for pair in self.pairs:
            controller, _, flt = pair.partition('+')
            if controller not in known or flt not in filters:
                raise BenchmarkSpecError(f'pair {pair!r}: expected <controller>+<filter> with a '
                                         f'controller of {sorted(known)} and a filter of '
                                         f'{sorted(filters)}')
        for name in self.categories:
            if name not in CATEGORIES:
                raise BenchmarkSpecError(f'category {name!r}: one of {CATEGORIES}')
        for task in self.tasks:
            task_state(task)
        for name in self.model_parameters:
            if name not in MODEL_PARAMETERS:
                raise BenchmarkSpecError(f'model parameter {name!r}: one of {MODEL_PARAMETERS}')
        if self.indices is not None and any(not 0 <= i < LEVELS for i in self.indices):
            raise BenchmarkSpecError(f'indices must be in 0..{LEVELS - 1}, got {self.indices}')
        for name, high in (('seeds', MAX_SEEDS), ('profiles', MAX_PROFILES),
                           ('seed_offset', 2**31 - 1)):
            value = getattr(self, name)
            low = 0 if name == 'seed_offset' else 1
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise BenchmarkSpecError(f'{name} must be an integer in {low}..{high}, '
                                         f'got {value!r}')
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
                and 0.0 < self.duration <= MAX_DURATION):
            raise BenchmarkSpecError(f'duration must be in (0, {MAX_DURATION:g}] s, got '
                                     f'{self.duration!r}')


FULL = BenchmarkSpec()
"""The whole benchmark: 16 pairs (the issue's 15 and ``ours+tuned``) x 2 tasks x 827 runs."""
QUICK = BenchmarkSpec(pairs=('ours+hinf',), tasks=('rest',), indices=(5, 15),
                      model_parameters=('m1', 'I3', 'l2'), seeds=1, profiles=2)
"""``--quick``: two values per sweep, three model parameters, one seed, two profiles, one pair."""


def _category_cases(category: str, spec: BenchmarkSpec) -> list[tuple[str, float, int]]:
    """``(label, value, seed)`` of every run of ``category``."""
    idx = spec.indices
    if category == 'model':
        return [(name, v, 0) for name in spec.model_parameters for v in levels('model', idx)]
    if category in NOISE_CATEGORIES:
        return [(category, v, seed) for v in levels(category, idx)
                for seed in range(spec.seed_offset, spec.seed_offset + spec.seeds)]
    if category == 'actuator':
        return [('lag', v, 0) for v in levels('actuator_lag', idx)] + \
            [('gain', v, 0) for v in levels('actuator_gain', idx)]
    if category == 'perturbation':
        return [(category, float(p), 0) for p in range(spec.profiles)]
    return [(category, v, 0) for v in levels(category, idx)]


def cases(spec: BenchmarkSpec) -> list[Case]:
    """Every run of ``spec``, pair by pair, task by task, category by category."""
    factories, variants = dict(spec.factories), dict(spec.filter_variants)
    out = []
    for pair in spec.pairs:
        controller, _, flt = pair.partition('+')
        for task in spec.tasks:
            for category in spec.categories:
                for label, value, seed in _category_cases(category, spec):
                    out.append(Case(category, label, value, seed, task, controller, flt,
                                    factories.get(controller, ''), spec.duration,
                                    variants.get(flt, '')))
    return out
