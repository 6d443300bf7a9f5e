"""``plant.engine: mujoco``: the true plant stepped by MuJoCo, the closed loop over DDS on it.

The simulator's plant (:mod:`brachiation_sim.plant_engine`) is either our RK4 of the model or
MuJoCo's RK4 of the same robot (the MJCF of the same planar tree). The paper's setpoint 1 runs
through the three nodes in lockstep on the MuJoCo plant: it meets the paper schedules' goals
(steady angle RMSE <= 1e-5 rad, settling <= 5 s; a 12 s schedule, steady window its last 4 s),
the DDS loop equals the offline loop on the same engine to 1e-12, and both stay within rounding
growth of the run on our own plant (the two engines are the same scheme on two implementations
of the dynamics, docs/multidof.md; the 8 full schedules on MuJoCo are tabled there).
"""
import dataclasses

import numpy as np
import pytest

import mujoco  # noqa: F401  (pinned in requirements.txt: this test must not be skipped)

from brachiation_experiments.analysis import compute_metrics
from brachiation_experiments.bag_analysis import run_data_from_bag
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.run import run_scenario
from brachiation_experiments.scenario import ScenarioError, load_scenario, validate_scenario
from brachiation_experiments.scenario_parameters import node_parameters
from brachiation_model import RobotParams, rk4_step
from brachiation_model.mjcf import MujocoPlant
from brachiation_sim.plant_engine import RungeKuttaPlant, make_plant_engine
from brachiation_sim.sim_config import SimConfig, SimConfigError
from brachiation_sim.simulator import Simulator

SETPOINT_1 = 'config/scenarios/setpoint_1.yaml'
DURATION = 8.0      # [s] of simulated time at 1 kHz
GOAL_DURATION = 12.0        # [s]: the shortened schedule of the DDS test
GOAL_STEADY_WINDOW = 4.0    # [s]: its steady-state window (the last 4 s; 10 s in the full runs)
GOAL_STEADY_RMSE = 1e-5     # [rad] the paper schedules' goals (issue 21)
GOAL_SETTLING = 5.0         # [s]


def _on(engine: str, duration: float = DURATION):
    scenario = load_scenario(SETPOINT_1)
    return scenario.with_changes(duration=duration, plant={**scenario.plant, 'engine': engine})


@pytest.mark.parametrize('robot', ['paper', 'ricmonk', 'five_link'])
def test_the_engines_step_the_same_robot(robot):
    params = RobotParams(robot=robot) if robot != 'paper' else RobotParams(b1=0.13, b3=0.07)
    ours, theirs = make_plant_engine('rk4', params), make_plant_engine('mujoco', params)
    assert isinstance(ours, RungeKuttaPlant) and isinstance(theirs, MujocoPlant)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.uniform(-1.0, 1.0, params.state_dim)
        u = rng.uniform(-1.0, 1.0, params.input_dim)
        expected = rk4_step(x, u, 1e-3, params, 2)
        np.testing.assert_allclose(theirs.step(x, u, 1e-3, 2), expected, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(ours.step(x, u, 1e-3, 2), expected)


def test_unknown_engine_and_mujoco_with_bars_are_refused():
    with pytest.raises(ValueError, match='plant engine'):
        make_plant_engine('bullet', RobotParams())
    with pytest.raises(SimConfigError, match='engine'):
        SimConfig(plant_engine='mujoco', bars=(0.0, 0.0, 1.4, 0.0))
    with pytest.raises(SimConfigError):
        SimConfig(plant_engine='bullet')


def test_scenario_plant_engine_reaches_the_sim_node_and_is_checked():
    scenario = _on('mujoco')
    assert scenario.plant_engine == 'mujoco' and scenario.plant_params() == RobotParams()
    assert node_parameters(scenario)['sim_node']['plant.engine'] == 'mujoco'
    assert 'plant.engine' not in node_parameters(load_scenario(SETPOINT_1))['sim_node']
    raw = {'name': 'x', 'setpoints': [{'t': 0.0, 'theta': [0.6, 1.2, 0.9]}]}
    with pytest.raises(ScenarioError, match='plant.engine'):
        validate_scenario({**raw, 'plant': {'engine': 'bullet'}})
    with pytest.raises(ScenarioError, match='plant.engine'):
        validate_scenario({**raw, 'plant': {'engine': 'mujoco'}, 'ladder': {'swings': 2}})


def test_simulator_on_mujoco_follows_our_plant():
    config = SimConfig()
    ours, theirs = Simulator(config), Simulator(dataclasses.replace(config, plant_engine='mujoco'))
    for sim in (ours, theirs):
        sim.set_command([10.0, -5.0])
        for _ in range(200):
            sim.step()
    assert not np.array_equal(ours.state, theirs.state)      # two implementations ...
    np.testing.assert_allclose(theirs.state, ours.state, rtol=0, atol=1e-12)   # ... one robot


def _steady_error(run, theta_d) -> float:
    """Largest angle error over the last second [rad]."""
    last = run.t >= run.t[-1] - 1.0
    return float(np.max(np.abs(run.x[last][:, 0::2] - theta_d)))


def test_offline_loop_holds_setpoint_1_on_mujoco_as_on_our_plant():
    scenario = _on('mujoco')
    mujoco_run = run_offline(scenario).run
    ours = run_offline(_on('rk4')).run
    np.testing.assert_allclose(mujoco_run.x, ours.x, rtol=0, atol=1e-9)
    error = _steady_error(mujoco_run, np.array(scenario.setpoints[0].theta))
    assert error < 2e-4, f'setpoint 1 on MuJoCo: {error:.3g} rad over the last second'


@pytest.mark.slow
@pytest.mark.timeout(0)
def test_dds_lockstep_loop_on_mujoco_meets_the_goals_and_equals_the_offline_loop(tmp_path,
                                                                                domain_id):
    scenario = _on('mujoco', GOAL_DURATION)
    result = run_scenario(scenario, tmp_path / 'run', progress=False, domain_id=domain_id,
                          analyse=False)
    dds = run_data_from_bag(result.bag_path, params=RobotParams())
    offline = run_offline(scenario).run
    assert len(dds.t) == len(offline.t)
    np.testing.assert_allclose(dds.x, offline.x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dds.u, offline.u, rtol=1e-12, atol=1e-12)
    metrics = compute_metrics(dds, steady_window=GOAL_STEADY_WINDOW)
    steady = max(metrics['rmse_steady'][i] for i in (0, 2, 4))
    settling = metrics['settling_time_s'][0]
    assert steady <= GOAL_STEADY_RMSE, f'steady angle RMSE {steady:.3g} rad on MuJoCo over DDS'
    assert settling is not None and settling <= GOAL_SETTLING, f'settling {settling} s'
