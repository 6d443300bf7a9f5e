"""Equations of motion: closed forms, an independent numerical re-derivation, SPD, Jacobians."""

import math

import numpy as np
import pytest

import brachiation_model as bm
from brachiation_model import ModelInputError, RobotParams

RNG_SEED = 20240611
PARAM_SETS = [
    RobotParams(),
    RobotParams(m1=2.3, m2=0.7, m3=0.9, l1=1.4, l2=0.8, l3=0.6, I1=0.3, I2=0.05, I3=0.01,
                b1=0.0, b2=0.4, b3=0.05, g=9.0),
    RobotParams().scaled(inertia_scale=(1.6, 1.6, 1.6)),
]


def random_state(rng):
    x = np.empty(6)
    x[[0, 2, 4]] = rng.uniform(-math.pi, math.pi, 3)
    x[[1, 3, 5]] = rng.uniform(-3.0, 3.0, 3)
    return x


# ----------------------------------------------------------------------------------------
# Independent kinematics (written here from the geometry, not taken from the package).
# Works with complex angles so that Jacobians can be taken by complex step (exact to rounding).
def kin_com(theta, p):
    """CoM positions (3, 2) and absolute link angles (3,) of the geometry in docs/model.md."""
    t1, t2, t3 = theta
    H = p.l1 + p.l2
    hinge = np.array([p.l1 * np.cos(t1), H - p.l1 * np.sin(t1)])
    c1 = np.array([0.5 * p.l1 * np.cos(t1), H - 0.5 * p.l1 * np.sin(t1)])
    c2 = hinge + 0.5 * p.l2 * np.array([np.cos(t1 + t2), -np.sin(t1 + t2)])
    c3 = hinge + 0.5 * p.l3 * np.array([np.cos(t1 + t3), -np.sin(t1 + t3)])
    return np.array([c1, c2, c3]), np.array([t1, t1 + t2, t1 + t3])


def kin_jacobians(theta, p, h=1e-30):
    """Complex-step Jacobians: Jv (3 links, 2, 3) and Jw (3 links, 3)."""
    Jv = np.zeros((3, 2, 3))
    Jw = np.zeros((3, 3))
    for j in range(3):
        th = np.array(theta, dtype=complex)
        th[j] += 1j * h
        pos, ang = kin_com(th, p)
        Jv[:, :, j] = pos.imag / h
        Jw[:, j] = ang.imag / h
    return Jv, Jw


def kin_mass_matrix(theta, p):
    Jv, Jw = kin_jacobians(theta, p)
    m = (p.m1, p.m2, p.m3)
    inertia = (p.I1, p.I2, p.I3)
    return sum(m[i] * Jv[i].T @ Jv[i] + inertia[i] * np.outer(Jw[i], Jw[i]) for i in range(3))


def kin_potential(theta, p):
    pos, _ = kin_com(theta, p)
    return p.g * (p.m1 * pos[0, 1] + p.m2 * pos[1, 1] + p.m3 * pos[2, 1])


def fd_gravity(theta, p, h=1e-6):
    theta = np.asarray(theta, float)
    return np.array([(kin_potential(theta + h * e, p) - kin_potential(theta - h * e, p)) / (2 * h)
                     for e in np.eye(3)])


def christoffel_coriolis(theta, theta_dot, p, h=1e-5):
    """C_i = sum_jk Gamma_ijk qd_j qd_k with dM/dtheta from central differences of kin M."""
    theta = np.asarray(theta, float)
    # dM[k, i, j] = dM_ij / dtheta_k
    dM = np.array([(kin_mass_matrix(theta + h * e, p) - kin_mass_matrix(theta - h * e, p))
                   / (2 * h) for e in np.eye(3)])
    gamma = 0.5 * (np.einsum('kij->ijk', dM) + np.einsum('jik->ijk', dM) - dM)
    return np.einsum('ijk,j,k->i', gamma, theta_dot, theta_dot)


# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize('p', PARAM_SETS)
def test_mass_matrix_equals_jacobian_form(p):
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(50):
        th = rng.uniform(-math.pi, math.pi, 3)
        np.testing.assert_allclose(bm.mass_matrix(th, p), kin_mass_matrix(th, p),
                                   rtol=0, atol=1e-12, err_msg=f'theta={th}')


