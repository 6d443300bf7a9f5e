"""The H-infinity Riccati equation (hinf_are, lyapunov, riccati_solver): the mathematics."""
import math

import numpy as np
import pytest
import scipy.linalg as sla

from brachiation_control.hinf_are import (hinf_are_residual, hinf_gain, hinf_quadratic_term,
                                          verify_hinf_solution)
from brachiation_control.hinf_are_solvers import (is_feasible, newton_kleinman, rho_min,
                                                  solve_hinf_are_schur, solve_hinf_are_scipy)
from brachiation_control.riccati_types import (RiccatiNoSolutionError, RiccatiShapeError,
                                               RiccatiStatus, SolveMethod)
from brachiation_control.lyapunov import LyapunovError, solve_lyapunov_sym
from brachiation_control.riccati_solver import HInfRiccatiSolver, solve_hinf_are
from brachiation_model import RobotParams, equilibrium_torque, linearize
from conftest import roundoff_bound

PARAMS = RobotParams()
Q = np.diag([3.0e4, 1.0, 1.0e4, 0.3, 100.0, 1.0])
R_WEIGHT = 0.01


def _paper_lin(a=5.0):
    th = np.array([math.pi / a, 2 * math.pi / a, math.pi / 2 - math.pi / a])
    x = np.array([th[0], 0.0, th[1], 0.0, th[2], 0.0])
    return linearize(x, equilibrium_torque(th, PARAMS), PARAMS)


def _random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = np.array([rng.uniform(0.2, 1.5), rng.uniform(-2, 2), rng.uniform(-2, 2.5),
                      rng.uniform(-2, 2), rng.uniform(-1, 1.5), rng.uniform(-2, 2)])
        u = rng.uniform(-50, 50, 2)
        yield linearize(x, u, PARAMS)


def _scalar_solution(a, b, q, r, rho, l=1.0):
    """Closed form of 2 a p + q - s p^2 = 0, s = 2 b^2 / r - l^2 / rho^2, stabilizing root."""
    s = 2 * b * b / r - l * l / rho ** 2
    return (a + math.sqrt(a * a + s * q)) / s


def test_residual_zero_and_positive_definite_at_random_model_states():
    for i, (A, B) in enumerate(_random_states(30)):
        rho = 2.0 * rho_min(A, B, Q, R_WEIGHT, rtol=1e-2)
        P = solve_hinf_are_schur(A, B, Q, R_WEIGHT, rho)
        assert np.allclose(P, P.T, rtol=0, atol=1e-12 * np.abs(P).max()), f'state {i}: P.T != P'
        assert np.linalg.eigvalsh(P)[0] > 0, f'state {i}: P not positive definite'
        assert hinf_are_residual(A, B, Q, R_WEIGHT, rho, P) <= 1e-10, f'state {i}: residual'
        K = hinf_gain(B, P, R_WEIGHT)
        assert np.max(np.linalg.eigvals(A - B @ K).real) < 0, f'state {i}: closed loop not Hurwitz'


@pytest.mark.parametrize('a', [-2.0, 0.0, 1.5])
def test_scalar_case_matches_closed_form(a):
    b, q, r, rho = 0.7, 3.0, 0.5, 2.0
    p = _scalar_solution(a, b, q, r, rho)
    A, B, Qs = np.array([[a]]), np.array([[b]]), np.array([[q]])
    assert solve_hinf_are_schur(A, B, Qs, r, rho)[0, 0] == pytest.approx(p, rel=1e-12)
    assert solve_hinf_are_scipy(A, B, Qs, r, rho)[0, 0] == pytest.approx(p, rel=1e-10)
    P_nk, _ = newton_kleinman(A, hinf_quadratic_term(B, r, rho), Qs, np.array([[2 * p]]), tol=1e-15)
    assert P_nk[0, 0] == pytest.approx(p, rel=1e-12)
    # closed loop of eq. (62): a - b^2 p / r < 0
    assert a - b * b * p / r < 0


