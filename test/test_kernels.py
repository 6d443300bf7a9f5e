"""The compiled kernels (numba) against the numpy reference and against independent computations.

Each kernel is checked twice: equal to the numpy path it replaces (the reference, same equations
in the same order), and equal to a computation that shares none of its code -- SciPy's CARE for
the Riccati fast path, the textbook (printed, explicit-inverse) filter for the filter step, the
numpy-array RK4 and finite differences for the model -- so that a bug copied into both backends
still fails. Last, whole offline runs on both backends agree to 1e-9.
"""
import numpy as np
import pytest
import scipy.linalg

from brachiation_control.controller_config import ControllerConfig
from brachiation_control.riccati_solver import HInfRiccatiSolver
from brachiation_control.riccati_types import RiccatiStatus
from brachiation_estimator import FilterConfig, FilterHealth, HInfinityKalmanFilter
from brachiation_estimator.hinf_recursion import measurement_matrix
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import validate_scenario
from brachiation_model import (RobotParams, equilibrium_torque, kernels, linearize, paper,
                               rk4_step, x_dot)

pytest.importorskip('numba')

DT = 1e-3                                        # s
SETPOINT = np.array(paper.SETPOINT_1)            # rad
X_D = np.array([SETPOINT[0], 0.0, SETPOINT[1], 0.0, SETPOINT[2], 0.0])
C = measurement_matrix()


def rel(a, b):
    """Largest entry of ``a - b`` relative to the largest of ``b``."""
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(b).max(), 1e-300))


def random_states(rng, count, spread=0.05):
    return [X_D + spread * rng.standard_normal(6) for _ in range(count)]


# ------------------------------------------------------------------------------------- switch
def test_backend_switch_restores_and_refuses_unknown_names():
    before = kernels.backend()
    with kernels.use('numpy'):
        assert kernels.backend() == 'numpy' and not kernels.is_compiled()
        with kernels.use('numba'):
            assert kernels.is_compiled()
        assert kernels.backend() == 'numpy'
    assert kernels.backend() == before
    with pytest.raises(kernels.KernelBackendError):
        kernels.set_backend('fortran')


def test_objects_keep_the_backend_they_were_built_with():
    cfg = ControllerConfig()
    with kernels.use('numpy'):
        solver = HInfRiccatiSolver(cfg.Q, cfg.r, cfg.rho)
        flt = HInfinityKalmanFilter(FilterConfig.paper())
    with kernels.use('numba'):
        assert solver._kernel is None and flt._kernel is None
        assert HInfRiccatiSolver(cfg.Q, cfg.r, cfg.rho)._kernel is not None
        assert HInfinityKalmanFilter(FilterConfig.paper())._kernel is not None
        # expm has no compiled kernel: that filter runs the reference
        assert HInfinityKalmanFilter(FilterConfig.paper(phi_method='expm'))._kernel is None


# ------------------------------------------------------------------------------------- model
def numpy_rk4(x, u, dt, p):
    """Classic RK4 with numpy vectors over x_dot: shares no code with the kernel's loop."""
    f = lambda s: x_dot(s, u, p)   # noqa: E731
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def test_model_kernels_equal_the_reference_and_independent_forms():
    p = RobotParams(m2=1.3, l3=0.9, b1=0.05)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = np.concatenate([rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3, 3, 3)])[[0, 3, 1, 4, 2, 5]]
        u = rng.uniform(-30.0, 30.0, 2)
        with kernels.use('numpy'):
            ref_step = rk4_step(x, u, DT, p, substeps=3)
            A_ref, B_ref = linearize(x, u, p)
            independent = numpy_rk4(numpy_rk4(numpy_rk4(x, u, DT / 3, p), u, DT / 3, p), u,
                                    DT / 3, p)
        with kernels.use('numba'):
            step = rk4_step(x, u, DT, p, substeps=3)
            A, B = linearize(x, u, p)
        assert rel(step, ref_step) <= 1e-15 and rel(A, A_ref) <= 1e-15 and rel(B, B_ref) <= 1e-15
        assert rel(step, independent) <= 1e-13
        h = 1e-6                                    # central differences of x_dot
        fd = np.column_stack([(x_dot(x + h * e, u, p) - x_dot(x - h * e, u, p)) / (2 * h)
                              for e in np.eye(6)])
        assert rel(A, fd) <= 1e-6


