"""The offline loop (the nodes' cores in one process) equals the DDS lockstep loop tick for tick.

One scenario with a setpoint step, angle noise and a plant heavier than the model runs once
through sim_node → estimator_node → controller_node over DDS (recorded to a bag) and once
offline; states, torques and estimates must agree to 1e-12, and so must every metric.
"""
import numpy as np
import pytest

from brachiation_experiments.analysis import compute_metrics
from brachiation_experiments.bag_analysis import run_data_from_bag
from brachiation_experiments.offline_loop import loop_configs, run_offline
from brachiation_experiments.run import run_scenario
from brachiation_experiments.scenario import validate_scenario

STEP_NOISE_MISMATCH = {
    'name': 'offline_equivalence', 'duration': 3.0, 'control_period': 0.002, 'sim_substeps': 2,
    'time_mode': 'lockstep',
    'setpoints': [{'t': 0.0, 'theta': ['pi/5', '2*pi/5', 'pi/2 - pi/5']},
                  {'t': 1.5, 'theta': ['pi/4', '2*pi/4', 'pi/2 - pi/4']}],
    'plant': {'mass_scale': [1.2, 1.2, 1.2], 'inertia_scale': [1.1, 1.1, 1.1]},
    'noise': {'angle_sigma': 1e-3, 'seed': 11},
}


def test_offline_loop_uses_the_node_configurations():
    configs = loop_configs(validate_scenario(STEP_NOISE_MISMATCH))
    assert configs.sim.step_size == 0.002 and configs.sim.substeps == 2
    assert configs.sim.plant.m1 == pytest.approx(1.2) and configs.controller.model.m1 == 1.0
    assert configs.estimator.filter.params.m1 == 1.0
    assert configs.controller.control_period == pytest.approx(0.002)
    assert configs.estimator.rate == pytest.approx(500.0)


@pytest.mark.slow
def test_offline_loop_equals_the_dds_lockstep_loop(tmp_path, domain_id):
    scenario = validate_scenario(STEP_NOISE_MISMATCH)
    result = run_scenario(scenario, tmp_path / 'run', progress=False, domain_id=domain_id)
    dds = run_data_from_bag(result.bag_path)
    offline = run_offline(scenario).run
    assert len(dds.t) == len(offline.t) == 1501
    np.testing.assert_allclose(offline.t, dds.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(offline.x, dds.x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(offline.u, dds.u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(offline.t_est, dds.t_est, rtol=0, atol=1e-12)
    np.testing.assert_allclose(offline.x_est, dds.x_est, rtol=1e-12, atol=1e-12)
    assert [s.t for s in offline.setpoints] == [s.t for s in dds.setpoints]
    assert len(offline.riccati_ok) == len(dds.riccati_ok)
    a, b = compute_metrics(offline), compute_metrics(dds)
    for key in ('rmse', 'rmse_steady', 'u_peak', 'u_effort', 'estimation_rmse'):
        assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-15), key
    assert a['settling_time_s'] == b['settling_time_s']
    assert a['chatter_fraction'] == b['chatter_fraction']


SIM_FAULTS = {
    'name': 'offline_equivalence_faults', 'duration': 2.0, 'control_period': 0.002,
    'time_mode': 'lockstep',
    'setpoints': [{'t': 0.0, 'theta': ['pi/5', '2*pi/5', 'pi/2 - pi/5']}],
    'noise': {'angle_sigma': 1e-3, 'seed': 3},
    'faults': {'dropout': {'start': 0.3, 'duration': 0.2},
               'stuck_sensor': {'start': 0.7, 'duration': 0.1},
               'noise_spikes': {'start': 1.0, 'duration': 0.5, 'period': 0.1, 'amplitude': 2.0},
               'actuator2_zero': {'start': 1.2, 'duration': 0.3}},
}


@pytest.mark.slow
def test_simulator_faults_over_dds_equal_the_offline_loop(tmp_path, domain_id):
    """Dropout (empty positions over DDS, predicted through), stuck sensor, gated spikes
    (HEALTH_GATED: the controller holds its last command) and actuator 2 at zero: the lockstep
    loop over DDS neither stalls nor differs from the offline loop."""
    scenario = validate_scenario(SIM_FAULTS)
    result = run_scenario(scenario, tmp_path / 'run', progress=False, domain_id=domain_id)
    dds = run_data_from_bag(result.bag_path)
    offline = run_offline(scenario).run
    assert len(dds.t) == len(offline.t) == 1001
    np.testing.assert_allclose(offline.x, dds.x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(offline.u, dds.u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(offline.x_est, dds.x_est, rtol=1e-12, atol=1e-12)
    assert np.all(dds.u[(dds.t > 1.201) & (dds.t < 1.5), 1] == 0.0)   # actuator 2 gave nothing
