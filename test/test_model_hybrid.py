"""Hybrid maps: hand-over (frame of the other gripper) and the catching impact, checked against
independent constructions (world kinematics by finite differences, Gauss's principle)."""

import math

import numpy as np
import pytest

import brachiation_model as bm
from brachiation_model import ModelInputError, RobotParams
from brachiation_model import hybrid
from brachiation_model.angles import wrap_angle

ASYMMETRIC = RobotParams(m1=1.3, m2=0.8, l1=1.1, l2=0.9, l3=0.45, I1=0.12, I2=0.07, b1=0.2,
                         b2=0.1, b3=0.05)
PARAMS = [RobotParams(), ASYMMETRIC]
RNG = np.random.default_rng(14)
STATES = [np.array([0.8, 1.2, -1.6, -0.7, 0.6, 2.0]),
          np.array([math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])] + \
    [RNG.uniform(-3.0, 3.0, 6) for _ in range(8)]


def world_points(x, params, pivot):
    """Independent world kinematics: holding gripper, elbow, free gripper, the three CoMs."""
    t1, t2, t3 = x[0], x[2], x[4]
    d = lambda a: np.array((math.cos(a), -math.sin(a)))   # noqa: E731 (positive downward)
    p = np.asarray(pivot, dtype=float)
    e = p + params.l1 * d(t1)
    return {'pivot': p, 'elbow': e, 'free': e + params.l2 * d(t1 + t2),
            'c1': p + params.l1 / 2 * d(t1), 'c2': e + params.l2 / 2 * d(t1 + t2),
            'c3': e + params.l3 / 2 * d(t1 + t3), 'tail': e + params.l3 * d(t1 + t3)}


def world_velocities(x, params, pivot, h=1e-6):
    """Point velocities by central differences of the world positions along the motion."""
    x = np.asarray(x, dtype=float)
    step = np.zeros(6)
    step[0::2] = x[1::2] * h
    plus, minus = world_points(x + step, params, pivot), world_points(x - step, params, pivot)
    return {k: (plus[k] - minus[k]) / (2 * h) for k in plus}


def at_rest(theta):
    x = np.zeros(6)
    x[0::2] = theta
    return x


def world_energy(x, params, pivot):
    """KE from the point velocities and link spins + PE from the world CoM heights."""
    v = world_velocities(x, params, pivot)
    pts = world_points(x, params, pivot)
    spins = (x[1], x[1] + x[3], x[1] + x[5])
    masses, inertias = (params.m1, params.m2, params.m3), (params.I1, params.I2, params.I3)
    ke = sum(0.5 * m * v[c] @ v[c] + 0.5 * i * w * w
             for m, i, w, c in zip(masses, inertias, spins, ('c1', 'c2', 'c3')))
    pe = params.g * sum(m * pts[c][1] for m, c in zip(masses, ('c1', 'c2', 'c3')))
    return ke + pe


def kinetic_energy_relative_to(x, params, pivot, origin_velocity):
    """KE of the links' motion seen from a frame translating with ``origin_velocity``."""
    v = world_velocities(x, params, pivot)
    spins = (x[1], x[1] + x[3], x[1] + x[5])
    masses, inertias = (params.m1, params.m2, params.m3), (params.I1, params.I2, params.I3)
    return sum(0.5 * m * (v[c] - origin_velocity) @ (v[c] - origin_velocity) + 0.5 * i * w * w
               for m, i, w, c in zip(masses, inertias, spins, ('c1', 'c2', 'c3')))


def at_rest_gripper(x, params):
    """``x`` with the free gripper at rest (the state right after a catch): the impact map."""
    return hybrid.impact_state(x, params)[0]


PAIRS = [('pivot', 'free'), ('free', 'pivot'), ('elbow', 'elbow'), ('c1', 'c2'), ('c2', 'c1'),
         ('c3', 'c3'), ('tail', 'tail')]
"""(point in B's frame, the same point in A's frame): links 1 and 2 exchanged."""


@pytest.mark.parametrize('params', PARAMS)
@pytest.mark.parametrize('x', STATES)
def test_handover_keeps_every_point_and_the_motion_relative_to_the_new_pivot(params, x):
    """Positions equal; velocities equal those seen from a frame moving with gripper B (the new
    pivot is at rest by definition of its frame); link spins equal."""
    pivot_a = (0.3, 2.0)
    before = world_points(x, params, pivot_a)
    vel_before = world_velocities(x, params, pivot_a)
    y = hybrid.handover_state(x)
    swapped = hybrid.swapped_params(params)
    pivot_b = before['free']
    after = world_points(y, swapped, pivot_b)
    vel_after = world_velocities(y, swapped, pivot_b)
    for new, old in PAIRS:
        np.testing.assert_allclose(after[new], before[old], atol=1e-12, err_msg=new)
        np.testing.assert_allclose(vel_after[new], vel_before[old] - vel_before['free'],
                                   atol=1e-6, err_msg=new)
    w_before = (x[1], x[1] + x[3], x[1] + x[5])
    w_after = (y[1], y[1] + y[3], y[1] + y[5])
    np.testing.assert_allclose((w_after[1], w_after[0], w_after[2]), w_before, atol=1e-12)
    assert bm.kinetic_energy(y, swapped) == pytest.approx(
        kinetic_energy_relative_to(x, params, pivot_a, vel_before['free']), rel=1e-7, abs=1e-9)


