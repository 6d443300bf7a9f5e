r"""One benchmark run and its judgement: success criterion and quality figures.

:func:`run_case` runs a :class:`~.spec.Case` through
:func:`brachiation_experiments.offline_loop.run_offline` (the nodes' own cores, ticking as the
lockstep DDS graph) and :func:`judge` scores the run.

**Three success criteria** (:func:`criteria`, on the true state; angle errors wrapped to
[-pi, pi) by :func:`brachiation_model.angles.wrap_angle`, so a link that settled a whole turn away,
after a pulse spun it, holds the setpoint, as the controller, which wraps its error too, sees it):

- ``hold`` (the main criterion, ``success``), over the last ``WINDOW`` = 2 s of the run, every
  condition: every angle within ``ANGLE_TOLERANCE`` = 0.01 rad of the setpoint at every sample;
  the controller's commands within the plant's torque limits (no saturation: a torque held at the
  limit is not control); the Riccati equation solved on every tick (a failure earlier in the run
  is allowed when it was recovered from); no divergence: the true state and the estimate finite
  over the whole run, every rate below ``DIVERGED_RATE`` = 100 rad/s. The rates are not judged:
  under white torque noise the instantaneous rate is set by the plant, not by the controller
  (docs/benchmark.md, "Torque noise"); what a hanging robot needs is the pose held.
- ``strict``: ``hold`` and every rate in the window below ``RATE_TOLERANCE`` = 0.05 rad/s (the
  benchmark's criterion before ``hold``).
- ``realaigym``: as RealAIGym's robustness_v2 judges a run (dfki-ric-underactuated-lab/
  double_pendulum, ``leaderboard/acrobot/robustness_v2/benchmark_controller.py``: ``eps = [0.35,
  0.35, 1.0, 1.0]``, ``check_only_final_state = True``; the test in
  ``src/python/double_pendulum/analysis/benchmark.py``, ``benchmarker.check_goal_success``: the
  final state, angles wrapped, ``|x - goal| < eps`` elementwise): the final sample only, every
  wrapped angle error below ``REALAIGYM_ANGLE_TOLERANCE`` = 0.35 rad and every rate below
  ``REALAIGYM_RATE_TOLERANCE`` = 1.0 rad/s (strict inequalities, as theirs). Torques and Riccati
  solves are not judged.

``reasons`` names the failed conditions of ``hold`` (``angle error``, ``torque limit``,
``riccati``, ``diverged``). A run stops at the first tick that breaks the divergence condition
(its outcome is known; integrating a spinning robot to the end cost up to 4x a normal run, with a
Riccati failure every tick): it fails all three criteria, its only reason is ``diverged`` and its
quality figures are None.

**Quality figures** (besides success): steady RMSE of the angles over the window
:math:`\sqrt{\frac{1}{3N}\sum_k \lVert\theta_k - \theta_d\rVert^2}` [rad]; settling time [s] (the
time after which every angle stays within 0.01 rad, ``None`` when never); peak torque
:math:`\max_{k,i} |u_i|` [N m]; control effort :math:`\int u^T u\,dt` [N² m² s]; chatter (the
fraction of ticks where a torque jumps by more than 10 % of its range).
"""
from __future__ import annotations

import importlib
import math
import time
from typing import Callable, Optional

import numpy as np

from brachiation_model.angles import wrap_angle

from .spec import Case

__all__ = ['WINDOW', 'ANGLE_TOLERANCE', 'RATE_TOLERANCE', 'REALAIGYM_ANGLE_TOLERANCE',
           'REALAIGYM_RATE_TOLERANCE', 'DIVERGED_RATE', 'CRITERIA', 'RESULT_KEYS', 'criteria',
           'run_case', 'judge', 'has_diverged', 'load_factory', 'failed_result', 'CONTROLLER_ERROR']

CONTROLLER_ERROR = 'controller error'
"""The reason of a run whose user controller could not be loaded, raised, or commanded a
non-finite torque: the run failed (it counts as a failure of its pair), the others go on."""

WINDOW = 2.0
"""Final window of ``hold`` and ``strict`` [s] (the whole run when shorter)."""
ANGLE_TOLERANCE = 0.01
"""``hold``: largest wrapped angle error in the window [rad]."""
RATE_TOLERANCE = 0.05
"""``strict``: largest joint rate in the window [rad/s]."""
REALAIGYM_ANGLE_TOLERANCE = 0.35
"""``realaigym``: wrapped angle error of the final state below this [rad] (RealAIGym's eps)."""
REALAIGYM_RATE_TOLERANCE = 1.0
"""``realaigym``: joint rates of the final state below this [rad/s] (RealAIGym's eps)."""
DIVERGED_RATE = 100.0
"""A joint rate above this, anywhere in the run, is a divergence [rad/s]."""
CRITERIA = ('hold', 'strict', 'realaigym')
"""The success criteria."""
RESULT_KEYS = {'hold': 'success', 'strict': 'strict', 'realaigym': 'realaigym'}
"""The key under which a result (:func:`judge`) holds each criterion's pass/fail (a bool)."""

