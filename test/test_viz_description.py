"""What the robot looks like: forward kinematics, the URDF (content and drift) and the markers."""
import math

import numpy as np
import pytest

from brachiation_model import RobotParams, com_positions
from brachiation_model.kinematics import free_gripper_position, link_points, planar_to_world
from brachiation_model.urdf import VELOCITY_LIMIT, robot_urdf
from conftest import CONFIG_DIR

PERTURBED = RobotParams(m1=1.3, m2=0.9, m3=0.4, l1=1.1, l2=0.95, l3=0.45, I1=0.11, I2=0.07,
                        I3=0.013, b1=0.2, b2=0.05, b3=0.01)


def _random_angles(n=50, seed=3):
    return np.random.default_rng(seed).uniform(-2 * math.pi, 2 * math.pi, size=(n, 3))


def test_link_midpoints_are_the_models_centres_of_mass():
    params = PERTURBED
    for theta in _random_angles():
        pivot, elbow, gripper, tail = link_points(theta, params)
        com = com_positions(theta, params)
        np.testing.assert_allclose([(pivot + elbow) / 2, (elbow + gripper) / 2,
                                    (elbow + tail) / 2], com, atol=1e-14)
        assert np.linalg.norm(elbow - pivot) == pytest.approx(params.l1, rel=1e-13)
        assert np.linalg.norm(gripper - elbow) == pytest.approx(params.l2, rel=1e-13)
        assert np.linalg.norm(tail - elbow) == pytest.approx(params.l3, rel=1e-13)


def test_kinematics_at_rest_and_vectorised():
    params = RobotParams()
    hanging = link_points([math.pi / 2, 0.0, 0.0], params)   # all links straight down
    np.testing.assert_allclose(hanging, [[0, 2], [0, 1], [0, 0], [0, 0.5]], atol=1e-15)
    angles = _random_angles(7)
    batch = link_points(angles, params)
    assert batch.shape == (7, 4, 2)
    np.testing.assert_array_equal(batch[4], link_points(angles[4], params))
    np.testing.assert_array_equal(free_gripper_position(angles, params), batch[:, 2])
    np.testing.assert_array_equal(planar_to_world([1.5, -2.0]), [1.5, 0.0, -2.0])


def _parse(text):
    from urdf_parser_py.urdf import URDF

    return URDF.from_xml_string(text)


@pytest.mark.parametrize('params', [RobotParams(),
                                    PERTURBED.replace(torque_limits=(150.0, 90.0))])
def test_urdf_parsers_view_equals_robot_params(params):
    limits = params.torque_limits
    robot = _parse(robot_urdf(params))
    links = {link.name: link for link in robot.links}
    joints = {joint.name: joint for joint in robot.joints}
    assert set(links) == {'world', 'link1', 'link2', 'link3'}
    assert set(joints) == {'joint1', 'joint2', 'joint3'}
    for i, name in enumerate(('link1', 'link2', 'link3'), start=1):
        inertial = links[name].inertial
        length = getattr(params, f'l{i}')
        assert inertial.mass == getattr(params, f'm{i}')
        assert inertial.origin.xyz == [length / 2, 0.0, 0.0], 'CoM at half length'
        assert inertial.inertia.iyy == getattr(params, f'I{i}'), 'planar inertia about +y'
        assert links[name].visual.geometry.length == length
    chain = {name: (j.parent, j.child) for name, j in joints.items()}
    assert chain == {'joint1': ('world', 'link1'), 'joint2': ('link1', 'link2'),
                     'joint3': ('link1', 'link3')}, 'links 2 and 3 both hinge on link 1'
    assert joints['joint1'].origin.xyz == [0.0, 0.0, params.l1 + params.l2]
    assert joints['joint2'].origin.xyz == joints['joint3'].origin.xyz == [params.l1, 0.0, 0.0]
    for k, name in enumerate(('joint1', 'joint2', 'joint3')):
        joint = joints[name]
        assert joint.type == 'continuous' and joint.axis == [0.0, 1.0, 0.0]
        assert joint.limit.effort == (limits[k] if k < 2 else 0.0), 'joint 3 is passive'
        assert joint.limit.velocity == VELOCITY_LIMIT
        assert joint.dynamics.damping == getattr(params, f'b{k + 1}')


