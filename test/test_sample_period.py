"""The one sample period: declared once (brachiation_model.sampling), derived by the three nodes'
settings and the scenario; a run whose nodes were given different periods is reported."""
import dataclasses

import numpy as np
import pytest

from brachiation_common.period_check import PeriodCheck
from brachiation_control.controller_config import ControllerConfig
from brachiation_control.controller_loop import ControllerLoop
from brachiation_control.controller_settings import ControllerNodeSettings
from brachiation_estimator.estimator import EstimatorConfig, StateEstimator
from brachiation_experiments.scenario import Scenario, validate_scenario
from brachiation_experiments.traverse import TraverseConfig
from brachiation_model.declaration import declaration_of
from brachiation_model.paper import SETPOINT_1
from brachiation_model.sampling import SAMPLE_PERIOD
from brachiation_sim.sim_config import SimConfig

TS = SAMPLE_PERIOD.default


def field(cls, name):
    found = next(f for f in dataclasses.fields(cls) if f.name == name)
    return found, declaration_of(found)


@pytest.mark.parametrize('cls, name', [(SimConfig, 'step_size'),
                                       (ControllerConfig, 'control_period')])
def test_the_periods_are_the_one_declaration(cls, name):
    f, decl = field(cls, name)
    assert (f.default, decl.low, decl.high, decl.unit) == \
        (SAMPLE_PERIOD.default, SAMPLE_PERIOD.low, SAMPLE_PERIOD.high, 's')
    assert SAMPLE_PERIOD.description in decl.description


@pytest.mark.parametrize('cls', [EstimatorConfig, ControllerNodeSettings])
def test_the_rates_are_the_one_declaration_inverted(cls):
    f, decl = field(cls, 'rate')
    assert f.default == 1.0 / SAMPLE_PERIOD.default == 500.0
    assert (decl.low, decl.high, decl.unit) == (1.0 / SAMPLE_PERIOD.high, 1e5, 'Hz')
    assert SAMPLE_PERIOD.description in decl.description


def test_the_nodes_default_to_500_hz_the_paper_runs_keep_1_ms():
    """issue 18: three processes on 2 cores do not keep 1 kHz; the paper's runs keep its 1 ms."""
    assert (SAMPLE_PERIOD.default, SAMPLE_PERIOD.paper) == (0.002, 0.001)
    assert SimConfig().step_size == ControllerConfig().control_period == 0.002
    assert EstimatorConfig().rate == ControllerNodeSettings().rate == 500.0


def test_scenario_and_traverse_default_to_the_papers_period_and_check_its_range():
    paper = SAMPLE_PERIOD.paper
    assert Scenario('s', ()).control_period == paper and TraverseConfig().step_size == paper
    raw = {'name': 's', 'setpoints': [{'t': 0.0, 'theta': list(SETPOINT_1)}]}
    assert validate_scenario(raw).control_period == paper
    with pytest.raises(ValueError, match='control_period'):
        validate_scenario({**raw, 'control_period': SAMPLE_PERIOD.high * 2})


def grid(period, n, start=0.0, skip=()):
    """Stamps on a simulator's grid, whole ns, with the sample indices in ``skip`` missing."""
    return [round((start + k * period) * 1e9) * 1e-9 for k in range(n) if k not in skip]


@pytest.mark.parametrize('stamps', [
    grid(TS, 60),
    grid(TS, 80, start=1.7e9),                            # wall-clock stamps
    grid(TS, 120, skip=set(range(1, 120, 2)) - {51}),     # most samples lost, two in a row left
    grid(TS, 200, skip=set(range(1, 200, 3))),            # a late real-time sim: gaps 1 and 2 Ts
    grid(TS, 200, skip=set(range(1, 200, 2)) | {40, 80}),  # all gaps >= 2 Ts, but irregular
    grid(2 * TS, 200, skip={30, 70, 71}),                 # 2 Ts, losing samples: not told apart
])
def test_stamps_at_the_period_or_a_late_stream_pass(stamps):
    check = PeriodCheck(TS, 'rate = 500 Hz')
    assert all(check.on_stamp(t) is None for t in stamps) and check.mismatch == ''


