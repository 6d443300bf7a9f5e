"""A closed-loop traverse through the ROS graph over DDS: sim_node (hybrid plant), estimator_node,
controller_node and state_machine_node (planning its swings by collocation), lockstep in one
executor. Two bars 1.4 m apart: the robot swings from bar 0 to bar 1, catches it, hands over and
the machine reports done; nothing falls."""
import math

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.parameter import Parameter

from brachiation_common import topics
from brachiation_common.qos import LATCHED_QOS, LOOP_QOS
from brachiation_control.controller_node import ControllerNode
from brachiation_estimator.estimator_node import EstimatorNode
from brachiation_model.ladder import ladder_bars
from brachiation_msgs.msg import ControllerStatus, GripperState
from brachiation_planner.state_machine import Phase
from brachiation_planner.state_machine_node import StateMachineNode
from brachiation_sim.sim_node import SimNode
from conftest import spin_until

HANGING = [math.pi / 2, 0.0, 0.0]


@pytest.mark.slow
def test_two_bar_traverse_through_the_nodes(executor, ros_context):
    bars = [float(v) for v in ladder_bars(1).ravel()]
    peer = rclpy.create_node('traverse_test_peer', context=ros_context)
    executor.add_node(peer)
    gripper_states, machine_states, statuses = [], [], []
    peer.create_subscription(GripperState, topics.GRIPPER_STATES, gripper_states.append,
                             LOOP_QOS)
    peer.create_subscription(DiagnosticStatus, topics.BRACHIATION_STATE, machine_states.append,
                             LATCHED_QOS)
    peer.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS, statuses.append,
                             LOOP_QOS)
    machine = StateMachineNode(context=ros_context, parameter_overrides=[
        Parameter('hybrid.bars', value=bars)])
    controller = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter('tick_mode', value='on_estimate'), Parameter('default_setpoint', value=HANGING)])
    estimator = EstimatorNode(context=ros_context)
    for node in (machine, controller, estimator):
        executor.add_node(node)
    assert spin_until(executor, lambda: machine.count_publishers(topics.STATE_ESTIMATE) > 0
                      and controller.count_subscribers(topics.REFERENCE_TRAJECTORY) > 0
                      and estimator.count_publishers(topics.EFFORT_COMMANDS) > 0)
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter('time_mode', value='lockstep'), Parameter('hybrid.bars', value=bars),
        Parameter('initial_state', value=[HANGING[0], 0.0, 0.0, 0.0, 0.0, 0.0]),
        Parameter('markers.enabled', value=False)])
    executor.add_node(sim)
    assert spin_until(executor, lambda: machine.phase in (Phase.DONE, Phase.FAILED)
                      or sim.sim.time > 6.0, timeout=300.0), f'stuck at t = {sim.sim.time}'
    assert machine.phase is Phase.DONE, [s.message for s in machine_states]
    swing = machine.machine.swings[0]
    assert swing.success and swing.catch_time - swing.start_time <= 2.5
    # the release went out with the last action: the simulator hands over on receipt
    assert spin_until(executor, lambda: sim.sim.hybrid_state().holding.gripper == 'B')
    assert sim.sim.hybrid_state().holding.bar == 1
    t_release = sim.sim.time
    assert spin_until(executor, lambda: sim.sim.time > t_release + 0.3, timeout=120.0)
    assert spin_until(executor, lambda: gripper_states and gripper_states[-1].holding == 'B')
    assert not any(m.fallen for m in gripper_states)
    assert sim.sim.hybrid_state().holding.gripper == 'B', 'let go after the hand-over'
    assert gripper_states[-1].catches == 1 and gripper_states[-1].handovers == 1
    assert spin_until(executor, lambda: machine_states and machine_states[-1].message == 'done')
    values = {kv.key: kv.value for kv in machine_states[-1].values}
    assert values['swings'] == '1' and values['swings_completed'] == '1'
    # the controller ran throughout, with a solved Riccati equation every tick
    assert statuses and all(s.mode == ControllerStatus.MODE_ACTIVE for s in statuses[1:])
    assert all(s.riccati_ok for s in statuses[1:])


@pytest.mark.slow
def test_ladder_scenario_is_recorded_and_its_swings_analysed(tmp_path, domain_id):
    """brachiation-run of a ladder scenario: the state machine joins the graph, the bag holds the
    hybrid topics, metrics.json gains swings / swings_completed, traverse.png is drawn."""
    import json

    from brachiation_experiments.bagio import read_messages
    from brachiation_experiments.run import run_scenario
    from brachiation_experiments.scenario import validate_scenario

    scenario = validate_scenario({
        'name': 'ladder_1', 'duration': 2.5, 'control_period': 0.001,
        'initial_state': [HANGING[0], 0.0, 0.0, 0.0, 0.0, 0.0],
        'setpoints': [{'t': 0.0, 'theta': HANGING}], 'ladder': {'swings': 1, 'spacing': 1.4}})
    result = run_scenario(scenario, tmp_path / 'run', progress=False, domain_id=domain_id,
                          animate=False)
    metrics = json.loads((tmp_path / 'run' / 'metrics.json').read_text())
    assert metrics['swings_completed'] == 1 and metrics['success']
    swing = metrics['swings'][0]
    assert swing['success'] and swing['from_bar'] == 0 and swing['to_bar'] == 1
    assert 0.5 < swing['duration_s'] <= 2.5
    assert swing['work_j'] > 0 and swing['cost_of_transport'] > 0
    assert swing['impact_loss_j'] >= 0 and swing['peak_torque'] <= 200.0
    assert swing['tracking_rmse'] < 0.05
    assert (tmp_path / 'run' / 'traverse.png').is_file()
    seen = {topic.lstrip('/') for topic, _, _ in read_messages(
        result.bag_path, [topics.GRIPPER_STATES, topics.REFERENCE_TRAJECTORY,
                          topics.GRIPPER_COMMANDS, topics.BRACHIATION_STATE])}
    assert seen == {topics.GRIPPER_STATES, topics.REFERENCE_TRAJECTORY,
                    topics.GRIPPER_COMMANDS, topics.BRACHIATION_STATE}