# ------------------------------------------------------------------------------------- Riccati
def solvers(cfg, **options):
    with kernels.use('numpy'):
        reference = HInfRiccatiSolver(cfg.Q, cfg.r, cfg.rho, nk_max_iter=cfg.nk_max_iter,
                                      **options)
    with kernels.use('numba'):
        compiled = HInfRiccatiSolver(cfg.Q, cfg.r, cfg.rho, nk_max_iter=cfg.nk_max_iter,
                                     **options)
    return reference, compiled


def test_riccati_kernel_equals_the_numpy_path_along_random_states():
    cfg = ControllerConfig()
    p, u_eq = cfg.model, equilibrium_torque(SETPOINT, cfg.model)
    reference, compiled = solvers(cfg)
    rng = np.random.default_rng(5)
    for x in random_states(rng, 200):
        A, B = linearize(x, u_eq, p)
        a, b = reference.solve(A, B), compiled.solve(A, B)
        assert (a.ok, a.status, a.method, a.iterations) == (b.ok, b.status, b.method,
                                                             b.iterations)
        assert rel(b.P, a.P) <= 1e-9 and rel(b.K, a.K) <= 1e-9
        assert b.residual <= 1e-8 and abs(b.min_eig - a.min_eig) <= 1e-9 * a.min_eig


def test_riccati_kernel_equals_scipy_care():
    """The independent check: SciPy's CARE of the same equation, A^T P + P A + Q - P S P = 0,
    S = (2/r) B B^T - I / rho^2, as solve_continuous_are(A, [B, I], Q, diag(r/2 I, -rho^2 I))."""
    cfg = ControllerConfig()
    p, u_eq = cfg.model, equilibrium_torque(SETPOINT, cfg.model)
    _, compiled = solvers(cfg)
    Ra = np.diag([cfg.r / 2.0] * 2 + [-cfg.rho ** 2] * 6)
    rng = np.random.default_rng(7)
    for x in random_states(rng, 40, spread=0.2):
        A, B = linearize(x, u_eq, p)
        res = compiled.solve(A, B)
        care = scipy.linalg.solve_continuous_are(A, np.hstack([B, np.eye(6)]), cfg.Q, Ra)
        assert res.ok and rel(res.P, care) <= 1e-8
        assert rel(res.K, B.T @ care / cfg.r) <= 1e-8


@pytest.mark.parametrize('case', ['not_definite', 'infeasible_rho', 'caller_asymmetric'])
def test_riccati_kernel_rejects_as_the_numpy_path(case):
    cfg = ControllerConfig()
    p, u_eq = cfg.model, equilibrium_torque(SETPOINT, cfg.model)
    A, B = linearize(X_D, u_eq, p)
    reference, compiled = solvers(cfg)
    kwargs = {}
    if case == 'not_definite':
        kwargs['P0'] = -np.eye(6)               # a negative definite warm start
    elif case == 'infeasible_rho':
        kwargs['rho'] = 1e-3                    # far below the attainable level
        reference.solve(A, B)
        compiled.solve(A, B)
    else:
        P0 = reference.solve(A, B).P.copy()
        compiled.solve(A, B)
        P0[0, 1] += 1e-3                        # not symmetric
        kwargs['P0'] = P0
    a, b = reference.solve(A, B, **kwargs), compiled.solve(A, B, **kwargs)
    assert (a.ok, a.status, a.method, a.fallback, a.reason) == (b.ok, b.status, b.method,
                                                                 b.fallback, b.reason)
    if case == 'infeasible_rho':
        assert not b.ok and b.status is not RiccatiStatus.OK


# ------------------------------------------------------------------------------------- filter
def filters(cfg):
    with kernels.use('numpy'):
        reference = HInfinityKalmanFilter(cfg)
    with kernels.use('numba'):
        compiled = HInfinityKalmanFilter(cfg)
    return reference, compiled


def random_spd(rng, scale):
    Qm, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    return Qm @ np.diag(scale * np.logspace(-2, 0, 6)) @ Qm.T


@pytest.mark.parametrize('theta', [0.0, 0.5, 50.0])
def test_filter_kernels_equal_the_numpy_path_on_random_states(theta):
    cfg = FilterConfig.paper(theta=theta, existence_margin=0.1 if theta else 0.0)
    rng = np.random.default_rng(11)
    u = equilibrium_torque(SETPOINT, cfg.params)
    for x in random_states(rng, 60, spread=0.1):
        P = random_spd(rng, 1e-3)
        y = x[[0, 2, 4]] + 1e-3 * rng.standard_normal(3)
        reference, compiled = filters(cfg)
        for flt in (reference, compiled):
            flt.reset(x, P)
            flt.update(y)
        assert reference.health == compiled.health
        assert rel(compiled.x, reference.x) <= 1e-12 and rel(compiled.P, reference.P) <= 1e-12
        for flt in (reference, compiled):
            flt.predict(u, DT)                 # from the posterior factor
            flt.predict(u, DT)                 # from a Cholesky factor of the prior
        assert rel(compiled.x, reference.x) <= 1e-12 and rel(compiled.P, reference.P) <= 1e-12


