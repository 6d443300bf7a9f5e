"""The runner's end condition (``graph.SimClock``) on a controllable clock (issue 22: real-time
runs of 10 s ended after 0.5 s with exit 0).

Real-time stamps are on the simulator's clock (seconds since the epoch), and the robot is held on
its stand with advancing stamps until the first command: the run's end is ``duration`` of
simulated time after the first command, whatever the stamps' origin and the hold's length.
"""
import math

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from brachiation_common import topics
from brachiation_common.conversions import seconds_to_stamp
from brachiation_experiments.graph import SimClock

EPOCH = 1.797e9   # [s] a real-time stamp origin: the simulator's clock at its start


class FakeRecorder:
    """The recorder's listener interface: the test delivers the raw messages itself."""

    def __init__(self):
        self.listeners = {}

    def add_listener(self, topic, callback):
        self.listeners.setdefault(topic, []).append(callback)

    def deliver(self, topic, msg):
        for callback in self.listeners.get(topic, []):
            callback(bytes(serialize_message(msg)))


def _truth(stamp):
    msg = JointState(name=['joint1'], position=[0.0], velocity=[0.0])
    msg.header.stamp = seconds_to_stamp(stamp)
    return msg


def _command():
    return Float64MultiArray(data=[0.0, 0.0])


@pytest.mark.parametrize('hold', [0.0, 0.3, 9.7, 25.0])
def test_a_realtime_run_lasts_its_duration_after_the_hold(hold):
    wall = [0.0]
    recorder = FakeRecorder()
    clock = SimClock(recorder, end=10.0 - 0.0005, lockstep=False, monotonic=lambda: wall[0])
    step = 0.001
    k = 0
    while k * step < hold:         # on the stand: stamps advance, no command yet
        recorder.deliver(topics.GROUND_TRUTH, _truth(EPOCH + k * step))
        k += 1
        assert not clock.reached.done(), f'ended during the hold, at {k * step:.3f} s'
    assert clock.time == 0.0
    recorder.deliver(topics.EFFORT_COMMANDS, _command())
    released = EPOCH + max(k - 1, 0) * step if k else None
    stepped = 0
    while not clock.reached.done():
        recorder.deliver(topics.GROUND_TRUTH, _truth(EPOCH + (k + stepped) * step))
        stepped += 1
        assert stepped < 20_000, 'never ended'
    if released is not None:
        assert clock.origin == pytest.approx(released)
    # 10 s of stepping, to a step (the stamp of the sample before the first command is t = 0)
    assert abs(stepped * step - 10.0) <= 1.5 * step, stepped
    assert clock.time == pytest.approx(10.0, abs=1.5 * step)


def test_lockstep_stamps_start_at_zero_and_a_command_moves_nothing():
    recorder = FakeRecorder()
    clock = SimClock(recorder, end=1.0 - 0.0005, lockstep=True, monotonic=lambda: 0.0)
    assert topics.EFFORT_COMMANDS not in recorder.listeners
    for k in range(1000):
        recorder.deliver(topics.GROUND_TRUTH, _truth(k * 0.001))
    assert not clock.reached.done() and math.isclose(clock.time, 0.999)
    recorder.deliver(topics.GROUND_TRUTH, _truth(1.0))
    assert clock.reached.done()


def test_a_slice_ends_on_the_controllable_wall_clock():
    wall = [100.0]
    recorder = FakeRecorder()
    clock = SimClock(recorder, end=10.0, lockstep=True, monotonic=lambda: wall[0])
    piece = clock.slice(0.05)
    recorder.deliver(topics.GROUND_TRUTH, _truth(0.001))
    assert not piece.done()
    wall[0] += 0.05
    recorder.deliver(topics.GROUND_TRUTH, _truth(0.002))
    assert piece.done() and not clock.reached.done()


@pytest.mark.realtime
def test_a_realtime_run_records_its_whole_duration(domain_id, tmp_path):
    """End to end: a 2 s real-time run (stamps since the epoch, a hold before the first command)
    records 2 s of stepped ground truth from the plant's start, not 0.5 s, and goes on after
    the first command. (That command comes some ms after the start: the controller's first tick
    plans its approach, 10-25 ms on a loaded machine, so the span after it is not 2 s exactly.)"""
    from brachiation_experiments.bagio import read_messages
    from brachiation_experiments.run import run_scenario
    from brachiation_experiments.scenario import load_scenario

    path = tmp_path / 'rt.yaml'
    path.write_text('name: rt2\ndescription: real time, 2 s\nduration: 2.0\n'
                    'time_mode: realtime\nsetpoints:\n'
                    '  - {t: 0.0, theta: ["pi/5", "2*pi/5", "pi/2 - pi/5"]}\n')
    result = run_scenario(load_scenario(path), tmp_path / 'run', progress=False,
                          domain_id=domain_id, analyse=False)
    first_command = None
    truth, after_command = [], []
    for topic, received, msg in read_messages(result.bag_path):
        if topic == '/' + topics.EFFORT_COMMANDS and first_command is None:
            first_command = received
        elif topic == '/' + topics.GROUND_TRUTH:
            truth.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
            if first_command is not None:
                after_command.append(truth[-1])
    assert first_command is not None and after_command, 'no command or no ground truth recorded'
    span = truth[-1] - truth[0]
    assert span >= 2.0 - 0.01, f'{span:.3f} s of ground truth, not 2 s'
    after = after_command[-1] - after_command[0]
    assert after >= 2.0 - 0.2, f'{after:.3f} s of ground truth after the first command, not 2 s'