def test_newton_kleinman_and_schur_agree_to_1e9():
    solver = HInfRiccatiSolver(Q, R_WEIGHT, 30.0, nk_tol=1e-14)
    rng = np.random.default_rng(3)
    A0, B0 = _paper_lin(5.0)
    solver.solve(A0, B0)                              # Schur, seeds the warm start
    for _ in range(20):                               # a slowly moving linearization point
        A = A0 + 1e-2 * rng.standard_normal((6, 6))
        res = solver.solve(A, B0)
        assert res.ok and res.method is SolveMethod.NEWTON_KLEINMAN and not res.fallback
        P_schur = solve_hinf_are_schur(A, B0, Q, R_WEIGHT, 30.0)
        assert np.max(np.abs(res.P - P_schur)) <= 1e-9 * np.max(np.abs(P_schur))


def test_scipy_augmented_form_identity():
    A, B = _paper_lin(3.0)
    rho = 30.0
    L = np.eye(6)
    Ba = np.hstack([B, L])
    Ra = np.diag([R_WEIGHT / 2] * 2 + [-rho ** 2] * 6)
    S = hinf_quadratic_term(B, R_WEIGHT, rho)
    assert np.allclose(Ba @ np.linalg.solve(Ra, Ba.T), S, rtol=1e-13, atol=1e-9)
    P_scipy = sla.solve_continuous_are(A, Ba, Q, Ra)
    P_schur = solve_hinf_are_schur(A, B, Q, R_WEIGHT, rho)
    assert np.max(np.abs(P_scipy - P_schur)) <= 1e-9 * np.max(np.abs(P_schur))


def test_lyapunov_kronecker_matches_scipy():
    rng = np.random.default_rng(7)
    F = rng.standard_normal((6, 6)) - 3 * np.eye(6)
    C = rng.standard_normal((6, 6))
    C = C @ C.T
    X = solve_lyapunov_sym(F, C)
    # two algorithms (21-unknown Kronecker LU vs Bartels-Stewart): equal up to the round-off of
    # the Lyapunov operator I (x) F^T + F^T (x) I (condition 16; 2e-15 seen, bound 7e-13)
    operator = np.kron(np.eye(6), F.T) + np.kron(F.T, np.eye(6))
    X_ref = sla.solve_continuous_lyapunov(F.T, -C)
    assert (np.linalg.norm(X - X_ref) / np.linalg.norm(X_ref)
            < roundoff_bound(np.linalg.cond(operator), n=21))
    assert np.allclose(F.T @ X + X @ F + C, 0, atol=1e-10)
    with pytest.raises(LyapunovError):
        solve_lyapunov_sym(np.diag([1.0, -1.0, 2.0, 3.0, 4.0, 5.0]), np.eye(6))   # l1 + l2 = 0


def test_rho_min_brackets_feasibility():
    A, B = _paper_lin(5.0)
    rm = rho_min(A, B, Q, R_WEIGHT, rtol=1e-4)
    assert is_feasible(A, B, Q, R_WEIGHT, rm)
    assert not is_feasible(A, B, Q, R_WEIGHT, rm * (1 - 2e-4))
    assert is_feasible(A, B, Q, R_WEIGHT, 10 * rm)


@pytest.mark.parametrize('a', [-1.5, 0.8])
def test_rho_min_scalar_closed_form(a):
    """Scalar: stable a -> rho_min^2 = l^2 / (2 b^2/r + a^2/q); unstable a -> l^2 r / (2 b^2)."""
    b, q, r = 0.5, 2.0, 0.3
    expected = math.sqrt(1 / (2 * b * b / r + a * a / q)) if a < 0 else math.sqrt(r / (2 * b * b))
    got = rho_min(np.array([[a]]), np.array([[b]]), np.array([[q]]), r, rtol=1e-6)
    assert got == pytest.approx(expected, rel=1e-4)


def test_rho_min_scales_with_sqrt_q():
    """rho_min(alpha Q, alpha r) = sqrt(alpha) rho_min(Q, r) exactly; Q alone roughly sqrt too."""
    A, B = _paper_lin(4.0)
    base = rho_min(A, B, Q, R_WEIGHT, rtol=1e-5)
    assert rho_min(A, B, 9 * Q, 9 * R_WEIGHT, rtol=1e-5) == pytest.approx(3 * base, rel=1e-4)
    ratio = rho_min(A, B, 100 * Q, R_WEIGHT, rtol=1e-4) / base
    assert 5 < ratio < 20     # ~ sqrt(100) = 10


