"""Robots other than the paper's through the three nodes (issue 21, item 2): ``model.robot``.

AcroMonk (2 links, 1 actuator) and RicMonk (3 links, 2 actuators), from their public URDFs
(config/robots), start 0.1 rad off a passive-equilibrium setpoint (the actuated joints moved from
the hanging rest, the passive hook joint where gravity holds it) and hold it: offline (the
nodes' cores in one process), and over DDS in lockstep (sim_node -> estimator_node ->
controller_node), which must equal the offline loop to 1e-12. JointState names are the URDF's.
"""
import numpy as np
import pytest

from brachiation_common.topics import GROUND_TRUTH, STATE_ESTIMATE
from brachiation_experiments.bag_analysis import read_columns, run_data_from_bag
from brachiation_experiments.bagio import read_messages
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.run import run_scenario
from brachiation_experiments.scenario import validate_scenario
from brachiation_model import RobotParams
from brachiation_model.robots import cached_robot

# robot: (actuated joints moved from rest [rad], duration [s], bound on the final angle error
# [rad], initial offset of the passive joints from the setpoint [rad]; the actuated joints start
# 0.1 rad off). RicMonk's hook swing is barely controllable: 6 N m cannot take a 0.1 rad hook
# swing out (docs/multidof.md), so it starts hanging at the setpoint's hook angle; so does the
# 5-link chain (passive pivot and joint 4).
CASES = {'acromonk': (0.3, 8.0, 1e-3, 0.1), 'ricmonk': (0.1, 10.0, 1e-3, 0.0),
         'five_link': (0.1, 8.0, 1e-3, 0.0)}


def _setpoint(robot: str, step: float) -> np.ndarray:
    description = cached_robot(robot)
    guess = description.rest_angles()
    guess[list(description.tree.actuated)] += step
    return description.tree.passive_equilibrium(guess)


def _initial_state(robot: str, theta_d: np.ndarray) -> np.ndarray:
    """At rest, the actuated joints 0.1 rad off ``theta_d``, the passive ones CASES' offset."""
    tree = cached_robot(robot).tree
    offset = np.full(tree.n, CASES[robot][3])
    offset[list(tree.actuated)] = 0.1
    return tree.state(theta_d + offset)


def _scenario(robot: str):
    step, duration, _, _ = CASES[robot]
    theta_d = _setpoint(robot, step)
    return validate_scenario({
        'name': f'hold_{robot}', 'duration': duration, 'control_period': 0.002,
        'time_mode': 'lockstep', 'model': {'robot': robot},
        'initial_state': _initial_state(robot, theta_d).tolist(),
        'setpoints': [{'t': 0.0, 'theta': theta_d.tolist()}]})


def _final_error(run, theta_d) -> float:
    """Largest angle error over the last 0.5 s [rad]."""
    last = run.t >= run.t[-1] - 0.5
    return float(np.max(np.abs(run.x[last][:, 0::2] - theta_d)))


@pytest.mark.parametrize('robot', sorted(CASES))
def test_scenario_sizes_every_node_by_the_robot(robot):
    scenario = _scenario(robot)
    params = RobotParams(robot=robot)
    assert len(scenario.initial_state) == params.state_dim
    run = run_offline(scenario.with_changes(duration=0.02)).run
    assert run.x.shape[1] == params.state_dim and run.u.shape[1] == params.input_dim
    assert np.all(np.abs(run.u) <= np.array(params.torque_limits) + 1e-12)


@pytest.mark.parametrize('robot', sorted(CASES))
def test_offline_loop_holds_a_passive_equilibrium_setpoint(robot):
    scenario = _scenario(robot)
    run = run_offline(scenario).run
    theta_d = np.array(scenario.setpoints[0].theta)
    error = _final_error(run, theta_d)
    assert error < CASES[robot][2], f'{robot}: final angle error {error:.3g} rad'
    assert np.all(np.abs(run.u) <= np.array(RobotParams(robot=robot).torque_limits) + 1e-12)


@pytest.mark.slow
@pytest.mark.timeout(0)
@pytest.mark.parametrize('robot', sorted(CASES))
def test_dds_lockstep_loop_holds_the_setpoint_and_equals_the_offline_loop(robot, tmp_path,
                                                                          domain_id):
    scenario = _scenario(robot)
    params = RobotParams(robot=robot)
    result = run_scenario(scenario, tmp_path / 'run', progress=False, domain_id=domain_id,
                          analyse=False)
    dds = run_data_from_bag(result.bag_path, params=params)
    offline = run_offline(scenario).run
    assert len(dds.t) == len(offline.t)
    np.testing.assert_allclose(offline.x, dds.x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(offline.u, dds.u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(offline.x_est, dds.x_est, rtol=1e-12, atol=1e-12)
    error = _final_error(dds, np.array(scenario.setpoints[0].theta))
    assert error < CASES[robot][2], f'{robot} over DDS: final angle error {error:.3g} rad'
    columns = read_columns(result.bag_path, '')
    for topic in (GROUND_TRUTH, STATE_ESTIMATE):
        assert tuple(columns[topic].groups[-1].strings['name']) == params.joint_names, topic
    _, _, estimates = list(read_messages(result.bag_path, [STATE_ESTIMATE]))[-1]
    assert len(estimates.covariance) == params.state_dim ** 2
    assert len(estimates.innovation) == params.state_dim // 2
