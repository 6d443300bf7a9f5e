"""Scenario and params files from a hostile user: bounded parsing, absurd numbers, fuzzing.

Issue 22: a YAML alias bomb under an allowed scenario key hung ``brachiation-run`` at 2.5 GB, and
``duration: 1.0e12`` ended in a traceback. Every user YAML file is read by
``brachiation_model.bounded_yaml`` (size, depth, aliases expanded counted), and every scenario
number has a range. The hypothesis tests feed arbitrary YAML documents to the scenario loader and
to the node's params-file check: each ends in a result or a typed one-line error, never another
exception (>= 500 examples per input with ``BRACHIATION_FUZZ_EXAMPLES``; cheap per example).
"""
import math
import os
import resource
import time

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from brachiation_model.bounded_yaml import (MAX_NODES, YamlFileError, YamlLimitError,
                                             load_bounded_yaml, parse_bounded_yaml)
from brachiation_common.node_main import CommandLineError, check_params_files
from brachiation_experiments.run import check_node_configs
from brachiation_experiments.scenario import ScenarioError, load_scenario, validate_scenario

FILE_EXAMPLES = max(500, int(os.environ.get('BRACHIATION_FUZZ_EXAMPLES', '500')))
FILES = settings(max_examples=FILE_EXAMPLES, deadline=None, database=None,
                 derandomize=not os.environ.get('BRACHIATION_FUZZ_RANDOM'),
                 suppress_health_check=list(HealthCheck))


def alias_bomb(levels: int = 9, width: int = 9, key: str = 'controller') -> str:
    """The billion-laughs document: level k is a list of ``width`` aliases of level k - 1."""
    lines = ['name: bomb', 'setpoints: [{t: 0.0, theta: [1.0, 0.5, 0.2]}]',
             f'{key}:', '  a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]']
    for level in range(1, levels):
        refs = ', '.join([f'*a{level - 1}'] * width)
        lines.append(f'  a{level}: &a{level} [{refs}]')
    return '\n'.join(lines) + '\n'


def test_an_alias_bomb_scenario_is_refused_fast_and_small(tmp_path):
    path = tmp_path / 'bomb.yaml'
    path.write_text(alias_bomb())
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    started = time.process_time()
    with pytest.raises(ScenarioError, match='alias bomb') as error:
        load_scenario(path)
    assert 'bomb.yaml' in str(error.value) and '\n' not in str(error.value)
    assert time.process_time() - started < 2.0
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mb < 50, f'the refusal itself grew the process by {grown_mb:.0f} MB'


def test_the_expanded_count_is_what_is_bounded():
    # 3 levels of 9: 1 + 9 + 81 + ... nodes, fine; a shared alias is counted per use
    assert parse_bounded_yaml('a: &a [1, 2]\nb: [*a, *a]\n') == {'a': [1, 2], 'b': [[1, 2]] * 2}
    small = 'x: &x [' + ', '.join(['0'] * 999) + ']\ny: [' + ', '.join(['*x'] * 90) + ']\n'
    with pytest.raises(YamlLimitError):      # 90 aliases of 1000 nodes: 90 091 > 50 000
        parse_bounded_yaml(small, max_nodes=50_000)
    assert len(parse_bounded_yaml(small)['y']) == 90     # the default 1e5: it fits


@pytest.mark.parametrize('text, reason', [
    ('a: &a [*a]\n', 'recursive'),
    ('[' * 200 + ']' * 200, 'nested deeper'),
    ('[' * 50_000 + ']' * 50_000, 'nested deeper'),
])
def test_recursive_and_deep_documents_are_refused(text, reason):
    with pytest.raises(YamlLimitError, match=reason):
        parse_bounded_yaml(text)


def test_a_huge_file_is_refused_without_reading_it(tmp_path):
    path = tmp_path / 'big.yaml'
    with path.open('w') as handle:
        handle.write('name: big\ndescription: "')
        handle.write('x' * (2 << 20))
        handle.write('"\n')
    with pytest.raises(YamlLimitError, match='larger than'):
        load_bounded_yaml(path)
    with pytest.raises(ScenarioError, match='larger than'):
        load_scenario(path)


def test_an_alias_bomb_params_file_is_a_one_line_error(tmp_path):
    path = tmp_path / 'params.yaml'
    path.write_text(alias_bomb(key='sim_node').replace('name: bomb\n', '').replace(
        'setpoints: [{t: 0.0, theta: [1.0, 0.5, 0.2]}]\n', ''))
    with pytest.raises(CommandLineError, match='alias bomb') as error:
        check_params_files(['sim_node', '--ros-args', '--params-file', str(path)], 'sim_node')
    assert str(path) in str(error.value)


GOOD = {'name': 'ok', 'setpoints': [{'t': 0.0, 'theta': [1.0, 0.5, 0.2]}]}


