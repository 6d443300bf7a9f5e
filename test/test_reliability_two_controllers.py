"""Two controllers on one command topic (issue 22): the later-started one yields, says so, and
resumes once the other is gone. The policy ROS-free (:mod:`brachiation_control.command_arbiter`),
then two real ``controller_node`` s with different setpoints over DDS."""
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter

from brachiation_common import topics
from brachiation_common.loop_messages import read_float64_array
from brachiation_control.command_arbiter import CommandArbiter, CommandClaim
from brachiation_control.controller_node import CLAIM_STATUS, ControllerNode
from conftest import spin_until
from test_node_controller import _peer, publish_estimate

OLD, NEW = CommandClaim(100.0, 'host/1/a'), CommandClaim(200.0, 'host/2/b')


# --- the policy -----------------------------------------------------------------------------
def test_the_later_started_controller_yields_once_the_claims_are_heard():
    old, new = CommandArbiter(OLD), CommandArbiter(NEW)
    assert old.on_writers(0.0, 0) is None and not old.yielding      # alone: commands
    # the newcomer finds the old one's writer at its first look: yields at once
    assert 'yielding' in new.on_writers(0.0, 1) and new.yielding
    assert old.on_writers(0.5, 1) is None and not old.yielding      # it appeared later: keep
    old.on_claim(0.5, NEW)
    new.on_claim(0.5, OLD)
    assert old.on_writers(1.0, 1) is None and not old.yielding
    assert new.on_writers(1.0, 1) is None and new.yielding and 'host/1/a' in new.reason
    # the old one leaves: the newcomer resumes, once
    assert new.on_writers(1.5, 0) == 'commanding again: no other controller commands'
    assert not new.yielding and new.on_writers(2.0, 0) is None


def test_a_newcomer_missed_at_first_look_is_made_to_yield_by_the_older_claim():
    new = CommandArbiter(NEW)
    assert new.on_writers(0.0, 0) is None        # discovery not done: saw nobody
    assert new.on_writers(0.5, 1) is None and not new.yielding   # unclaimed, appeared later
    new.on_claim(0.6, OLD)
    assert new.on_writers(1.0, 1) is not None and new.yielding
    assert new.on_writers(1.0 + 2.5, 1) is None and new.yielding, \
        'the other writer is still there: an unclaimed writer seen since the start of the ' \
        'episode was there first'  # the old claim expired, the episode's graph order holds


def test_simultaneous_starts_end_with_exactly_one_commanding():
    a, b = CommandArbiter(OLD), CommandArbiter(NEW)
    a.on_writers(0.0, 1)
    b.on_writers(0.0, 1)
    assert a.yielding and b.yielding          # both found the other at the first look
    a.on_claim(0.5, NEW)
    b.on_claim(0.5, OLD)
    a.on_writers(0.5, 1)
    b.on_writers(0.5, 1)
    assert (a.yielding, b.yielding) == (False, True)
    # equal start times: the ident decides, the same way on both sides
    c, d = CommandArbiter(CommandClaim(5.0, 'x')), CommandArbiter(CommandClaim(5.0, 'y'))
    c.on_claim(0.0, d.own)
    d.on_claim(0.0, c.own)
    assert c.on_writers(0.0, 1) is None and d.on_writers(0.0, 1) is not None
    assert (c.yielding, d.yielding) == (False, True)


def test_own_claim_ignored_and_every_later_writer_accounted_for():
    arbiter = CommandArbiter(OLD)
    arbiter.on_writers(0.0, 0)
    arbiter.on_claim(0.1, OLD)
    arbiter.on_claim(0.1, NEW)
    arbiter.on_claim(0.1, CommandClaim(300.0, 'host/3/c'))
    assert arbiter.on_writers(0.2, 2) is None and not arbiter.yielding
    with pytest.raises(ValueError):
        CommandArbiter(OLD, claim_timeout=0.0)