@pytest.mark.parametrize('theta', [0.0, 2.0])
def test_filter_kernel_is_the_printed_textbook_recursion(theta):
    """Eq. 74 as printed (explicit inverses; theta = 0 also the Kalman form P^+ = (I - K C) P^-)
    and eq. 75 as printed (Phi = I + A dt + (A dt)^2 / 2, Q_d = dt M Q M^T)."""
    cfg = FilterConfig.paper(theta=theta, existence_margin=0.0)
    R, W, Q, p = cfg.R, cfg.W, cfg.Q, cfg.params
    _, flt = filters(cfg)
    rng = np.random.default_rng(13)
    u = equilibrium_torque(SETPOINT, p)
    for x in random_states(rng, 30, spread=0.1):
        P = random_spd(rng, 1e-4)
        y = x[[0, 2, 4]] + 1e-3 * rng.standard_normal(3)
        flt.reset(x, P)
        assert flt.update(y) is FilterHealth.OK
        R_inv = np.linalg.inv(R)
        D = np.linalg.inv(np.eye(6) - theta * W @ P + C.T @ R_inv @ C @ P)
        K = P @ D @ C.T @ R_inv
        x_post, P_post = x + K @ (y - C @ x), P @ D
        if theta == 0.0:
            K_kf = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
            assert rel(P_post, (np.eye(6) - K_kf @ C) @ P) <= 1e-9
        assert rel(flt.x, x_post) <= 1e-10 and rel(flt.P, P_post) <= 1e-8
        flt.predict(u, DT)
        with kernels.use('numpy'):
            A, _ = linearize(x_post, u, p)
            x_pred = rk4_step(x_post, u, DT, p)
        Phi = np.eye(6) + A * DT + (A * DT) @ (A * DT) / 2
        M = np.eye(6) + 0.5 * DT * A
        assert rel(flt.x, x_pred) <= 1e-14
        assert rel(flt.P, Phi @ P_post @ Phi.T + DT * M @ Q @ M.T) <= 1e-8


def test_filter_kernel_resets_on_a_broken_covariance():
    reference, compiled = filters(FilterConfig.paper())
    for flt in (reference, compiled):
        flt.P = -np.eye(6)
        assert flt.update(np.zeros(3)) is FilterHealth.DIVERGED
        flt.x = np.full(6, np.nan)
        assert flt.predict(np.zeros(2), DT) is FilterHealth.DIVERGED
        assert np.isfinite(flt.x).all()
    assert reference.n_resets == compiled.n_resets == 2


# ------------------------------------------------------------------------------------- runs
RUN = {
    'name': 'kernels_equivalence', 'duration': 3.0,
    'setpoints': [{'t': 0.0, 'theta': ['pi/3', '2*pi/3', 'pi/2 - pi/3']},
                  {'t': 1.5, 'theta': ['pi/3.8', '2*pi/3.8', 'pi/2 - pi/3.8']}],
    'initial_state': ['pi/3 + 0.1', 0.0, '2*pi/3 + 0.1', 0.0, 'pi/2 - pi/3 + 0.1', 0.0],
}


@pytest.mark.parametrize('variant', ['paper', 'noise_mismatch_riccati_failure'])
def test_offline_runs_agree_on_both_backends(variant):
    raw = dict(RUN)
    if variant != 'paper':
        raw.update({'noise': {'angle_sigma': 1e-3, 'seed': 3},
                    'plant': {'mass_scale': [1.3, 1.0, 1.0]},
                    'faults': {'riccati_failure': {'start': 1.0, 'duration': 0.05}}})
    scenario = validate_scenario(raw)
    runs = {}
    for name in ('numpy', 'numba'):
        with kernels.use(name):
            runs[name] = run_offline(scenario)
    a, b = runs['numpy'].run, runs['numba'].run
    for field in ('x', 'u', 'x_est'):
        assert np.abs(getattr(a, field) - getattr(b, field)).max() <= 1e-9, field
    assert np.array_equal(a.riccati_ok, b.riccati_ok)
    methods = [(o.method, o.nk_iterations, o.riccati_reused) for o in runs['numpy'].outputs]
    assert methods == [(o.method, o.nk_iterations, o.riccati_reused)
                       for o in runs['numba'].outputs]
