"""controller_node over real DDS against hostile input: wild stamps, huge values, setpoints on
the other time base. Every published command stays finite and within the limits."""
import math
import time

import numpy as np
from rclpy.parameter import Parameter

from brachiation_control.controller_node import ControllerNode
from brachiation_msgs.msg import ControllerStatus
from conftest import spin_until
from test_node_controller import _lockstep, _peer, _theta, publish_estimate, publish_setpoint

LIMITS = np.array([200.0, 300.0])


def _all_commands_safe(peer):
    return all(len(c.data) == 2 and np.all(np.abs(c.data) <= LIMITS) for c in peer.commands)


def _tick(executor, peer, t, theta, rates=(0.0, 0.0, 0.0)):
    count = len(peer.statuses)
    publish_estimate(peer, t, theta, rates)
    assert spin_until(executor, lambda: len(peer.statuses) > count), f'no tick at t = {t}'
    return peer.statuses[-1]


def _held(executor, peer, node, count):
    """Wait for ``count`` rejected estimates, each answered by a held command (on-estimate ticks:
    a lockstep loop must not stall on a rejected estimate); return those statuses."""
    before = len(peer.statuses)
    assert spin_until(executor, lambda: node.rejected_messages >= count
                      and len(peer.statuses) >= before + count), 'rejected estimate unanswered'
    held = peer.statuses[before:]
    assert all(s.mode == ControllerStatus.MODE_HOLD for s in held), [s.message for s in held]
    return held


def test_a_single_wild_stamp_does_not_latch_the_controller_off(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    publish_setpoint(peer, _theta(5))
    executor.spin_once(timeout_sec=0.1)
    for k in range(1, 4):
        _tick(executor, peer, 0.001 * k, np.add(_theta(5), 0.05))
    last = list(peer.commands[-1].data)
    publish_estimate(peer, 3e8, _theta(5))                    # stamped ten years ahead
    _held(executor, peer, node, 1)
    assert list(peer.commands[-1].data) == last, 'the last command, held'
    for k in range(4, 8):
        status = _tick(executor, peer, 0.001 * k, np.add(_theta(5), 0.05))
        assert status.mode == ControllerStatus.MODE_ACTIVE, status.message
        assert status.rejected_inputs == 1
    assert peer.commands[-1].data[0] != 0.0 and _all_commands_safe(peer)


def test_a_stream_that_went_back_is_reanchored(executor, ros_context):
    node, peer = _lockstep(executor, ros_context, reanchor_count=3)
    publish_setpoint(peer, _theta(5))
    executor.spin_once(timeout_sec=0.1)
    _tick(executor, peer, 40.0, _theta(5))
    for k in (1, 2):                                 # a simulator reset: back to 0
        publish_estimate(peer, 0.001 * k, _theta(5))
    _held(executor, peer, node, 2)
    status = _tick(executor, peer, 0.003, _theta(5))
    assert status.header.stamp.sec == 0 and status.mode == ControllerStatus.MODE_ACTIVE


def test_huge_finite_estimates_are_rejected_and_never_give_nan(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    publish_setpoint(peer, _theta(5))
    executor.spin_once(timeout_sec=0.1)
    _tick(executor, peer, 0.001, _theta(5))
    publish_estimate(peer, 0.002, _theta(5), rates=(1e308, 1e308, 1e308))
    publish_estimate(peer, 0.003, [1e306, 0.0, 0.0])
    publish_estimate(peer, 0.004, [2e5, 0.0, 0.0])          # beyond the 1e5 rad range
    _held(executor, peer, node, 3)
    status = _tick(executor, peer, 0.005, _theta(5))
    assert status.mode == ControllerStatus.MODE_ACTIVE and len(peer.statuses) == 5
    assert _all_commands_safe(peer) and all(math.isfinite(v) for v in status.effort)


def test_setpoint_of_1e308_is_rejected_and_the_node_lives(executor, ros_context):
    for policy in ('warn', 'reject'):
        node, peer = _lockstep(executor, ros_context, setpoint_policy=policy)
        publish_setpoint(peer, [1e308, 0.0, 1e308])
        assert spin_until(executor, lambda: node.rejected_messages == 1)
        publish_setpoint(peer, _theta(5))
        executor.spin_once(timeout_sec=0.1)
        status = _tick(executor, peer, 0.001, _theta(5))
        assert status.mode == ControllerStatus.MODE_ACTIVE
        executor.remove_node(node)
        executor.remove_node(peer.node)
        node.destroy_node()
        peer.node.destroy_node()


def test_wall_clock_setpoint_takes_effect_on_simulated_time(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    # before any estimate: placed at the first
    publish_setpoint(peer, _theta(5), t=time.time())
    publish_setpoint(peer, _theta(4), t=time.time() + 1e4)   # a wall-clock delay of ~3 hours
    executor.spin_once(timeout_sec=0.1)
    status = _tick(executor, peer, 0.001, _theta(5))
    assert status.mode == ControllerStatus.MODE_ACTIVE, status.message
    assert abs(status.tracking_error[0]) < 1e-12, 'the "now" setpoint was not applied'
    publish_setpoint(peer, _theta(4), t=time.time())          # "now", during the run
    executor.spin_once(timeout_sec=0.1)
    status = _tick(executor, peer, 0.002, _theta(5))
    assert abs(status.tracking_error[0] - (math.pi / 5 - math.pi / 4)) < 1e-12


def test_timer_mode_no_command_before_the_first_estimate(executor, ros_context):
    node = ControllerNode(context=ros_context, parameter_overrides=[Parameter('rate', value=500.0)])
    executor.add_node(node)
    peer = _peer(executor, ros_context)
    assert spin_until(executor, lambda: len(peer.statuses) >= 20)
    assert peer.commands == []
    assert {s.mode for s in peer.statuses} == {ControllerStatus.MODE_IDLE}


def test_out_of_order_estimates_are_not_used_and_the_status_never_goes_back(executor,
                                                                             ros_context):
    """Estimates stamped 1, 3, 2, 4 ms: the late one (2 ms) is rejected, answered with the held
    command, and never used; the status stamps (the estimate each tick used) only increase."""
    node, peer = _lockstep(executor, ros_context)
    publish_setpoint(peer, _theta(5))
    executor.spin_once(timeout_sec=0.1)
    _tick(executor, peer, 0.001, np.add(_theta(5), 0.05))
    active = _tick(executor, peer, 0.003, np.add(_theta(5), 0.05))
    publish_estimate(peer, 0.002, np.add(_theta(5), -0.3))          # late, and far off
    held = _held(executor, peer, node, 1)[0]
    assert list(held.effort) == list(active.effort), 'the last command, not the late estimate'
    status = _tick(executor, peer, 0.004, np.add(_theta(5), 0.05))
    assert status.mode == ControllerStatus.MODE_ACTIVE
    assert abs(status.tracking_error[0] - 0.05) < 1e-12
    stamps = [s.header.stamp.nanosec for s in peer.statuses]
    assert stamps == sorted(stamps) and stamps[-1] == 4_000_000
    assert _all_commands_safe(peer)