def test_failure_is_reported_not_raised():
    A, B = _paper_lin(5.0)
    rm = rho_min(A, B, Q, R_WEIGHT, rtol=1e-3)
    solver = HInfRiccatiSolver(Q, R_WEIGHT, 0.05 * rm)
    res = solver.solve(A, B)
    assert not res.ok and res.P is None
    assert isinstance(res.status, RiccatiStatus) and res.status is not RiccatiStatus.OK
    assert res.reason
    # with a good warm start the fast path fails, the Schur fallback fails, still no exception
    good = HInfRiccatiSolver(Q, R_WEIGHT, 2 * rm)
    assert good.solve(A, B).ok
    res = good.solve(A, B, rho=0.05 * rm)
    assert not res.ok and res.fallback
    nan = A.copy()
    nan[1, 1] = np.nan
    assert good.solve(nan, B).status is RiccatiStatus.INVALID_INPUT
    with pytest.raises(RiccatiNoSolutionError) as info:
        solve_hinf_are_schur(A, B, Q, R_WEIGHT, 0.05 * rm)
    assert isinstance(info.value, ArithmeticError)
    with pytest.raises(RiccatiNoSolutionError):
        solve_hinf_are(A, B, Q, R_WEIGHT, 0.05 * rm)


def test_verification_flags_bad_candidates():
    A, B = _paper_lin(5.0)
    P = solve_hinf_are_schur(A, B, Q, R_WEIGHT, 30.0)
    assert verify_hinf_solution(A, B, Q, R_WEIGHT, 30.0, P).ok
    skew = P.copy()
    skew[0, 1] += 1e-3 * np.abs(P).max()
    assert verify_hinf_solution(A, B, Q, R_WEIGHT, 30.0, skew).status is RiccatiStatus.NOT_SYMMETRIC
    neg = verify_hinf_solution(A, B, Q, R_WEIGHT, 30.0, -P)
    assert neg.status is RiccatiStatus.NOT_POSITIVE_DEFINITE
    chk = verify_hinf_solution(A, B, Q, R_WEIGHT, 30.0, 1.001 * P)
    assert chk.status is RiccatiStatus.RESIDUAL_TOO_LARGE and chk.residual > 1e-8


def test_shape_errors_are_value_errors():
    A, B = _paper_lin(5.0)
    with pytest.raises(RiccatiShapeError):
        solve_hinf_are_schur(A[:5], B, Q, R_WEIGHT, 30.0)
    with pytest.raises(RiccatiShapeError):
        solve_hinf_are_schur(A, B, Q[:5, :5], R_WEIGHT, 30.0)
    with pytest.raises(ValueError):
        solve_hinf_are_schur(A, B, Q, -1.0, 30.0)
    with pytest.raises(RiccatiShapeError):
        HInfRiccatiSolver(Q, R_WEIGHT, 0.0)