_ANGLES = [0, 2, 4]
_RATES = [1, 3, 5]


def load_factory(path: str) -> Callable:
    """The callable ``module:function`` (a user's controller factory ``f(config) -> Controller``).

    Raises
    ------
    ValueError
        Not of the form ``module:function``, or the module has no such attribute.
    """
    module, _, name = path.partition(':')
    if not module or not name:
        raise ValueError(f"controller factory must be 'module:function', got {path!r}")
    try:
        return getattr(importlib.import_module(module), name)
    except AttributeError:
        raise ValueError(f'{module} has no {name!r}') from None
    except ImportError as error:
        raise ValueError(f'cannot import {module!r}: {error}') from None


def failed_result(error: BaseException, wall_s: float = 0.0) -> dict:
    """The result of a run whose user controller failed (:data:`CONTROLLER_ERROR`), with the
    error in one line; never cached (the user's module is not part of the cache key)."""
    text = str(error).splitlines()[0] if str(error) else ''
    return {'success': False, 'strict': False, 'realaigym': False, 'reasons': [CONTROLLER_ERROR],
            'error': f'{type(error).__name__}: {text}'[:300],
            'max_angle_error': None, 'max_rate': None, 'final_angle_error': None,
            'final_rate': None, 'steady_rmse': None, 'settling_time': None,
            'peak_torque': None, 'control_effort': None, 'chatter': None, 'wall_s': wall_s}


def _checked(make: Callable) -> Callable:
    """``make`` whose controllers raise ``FloatingPointError`` on a non-finite torque (a user
    controller's NaN is its failure, named as such, not a plant error further down)."""
    def build(config):
        controller = make(config)
        compute = controller.compute

        def checked_compute(*args, **kwargs):
            output = compute(*args, **kwargs)
            if not np.all(np.isfinite(np.asarray(output.u, dtype=float))):
                raise FloatingPointError(f'the controller returned a non-finite torque '
                                         f'{np.asarray(output.u).tolist()}')
            return output
        controller.compute = checked_compute
        return controller
    return build


def _finite_or_none(value) -> Optional[float]:
    return float(value) if value is not None and math.isfinite(value) else None


def has_diverged(x: np.ndarray, x_hat: np.ndarray) -> bool:
    """The divergence condition on one tick: a state or estimate not finite, or a true rate
    above ``DIVERGED_RATE`` (``x``, ``x_hat``: 6-vectors [rad, rad/s])."""
    return not (np.isfinite(x).all() and np.isfinite(x_hat).all()
                and np.abs(x[_RATES]).max() <= DIVERGED_RATE)


def criteria(t: np.ndarray, x: np.ndarray, setpoint, commands: np.ndarray,
             riccati_ok: np.ndarray, torque_limits, estimate_finite: bool = True) -> dict:
    r"""The three success criteria of one run (see :mod:`.evaluate`), from its arrays.

    Parameters
    ----------
    t : ndarray (N,)
        Sample times [s].
    x : ndarray (N, 6)
        True state ``[θ1, θ̇1, θ2, θ̇2, θ3, θ̇3]`` at ``t`` [rad, rad/s].
    setpoint : array_like (3,)
        ``θd`` [rad].
    commands : ndarray (M, 2)
        The controller's unclipped torques [N m], one per tick, the last at the last sample; the
        window's are the last ``n`` of them, ``n`` = the samples in the window.
    riccati_ok : ndarray (M,) of bool
        Per tick: the Riccati equation was solved (aligned with ``commands``).
    torque_limits : array_like (2,)
        The plant's limits [N m].
    estimate_finite : bool
        The estimate was finite over the whole run.

    Returns
    -------
    dict
        ``hold``, ``strict``, ``realaigym`` (bool); ``reasons`` (the failed conditions of
        ``hold``); ``max_angle_error`` [rad] and ``max_rate`` [rad/s] over the window (inf when
        the run is not finite); ``final_angle_error`` [rad] and ``final_rate`` [rad/s]: the largest
        wrapped angle error and rate of the final sample.
    """
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    in_window = t >= t[-1] - WINDOW
    reasons = []
    finite = bool(np.isfinite(x).all() and estimate_finite)
    if not finite or np.abs(x[:, _RATES]).max() > DIVERGED_RATE:
        reasons.append('diverged')
    with np.errstate(invalid='ignore'):
        angle_error = np.abs(wrap_angle(x[:, _ANGLES] - np.asarray(setpoint, dtype=float)))
        rate = np.abs(x[:, _RATES])
    max_angle_error = float(np.max(angle_error[in_window])) if finite else math.inf
    max_rate = float(np.max(rate[in_window])) if finite else math.inf
    if not max_angle_error <= ANGLE_TOLERANCE:
        reasons.append('angle error')
    window_ticks = int(np.count_nonzero(in_window))
    window_commands = np.asarray(commands, dtype=float).reshape(-1, 2)[-window_ticks:]
    if len(window_commands) and not np.all(np.abs(window_commands) <= np.asarray(torque_limits)):
        reasons.append('torque limit')
    if not np.all(np.asarray(riccati_ok, dtype=bool)[-window_ticks:]):
        reasons.append('riccati')
    final_angle_error = float(np.max(angle_error[-1]))        # nan when not finite
    final_rate = float(np.max(rate[-1]))
    hold = not reasons
    return {
        'hold': hold,
        'strict': hold and max_rate <= RATE_TOLERANCE,
        # RealAIGym: |wrap(x_final) - goal| < eps, elementwise (nan compares False)
        'realaigym': bool(final_angle_error < REALAIGYM_ANGLE_TOLERANCE
                          and final_rate < REALAIGYM_RATE_TOLERANCE),
        'reasons': reasons,
        'max_angle_error': max_angle_error,
        'max_rate': max_rate,
        'final_angle_error': final_angle_error,
        'final_rate': final_rate,
    }