@pytest.mark.parametrize('period, skip', [(2 * TS, ()), (0.5 * TS, ()), (1.02 * TS, ()),
                                          (0.98 * TS, ()),
                                          (0.5 * TS, set(range(1, 200, 3)))])  # faster, lossy
def test_stamps_at_another_period_are_reported_once(period, skip):
    check = PeriodCheck(TS, 'rate = 500 Hz', samples=50)
    results = [check.on_stamp(t) for t in grid(period, 300, skip=skip)]
    reported = [r for r in results if r is not None]
    assert len(reported) == 1 and results.index(reported[0]) == 50, 'once, after 50 gaps'
    assert f'{period:.6g} s' in reported[0] and 'rate = 500 Hz' in reported[0]
    assert check.mismatch == reported[0]


def collecting_log():
    lines = []
    return lines, lambda level, text, key=None: lines.append((level, text))


@pytest.mark.parametrize('sim_period, warned', [(TS, False), (2 * TS, True)])
def test_the_estimator_warns_of_measurements_at_another_period(sim_period, warned):
    lines, log = collecting_log()
    estimator = StateEstimator(EstimatorConfig(), log=log)
    for t in grid(sim_period, 100):
        estimator.advance(t, np.array(SETPOINT_1), np.zeros(2))
    period_lines = [text for level, text in lines if 'sample period' in text]
    assert len(period_lines) == int(warned), lines
    assert all(level == 'warning' for level, text in lines if 'sample period' in text)


@pytest.mark.parametrize('rate, warned', [(1.0 / TS, False), (0.5 / TS, True)])
def test_the_controller_loop_warns_of_estimates_at_another_period(rate, warned):
    lines, log = collecting_log()
    loop = ControllerLoop(ControllerConfig(control_period=1.0 / rate),
                          ControllerNodeSettings(tick_mode='on_estimate', rate=rate), log=log)
    x = np.zeros(6)
    x[0::2] = SETPOINT_1
    for t in grid(TS, 100):
        loop.on_estimate(t, x.copy())
    assert bool(loop.period_check.mismatch) is warned
    assert sum('sample period' in text for _, text in lines) == int(warned), lines


def test_a_lockstep_controller_node_reports_the_mismatch_on_diagnostics(executor, ros_context):
    """controller_node at rate 1 kHz fed estimates every 2 ms (TS): one WARN on /diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.parameter import Parameter

    from brachiation_common import topics
    from brachiation_common.conversions import seconds_to_stamp
    from brachiation_control.controller_node import ControllerNode
    from brachiation_msgs.msg import ControllerStatus, StateEstimate
    from conftest import Peer, spin_until

    node = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter('tick_mode', value='on_estimate'), Parameter('rate', value=2.0 / TS)])
    executor.add_node(node)
    peer = Peer(executor, ros_context, 'period_test_peer')
    diagnostics = peer.record(DiagnosticArray, topics.DIAGNOSTICS)
    statuses = peer.record(ControllerStatus, topics.CONTROLLER_STATUS)
    estimates = peer.publisher(StateEstimate, topics.STATE_ESTIMATE)
    assert spin_until(executor, lambda: estimates.get_subscription_count() > 0
                      and node.count_subscribers(topics.DIAGNOSTICS) > 0)
    for t in grid(TS, 60, start=TS):
        msg = StateEstimate(name=['joint1', 'joint2', 'joint3'], position=list(SETPOINT_1),
                            velocity=[0.0] * 3, healthy=True)
        msg.header.stamp = seconds_to_stamp(t)
        peer.send(estimates, msg, statuses)

    def period_warnings():
        return [s for array in diagnostics for s in array.status
                if s.name == 'brachiation_control: sample period']
    assert spin_until(executor, lambda: period_warnings()), 'no sample-period diagnostics'
    for _ in range(20):
        executor.spin_once(timeout_sec=0.01)
    found = period_warnings()
    assert len(found) == 1 and found[0].level == DiagnosticStatus.WARN, found
    assert f'{TS:g} s' in found[0].message and 'rate = 1000 Hz' in found[0].message