def test_lyapunov_derivative_satisfies_hinf_criterion_eq70():
    """Along e' = A e + B u + L d with u = -(1/r) B^T P e (eq. 62) and P from eq. (61):

    V' = -1/2 e^T Q e - 1/(2 rho^2) |L^T P e|^2 + e^T P L d           (eq. 65, exact)
       <= -1/2 e^T Q e + 1/2 rho^2 |d|^2                                 (eq. 70)

    with equality for the worst-case disturbance d = L^T P e / rho^2.  The paper's intermediate
    eq. (63) (1/(2 rho^2) inside the bracket) is off by |L^T P e|^2 / (4 rho^2): a typo that does
    not affect eqs. (65)-(70).
    """
    rng = np.random.default_rng(11)
    for A, B in list(_random_states(5, seed=5)) + [_paper_lin(5.0)]:
        rho = 1.5 * rho_min(A, B, Q, R_WEIGHT, rtol=1e-3)
        P = solve_hinf_are_schur(A, B, Q, R_WEIGHT, rho)
        for _ in range(50):
            e = rng.standard_normal(6)
            d = rng.standard_normal(6) * rng.uniform(0.01, 100)
            u = -(B.T @ P @ e) / R_WEIGHT
            vdot = e @ P @ (A @ e + B @ u + d)        # V = 1/2 e^T P e, P symmetric
            pe = P @ e
            eq65 = -0.5 * e @ Q @ e - pe @ pe / (2 * rho ** 2) + pe @ d
            scale = abs(e @ Q @ e) + pe @ pe / rho ** 2 + abs(pe @ d)
            assert vdot == pytest.approx(eq65, abs=1e-9 * scale)
            bound = -0.5 * e @ Q @ e + 0.5 * rho ** 2 * d @ d
            assert vdot <= bound + 1e-9 * (scale + rho ** 2 * d @ d)
            typo = (2 / R_WEIGHT) * B @ B.T - np.eye(6) / (2 * rho ** 2)
            eq63 = 0.5 * e @ (-Q + P @ typo @ P) @ e + e @ P @ B @ u + pe @ d
            assert eq63 - vdot == pytest.approx(pe @ pe / (4 * rho ** 2), rel=1e-6,
                                                abs=1e-9 * scale)
        e = rng.standard_normal(6)
        d_worst = (P @ e) / rho ** 2
        u = -(B.T @ P @ e) / R_WEIGHT
        vdot = e @ P @ (A @ e + B @ u + d_worst)
        bound = -0.5 * e @ Q @ e + 0.5 * rho ** 2 * d_worst @ d_worst
        assert vdot == pytest.approx(bound, rel=1e-8)


def _are_solution_from_subspace(A, B, rho, flip_slowest):
    """An ARE solution ``P = U21 U11^-1`` from an invariant subspace of the Hamiltonian.

    The Hamiltonian's eigenvalues come in pairs ``(l, -conj(l))``.  ``flip_slowest`` = 0 takes the
    stable half (the stabilizing solution); k > 0 swaps the k slowest stable conjugate pairs for
    their mirror images (another solution of the same equation, with those eigenvalues in
    ``A - S P``); k = n/2 (all pairs, for this plant) takes the whole unstable half (the
    anti-stabilizing solution).
    """
    S = hinf_quadratic_term(B, R_WEIGHT, rho)
    w, V = np.linalg.eig(np.block([[A, -S], [-Q, -A.T]]))
    stable = sorted(np.flatnonzero(w.real < 0), key=lambda i: (-w[i].real, w[i].imag))
    chosen = list(stable)
    for i in stable[:2 * flip_slowest]:          # complex pairs: both members flip
        chosen[chosen.index(i)] = int(np.argmin(np.abs(w + np.conj(w[i]))))
    U = V[:, chosen]
    P = np.linalg.solve(U[:6].T, U[6:].T).T
    assert np.abs(P.imag).max() <= 1e-9 * np.abs(P.real).max(), 'subspace not closed under conj'
    P = 0.5 * (P.real + P.real.T)
    return P, np.sort_complex(w[chosen])


def test_verification_rejects_a_candidate_whose_closed_loop_of_eq_62_is_unstable():
    """P > 0 within a (loose) residual tolerance, but A - (1/r) B B^T P has an eigenvalue at
    +1: rejected as CLOSED_LOOP_UNSTABLE, with and without the stabilizing test. (With a zero
    residual the Lyapunov identity implies the closed loop is stable, so only an inexact
    candidate reaches this check.)"""
    A = np.array([[1.0, 0.0], [0.0, -1.0]])
    B = np.array([[1.0], [0.0]])
    P = 1e-9 * np.eye(2)
    for check_stabilizing in (True, False):
        chk = verify_hinf_solution(A, B, np.eye(2), 2.0, 10.0, P, residual_tol=2.0,
                                   check_stabilizing=check_stabilizing)
        assert chk.status is RiccatiStatus.CLOSED_LOOP_UNSTABLE and not chk.ok
        assert chk.cl_max_real == pytest.approx(1.0, abs=1e-8)