@pytest.mark.parametrize('p', PARAM_SETS)
def test_gravity_is_gradient_of_potential(p):
    rng = np.random.default_rng(RNG_SEED + 1)
    for _ in range(50):
        th = rng.uniform(-math.pi, math.pi, 3)
        np.testing.assert_allclose(bm.gravity(th, p), fd_gravity(th, p), rtol=0, atol=1e-7,
                                   err_msg=f'theta={th}')
        assert bm.potential_energy(th, p) == pytest.approx(kin_potential(th, p), abs=1e-12)


@pytest.mark.parametrize('p', PARAM_SETS)
def test_coriolis_equals_christoffel_form(p):
    rng = np.random.default_rng(RNG_SEED + 2)
    for _ in range(50):
        x = random_state(rng)
        th, thd = x[[0, 2, 4]], x[[1, 3, 5]]
        np.testing.assert_allclose(bm.coriolis(th, thd, p), christoffel_coriolis(th, thd, p),
                                   rtol=0, atol=1e-7, err_msg=f'x={x}')


@pytest.mark.parametrize('p', PARAM_SETS)
def test_x_dot_equals_independent_equations_of_motion(p):
    rng = np.random.default_rng(RNG_SEED + 3)
    for _ in range(30):
        x = random_state(rng)
        u = rng.uniform(-20, 20, 2)
        th, thd = x[[0, 2, 4]], x[[1, 3, 5]]
        rhs = (np.array([u[0], u[1], 0.0]) - christoffel_coriolis(th, thd, p)
               - fd_gravity(th, p) - np.array([p.b1, p.b2, p.b3]) * thd)
        acc = np.linalg.solve(kin_mass_matrix(th, p), rhs)
        expected = np.array([thd[0], acc[0], thd[1], acc[1], thd[2], acc[2]])
        np.testing.assert_allclose(bm.x_dot(x, u, p), expected, rtol=1e-9, atol=1e-6)


def test_closed_forms_from_derivation():
    """The printed formulas of docs/model.md, typed in independently."""
    p = PARAM_SETS[1]
    m1, m2, m3, l1, l2, l3, I1, I2, I3, g = (p.m1, p.m2, p.m3, p.l1, p.l2, p.l3,
                                             p.I1, p.I2, p.I3, p.g)
    t1, t2, t3 = 0.3, -1.1, 2.0
    w1, w2, w3 = 0.7, -1.3, 2.1
    M = bm.mass_matrix([t1, t2, t3], p)
    c2, c3 = math.cos(t2), math.cos(t3)
    assert M[0, 0] == pytest.approx(m1 * l1**2 / 4 + I1 + m2 * (l1**2 + l2**2 / 4 + l1 * l2 * c2)
                                    + I2 + m3 * (l1**2 + l3**2 / 4 + l1 * l3 * c3) + I3)
    assert M[0, 1] == pytest.approx(m2 * (l2**2 / 4 + 0.5 * l1 * l2 * c2) + I2)
    assert M[0, 2] == pytest.approx(m3 * (l3**2 / 4 + 0.5 * l1 * l3 * c3) + I3)
    assert M[1, 1] == pytest.approx(m2 * l2**2 / 4 + I2)
    assert M[2, 2] == pytest.approx(m3 * l3**2 / 4 + I3)
    assert M[1, 2] == 0.0 and M[2, 1] == 0.0
    G = bm.gravity([t1, t2, t3], p)
    assert G[0] == pytest.approx(-g * ((m1 / 2 + m2 + m3) * l1 * math.cos(t1)
                                       + m2 * l2 / 2 * math.cos(t1 + t2)
                                       + m3 * l3 / 2 * math.cos(t1 + t3)))
    assert G[1] == pytest.approx(-m2 * g * l2 / 2 * math.cos(t1 + t2))
    assert G[2] == pytest.approx(-m3 * g * l3 / 2 * math.cos(t1 + t3))
    C = bm.coriolis([t1, t2, t3], [w1, w2, w3], p)
    s2, s3 = math.sin(t2), math.sin(t3)
    assert C[0] == pytest.approx(-m2 * l1 * l2 * s2 * w2 * (w1 + w2 / 2)
                                 - m3 * l1 * l3 * s3 * w3 * (w1 + w3 / 2))
    assert C[1] == pytest.approx(0.5 * m2 * l1 * l2 * s2 * w1**2)
    assert C[2] == pytest.approx(0.5 * m3 * l1 * l3 * s3 * w1**2)
    np.testing.assert_allclose(bm.friction([w1, w2, w3], p), [p.b1 * w1, p.b2 * w2, p.b3 * w3])