@pytest.mark.parametrize('changes, key', [
    ({'duration': 1.0e12}, 'duration'),
    ({'duration': 1e308}, 'duration'),
    ({'setpoints': [{'t': 0.0, 'theta': [1e300, 0.5, 0.2]}]}, 'theta'),
    ({'setpoints': [{'t': 0.0, 'theta': [100.0, 0.5, 0.2]}]}, 'theta'),
    ({'setpoints': [{'t': float(t), 'theta': [1.0, 0.5, 0.2]} for t in range(101)]},
     'setpoints'),
])
def test_absurd_finite_numbers_are_scenario_errors(changes, key):
    with pytest.raises(ScenarioError, match=key):
        validate_scenario({**GOOD, **changes})


def test_absurd_node_values_are_caught_before_a_run(tmp_path):
    scenario = validate_scenario({**GOOD, 'initial_state': [1e300, 0, 0, 0, 0, 0]})
    with pytest.raises(ScenarioError, match='initial_state'):
        check_node_configs(scenario)
    check_node_configs(validate_scenario(GOOD))       # a sane one passes


# --- fuzzing the files ----------------------------------------------------------------------
SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-2**70, 2**70),
                    st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([1e12, -1e12, 1e308, 5e-324, 0.0, -0.0, 'pi/2', 'pi/0',
                                     '1e999', '', 'nan', '2**1000', '(', 'lockstep']),
                    st.text(max_size=10))
TOP_KEYS = ['name', 'description', 'duration', 'control_period', 'sim_substeps', 'time_mode',
            'initial_state', 'setpoints', 'plant', 'noise', 'actuator', 'sensor', 'disturbance',
            'pulses', 'ladder', 'faults', 'controller', 'estimator', 'bogus']
values = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=6), st.dictionaries(st.sampled_from(
        TOP_KEYS + ['t', 'theta', 'start', 'swings', 'spacing', 'torque', 'rate', 'gate']),
        inner, max_size=4)), max_leaves=8)
# a valid scenario with up to three keys replaced by anything: each example reaches the checks
scenarios = st.dictionaries(st.sampled_from(TOP_KEYS), values, max_size=3).map(
    lambda changes: {**GOOD, **changes})


def _yaml_text(data, anchors: bool) -> str:
    text = yaml.safe_dump(data, default_flow_style=True, allow_unicode=True)
    if anchors:   # a few aliases of the first list anywhere in the text
        text = 'defs: &d [1, 2, 3]\n' + text.replace('[1.0, 0.5, 0.2]', '*d', 1)
    return text


@FILES
@given(raw=scenarios, anchors=st.booleans(), garble=st.integers(0, 40))
@example(raw={**GOOD, 'controller': 1}, anchors=False, garble=0)   # found by the random run
@example(raw={**GOOD, 'controller': {'rate': 'abc'}}, anchors=False, garble=0)
@example(raw={**GOOD, 'estimator': {'Q': [1, 'x']}}, anchors=False, garble=0)
def test_fuzz_scenario_files_end_in_a_scenario_or_a_scenario_error(tmp_path_factory, raw,
                                                                   anchors, garble):
    text = _yaml_text(raw, anchors)
    if garble:         # cut the document short or splice a YAML indicator into it
        cut = len(text) * garble // 41
        text = text[:cut] + ('&' if garble % 3 == 0 else '*x ' if garble % 3 == 1 else '')
    path = tmp_path_factory.mktemp('scenario') / 'fuzz.yaml'
    path.write_text(text)
    try:
        scenario = load_scenario(path)
        assert 0 < scenario.duration <= 86_400 and math.isfinite(scenario.control_period)
        check_node_configs(scenario)     # what brachiation-run does next, before any node
    except ScenarioError:
        return


params_sections = st.dictionaries(
    st.sampled_from(['sim_node', '/sim_node', '/**', 'other', 'ros__parameters', '']),
    st.one_of(values, st.fixed_dictionaries({'ros__parameters': values})), max_size=3)


@FILES
@given(content=st.one_of(params_sections, values), anchors=st.booleans(),
       garble=st.integers(0, 40))
def test_fuzz_params_files_end_in_warnings_or_a_command_line_error(tmp_path_factory, content,
                                                                   anchors, garble):
    text = _yaml_text(content, anchors)
    if garble:
        text = text[:len(text) * garble // 41] + ('{' if garble % 2 else ': :')
    path = tmp_path_factory.mktemp('params') / 'params.yaml'
    path.write_text(text)
    try:
        warnings = check_params_files(['sim_node', '--ros-args', '--params-file', str(path)],
                                      'sim_node')
    except CommandLineError as error:
        assert str(path) in str(error)
        return
    assert isinstance(warnings, list)


def test_yaml_file_errors_are_value_errors_naming_the_file(tmp_path):
    with pytest.raises(YamlFileError, match='no.yaml'):
        load_bounded_yaml(tmp_path / 'no.yaml')
    assert issubclass(YamlLimitError, YamlFileError) and issubclass(YamlFileError, ValueError)
    assert MAX_NODES == 100_000
