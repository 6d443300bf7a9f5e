"""Our planar-tree model against MuJoCo (an independent engine): forward dynamics to 1e-9.

The MJCF is generated from the same description (brachiation_model.mjcf.tree_mjcf); MuJoCo's own
URDF importer reads config/brachiation.urdf and the shipped robots' URDFs, which checks our URDF
reduction (fixed joints, rpy, full inertia tensors) independently as well.
"""
import math
import re
from pathlib import Path

import numpy as np
import pytest

from brachiation_model.planar_builders import paper_tree, serial_chain
from brachiation_model.planar_urdf import load_urdf
from brachiation_model import RobotParams
from brachiation_model.robots import load_robot

mujoco = pytest.importorskip('mujoco')
from brachiation_model.mjcf import MujocoPlant, tree_mjcf  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REL = 1e-9


def random_states(rng, n, count=50):
    x = np.empty((count, 2 * n))
    x[:, 0::2] = rng.uniform(-math.pi, math.pi, (count, n))
    x[:, 1::2] = rng.uniform(-4.0, 4.0, (count, n))
    return x


def rel_error(actual, expected):
    return float(np.max(np.abs(actual - expected)) / max(1.0, float(np.max(np.abs(expected)))))


TREES = {
    'paper': paper_tree(RobotParams(b1=0.13, b2=0.2, b3=0.07)),
    'chain2': serial_chain([0.31, 0.29], [0.9, 0.6], [0.05, 0.02], [False, True]),
    'chain5': serial_chain([0.3, 0.25, 0.2, 0.2, 0.15], [0.5, 0.4, 0.4, 0.3, 0.2],
                           [0.02, 0.0, 0.03, 0.01, 0.05], [False, True, True, False, True]),
    'acromonk': load_robot('acromonk').tree,
    'ricmonk': load_robot('ricmonk').tree,
}


@pytest.mark.parametrize('name', sorted(TREES))
def test_forward_dynamics_agree_with_mujoco(name):
    tree = TREES[name]
    plant = MujocoPlant(tree)
    assert plant.model.nv == tree.n and plant.model.nu == tree.m
    rng = np.random.default_rng(17)
    worst = 0.0
    for x in random_states(rng, tree.n):
        u = rng.uniform(-5.0, 5.0, tree.m)
        worst = max(worst, rel_error(plant.forward_dynamics(x, u), tree.forward_dynamics(x, u)))
    assert worst <= REL, f'{name}: MuJoCo qacc differs by {worst:.2e} (relative)'


def test_mujoco_plant_steps_like_our_rk4():
    """MuJoCo's RK4 over 0.2 s (200 steps of 1 ms) = our RK4 of the same model."""
    tree = TREES['chain5']
    plant = MujocoPlant(tree)
    rng = np.random.default_rng(3)
    x = tree.state(rng.uniform(-1, 1, tree.n), rng.uniform(-1, 1, tree.n))
    ours = x.copy()
    for _ in range(20):
        u = rng.uniform(-1.0, 1.0, tree.m)
        x = plant.step(x, u, 0.01, substeps=10)
        ours = tree.rk4_step(ours, u, 0.01, substeps=10)
    assert rel_error(x, ours) <= 1e-9, rel_error(x, ours)


def mujoco_from_urdf(path):
    """MuJoCo's URDF importer on the file: meshes and comments stripped (contact-free), a
    ``world`` link declared where the file only names it, and our slender rods' ``ixx = 0``
    (MuJoCo wants positive principal inertias) set to 1e-6: ``ixx`` is about the link's own
    axis, perpendicular to the joint axis, so it does not act in planar motion."""
    text = Path(path).read_text()
    text = re.sub(r'<visual>.*?</visual>|<collision>.*?</collision>|<!--.*?-->', '', text,
                  flags=re.S)
    text = text.replace('ixx="0.0"', 'ixx="1e-6"')
    if '<link name="world"' not in text:
        text = re.sub(r'(<robot[^>]*>)', r'\1<link name="world"/>', text, count=1)
    return mujoco.MjModel.from_xml_string(text)


URDFS = [ROOT / 'config' / 'brachiation.urdf'] + sorted((ROOT / 'config' / 'robots').glob('*.urdf'))


@pytest.mark.parametrize('path', URDFS, ids=[p.stem for p in URDFS])
def test_urdf_reduction_agrees_with_mujoco_urdf_importer(path):
    tree = load_urdf(path)
    model = mujoco_from_urdf(path)
    data = mujoco.MjData(model)
    names = [model.joint(i).name for i in range(model.njnt)]
    assert sorted(names) == sorted(tree.joint_names)
    idx = [names.index(n) for n in tree.joint_names]
    np.testing.assert_array_equal(model.dof_damping[idx], tree.damping)
    rng = np.random.default_rng(8)
    worst = 0.0
    for x in random_states(rng, tree.n, count=30):
        u = rng.uniform(-2.0, 2.0, tree.m)
        mujoco.mj_resetData(model, data)
        # inside the URDF's +-pi joint ranges, so MuJoCo's limit constraints stay inactive
        data.qpos[idx] = np.clip(x[0::2], -3.0, 3.0)
        data.qvel[idx] = x[1::2]
        data.qfrc_applied[idx] = tree.S @ u
        mujoco.mj_forward(model, data)
        assert data.nefc == 0
        x_in = tree.state(data.qpos[idx], x[1::2])
        worst = max(worst, rel_error(data.qacc[idx], tree.forward_dynamics(x_in, u)))
    assert worst <= REL, f'{path.name}: MuJoCo (own URDF import) differs by {worst:.2e}'


def test_mjcf_text_is_deterministic_and_contact_free():
    text = tree_mjcf(TREES['paper'])
    assert text == tree_mjcf(TREES['paper'])
    assert '<flag contact="disable"/>' in text and '<geom' not in text
    assert 'damping="0.13"' in text and 'armature="0"' in text