@pytest.mark.parametrize('p', PARAM_SETS)
def test_mass_matrix_symmetric_positive_definite(p):
    # M depends on th2, th3 only; grid them, plus random th1 to be sure.
    rng = np.random.default_rng(RNG_SEED + 4)
    grid = np.linspace(-math.pi, math.pi, 25)
    for t2 in grid:
        for t3 in grid:
            M = bm.mass_matrix([rng.uniform(-math.pi, math.pi), t2, t3], p)
            assert np.array_equal(M, M.T)
            assert np.linalg.eigvalsh(M).min() > 0.0, (t2, t3)
            np.testing.assert_allclose(np.linalg.cholesky(M) @ np.linalg.cholesky(M).T, M,
                                       atol=1e-13)


def _fd_jacobians(x, u, p, h=1e-5):
    A = np.column_stack([(bm.x_dot(x + h * e, u, p) - bm.x_dot(x - h * e, u, p)) / (2 * h)
                         for e in np.eye(6)])
    B = np.column_stack([(bm.x_dot(x, u + h * e, p) - bm.x_dot(x, u - h * e, p)) / (2 * h)
                         for e in np.eye(2)])
    return A, B


@pytest.mark.parametrize('p', PARAM_SETS)
def test_linearize_matches_central_differences(p):
    rng = np.random.default_rng(RNG_SEED + 5)
    for _ in range(100):
        x = random_state(rng)
        u = rng.uniform(-50.0, 50.0, 2)
        A, B = bm.linearize(x, u, p)
        Af, Bf = _fd_jacobians(x, u, p)
        assert A.shape == (6, 6) and B.shape == (6, 2)
        np.testing.assert_allclose(A, Af, rtol=1e-6, atol=1e-6, err_msg=f'A at x={x}, u={u}')
        np.testing.assert_allclose(B, Bf, rtol=1e-6, atol=1e-6, err_msg=f'B at x={x}, u={u}')