def judge(offline, setpoint) -> dict:
    """The criteria and quality figures of an ``OfflineRun`` (see :mod:`.evaluate`).

    ``success`` is ``hold``; ``strict`` and ``realaigym`` are the other two criteria.
    """
    from brachiation_experiments.analysis import compute_metrics

    if offline.stopped:
        return {'success': False, 'strict': False, 'realaigym': False, 'reasons': ['diverged'],
                'max_angle_error': None, 'max_rate': None, 'final_angle_error': None,
                'final_rate': None, 'steady_rmse': None, 'settling_time': None,
                'peak_torque': None, 'control_effort': None, 'chatter': None,
                'diverged_at': float(offline.run.t[-1])}
    run = offline.run
    verdict = criteria(run.t, run.x, setpoint,
                       np.array([o.u_unclipped for o in offline.outputs]),
                       np.array([o.riccati_ok for o in offline.outputs], dtype=bool),
                       offline.configs.sim.plant.torque_limits,
                       estimate_finite=bool(np.isfinite(run.x_est).all()))
    finite = math.isfinite(verdict['max_angle_error'])
    metrics = compute_metrics(run, steady_window=WINDOW) if finite else None
    steady_rmse = None
    if finite:
        in_window = run.t >= run.t[-1] - WINDOW
        error = wrap_angle(run.x[in_window][:, _ANGLES] - np.asarray(setpoint))
        steady_rmse = float(np.sqrt(np.mean(error ** 2)))
    return {
        'success': verdict['hold'],
        'strict': verdict['strict'],
        'realaigym': verdict['realaigym'],
        'reasons': verdict['reasons'],
        'max_angle_error': _finite_or_none(verdict['max_angle_error']),
        'max_rate': _finite_or_none(verdict['max_rate']),
        'final_angle_error': _finite_or_none(verdict['final_angle_error']),
        'final_rate': _finite_or_none(verdict['final_rate']),
        'steady_rmse': steady_rmse,
        'settling_time': metrics['settling_time_s'][0] if metrics else None,
        'peak_torque': float(max(metrics['u_peak'])) if metrics else None,
        'control_effort': float(sum(metrics['u_effort'])) if metrics else None,
        'chatter': float(metrics['chatter_fraction']) if metrics else None,
    }


def run_case(case: dict) -> dict:
    """Run one case (a :meth:`Case.as_dict`) and return its judgement plus the wall time [s].

    A pure function of ``case``: the same case gives the same result on any worker.
    """
    from brachiation_estimator.finite_difference import FiniteDifferenceEstimator
    from brachiation_experiments.offline_loop import run_offline
    from brachiation_experiments.scenario import validate_scenario

    spec = Case(**case)
    scenario = validate_scenario(spec.scenario())
    estimator = (lambda config: FiniteDifferenceEstimator(config.max_gap)) \
        if spec.filter == 'fd' else None
    start = time.perf_counter()
    make = None
    try:
        if spec.controller_factory:      # a user's controller: its failure is its run's result
            make = _checked(load_factory(spec.controller_factory))
        with np.errstate(all='ignore'):    # a diverging plant overflows; judged as 'diverged'
            offline = run_offline(scenario, make=make, estimator=estimator,
                                  stop_when=has_diverged)
    except Exception as error:            # noqa: BLE001 - any failure of the user's code
        if not spec.controller_factory:
            raise                         # our own controllers failing is a bug: loud
        return failed_result(error, time.perf_counter() - start)
    result = judge(offline, scenario.setpoints[0].theta)
    result['wall_s'] = time.perf_counter() - start
    return result
