"""The three nodes in one lockstep loop over DDS: it never stalls on a measurement rejected for
its stamp, and a simulator reset (stamps back to 0) is re-anchored on by the estimator and the
controller, which then control the robot again."""
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from brachiation_common import topics
from brachiation_common.qos import LOOP_QOS
from brachiation_control.controller_node import ControllerNode
from brachiation_estimator.estimator_node import EstimatorNode
from brachiation_model.paper import SETPOINT_1
from brachiation_msgs.msg import ControllerStatus
from brachiation_sim.sim_node import SimNode
from conftest import spin_until


def _lockstep_loop(executor, context):
    sim = SimNode(context=context, parameter_overrides=[Parameter('time_mode', value='lockstep'),
                                                        Parameter('markers.enabled', value=False)])
    estimator = EstimatorNode(context=context)
    controller = ControllerNode(context=context,
                                parameter_overrides=[Parameter('tick_mode', value='on_estimate')])
    peer = rclpy.create_node('loop_observer', context=context)
    truth, statuses = [], []
    peer.create_subscription(JointState, topics.GROUND_TRUTH, truth.append, LOOP_QOS)
    peer.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS, statuses.append,
                             LOOP_QOS)
    for node in (sim, estimator, controller, peer):
        executor.add_node(node)
    return sim, controller, peer, truth, statuses


def _sim_time(msg: JointState) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.mark.slow
def test_a_simulator_reset_does_not_stall_the_lockstep_loop_and_is_reanchored(executor,
                                                                              ros_context):
    sim, controller, peer, truth, statuses = _lockstep_loop(executor, ros_context)
    # progress, not a rate: the loop must reach 0.3 s of simulated time (no wall-clock bound
    # beyond spin_until's generous one, which only a stalled loop hits)
    assert spin_until(executor, lambda: truth and _sim_time(truth[-1]) >= 0.3, timeout=120.0), \
        'the loop did not start'
    reset = peer.create_client(Trigger, '/sim_node/reset')
    assert reset.wait_for_service(timeout_sec=10.0)
    future = reset.call_async(Trigger.Request())
    assert spin_until(executor, future.done, timeout=30.0) and future.result().success
    reanchored_from = len(statuses)
    # after the reset: back at t = 0, the loop must go on to 0.3 s again
    assert spin_until(executor, lambda: _sim_time(truth[-1]) < 0.1, timeout=30.0)
    assert spin_until(executor, lambda: _sim_time(truth[-1]) >= 0.3, timeout=120.0), \
        'the lockstep loop stalled after the reset'
    after = statuses[reanchored_from:]
    held = [s for s in after if s.mode == ControllerStatus.MODE_HOLD]
    assert held, 'the stamp-rejected measurements were answered by held commands'
    assert len(held) <= 2 * 5, 'estimator and controller re-anchor within reanchor_count'
    assert after[-1].mode == ControllerStatus.MODE_ACTIVE and after[-1].header.stamp.sec == 0
    assert controller.loop.guard.reanchors == 1
    # and the robot is controlled again: back on the setpoint after the reset's 0.1 rad offset
    assert spin_until(executor, lambda: _sim_time(truth[-1]) >= 3.0, timeout=300.0)
    np.testing.assert_allclose(truth[-1].position, SETPOINT_1, atol=0.02)