def test_f_g_consistent_with_x_dot_and_linearize():
    p = PARAM_SETS[1]
    rng = np.random.default_rng(RNG_SEED + 6)
    for _ in range(20):
        x = random_state(rng)
        u = rng.uniform(-10, 10, 2)
        f, g = bm.f_g(x, p)
        assert f.shape == (6,) and g.shape == (6, 2)
        np.testing.assert_allclose(f + g @ u, bm.x_dot(x, u, p), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(g, bm.linearize(x, u, p)[1], rtol=1e-13, atol=1e-14)
        assert np.all(g[[0, 2, 4]] == 0.0)
        Minv = np.linalg.inv(bm.mass_matrix(x[[0, 2, 4]], p))
        np.testing.assert_allclose(g[[1, 3, 5]], Minv[:, :2], rtol=1e-12, atol=1e-12)


def test_kinematic_rows_of_A():
    A, _ = bm.linearize([0.1, 0.2, 0.3, 0.4, 0.5, 0.6], [1.0, 2.0], RobotParams())
    for i in (0, 2, 4):
        np.testing.assert_array_equal(A[i], np.eye(6)[i + 1])


def test_hanging_rest_is_stable_equilibrium():
    p = RobotParams()
    x_rest = np.array([math.pi / 2, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(bm.x_dot(x_rest, [0, 0], p), 0.0, atol=1e-14)
    np.testing.assert_allclose(bm.gravity(x_rest[[0, 2, 4]], p), 0.0, atol=1e-14)
    # Undamped: purely oscillatory; the frequencies solve K v = w^2 M v with K = Hessian of P
    # (computed independently by finite differences of the kinematic potential).
    p0 = p.replace(b1=0.0, b2=0.0, b3=0.0)
    A, _ = bm.linearize(x_rest, [0, 0], p0)
    eig = np.linalg.eigvals(A)
    assert np.abs(eig.real).max() < 1e-9, eig
    th0, h = x_rest[[0, 2, 4]], 1e-4
    K = np.column_stack([(fd_gravity(th0 + h * e, p0) - fd_gravity(th0 - h * e, p0)) / (2 * h)
                         for e in np.eye(3)])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(kin_mass_matrix(th0, p0), K)).real)
    assert w2.min() > 0
    np.testing.assert_allclose(np.sort(np.abs(eig.imag))[::2], np.sqrt(w2), rtol=1e-5)
    # Damped: asymptotically stable.
    assert np.linalg.eigvals(bm.linearize(x_rest, [0, 0], p)[0]).real.max() < 0
    # Link 1 pointing straight up is unstable.
    x_up = np.array([-math.pi / 2, 0, 0, 0, 0, 0])
    assert np.linalg.eigvals(bm.linearize(x_up, [0, 0], p)[0]).real.max() > 0.5


def test_accepts_lists_tuples_and_arrays():
    p = RobotParams()
    x = [0.3, 0.5, 0.8, -0.4, 1.0, 0.7]
    u = (1.0, -2.0)
    ref = bm.x_dot(np.array(x), np.array(u), p)
    for xx, uu in ((x, u), (tuple(x), list(u)), (np.array(x, np.float32), np.array(u)),
                   ([np.float64(v) for v in x], u)):
        out = bm.x_dot(xx, uu, p)
        assert isinstance(out, np.ndarray) and out.shape == (6,) and out.dtype == float
        np.testing.assert_allclose(out, ref, rtol=1e-6)
        A, B = bm.linearize(xx, uu, p)
        assert isinstance(A, np.ndarray) and isinstance(B, np.ndarray)
    xa = np.array(x)
    bm.x_dot(xa, u, p)
    bm.linearize(xa, u, p)
    np.testing.assert_array_equal(xa, x)  # inputs never modified


def test_validate_state_and_input():
    np.testing.assert_array_equal(bm.validate_state([0, 1, 2, 3, 4, 5]), np.arange(6.0))
    assert bm.validate_input((1, 2)).dtype == float
    for bad in ([0.0] * 5, np.zeros((6, 1)), [0, 0, math.nan, 0, 0, 0], 'abcdef',
                [0, 0, 0, 0, 0, math.inf], None):
        with pytest.raises(ModelInputError, match='x'):
            bm.validate_state(bad)
    for bad in ([1.0], [1.0, 2.0, 3.0], [math.nan, 0.0], [[1.0, 2.0]]):
        with pytest.raises(ModelInputError, match='u'):
            bm.validate_input(bad)
    with pytest.raises(ValueError):  # ModelInputError is a ValueError
        bm.validate_state([1, 2], name='x_hat')


def test_com_positions_match_independent_kinematics():
    p = PARAM_SETS[1]
    th = [0.4, -0.9, 1.7]
    np.testing.assert_allclose(bm.com_positions(th, p), kin_com(np.array(th), p)[0], atol=1e-15)
    hanging = bm.com_positions([math.pi / 2, 0.0, 0.0], p)
    np.testing.assert_allclose(hanging[:, 0], 0.0, atol=1e-15)   # straight below the pivot
    H = p.l1 + p.l2
    np.testing.assert_allclose(hanging[:, 1], [H - p.l1 / 2, H - p.l1 - p.l2 / 2,
                                               H - p.l1 - p.l3 / 2], atol=1e-15)


def test_printed_paper_terms_are_physically_inconsistent():
    """docs/model.md #10, #11, #16: why the code does not follow the printed m12 / G1."""
    p = RobotParams()
    p1, a2, a3, _h2, _h3, d2, d3, g1, g2, g3 = p._dyn[:10]
    # Printed m11 (m1 l1^2/2) and m12, m13 (no 1/2 on the cos term), at th2 = th3 = 0.
    m11 = p1 + p.m1 * p.l1 ** 2 / 4 + a2 + a3
    printed_M = np.array([[m11, d2 + a2, d3 + a3], [d2 + a2, d2, 0.0], [d3 + a3, 0.0, d3]])
    assert np.linalg.eigvalsh(printed_M).min() < -0.1          # not an inertia matrix
    assert np.linalg.eigvalsh(bm.mass_matrix([0.0, 0.0, 0.0], p)).min() > 0.0
    # Printed overall sign of G1 (+): stiffness at hanging rest gets a negative eigenvalue.
    rest = [math.pi / 2, 0.0, 0.0]
    K_printed = np.array([[-(g1 + g2 + g3), -g2, -g3], [g2, g2, 0.0], [g3, 0.0, g3]])
    M_rest = bm.mass_matrix(rest, p)
    assert np.linalg.eigvals(np.linalg.solve(M_rest, K_printed)).real.min() < 0.0
    h = 1e-6
    K = np.column_stack([(bm.gravity(np.add(rest, h * e), p)
                          - bm.gravity(np.subtract(rest, h * e), p)) / (2 * h)
                         for e in np.eye(3)])
    np.testing.assert_allclose(K, [[g1 + g2 + g3, g2, g3], [g2, g2, 0.0], [g3, 0.0, g3]],
                               atol=1e-6)
    assert np.linalg.eigvals(np.linalg.solve(M_rest, K)).real.min() > 0.0
