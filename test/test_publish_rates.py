"""Publish rates per topic (issue 18, item 3): the observing topics go at their own rates.

The rate gate itself (ROS-free), then a lockstep run of the three nodes over DDS, recorded: each
rate-limited topic carries exactly the samples of its grid ``k / rate`` (on simulated time or the
estimates' clock), the loop's own topics every step, and the controller's status every tick that
is not a plain active one.
"""
import math

import numpy as np
import pytest

from brachiation_common import topics
from brachiation_common.publish_rate import RateGate
from brachiation_experiments import run as run_module
from brachiation_experiments.bagio import read_messages
from brachiation_experiments.run import run_scenario
from brachiation_experiments.scenario import validate_scenario
from brachiation_control.controller_base import ControlOutput
from brachiation_control.controller_loop import ControlMode, TickResult
from brachiation_control.status_rate import StatusSchedule
from brachiation_msgs.msg import ControllerStatus


def test_rate_zero_is_every_sample_and_a_rate_keeps_its_grid():
    every = RateGate(0.0)
    assert all(every(k * 1e-3) for k in range(10))
    gate = RateGate(100.0)
    times = [k * 0.001 for k in range(1001)]  # sums of float steps, as a loop's clock
    taken = [t for t in times if gate(t)]
    assert len(taken) == 101
    np.testing.assert_allclose(taken, np.arange(101) * 0.01, atol=1e-12)


def test_a_slower_loop_publishes_every_sample_and_late_samples_keep_the_grid():
    gate = RateGate(100.0)
    assert [gate(t) for t in (0.0, 0.02, 0.04)] == [True, True, True]   # loop at 50 Hz
    gate = RateGate(100.0)
    assert [gate(t) for t in (0.0, 0.013, 0.017, 0.021)] == [True, True, False, True]
    gate.reset()
    assert gate(0.0211)   # after a reset the next sample is due whatever its time


def test_a_bad_rate_is_refused():
    for rate in (-1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match='publish rate'):
            RateGate(rate)


def _tick(mode=ControlMode.ACTIVE, message='', ok=True) -> TickResult:
    output = ControlOutput(np.zeros(2), np.zeros(2), (False, False), np.zeros((2, 6)), 1.0, 0.0,
                           ok, False, 0, 1.0, 1, 30.0, 0.0, np.zeros(6))
    return TickResult(mode, np.zeros(2), message, output, np.zeros(2))


def test_the_status_of_a_tick_that_is_not_plain_always_goes_out():
    schedule = StatusSchedule(10.0)
    sent = [schedule.due(result, t) for t, result in [
        (0.00, _tick()), (0.01, _tick()), (0.02, _tick(ControlMode.DEGRADED, 'late')),
        (0.03, _tick()), (0.04, _tick(ok=False)), (0.05, _tick(message='rho raised')),
        (0.06, _tick()), (0.10, _tick()), (0.11, _tick(ControlMode.HOLD)), (0.12, _tick())]]
    # 0.03: the mode changed back to ACTIVE; 0.10: the grid; 0.12: ACTIVE again after HOLD
    assert sent == [True, False, True, True, True, True, False, True, True, True]
    schedule = StatusSchedule(10.0)   # a status sent off the grid: the next plain one on it
    assert [schedule.due(_tick(m), t) for m, t in [
        (ControlMode.IDLE, 0.0), (ControlMode.ACTIVE, 0.001), (ControlMode.ACTIVE, 0.002),
        (ControlMode.ACTIVE, 0.1)]] == [True, True, False, True]
    every = StatusSchedule(0.0)
    assert all(every.due(_tick(), k * 1e-3) for k in range(5))


RATES = {'sim': {'ground_truth.rate': 100.0, 'markers.rate': 25.0},
         'controller': {'status.rate': 50.0}, 'estimator': {'estimated_joint_states.rate': 20.0}}
SCENARIO = {'name': 'publish_rates', 'duration': 1.0, 'control_period': 0.001,
            'time_mode': 'lockstep',
            'setpoints': [{'t': 0.0, 'theta': ['pi/5', '2*pi/5', 'pi/2 - pi/5']},
                          {'t': 0.5, 'theta': ['pi/4', '2*pi/4', 'pi/2 - pi/4']}],
            'controller': RATES['controller'], 'estimator': RATES['estimator']}


def _stamps(bag, topic) -> tuple[np.ndarray, list]:
    messages = [msg for _, _, msg in read_messages(bag, [topic])]
    headers = [m.markers[0].header if hasattr(m, 'markers') else m.header for m in messages]
    stamps = np.array([h.stamp.sec + 1e-9 * h.stamp.nanosec for h in headers])
    return stamps, messages


def _unique(stamps) -> np.ndarray:
    return np.unique(np.round(stamps, 9))   # the first measurement may be re-sent (same stamp)


def _on_grid(stamps, rate) -> np.ndarray:
    return np.abs(stamps * rate - np.round(stamps * rate)) < 1e-6


@pytest.mark.slow
def test_each_topic_at_its_rate_in_a_lockstep_bag(tmp_path, domain_id, monkeypatch):
    def with_sim_rates(scenario):   # the scenario format has no sim section: added here
        params = node_parameters(scenario)
        params['sim_node'].update(RATES['sim'])
        return params

    node_parameters = run_module.node_parameters
    monkeypatch.setattr(run_module, 'node_parameters', with_sim_rates)
    result = run_scenario(validate_scenario(SCENARIO), tmp_path / 'run', progress=False,
                          domain_id=domain_id, analyse=False)
    bag = result.bag_path
    steps = np.arange(1001) * 0.001
    for topic in (topics.JOINT_STATES, topics.STATE_ESTIMATE):   # the loop: every step
        np.testing.assert_allclose(_unique(_stamps(bag, topic)[0]), steps, atol=1e-9,
                                   err_msg=topic)
    commands = list(read_messages(bag, [topics.EFFORT_COMMANDS]))
    assert len(commands) >= 1000, len(commands)
    for topic, rate in ((topics.GROUND_TRUTH, 100.0), (topics.ROBOT_MARKERS, 25.0),
                        (topics.ESTIMATED_JOINT_STATES, 20.0)):
        stamps = _unique(_stamps(bag, topic)[0])
        np.testing.assert_allclose(stamps, np.arange(int(rate) + 1) / rate, atol=1e-9,
                                   err_msg=topic)
    stamps, statuses = _stamps(bag, topics.CONTROLLER_STATUS)
    plain = np.array([s.mode == ControllerStatus.MODE_ACTIVE and not s.message and s.riccati_ok
                      for s in statuses])
    assert plain.sum() > 40, plain.sum()
    grid = _on_grid(stamps, 50.0)
    # off the grid: only the first active tick (a change of mode)
    off_grid_plain = np.flatnonzero(plain & ~grid)
    assert len(off_grid_plain) <= 1 and (not len(off_grid_plain) or off_grid_plain[0] ==
                                         np.flatnonzero(plain)[0]), stamps[off_grid_plain]
    on_grid = _unique(stamps[plain & grid])
    np.testing.assert_allclose(on_grid, np.arange(len(on_grid)) * 0.02 + on_grid[0], atol=1e-9)
    assert on_grid[-1] == pytest.approx(1.0, abs=1e-9)
