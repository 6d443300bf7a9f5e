"""Every shipped scenario loads, validates and becomes node parameters; a bad scenario is a
ScenarioError that names the key."""
import pytest

from brachiation_experiments.offline_loop import loop_configs
from brachiation_experiments.scenario import ScenarioError, load_scenario, validate_scenario
from conftest import CONFIG_DIR

SHIPPED = sorted((CONFIG_DIR / 'scenarios').glob('*.yaml'))


def test_there_are_shipped_scenarios():
    assert len(SHIPPED) >= 19, [p.name for p in SHIPPED]


@pytest.mark.parametrize('path', SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_loads_and_configures_the_three_nodes(path):
    scenario = load_scenario(path)
    assert scenario.name == path.stem
    configs = loop_configs(scenario)            # node parameters, checked by the declarations
    assert configs.sim.step_size == scenario.control_period
    assert scenario.with_changes() == scenario  # a round trip through the schema


GOOD = {'name': 'ok', 'setpoints': [{'t': 0.0, 'theta': [0.6, 1.2, 0.9]}]}


@pytest.mark.parametrize('change, key', [
    ({'durationn': 3.0}, 'durationn'),
    ({'name': ''}, 'name'),
    ({'duration': -1.0}, 'duration'),
    ({'duration': 'pi/0'}, 'duration'),
    ({'control_period': 1.0}, 'control_period'),
    ({'sim_substeps': 1.5}, 'sim_substeps'),
    ({'time_mode': 'fast'}, 'time_mode'),
    ({'initial_state': [0.0] * 5}, 'initial_state'),
    ({'setpoints': []}, 'setpoints'),
    ({'setpoints': [{'t': 0.0, 'theta': [0.6, 1.2]}]}, r'setpoints\[0\]\.theta'),
    ({'setpoints': [{'t': 0.0, 'theta': [0.6, 1.2, 'nan']}]}, r'setpoints\[0\]\.theta\[2\]'),
    ({'setpoints': [{'t': 1.0, 'theta': [0.6, 1.2, 0.9]}]}, 'setpoints'),
    ({'setpoints': [{'t': 0.0, 'theta': [0.6, 1.2, 0.9], 'dt': 1}]}, r'setpoints\[0\]\.dt'),
    ({'plant': {'I4': 1.0}}, r'plant\.I4'),
    ({'plant': {'inertia_scale': [1.0, 1.0]}}, r'plant\.inertia_scale'),
    ({'noise': {'angle_sigma': -1.0}}, r'noise\.angle_sigma'),
    ({'noise': {'seed': -1}}, r'noise\.seed'),
    ({'actuator': {'response_gain': 3.0}}, r'actuator\.response_gain'),
    ({'sensor': {'lag': 0.1}}, r'sensor\.lag'),
    ({'disturbance': {'torque': [1.0]}}, r'disturbance\.torque'),
    ({'pulses': [{'joint': 3, 't': 1.0, 'width': 0.1, 'amplitude': 1.0}]}, r'pulses\[0\]\.joint'),
    ({'faults': {'dropout': {'start': 1.0, 'duration': -0.2}}}, r'faults\.dropout\.duration'),
])
def test_a_bad_scenario_is_a_scenario_error_naming_the_key(change, key):
    with pytest.raises(ScenarioError, match=key):
        validate_scenario({**GOOD, **change})


def test_an_unknown_node_parameter_names_the_section_and_key():
    scenario = validate_scenario({**GOOD, 'controller': {'rhoo': 1.0}})
    with pytest.raises(ScenarioError, match=r'controller\.rhoo'):
        loop_configs(scenario)


def test_a_broken_file_names_the_file(tmp_path):
    path = tmp_path / 'broken.yaml'
    path.write_text('name: [unclosed\n')
    with pytest.raises(ScenarioError, match='broken.yaml'):
        load_scenario(path)