def test_verification_rejects_other_are_solutions_non_and_anti_stabilizing():
    """Every choice of n Hamiltonian eigenvalues closed under conjugation gives an ARE solution;
    only the stable half gives the stabilizing one.  The verification (and the per-tick solver's
    Lyapunov-certificate path) must reject the others, and fall back to the right solution."""
    A, B = _paper_lin(5.0)
    rho = 30.0
    P_stab, eig_stab = _are_solution_from_subspace(A, B, rho, 0)
    assert np.all(eig_stab.real < 0)
    assert verify_hinf_solution(A, B, Q, R_WEIGHT, rho, P_stab).ok
    S = hinf_quadratic_term(B, R_WEIGHT, rho)

    # non-stabilizing: slowest pair mirrored. Positive definite, zero residual, closed loop of
    # eq. (62) Hurwitz -- only the stabilizing test can tell.
    P_non, eig_non = _are_solution_from_subspace(A, B, rho, 1)
    assert np.sum(eig_non.real > 0) == 2
    assert np.linalg.eigvalsh(P_non)[0] > 0
    assert hinf_are_residual(A, B, Q, R_WEIGHT, rho, P_non) <= 1e-10
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A - S @ P_non)), eig_non,
                               rtol=1e-6)
    lax = verify_hinf_solution(A, B, Q, R_WEIGHT, rho, P_non, check_stabilizing=False)
    assert lax.ok, 'the candidate is otherwise a valid solution'
    chk = verify_hinf_solution(A, B, Q, R_WEIGHT, rho, P_non)
    assert chk.status is RiccatiStatus.NOT_STABILIZING and chk.ham_max_real > 0

    # anti-stabilizing: the whole unstable half
    P_anti, eig_anti = _are_solution_from_subspace(A, B, rho, 3)
    assert np.all(eig_anti.real > 0)
    assert hinf_are_residual(A, B, Q, R_WEIGHT, rho, P_anti) <= 1e-10
    chk = verify_hinf_solution(A, B, Q, R_WEIGHT, rho, P_anti)
    assert chk.status is RiccatiStatus.NOT_POSITIVE_DEFINITE

    # The per-tick solver: a warm start that already solves the equation is verified as it is
    # (no Newton step) with the Lyapunov certificates; both candidates must be rejected there and
    # the Schur fallback must return the stabilizing solution.
    solver = HInfRiccatiSolver(Q, R_WEIGHT, rho)
    for name, P0 in (('non-stabilizing', P_non), ('anti-stabilizing', P_anti)):
        res = solver.solve(A, B, P0=P0, store=False)
        assert res.ok and res.fallback and res.method is SolveMethod.SCHUR, name
        assert res.iterations == 0, f'{name}: expected to be verified without a Newton step'
        np.testing.assert_allclose(res.P, P_stab, rtol=1e-9, atol=1e-9 * np.abs(P_stab).max())
    res = solver.solve(A, B, P0=P_stab, store=False)
    assert res.ok and res.method is SolveMethod.NEWTON_KLEINMAN and not res.fallback


def _riccati_condition(A, S, Q, P):
    """First-order condition number of ``A^T P + P A + Q - P S P = 0`` at its solution ``P``:
    the residual's scale over ``sep = sigma_min`` of the closed-loop Lyapunov operator
    ``X -> F^T X + X F`` (``F = A - S P``) times ``|P|`` (the Frechet derivative's inverse)."""
    F = A - S @ P
    operator = np.kron(np.eye(6), F.T) + np.kron(F.T, np.eye(6))
    sep = np.linalg.svd(operator, compute_uv=False).min()
    scale = 2 * np.linalg.norm(A.T @ P) + np.linalg.norm(Q) + np.linalg.norm(P @ S @ P)
    return scale / (sep * np.linalg.norm(P))