def test_urdf_joint_angles_follow_the_model_convention():
    """Rotating link frames about +y by the joint angles puts the tips where the model does."""
    params = PERTURBED

    def rot_y(angle):
        c, s = math.cos(angle), math.sin(angle)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    robot = _parse(robot_urdf(params))
    joints = {joint.name: joint for joint in robot.joints}
    for theta in _random_angles(10):
        r1 = rot_y(theta[0])
        elbow = np.array(joints['joint1'].origin.xyz) + r1 @ joints['joint2'].origin.xyz
        gripper = elbow + r1 @ rot_y(theta[1]) @ [params.l2, 0, 0]
        tail = elbow + r1 @ rot_y(theta[2]) @ [params.l3, 0, 0]
        expected = planar_to_world(link_points(theta, params))
        np.testing.assert_allclose([elbow, gripper, tail], expected[1:], atol=1e-14)


def test_shipped_urdf_is_up_to_date(capsys):
    from brachiation_sim.urdf_cli import default_urdf, main

    assert (CONFIG_DIR / 'brachiation.urdf').read_text() == default_urdf(), \
        'config/brachiation.urdf is stale: run brachiation-urdf --out config/brachiation.urdf'
    assert main(['--check', str(CONFIG_DIR / 'brachiation.urdf')]) == 0


def test_urdf_command_check_and_errors(tmp_path, capsys):
    from brachiation_sim.urdf_cli import main

    stale = tmp_path / 'old.urdf'
    stale.write_text('<robot name="old"/>')
    assert main(['--check', str(stale)]) == 1
    assert f'brachiation-urdf --out {stale}' in capsys.readouterr().err, 'names the fix'
    assert main(['--out', str(tmp_path / 'missing' / 'x.urdf')]) == 2
    assert 'missing' in capsys.readouterr().err
    assert main(['--out', str(tmp_path / 'new.urdf')]) == 0
    assert main(['--check', str(tmp_path / 'new.urdf')]) == 0


def test_markers_positions_equal_forward_kinematics():
    from builtin_interfaces.msg import Time
    from visualization_msgs.msg import Marker

    from brachiation_sim.markers import (BAR_ID, FRAME_ID, GRIPPER_ID, JOINTS_ID, LINKS_ID,
                                         TRAIL_ID, robot_markers)

    params = PERTURBED
    theta = [0.7, 1.1, 0.6]
    trail = [(0.1, 0.2), (0.3, 0.4), (0.5, 0.6)]
    array = robot_markers(theta, params, Time(sec=3, nanosec=5), trail)
    by_id = {m.id: m for m in array.markers}
    assert set(by_id) == {BAR_ID, LINKS_ID, JOINTS_ID, GRIPPER_ID, TRAIL_ID}
    assert all(m.header.frame_id == FRAME_ID == 'world' for m in array.markers)
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (3, 5) for m in array.markers)

    def xyz(points):
        return np.array([[p.x, p.y, p.z] for p in points])

    pivot, elbow, gripper, tail = planar_to_world(link_points(theta, params))
    assert by_id[LINKS_ID].type == Marker.LINE_LIST
    np.testing.assert_array_equal(xyz(by_id[LINKS_ID].points),
                                  [pivot, elbow, elbow, gripper, elbow, tail])
    assert len(by_id[LINKS_ID].colors) == 6
    np.testing.assert_array_equal(xyz(by_id[JOINTS_ID].points), [pivot, elbow])
    position = by_id[GRIPPER_ID].pose.position
    np.testing.assert_array_equal([position.x, position.y, position.z], gripper)
    assert all(p.z == pivot[2] for p in by_id[BAR_ID].points), 'the bar at the pivot height'
    np.testing.assert_array_equal(xyz(by_id[TRAIL_ID].points), planar_to_world(trail))
    alphas = [c.a for c in by_id[TRAIL_ID].colors]
    assert alphas == sorted(alphas) and alphas[0] < alphas[-1], 'the trail fades with age'
    assert TRAIL_ID not in {m.id for m in robot_markers(theta, params, Time()).markers}


def test_marker_sampler_follows_the_time_base():
    from builtin_interfaces.msg import Time

    from brachiation_sim.markers import TRAIL_ID, MarkerSampler

    sampler = MarkerSampler(RobotParams(), rate=30.0, trail_duration=0.5)
    published = []
    for step in range(2001):  # 2 s of 1 kHz steps
        t = step * 0.001
        if sampler.due(t):
            published.append((t, sampler.sample([0.6, 1.2, 0.9 + t], t, Time())))
    times = np.array([t for t, _ in published])
    assert len(times) == 61, '30 Hz over 2 s, from t = 0'
    assert np.all(np.abs(np.diff(times) - 1 / 30) <= 0.001 + 1e-12)
    trail = [m for m in published[-1][1].markers if m.id == TRAIL_ID][0]
    assert len(trail.points) == 15, '0.5 s of trail at 30 Hz'
    with pytest.raises(ValueError, match='markers.rate'):
        MarkerSampler(RobotParams(), rate=0.0, trail_duration=1.0)
