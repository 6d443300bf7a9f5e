"""Generic planar-tree model: = the hand-derived 3-link model to 1e-12, exact Jacobians, energy."""

import math
from pathlib import Path

import numpy as np
import pytest

from brachiation_model import RobotParams, dynamics
from brachiation_model.errors import ModelInputError, ModelParameterError
from brachiation_model.planar_builders import paper_tree, serial_chain
from brachiation_model.planar_tree import PlanarLink, PlanarTree
from brachiation_model.planar_urdf import URDFError, load_urdf, tree_from_urdf

ROOT = Path(__file__).resolve().parents[1]
PARAM_SETS = [
    RobotParams(),
    RobotParams(m1=2.3, m2=0.7, m3=0.9, l1=1.4, l2=0.8, l3=0.6, I1=0.3, I2=0.05, I3=0.01,
                b1=0.0, b2=0.4, b3=0.05, g=9.0),
]
N_STATES = 100


def close(actual, expected, rel=1e-12):
    """``|actual - expected| <= rel * max(1, |expected|_max)``, entrywise."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    scale = max(1.0, float(np.max(np.abs(expected))))
    err = float(np.max(np.abs(actual - expected)))
    assert err <= rel * scale, f'max error {err:.3e} > {rel:.0e} * {scale:.3e}'


def random_states(rng, n, count=N_STATES, rate=4.0):
    x = np.empty((count, 2 * n))
    x[:, 0::2] = rng.uniform(-math.pi, math.pi, (count, n))
    x[:, 1::2] = rng.uniform(-rate, rate, (count, n))
    return x


def branched_tree():
    """5 links: a chain of 3 with a branch of 2 on link 0, one axis reversed, off-axis CoMs."""
    links = (
        PlanarLink('a', -1, (0.1, -0.3), (0.2, 0.05), 1.2, 0.03, 0.05, False, 0.0),
        PlanarLink('b', 0, (0.4, 0.02), (0.15, -0.04), 0.8, 0.02, 0.1, True, 10.0),
        PlanarLink('c', 1, (0.3, 0.0), (0.1, 0.03), 0.5, 0.01, 0.0, True, 5.0, axis_sign=-1),
        PlanarLink('d', 0, (0.35, -0.05), (0.2, 0.0), 0.6, 0.015, 0.02, False, 0.0),
        PlanarLink('e', 3, (0.4, 0.0), (0.12, 0.02), 0.4, 0.008, 0.03, True, 3.0),
    )
    return PlanarTree(links, gravity=9.81, sites={'e_tip': (4, (0.24, 0.0))}, name='branched')


@pytest.fixture(scope='module', params=['params', 'urdf'])
def paper_models(request):
    """(tree, RobotParams) pairs: built from the parameters, or read from config/brachiation.urdf."""
    if request.param == 'params':
        return [(paper_tree(p), p) for p in PARAM_SETS]
    return [(load_urdf(ROOT / 'config' / 'brachiation.urdf'), RobotParams())]


def test_generic_equals_hand_model(paper_models):
    rng = np.random.default_rng(21)
    for tree, p in paper_models:
        assert tree.joint_names == dynamics.JOINT_NAMES and tree.actuated == (0, 1)
        for x in random_states(rng, 3):
            u = rng.uniform(-50.0, 50.0, 2)
            q, dq = x[0::2], x[1::2]
            close(tree.x_dot(x, u), dynamics.x_dot(x, u, p))
            close(tree.x_dot_array(x, u), dynamics.x_dot(x, u, p))
            f, g = tree.f_g(x)
            f_ref, g_ref = dynamics.f_g(x, p)
            close(f, f_ref)
            close(g, g_ref)
            jac_ref, b_ref = dynamics.linearize(x, u, p)
            for jac, b_mat in (tree.linearize(x, u), tree.linearize_array(x, u)):
                close(jac, jac_ref)
                close(b_mat, b_ref)
            close(tree.mass_matrix(q), dynamics.mass_matrix(q, p))
            close(tree.coriolis(q, dq), dynamics.coriolis(q, dq, p))
            close(tree.gravity_torque(q), dynamics.gravity(q, p))
            close(tree.friction(dq), dynamics.friction(dq, p))
            close(tree.energy(x), dynamics.energy(x, p))
            close(tree.kinetic_energy(x), dynamics.kinetic_energy(x, p))
            # Planar e2 is down, the paper's y up (same origin): com (x, y) = (p1, -p2).
            close(tree.com_positions(q) * [1.0, -1.0], dynamics.com_positions(q, p))
            close(tree.equilibrium_torque(q), dynamics.equilibrium_torque(q, p))
            close(tree.passive_residual(q)[0], dynamics.passive_joint_residual(q, p))


@pytest.mark.parametrize('tree', [branched_tree(), serial_chain(
    [0.3, 0.25, 0.2, 0.2, 0.15], [0.5, 0.4, 0.4, 0.3, 0.2], [0.02] * 5,
    [False, True, True, False, True])], ids=['branched5', 'chain5'])
def test_jacobians_against_complex_step(tree):
    """``linearize`` = complex-step derivatives of ``x_dot`` (exact to rounding, no FD error)."""
    rng = np.random.default_rng(5)
    h = 1e-30
    n2 = tree.state_dim
    for x in random_states(rng, tree.n, count=20):
        u = rng.uniform(-2.0, 2.0, tree.m)
        jac, b_mat = tree.linearize(x, u)
        close(jac, tree.linearize_array(x, u)[0])
        close(b_mat, tree.linearize_array(x, u)[1])
        jac_cs = np.column_stack([tree.x_dot_array(x + 1j * h * np.eye(n2)[k], u).imag / h
                                  for k in range(n2)])
        close(jac, jac_cs)
        b_fd = np.column_stack([(tree.x_dot(x, u + 1e-6 * e) - tree.x_dot(x, u - 1e-6 * e))
                                / 2e-6 for e in np.eye(tree.m)])
        close(b_mat, b_fd, rel=1e-8)   # affine in u: central differences are exact but rounding
        f, g = tree.f_g(x)
        close(f + g @ u, tree.x_dot(x, u))
        close(tree.x_dot_array(x, u), tree.x_dot(x, u))


@pytest.mark.parametrize('tree', [branched_tree(), paper_tree(PARAM_SETS[1])],
                         ids=['branched5', 'paper'])
def test_energy_balance_and_gravity_gradient(tree):
    """``dE/dt = u . dq_act - sum b dq^2`` and ``G = dV/dq`` (central differences)."""
    rng = np.random.default_rng(9)
    for x in random_states(rng, tree.n, count=20):
        u = rng.uniform(-2.0, 2.0, tree.m)
        xd = tree.x_dot(x, u)
        h = 1e-6
        de_dt = (tree.energy(x + h * xd) - tree.energy(x - h * xd)) / (2 * h)
        dq = x[1::2]
        power = float(u @ dq[list(tree.actuated)] - tree.damping @ (dq * dq))
        assert abs(de_dt - power) <= 1e-6 * max(1.0, abs(power)), (de_dt, power)
        q = x[0::2]
        grad = [(tree.potential_energy(q + h * e) - tree.potential_energy(q - h * e)) / (2 * h)
                for e in np.eye(tree.n)]
        close(tree.gravity_torque(q), grad, rel=1e-7)
        mass = tree.mass_matrix(q)
        close(mass, mass.T)
        assert np.all(np.linalg.eigvalsh(mass) > 0.0)


def test_passive_equilibrium_family():
    tree = paper_tree()
    for a in (3.0, 4.0, 6.0, 8.0):
        q_set = np.array([math.pi / a, 2 * math.pi / a, math.pi / 2 - math.pi / a])
        assert abs(tree.passive_residual(q_set)[0]) < 1e-12
        q = tree.passive_equilibrium(q_set + [0.0, 0.0, 0.4])
        close(q[:2], q_set[:2])
        close(q[0] + q[2], math.pi / 2)   # link 3 hangs straight down
        assert dynamics.is_passive_equilibrium(q, RobotParams())
    chain = serial_chain([0.3, 0.3, 0.3], [1.0, 1.0, 1.0], [0.0] * 3, [True, False, False])
    q = chain.passive_equilibrium([0.3, 1.0, -0.5])
    close(q[0] + q[1], math.pi / 2)
    close(q[0] + q[1] + q[2], math.pi / 2)
    close(chain.site_position(q, 'tip')[0], chain.site_position(q, 'pivot')[0]
          + 0.3 * math.cos(0.3))


def test_kinematics_sites_and_joints():
    p = PARAM_SETS[1]
    tree = paper_tree(p)
    rng = np.random.default_rng(3)
    from brachiation_model.kinematics import link_points
    for q in rng.uniform(-3, 3, (10, 3)):
        points = link_points(q, p)
        for row, name in enumerate(('pivot', 'elbow', 'gripper', 'tail')):
            close(tree.site_position(q, name) * [1.0, -1.0], points[row])
        close(tree.joint_positions(q)[[0, 1, 2]] * [1.0, -1.0], points[[0, 1, 1]])


def test_urdf_reduction_handles_fixed_joints_rpy_and_reversed_axes():
    """A URDF with link 2 split in two welded halves and joint 3's frame turned by pi about z
    (so its axis is -y in the world and its CoM offset is written mirrored) = the paper."""
    p = RobotParams()
    text = (ROOT / 'config' / 'brachiation.urdf').read_text()
    text = text.replace(
        '<origin xyz="1.0 0.0 0.0" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>\n'
        '    <limit effort="0.0"',
        '<origin xyz="1.0 0.0 0.0" rpy="0 0 3.141592653589793"/>\n    <axis xyz="0 1 0"/>\n'
        '    <limit effort="0.0"')
    text = text.replace('<origin xyz="0.25 0 0" rpy="0 0 0"/>\n      <mass value="0.5"/>',
                        '<origin xyz="-0.25 0 0" rpy="0 0 0"/>\n      <mass value="0.5"/>')
    half = 0.5 * 0.25 / 12.0                      # half rod: m = 0.5, length 0.5
    text = text.replace(
        '<origin xyz="0.5 0 0" rpy="0 0 0"/>\n      <mass value="1.0"/>\n      <inertia ixx="0.0" '
        'ixy="0.0" ixz="0.0" iyy="0.08333333333333333" iyz="0.0" izz="0.08333333333333333"/>\n'
        '    </inertial>\n    <visual>\n      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>'
        '\n      <geometry><cylinder radius="0.025" length="1.0"/></geometry>\n      <material '
        'name="link2_colour">',
        f'<origin xyz="0.25 0 0" rpy="0 0 0"/>\n      <mass value="0.5"/>\n      <inertia '
        f'ixx="0.0" ixy="0.0" ixz="0.0" iyy="{half!r}" iyz="0.0" izz="{half!r}"/>\n'
        '    </inertial>\n    <visual>\n      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>'
        '\n      <geometry><cylinder radius="0.025" length="1.0"/></geometry>\n      <material '
        'name="link2_colour">', 1)
    assert f'iyy="{half!r}"' in text
    text = text.replace('</robot>', f'''  <link name="link2b"><inertial><origin xyz="0 0 0.25"
      rpy="0 0.7 0"/><mass value="0.5"/><inertia ixx="0.3" iyy="{half!r}" izz="0.2" ixy="0"
      ixz="0" iyz="0"/></inertial></link>
  <joint name="weld" type="fixed"><parent link="link2"/><child link="link2b"/>
    <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/></joint>
</robot>''')
    tree = tree_from_urdf(text)
    assert tree.n == 3 and tree.links[2].axis_sign == -1 and 'link2b' in tree.sites
    close(tree.links[1].inertia, p.I2)
    rng = np.random.default_rng(4)
    mirror = np.array([1, 1, 1, 1, -1, -1])           # q3 about -y is -theta3
    for x in random_states(rng, 3, count=20):
        u = rng.uniform(-5, 5, 2)
        close(tree.x_dot(x * mirror, u) * mirror, dynamics.x_dot(x, u, p))


def test_urdf_errors():
    text = (ROOT / 'config' / 'brachiation.urdf').read_text()
    with pytest.raises(URDFError, match='not parallel'):
        tree_from_urdf(text.replace('<axis xyz="0 1 0"/>\n    <limit effort="0.0"',
                                    '<axis xyz="1 0 0"/>\n    <limit effort="0.0"'))
    with pytest.raises(URDFError, match='not horizontal'):
        tree_from_urdf(text.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 1"/>'))
    with pytest.raises(URDFError, match='prismatic'):
        tree_from_urdf(text.replace('type="continuous"', 'type="prismatic"', 1))
    with pytest.raises(URDFError, match='unknown joint'):
        tree_from_urdf(text, damping={'nope': 1.0})
    with pytest.raises(URDFError, match='not XML'):
        tree_from_urdf('<robot')
    assert isinstance(URDFError('x'), ModelParameterError)
    with pytest.raises(ModelParameterError, match='parent'):
        PlanarTree([PlanarLink('a', 0, (0, 0), (0, 0), 1.0, 1.0)])
    with pytest.raises(ModelInputError):
        paper_tree().validate_state([0.0] * 5)