@pytest.mark.parametrize('params', PARAMS)
@pytest.mark.parametrize('x', STATES[:1] + STATES[2:])
def test_handover_is_an_involution_and_keeps_the_energy_when_the_new_pivot_rests(params, x):
    y = hybrid.handover_state(x)
    back = hybrid.handover_state(y)
    wrapped = np.array(x, dtype=float)
    wrapped[0::2] = [wrap_angle(a) for a in wrapped[0::2]]
    diff = back - wrapped
    diff[0::2] = [wrap_angle(a) for a in diff[0::2]]
    np.testing.assert_allclose(diff, 0.0, atol=1e-12)
    assert hybrid.swapped_params(hybrid.swapped_params(params)) == params
    # the model's own energy (pivot at (0, H)) agrees with the independent world energy
    assert bm.energy(x, params) == pytest.approx(
        world_energy(x, params, (0.0, params.l1 + params.l2)), rel=1e-8, abs=1e-8)
    # a hand-over without impact: gripper B already at rest (here: right after a catch)
    rest = at_rest_gripper(x, params)
    swapped = hybrid.swapped_params(params)
    y = hybrid.handover_state(rest)
    pivot_a = (0.0, 2.0)
    pivot_b = world_points(rest, params, pivot_a)['free']
    assert world_energy(y, swapped, pivot_b) == pytest.approx(
        world_energy(rest, params, pivot_a), rel=1e-8, abs=1e-8)
    assert bm.kinetic_energy(y, swapped) == pytest.approx(bm.kinetic_energy(rest, params),
                                                           rel=1e-12, abs=1e-12)
    for new, old in PAIRS:
        np.testing.assert_allclose(world_velocities(y, swapped, pivot_b)[new],
                                   world_velocities(rest, params, pivot_a)[old], atol=1e-6)
    # and the gripper released (A, now free) is at rest as well
    np.testing.assert_allclose(hybrid.free_gripper_velocity(y, swapped), 0.0, atol=1e-12)


@pytest.mark.parametrize('params', PARAMS)
def test_energy_continuous_across_catch_handover_and_on(params):
    """Swing hanging from A, catch (energy drops by exactly the reported loss), hand over to B
    (no jump), and swing on from B's frame: the world energy continues smoothly."""
    frictionless = params.replace(b1=0.0, b2=0.0, b3=0.0)
    x = bm.integrate(STATES[0], [0.0, 0.0], 1e-3, 300, frictionless)[-1]
    pivot_a = (0.0, 2.0)
    e_before = world_energy(x, frictionless, pivot_a)
    caught, lost = hybrid.impact_state(x, frictionless)
    assert world_energy(caught, frictionless, pivot_a) == pytest.approx(e_before - lost,
                                                                        abs=1e-8)
    y = hybrid.handover_state(caught)
    swapped = hybrid.swapped_params(frictionless)
    pivot_b = world_points(x, frictionless, pivot_a)['free']
    e_handover = world_energy(y, swapped, pivot_b)
    assert e_handover == pytest.approx(e_before - lost, abs=1e-8)
    z = bm.integrate(y, [0.0, 0.0], 1e-3, 1000, swapped)
    energies = [world_energy(s, swapped, pivot_b) for s in z]
    assert np.ptp(energies) < 1e-6 * max(1.0, abs(e_handover))


@pytest.mark.parametrize('params', PARAMS)
@pytest.mark.parametrize('x', STATES[:1] + STATES[2:])
def test_free_gripper_jacobian_is_the_finite_difference_of_its_position(params, x):
    theta = x[0::2]
    jac = hybrid.free_gripper_jacobian(theta, params)
    h = 1e-6
    fd = np.zeros((2, 3))
    for j in range(3):
        step = np.zeros(3)
        step[j] = h
        plus = hybrid.gripper_positions(at_rest(theta + step), params)[1]
        minus = hybrid.gripper_positions(at_rest(theta - step), params)[1]
        fd[:, j] = (plus - minus) / (2 * h)
    np.testing.assert_allclose(jac, fd, atol=1e-8)
    np.testing.assert_allclose(hybrid.free_gripper_velocity(x, params),
                               world_velocities(x, params, (0.0, 2.0))['free'], atol=1e-7)
    np.testing.assert_allclose(hybrid.gripper_positions(x, params, (0.5, 1.0))[1],
                               world_points(x, params, (0.5, 1.0))['free'], atol=1e-12)


