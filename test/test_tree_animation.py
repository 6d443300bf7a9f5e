"""The animation draws N links for a robot other than the paper's (issue 21, item 5)."""
import numpy as np
from PIL import Image

from brachiation_experiments.animation import AnimationOptions, frame_times, render_gif
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import validate_scenario
from brachiation_model import RobotParams
from brachiation_model.robots import cached_robot
from brachiation_experiments.tree_animation import COLOURS, link_segments

FIVE_LINK_LENGTHS = (0.30, 0.25, 0.20, 0.20, 0.15)     # config/robots/five_link.yaml [m]


def test_five_link_segments_run_joint_to_joint_and_end_at_the_tip():
    robot = cached_robot('five_link')
    q = robot.rest_angles() + np.array([0.0, 0.3, -0.2, 0.4, 0.1])
    segments = link_segments(q, robot.tree)
    assert segments.shape == (5, 2, 2)
    flip = np.array([1.0, -1.0])
    np.testing.assert_allclose(segments[:, 0], robot.tree.joint_positions(q) * flip, atol=1e-12)
    np.testing.assert_allclose(segments[:-1, 1], segments[1:, 0], atol=1e-12)
    np.testing.assert_allclose(segments[-1, 1], robot.tree.site_position(q, 'tip') * flip,
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1),
                               FIVE_LINK_LENGTHS, atol=1e-12)


def test_ricmonk_coaxial_links_each_reach_their_own_end():
    robot = cached_robot('ricmonk')
    q = robot.rest_angles()
    segments = link_segments(q, robot.tree)
    assert segments.shape == (3, 2, 2)
    np.testing.assert_allclose(segments[1, 0], segments[2, 0], atol=1e-12)   # Joint1 = Joint3
    np.testing.assert_allclose(segments[2, 1], robot.tree.site_position(q, 'hook_2')
                               * np.array([1.0, -1.0]), atol=1e-12)
    assert np.linalg.norm(segments[1, 1] - segments[1, 0]) > 0.05            # the tail is drawn


def test_render_gif_of_a_five_link_run_draws_every_link(tmp_path):
    robot = cached_robot('five_link')
    theta = robot.rest_angles()
    run = run_offline(validate_scenario({
        'name': 'draw_five_link', 'duration': 0.5, 'control_period': 0.002,
        'model': {'robot': 'five_link'}, 'setpoints': [{'t': 0.0, 'theta': theta.tolist()}]})).run
    options = AnimationOptions(fps=10.0)
    path = tmp_path / 'five_link.gif'
    frames = render_gif(run, RobotParams(robot='five_link'), path, options)
    assert frames == len(frame_times(run, options)) > 1
    gif = Image.open(path)
    assert gif.n_frames == frames
    pixels = np.asarray(gif.convert('RGB')).reshape(-1, 3).astype(int)
    for colour in COLOURS[:5]:                           # every link's colour is on the frame
        rgb = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)])
        assert np.any(np.abs(pixels - rgb).sum(axis=1) < 30), f'no pixel of link colour {colour}'
