"""Which implementation the hot-path numerics run on: ``'numba'`` (compiled) or ``'numpy'``.

The per-tick numerics (plant RK4, the model's Jacobians, the filter's update and prediction, the
Riccati solve) have two implementations: the numpy/plain-Python one (the *reference*: readable,
checked against textbooks and SciPy) and a numba-compiled one (:mod:`.compiled`,
``brachiation_control.riccati_kernel``, ``brachiation_estimator.filter_kernel``) that computes the
same equations in the same order, several times faster. ``test_kernels`` holds the two equal
(1e-9 over whole runs, ~1e-15 per call) and each compiled kernel to an independent computation.

The backend is process-wide:

- the environment variable ``BRACHIATION_KERNELS`` (``numba`` or ``numpy``) chooses it at import
  (default ``numba`` when numba imports, else ``numpy``), so a node, a test run or a Dask worker
  (it inherits the environment) can be switched without code;
- :func:`use` switches it in a ``with`` block (or for good with :func:`set_backend`).

The filter and the Riccati solver read it when they are built (an object keeps its backend);
:func:`~brachiation_model.integration.rk4_step` and :func:`~brachiation_model.dynamics.linearize`
read it on every call.

Compilation: ``@njit(cache=True)`` keeps the machine code in the ``__pycache__`` folder beside each
source file (or ``NUMBA_CACHE_DIR``), so only the first process after a change compiles (a few
seconds; measured in ``docs/kernels.md``); later ones load it (tens of ms). This module itself
imports no numba.
"""
from __future__ import annotations

import contextlib
import os
from typing import Iterator

import numpy as np

__all__ = ['BACKENDS', 'KernelBackendError', 'backend', 'compile_all', 'compiled_module',
           'dyn_array', 'is_compiled', 'preload', 'set_backend', 'use']

BACKENDS = ('numba', 'numpy')
ENV_VARIABLE = 'BRACHIATION_KERNELS'


class KernelBackendError(ValueError):
    """An unknown backend name, or ``'numba'`` asked for where numba does not import."""


def _numba_importable() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def _checked(name: str) -> str:
    if name not in BACKENDS:
        raise KernelBackendError(f'kernel backend must be one of {BACKENDS}, got {name!r}')
    if name == 'numba' and not _numba_importable():
        raise KernelBackendError('kernel backend numba: numba does not import')
    return name


def _default() -> str:
    name = os.environ.get(ENV_VARIABLE, '')
    if name:
        return _checked(name)
    return 'numba' if _numba_importable() else 'numpy'


_state = {'backend': None, 'compiled': None}


def backend() -> str:
    """The current backend, ``'numba'`` or ``'numpy'``."""
    name = _state['backend']
    if name is None:
        name = _state['backend'] = _default()
    return name


def is_compiled() -> bool:
    """Whether the current backend is the compiled one."""
    return backend() == 'numba'


def compiled_module():
    """:mod:`brachiation_model.compiled`, imported on first use (it imports numba and compiles or
    loads the model's kernels)."""
    module = _state['compiled']
    if module is None:
        from . import compiled as module
        _state['compiled'] = module
    return module


def preload() -> None:
    """Load the compiled model kernels now, when this process uses them (no-op otherwise).

    Importing :mod:`.compiled` loads the kernels from the on-disk cache (about 1 s here); a node
    calls this while it is built, so that the cost is not paid by its first step, which would
    then start about 1 s late (a real-time simulator would see its first command go stale)."""
    if is_compiled():
        compiled_module()


def compile_all() -> None:
    """Compile (or load) every kernel of the suite now: the model's, the filter's (the default
    and the paper's filter built) and the Riccati solver's (one solver built). ``make venv`` runs it so that the cache
    exists before the first test. The packages are imported here, not at the top: this module
    belongs to the model, which the other two import."""
    import importlib

    with use('numba'):
        model = compiled_module()
        params = importlib.import_module('brachiation_model.params').RobotParams()
        model.rk4_step(params, np.zeros(6), np.zeros(2), 1e-3, 1)
        model.linearize(params, np.zeros(6), np.zeros(2))
        estimator = importlib.import_module('brachiation_estimator')
        estimator.HInfinityKalmanFilter(estimator.FilterConfig())          # 12 states
        estimator.HInfinityKalmanFilter(estimator.FilterConfig.paper())    # 6 states
        control = importlib.import_module('brachiation_control.controller_config')
        cfg = control.ControllerConfig()
        solver = importlib.import_module('brachiation_control.riccati_solver')
        solver.HInfRiccatiSolver(cfg.Q, cfg.r, cfg.rho)


def set_backend(name: str) -> None:
    """Make ``name`` the backend of this process from now on.

    Raises
    ------
    KernelBackendError
    """
    _state['backend'] = _checked(name)


@contextlib.contextmanager
def use(name: str) -> Iterator[str]:
    """``with use('numpy'): ...`` runs the block on ``name``, then restores the previous one."""
    previous = backend()
    set_backend(name)
    try:
        yield name
    finally:
        _state['backend'] = previous


_ARRAYS: dict = {}


def dyn_array(params) -> np.ndarray:
    """The model constants ``params._dyn`` as a read-only float array (what the compiled kernels
    take), built once per :class:`~brachiation_model.params.RobotParams` instance."""
    entry = _ARRAYS.get(id(params))
    if entry is None or entry[0] is not params:
        k = np.array(params._dyn, dtype=float)
        k.setflags(write=False)
        if len(_ARRAYS) > 64:           # models come and go (benchmark variants): keep a few
            _ARRAYS.clear()
        entry = _ARRAYS[id(params)] = (params, k)
    return entry[1]