@pytest.mark.parametrize('params', PARAMS)
@pytest.mark.parametrize('x', STATES[:1] + STATES[2:])
def test_impact_matches_gauss_principle_and_conserves_free_momentum(params, x):
    x_plus, lost = hybrid.impact_state(x, params)
    theta, rates, rates_plus = x[0::2], x[1::2], x_plus[1::2]
    mass = bm.mass_matrix(theta, params)
    jac = hybrid.free_gripper_jacobian(theta, params)
    np.testing.assert_array_equal(x_plus[0::2], theta)
    np.testing.assert_allclose(jac @ rates_plus, 0.0, atol=1e-10)
    # Gauss: the closest admissible velocity in the kinetic metric
    m_inv = np.linalg.inv(mass)
    gauss = rates - m_inv @ jac.T @ np.linalg.solve(jac @ m_inv @ jac.T, jac @ rates)
    np.testing.assert_allclose(rates_plus, gauss, atol=1e-10)
    # momentum conserved along every admissible direction v (J v = 0): v^T M (q+ - q-) = 0
    null = np.linalg.svd(jac)[2][2:].T
    np.testing.assert_allclose(null.T @ mass @ (rates_plus - rates), 0.0, atol=1e-10)
    # energy lost is the kinetic energy of the velocity jump (inelastic impact) and >= 0
    jump = rates - rates_plus
    assert lost == pytest.approx(0.5 * jump @ mass @ jump, rel=1e-9, abs=1e-12)
    assert lost >= 0.0
    # with the elbow bent, B at rest means links 1 and 2 at rest
    np.testing.assert_allclose(rates_plus[:2], 0.0, atol=1e-10)


def test_impact_at_full_reach_is_a_typed_error():
    with pytest.raises(ModelInputError, match='singular'):
        hybrid.impact_state([0.0, 1.0, 0.0, 1.0, 0.3, 0.0], RobotParams())


@pytest.mark.parametrize('params', PARAMS)
def test_double_support_configuration_reaches_the_bar_with_the_elbow_below(params):
    for offset in [(1.4, 0.0), (-1.4, 0.0), (1.2, 0.2), (-1.7, -0.2), (1.1, -0.2)]:
        t1, t2 = hybrid.double_support_configuration(offset, params)
        pts = world_points(np.array([t1, 0, t2, 0, 0, 0]), params, (0.0, 0.0))
        np.testing.assert_allclose(pts['free'], offset, atol=1e-12)
        # elbow below the segment pivot-gripper
        mid_y = 0.5 * offset[1]
        assert pts['elbow'][1] < mid_y
    with pytest.raises(ModelInputError, match='out of reach'):
        hybrid.double_support_configuration((2.5, 0.0), params)


def test_double_support_moves_link_3_as_a_damped_pendulum_about_the_elbow():
    params = RobotParams()
    t1, t2 = hybrid.double_support_configuration((1.4, 0.0), params)
    x = np.array([t1, 0.0, t2, 0.0, math.pi / 2 - t1 + 0.3, 0.0])
    traj = [x]
    for _ in range(3000):
        traj.append(hybrid.double_support_step(traj[-1], 1e-3, params))
    traj = np.array(traj)
    np.testing.assert_array_equal(traj[:, :4], np.tile(x[:4], (len(traj), 1)))
    # frictionless: the link-3 pendulum conserves its energy
    free = params.replace(b3=0.0)
    y = x.copy()
    energies = []
    for _ in range(2000):
        y = hybrid.double_support_step(y, 1e-3, free)
        energies.append(bm.energy(y, free))
    assert np.ptp(energies) < 1e-8
    # damped: it settles hanging straight down (th1 + th3 = pi/2)
    assert abs(traj[-1, 0] + traj[-1, 4] - math.pi / 2) < abs(x[0] + x[4] - math.pi / 2)


def test_contact_and_gripper_names():
    assert hybrid.other_gripper('A') == 'B' and hybrid.other_gripper('B') == 'A'
    with pytest.raises(ModelInputError):
        hybrid.other_gripper('C')
    c = hybrid.Contact('B', 3, (1, 2))
    assert c.pivot == (1.0, 2.0)
    assert hybrid.params_holding('A', ASYMMETRIC) is ASYMMETRIC
    assert hybrid.params_holding('B', ASYMMETRIC).m1 == ASYMMETRIC.m2