# --- two controller_nodes over DDS ----------------------------------------------------------
SETPOINT_A = (math.pi / 2, 0.0, 0.0)
SETPOINT_B = (math.pi / 4, math.pi / 2, math.pi / 4)


def _controller(executor, ros_context, setpoint, name):
    # two processes in real life; here two nodes of one participant, which need two names (the
    # graph cache loses a node's name when a namesake in the same participant is destroyed)
    node = ControllerNode(context=ros_context, cli_args=['--ros-args', '-r', f'__node:={name}'],
                          parameter_overrides=[
        Parameter('tick_mode', value='on_estimate'),
        Parameter('default_setpoint', value=[float(v) for v in setpoint])])
    sent = []
    publish = node._cmd_pub.publish
    # the node publishes its commands as bytes (brachiation_common.loop_messages)
    node._cmd_pub.publish = lambda data: (sent.append(list(read_float64_array(data).data)),
                                          publish(data))
    executor.add_node(node)
    return node, sent


def test_two_controllers_only_one_commands_the_later_yields_and_says_so(executor, ros_context,
                                                                        capfd):
    first, sent_first = _controller(executor, ros_context, SETPOINT_A, 'controller_a')
    peer = _peer(executor, ros_context)
    diagnostics = peer.record(DiagnosticArray, topics.DIAGNOSTICS, 50)
    stamp = [0.0]

    def tick():   # one estimate, both controllers answer it (lockstep)
        stamp[0] += 0.001
        publish_estimate(peer, stamp[0], (math.pi / 3, 0.1, math.pi / 6))

    assert spin_until(executor, lambda: peer.estimates.get_subscription_count() > 0)
    tick()
    assert spin_until(executor, lambda: sent_first), 'the first controller never commanded'
    for _ in range(60):        # its first looks at the graph: alone
        executor.spin_once(timeout_sec=0.01)
    second, sent_second = _controller(executor, ros_context, SETPOINT_B, 'controller_b')
    assert spin_until(executor, lambda: peer.estimates.get_subscription_count() > 1)
    assert spin_until(executor, lambda: second.arbiter.yielding), 'the later one never yielded'
    # both have heard the other's claim: the decision is final
    assert spin_until(executor, lambda: len(first.arbiter._claims) == 1
                      and len(second.arbiter._claims) == 1)
    assert not first.arbiter.yielding and second.arbiter.yielding
    n_first, n_second = len(sent_first), len(sent_second)
    statuses = peer.statuses
    for _ in range(20):
        count = len(sent_first)
        tick()
        assert spin_until(executor, lambda: len(sent_first) > count)
    assert len(sent_second) == n_second, 'the yielding controller sent commands'
    assert len(sent_first) - n_first >= 20
    # the commands on the topic all come from the first: the robot is not fought over
    answered = [s for s in statuses if s.message.startswith('yielding')]
    assert answered, 'the yielding controller\'s status does not say so'
    effort_b = np.asarray(answered[-1].effort)
    assert not np.allclose(effort_b, sent_first[-1], atol=1e-3), \
        'the two setpoints give the same command: the test cannot tell them apart'
    yielding = [s for d in diagnostics for s in d.status if s.name == CLAIM_STATUS
                and s.level == DiagnosticStatus.WARN and s.message.startswith('yielding')]
    assert yielding, 'no WARN on /diagnostics from the yielding controller'
    # the first leaves: the second resumes and commands
    executor.remove_node(first)
    first.destroy_node()
    assert spin_until(executor, lambda: not second.arbiter.yielding), \
        f'never resumed: writers {second.writer_watch.writers(topics.EFFORT_COMMANDS)}'
    count = len(sent_second)
    tick()
    assert spin_until(executor, lambda: len(sent_second) > count), 'resumed but no command'
    log = capfd.readouterr().err
    assert log.count('yielding: ') == 1, log[-2000:]   # one warning for the episode
    assert 'commanding again' in log
