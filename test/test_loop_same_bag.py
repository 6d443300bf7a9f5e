"""The fast loop records the same bag as the reference loop, message by message; so does the
composed deployment (``brachiation-stack``) as the three node processes.

The EventsExecutor (the default, docs/performance.md) and rclpy's SingleThreadedExecutor (the
reference the suite was validated with) run the same short lockstep scenario, with a setpoint
switch, in one process. Every recorded message must be byte-identical, except one field that is a
wall-clock measurement by nature (``controller_status.solve_time_us``), and the metrics computed
from the two bags must be equal.
"""
import numpy as np
import pytest

from brachiation_common import topics
from brachiation_common.topics import BRACHIATION_TOPICS
from brachiation_experiments.bagio import read_messages
from brachiation_experiments.graph import STACK
from brachiation_experiments.run import TOPIC_TYPES, run_scenario
from brachiation_experiments.scenario import validate_scenario

SHORT = {
    'name': 'same_bag_test', 'duration': 0.6, 'control_period': 0.001, 'time_mode': 'lockstep',
    'noise': {'angle_sigma': 1e-4, 'seed': 3},  # the same noise draws too
    'setpoints': [{'t': 0.0, 'theta': ['pi/5', '2*pi/5', 'pi/2 - pi/5']},
                  {'t': 0.3, 'theta': ['pi/4', '2*pi/4', 'pi/2 - pi/4']}],
}
# Fields that measure wall-clock time, not the loop: excluded from the comparison.
WALL_CLOCK_FIELDS = {'/controller_status': ('solve_time_us',)}


def _raw_messages(bag_path) -> dict[str, list[bytes]]:
    """Every message's bytes per topic, in order, without consecutive duplicates.

    A lockstep simulator re-sends its first measurement (the same bytes: same stamp, same noise
    draw) every ``lockstep_resend_period`` of wall time until the first command arrives, so how
    many copies a bag holds depends on the machine's load, with either executor; the loop ignores
    them (the estimator drops a stamp that is not newer).
    """
    from rosbags.rosbag2 import Reader

    messages: dict[str, list[bytes]] = {}
    with Reader(bag_path) as reader:
        for connection, _, raw in reader.messages():
            topic = messages.setdefault(connection.topic, [])
            if not topic or bytes(raw) != topic[-1]:
                topic.append(bytes(raw))
    return messages


def _same_field(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    if hasattr(a, '__dataclass_fields__'):
        return all(_same_field(getattr(a, f), getattr(b, f)) for f in a.__dataclass_fields__)
    return a == b or (a != a and b != b)  # NaN: "not computed this tick" in both


def _assert_same_bags(reference, candidate) -> None:
    ref_raw, new_raw = _raw_messages(reference), _raw_messages(candidate)
    published = [t for t in TOPIC_TYPES if t not in BRACHIATION_TOPICS]   # a regulation run
    assert sorted(ref_raw) == sorted('/' + t for t in published), sorted(ref_raw)
    assert sorted(new_raw) == sorted(ref_raw)
    for topic, ref in ref_raw.items():
        new = new_raw[topic]
        assert len(new) == len(ref), f'{topic}: {len(new)} messages, reference {len(ref)}'
        if topic not in WALL_CLOCK_FIELDS:
            differing = [i for i, (a, b) in enumerate(zip(ref, new)) if a != b]
            assert not differing, f'{topic}: messages {differing[:5]} differ ({len(differing)})'
    for topic, ignored in WALL_CLOCK_FIELDS.items():
        pairs = zip(read_messages(reference, [topic]), read_messages(candidate, [topic]))
        for k, ((_, _, a), (_, _, b)) in enumerate(pairs):
            for field in a.__dataclass_fields__:
                if field not in ignored:
                    assert _same_field(getattr(a, field), getattr(b, field)), \
                        f'{topic}[{k}].{field}: {getattr(a, field)} != {getattr(b, field)}'


def _loop_metrics(metrics: dict) -> dict:
    """The metrics of the loop itself (without wall-clock figures)."""
    loop = {k: v for k, v in metrics.items() if k not in ('wall_time_s', 'riccati')}
    loop['riccati'] = {k: v for k, v in metrics['riccati'].items() if 'time' not in k}
    return loop


@pytest.mark.slow
def test_events_executor_records_the_same_bag_as_the_reference(tmp_path, domain_id):
    scenario = validate_scenario(SHORT)
    reference = run_scenario(scenario, tmp_path / 'single', progress=False, domain_id=domain_id,
                             executor_kind='single')
    candidate = run_scenario(scenario, tmp_path / 'events', progress=False, domain_id=domain_id,
                             executor_kind='events')
    assert reference.metrics['samples'] == 601, 'one ground-truth sample per tick from t = 0'
    _assert_same_bags(reference.bag_path, candidate.bag_path)
    assert len(_raw_messages(candidate.bag_path)['/joint_states']) == 601
    assert _loop_metrics(candidate.metrics) == _loop_metrics(reference.metrics)


@pytest.mark.slow
def test_the_composed_stack_records_the_same_bag_as_the_three_processes(tmp_path, domain_id):
    """issue 18: ``brachiation-stack`` (sim, estimator, controller: three nodes, one process,
    one executor) and the three node processes, in lockstep: the same topics, the same messages,
    stamps included (lockstep stamps are simulated time), byte for byte.

    The estimator predicts with the efforts of ``joint_states`` (the torque the simulator held),
    not with the last command it received: three processes deliver the command and the next
    measurement to it in either order (the controller's publish may reach the simulator, which
    steps and publishes, before it reaches the estimator), which once made the two bags differ
    by 1e-6 rad from the 8th estimate on, in some runs."""
    scenario = validate_scenario(SHORT)
    processes = run_scenario(scenario, tmp_path / 'processes', processes=True, progress=False,
                             domain_id=domain_id)
    stack = run_scenario(scenario, tmp_path / 'stack', processes=STACK, progress=False,
                         domain_id=domain_id)
    assert (tmp_path / 'stack' / f'{STACK}.log').exists() and \
        not (tmp_path / 'stack' / 'sim_node.log').exists(), 'the stack ran as one process'
    _assert_same_bags(processes.bag_path, stack.bag_path)
    assert len(_raw_messages(stack.bag_path)['/joint_states']) == 601
    assert _loop_metrics(stack.metrics) == _loop_metrics(processes.metrics)


def test_the_comparison_sees_a_changed_message(tmp_path):
    """The bag comparison above fails when one value of one message differs."""
    from rosbags.rosbag2 import Writer

    from brachiation_experiments.bagio import open_writer, typestore
    from brachiation_experiments.run import TOPIC_TYPES as types

    store = typestore()
    bags = []
    for name, value in (('a', 0.5), ('b', 0.5 + 1e-15)):
        writer: Writer = open_writer(tmp_path / name)
        for topic, type_name in types.items():
            connection = writer.add_connection('/' + topic, type_name, typestore=store)
            message = store.types[type_name]
            if topic == topics.EFFORT_COMMANDS:
                msg = message(layout=store.types['std_msgs/msg/MultiArrayLayout'](
                    dim=[], data_offset=0), data=np.array([value, 0.0]))
                writer.write(connection, 1, store.serialize_cdr(msg, type_name))
        writer.close()
        bags.append(tmp_path / name)
    with pytest.raises(AssertionError, match=topics.EFFORT_COMMANDS):
        _assert_same_bags(*bags)
