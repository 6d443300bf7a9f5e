"""Every fault of the catalogue (docs/reliability.md) has its documented behaviour and recovers.

The faults come from scenario keys (``faults:``), run through the offline loop of the nodes'
cores (deterministic, independent of the machine's load); the robot starts at rest on setpoint 1
with the filter's configured angle noise, the fault starts at 2 s. Recovery: every true angle back
within 0.02 rad of the setpoint, for good. The DDS plumbing of the simulator's faults (empty
positions for a dropout, HEALTH_GATED estimates) is the offline loop's, tick for tick:
``test_offline_loop.py``.
"""
import numpy as np
import pytest

from brachiation_experiments.fault_study import (FAULT_CASES, TOLERANCE, fault_scenario,
                                                 run_fault)
from brachiation_experiments.run import run_scenario
from brachiation_experiments.scenario import ScenarioError, validate_scenario
from brachiation_experiments.scenario_parameters import node_parameters

pytestmark = pytest.mark.slow
GATE_RESET_COUNT = 5     # the estimator's default


def test_without_a_fault_the_robot_stays_in_the_band():
    outcome = run_fault(FAULT_CASES['none'], after=1.0)
    assert outcome.peak_angle_error_rad < TOLERANCE and outcome.recovery_s == 0.0


def test_dropout_is_predicted_through_and_the_robot_stays_in_the_band():
    outcome = run_fault(FAULT_CASES['dropout_200ms'], after=1.0)
    assert outcome.estimator_events == {'started': 1, 'predicted': 200}
    assert outcome.peak_angle_error_rad < TOLERANCE and outcome.recovery_s == 0.0


def test_stuck_sensor_leaves_the_band_and_recovers_within_a_second_without_a_restart():
    outcome = run_fault(FAULT_CASES['stuck_sensor_200ms'], after=2.0)
    assert outcome.peak_angle_error_rad > TOLERANCE           # the fault is felt
    assert outcome.recovery_s is not None and outcome.recovery_s < 1.0
    assert outcome.estimator_events == {'started': 1}


def test_spikes_beyond_the_gate_are_rejected_and_the_controller_holds_meanwhile():
    outcome = run_fault(FAULT_CASES['noise_spikes_2rad'], after=0.5)
    assert outcome.held_ticks == 10                            # one spike per 0.1 s for 1 s
    assert outcome.estimator_events == {'started': 1, 'rejected': 10}
    assert outcome.peak_angle_error_rad < TOLERANCE
    nominal = run_fault(FAULT_CASES['none'], after=1.5)          # the same 3.5 s
    np.testing.assert_allclose(outcome.u_peak, nominal.u_peak, atol=0.5)  # hardly felt


def test_spikes_within_the_gate_pass_and_the_loop_recovers_after_each():
    outcome = run_fault(FAULT_CASES['noise_spikes_0.2rad'], after=1.0)
    assert outcome.held_ticks == 0
    assert outcome.recovery_s is not None and outcome.recovery_s < 0.2


def test_estimator_divergence_is_gated_then_restarted_from_the_measurements():
    """x_hat off by 3 rad and 20 rad/s: gate_reset_count - 1 gated ticks (the controller holds
    its last command), then the filter restarts at the measurement; the robot never notices."""
    outcome = run_fault(FAULT_CASES['estimator_divergence'], after=0.5)
    assert outcome.estimator_events == {'started': 1, 'recovered': 1,
                                        'rejected': GATE_RESET_COUNT - 1}
    assert outcome.held_ticks == GATE_RESET_COUNT - 1
    assert outcome.peak_angle_error_rad < TOLERANCE
    assert max(outcome.u_peak) < 50.0


@pytest.mark.parametrize('name, bound', [('actuator2_zero_500ms', 3.0),
                                         ('stale_commands_200', 4.0)])
def test_actuator_2_at_zero_and_a_burst_of_stale_commands_are_felt_and_recovered(name, bound):
    """Nothing detects either (no torque sensing; a stale command looks like any other): the
    robot leaves the band and the feedback brings it back within ``bound`` s."""
    outcome = run_fault(FAULT_CASES[name], after=bound)
    assert outcome.peak_angle_error_rad > 0.1
    assert outcome.recovery_s is not None and outcome.recovery_s < bound


def test_riccati_failure_reuses_the_last_good_gain_and_settles_as_without_it():
    nominal = run_fault(FAULT_CASES['none_step'], after=2.5)
    outcome = run_fault(FAULT_CASES['riccati_failure_1s'], after=1.5)
    assert outcome.reused_gain_ticks == 1000
    assert nominal.recovery_s is not None and outcome.recovery_s is not None
    assert abs(outcome.recovery_s - nominal.recovery_s) < 0.05


def test_a_measurement_delay_of_20_ms_stays_bounded():
    """Not recovered: the loop ends in a bounded oscillation (documented), with no restart."""
    outcome = run_fault(FAULT_CASES['delay_20ms'], after=2.0)
    assert outcome.estimator_events == {'started': 1}
    assert max(outcome.u_peak) < 200.0


# --- the scenario keys ------------------------------------------------------------------------
def _with_faults(faults: dict) -> dict:
    return {'name': 'f', 'setpoints': [{'t': 0.0, 'theta': [0.6, 1.2, 0.9]}], 'faults': faults}


@pytest.mark.parametrize('faults, key', [
    ({'dropuot': {'start': 1.0, 'duration': 0.2}}, 'dropuot'),
    ({'dropout': {'start': 1.0}}, 'faults.dropout.duration'),
    ({'dropout': {'start': 1.0, 'duration': 0.0}}, 'faults.dropout.duration'),
    ({'dropout': {'start': -1.0, 'duration': 0.2}}, 'faults.dropout.start'),
    ({'noise_spikes': {'start': 1, 'duration': 1, 'period': 0, 'amplitude': 1}},
     'faults.noise_spikes.period'),
    ({'stale_commands': {'start': 1.0, 'count': 0, 'torque': [0, 0]}},
     'faults.stale_commands.count'),
    ({'estimator_divergence': {'t': 1.0, 'offset': [1, 2]}}, 'faults.estimator_divergence.offset'),
])
def test_bad_fault_keys_raise_a_scenario_error_naming_the_key(faults, key):
    with pytest.raises(ScenarioError, match=key.replace('.', r'\.')):
        validate_scenario(_with_faults(faults))


def test_simulator_faults_become_its_fault_parameters_and_survive_a_copy():
    scenario = validate_scenario(_with_faults({
        'dropout': {'start': 1.0, 'duration': 0.2},
        'noise_spikes': {'start': 1.0, 'duration': 1.0, 'period': 0.1, 'amplitude': 2.0}}))
    sim = node_parameters(scenario)['sim_node']
    assert sim['fault.dropout'] == [1.0, 0.2]
    assert sim['fault.noise_spikes'] == [1.0, 1.0, 0.1, 2.0]
    assert 'fault.stuck_sensor' not in sim
    assert scenario.with_changes(duration=5.0).faults == scenario.faults


def test_a_run_of_the_nodes_refuses_the_offline_only_faults(tmp_path):
    scenario = validate_scenario(_with_faults({'riccati_failure': {'start': 1.0,
                                                                   'duration': 0.5}}))
    with pytest.raises(ScenarioError, match='faults.riccati_failure: injected by the offline'):
        run_scenario(scenario, tmp_path / 'out', progress=False)
    assert not (tmp_path / 'out').exists()


def test_fault_scenarios_are_valid_scenarios():
    for name, case in FAULT_CASES.items():
        scenario = fault_scenario(case, name)
        assert np.isclose(scenario.duration, case.end + 6.0), name