def test_the_controllers_warm_started_ticks_are_scipys_riccati_solution():
    """The per-tick fast path (Newton-Kleinman warm-started from the previous tick), checked
    against an independent solver: scipy's solve_continuous_are on the augmented form
    B_a = [B, L], R_a = diag(r/2, r/2, -rho^2 I) of eq. 54 (B_a R_a^-1 B_a^T = 2/r B B^T -
    L L^T / rho^2), at the controller's own linearization (x_hat, u* = setpoint torque), and
    K = B^T P / r. The tolerance is the round-off bound of the Riccati problem's condition."""
    from brachiation_control.controller_config import ControllerConfig
    from brachiation_control.controller_factory import make_controller

    cfg = ControllerConfig()
    theta_d = np.array([math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5])
    u_star = equilibrium_torque(theta_d, cfg.model)
    ctrl = make_controller(cfg)
    ctrl.set_setpoint(theta_d)
    methods = []
    for k in range(20):                      # an estimate drifting away from the setpoint
        x = np.zeros(6)
        x[0::2] = theta_d + 0.004 * k * np.array([1.0, -0.7, 0.4])
        x[1::2] = 0.02 * k * np.array([0.5, 1.0, -1.0])
        out = ctrl.compute(x)
        assert out.riccati_ok and out.rho == cfg.rho, out.message
        methods.append(out.method)
        A, B = linearize(x, u_star, cfg.model)
        B_aug = np.hstack([B, np.eye(6)])
        R_aug = np.diag([cfg.r / 2] * 2 + [-cfg.rho ** 2] * 6)
        P = sla.solve_continuous_are(A, B_aug, cfg.Q, R_aug)
        K = B.T @ P / cfg.r
        S = hinf_quadratic_term(B, cfg.r, cfg.rho)
        # condition ~5e3: bound ~7e-11; up to 1.5e-12 seen on four OpenBLAS kernels
        tol = roundoff_bound(_riccati_condition(A, S, cfg.Q, P))
        assert np.linalg.norm(out.K - K) / np.linalg.norm(K) < tol, k
    assert methods[1:] == [SolveMethod.NEWTON_KLEINMAN] * 19, 'the fast path was not used'


@pytest.mark.parametrize('alpha', [0.5, 2.0])
def test_stability_margin_solves_the_shifted_equation_scalar_closed_form(alpha):
    a, b, q, r, rho = -0.3, 0.7, 3.0, 0.5, 2.0
    res = HInfRiccatiSolver(np.array([[q]]), r, rho, stability_margin=alpha).solve(
        np.array([[a]]), np.array([[b]]))
    assert res.ok, res.reason
    assert res.P[0, 0] == pytest.approx(_scalar_solution(a + alpha, b, q, r, rho), rel=1e-12)
    assert a - b * res.K[0, 0] < -alpha      # the closed loop decays faster than exp(-alpha t)


def test_stability_margin_places_every_closed_loop_pole_left_of_minus_alpha():
    """RicMonk at rest: no diagonal Q moves the barely controllable hook swing beyond -0.05 1/s;
    the shifted equation moves every pole left of -alpha, and the gain certifies the decay
    ``(A - B K)^T P + P (A - B K) <= -2 alpha P``."""
    from brachiation_model.robots import cached_robot
    tree = cached_robot('ricmonk').tree
    q = tree.passive_equilibrium(np.array([0.0, 0.1, 0.1]))
    A, B = tree.linearize(tree.state(q), tree.equilibrium_torque(q))
    weights = np.diag([100.0, 1.0, 10.0, 1.0, 10.0, 1.0])
    plain = HInfRiccatiSolver(weights, 1.0, 1000.0).solve(A, B)
    assert plain.ok and np.max(np.linalg.eigvals(A - B @ plain.K).real) > -0.05
    alpha = 1.0
    shifted = HInfRiccatiSolver(weights, 1.0, 1000.0, stability_margin=alpha).solve(A, B)
    assert shifted.ok, shifted.reason
    closed = A - B @ shifted.K
    assert np.max(np.linalg.eigvals(closed).real) < -alpha
    decay = closed.T @ shifted.P + shifted.P @ closed + 2 * alpha * shifted.P
    assert np.max(np.linalg.eigvalsh(0.5 * (decay + decay.T))) < 0.0


def test_zero_stability_margin_is_the_papers_equation_and_a_negative_one_is_refused():
    A, B = _paper_lin()
    plain = HInfRiccatiSolver(Q, R_WEIGHT, 30.0).solve(A, B)
    zero = HInfRiccatiSolver(Q, R_WEIGHT, 30.0, stability_margin=0.0).solve(A, B)
    np.testing.assert_array_equal(plain.P, zero.P)
    with pytest.raises(RiccatiShapeError):
        HInfRiccatiSolver(Q, R_WEIGHT, 30.0, stability_margin=-1.0)
