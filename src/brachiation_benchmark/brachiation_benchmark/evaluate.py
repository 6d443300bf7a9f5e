r"""One benchmark run and its judgement: success criterion and quality figures.

:func:`run_case` runs a :class:`~.spec.Case` through
:func:`brachiation_experiments.offline_loop.run_offline` (the nodes' own cores, ticking as the
lockstep DDS graph) and :func:`judge` scores the run.

**Success** (over the last ``WINDOW`` = 2 s of the run, every condition):

- every angle within ``ANGLE_TOLERANCE`` = 0.01 rad of the setpoint, the error wrapped to
  [-pi, pi) (a link that settled a whole turn away, after a pulse spun it, holds the setpoint);
- every rate below ``RATE_TOLERANCE`` = 0.05 rad/s;
- the controller's commands within the plant's torque limits (no saturation: a torque held at
  the limit is not control);
- the Riccati equation solved on every tick (a failure earlier in the run is allowed when it was
  recovered from);
- no divergence: the true state and the estimate finite over the whole run, every rate below
  ``DIVERGED_RATE`` = 100 rad/s. A run stops at the first tick that breaks this (its outcome is
  known; integrating a spinning robot to the end cost up to 4x a normal run, with a Riccati
  failure every tick): its only reason is then ``diverged`` and its quality figures are None.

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

from brachiation_model import wrap_angle

from .spec import Case

__all__ = ['WINDOW', 'ANGLE_TOLERANCE', 'RATE_TOLERANCE', 'DIVERGED_RATE', 'run_case', 'judge',
           'has_diverged', 'load_factory', 'failed_result', 'CONTROLLER_ERROR']

CONTROLLER_ERROR = 'controller error'
"""The reason of a run whose user controller could not be loaded, raised, or commanded a
non-finite torque: the run failed (it counts as a failure of its pair), the others go on."""

WINDOW = 2.0
"""Final window of the success criterion [s] (the whole run when shorter)."""
ANGLE_TOLERANCE = 0.01
"""Largest angle error in the window [rad]."""
RATE_TOLERANCE = 0.05
"""Largest joint rate in the window [rad/s]."""
DIVERGED_RATE = 100.0
"""A joint rate above this, anywhere in the run, is a divergence [rad/s]."""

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
    return {'success': False, 'reasons': [CONTROLLER_ERROR],
            'error': f'{type(error).__name__}: {text}'[:300],
            'max_angle_error': None, 'max_rate': None, 'steady_rmse': None,
            'settling_time': None, 'peak_torque': None, 'energy': None, 'chatter': None,
            'wall_s': wall_s}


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


def judge(offline, setpoint) -> dict:
    """Success and quality figures of an ``OfflineRun`` (see :mod:`.evaluate`)."""
    from brachiation_experiments.analysis import compute_metrics

    if offline.stopped:
        return {'success': False, 'reasons': ['diverged'], 'max_angle_error': None,
                'max_rate': None, 'steady_rmse': None, 'settling_time': None,
                'peak_torque': None, 'control_effort': None, 'chatter': None,
                'diverged_at': float(offline.run.t[-1])}
    run = offline.run
    limits = np.array(offline.configs.sim.plant.torque_limits)
    in_window = run.t >= run.t[-1] - WINDOW
    reasons = []
    finite = bool(np.isfinite(run.x).all() and np.isfinite(run.x_est).all())
    if not finite or np.abs(run.x[:, _RATES]).max() > DIVERGED_RATE:
        reasons.append('diverged')
    with np.errstate(invalid='ignore'):
        # a link a whole turn away is at the setpoint (the controller wraps its error too)
        offset = run.x[in_window][:, _ANGLES] - np.asarray(setpoint)
        angle_error = np.abs(wrap_angle(offset))
        rate = np.abs(run.x[in_window][:, _RATES])
    max_angle_error = float(np.max(angle_error)) if finite else math.inf
    max_rate = float(np.max(rate)) if finite else math.inf
    if not max_angle_error <= ANGLE_TOLERANCE:
        reasons.append('angle error')
    if not max_rate <= RATE_TOLERANCE:
        reasons.append('rate')
    window_ticks = int(np.count_nonzero(in_window))
    tail = offline.outputs[-window_ticks:]
    commands = np.array([o.u_unclipped for o in tail]) if tail else np.zeros((0, 2))
    if len(commands) and not np.all(np.abs(commands) <= limits):
        reasons.append('torque limit')
    if any(not o.riccati_ok for o in tail):
        reasons.append('riccati')
    metrics = compute_metrics(run, steady_window=WINDOW) if finite else None
    steady_rmse = float(np.sqrt(np.mean(angle_error ** 2))) if finite else None
    return {
        'success': not reasons,
        'reasons': reasons,
        'max_angle_error': _finite_or_none(max_angle_error),
        'max_rate': _finite_or_none(max_rate),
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
