"""Run metrics: compute_metrics on synthetic arrays with known values, and the same numbers read
back from MCAP and sqlite3 bags (run_data_from_bag) and printed by ``brachiation-analyze``."""
import json
import math

import numpy as np
import pytest

from brachiation_common import topics
from brachiation_experiments import analyze_cli as analyze
from brachiation_experiments.analysis import (RunData, Setpoint, chatter_fraction,
                                              compute_metrics, setpoint_states)
from brachiation_experiments.bag_analysis import (REQUIRED_TOPICS, TOPICS, BagError,
                                                  run_data_from_bag)
from brachiation_experiments.bagio import open_writer, read_messages, typestore

THETA_A = (math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5)
THETA_B = (0.5, 1.0, math.pi / 2 - 0.5)


def run_with_error(error, t=None, setpoints=(Setpoint(0.0, THETA_A),), u=None, **kwargs):
    """A run whose true state is x_d(t) + ``error`` (``error``: (6,) or (N, 6))."""
    t = np.arange(0, 2001) * 1e-3 if t is None else t
    x = setpoint_states(t, setpoints) + np.broadcast_to(error, (len(t), 6))
    u = np.zeros((len(t), 2)) if u is None else u
    return RunData(t=t, x=x, u=u, setpoints=list(setpoints), **kwargs)


# --- (a) compute_metrics on arrays ---------------------------------------------------------
def test_constant_error_on_x1_gives_rmse_exactly_that_error():
    metrics = compute_metrics(run_with_error([0.01, 0, 0, 0, 0, 0]))
    assert metrics['rmse'][0] == pytest.approx(0.01, rel=1e-14)
    assert metrics['rmse'][1:] == [0.0] * 5
    assert metrics['rmse_steady'][0] == pytest.approx(0.01, rel=1e-14)
    assert metrics['samples'] == 2001
    assert metrics['duration_s'] == pytest.approx(2.0, abs=1e-12)


def test_rmse_of_each_state_and_steady_window_of_each_segment():
    # The steady window of 4 s (last 4 s of each segment) sees only 0.002; the whole run both.
    t = np.arange(0, 20001) * 1e-3
    setpoints = [Setpoint(0.0, THETA_A), Setpoint(10.0, THETA_B)]
    error = np.zeros((len(t), 6))
    # 0.1 in the first 5 s of each segment, incl. the switch sample t = 10 s, which belongs to
    # the second segment only
    error[:, 2] = np.where((t < 5.0) | ((t >= 10.0) & (t < 15.0)), 0.1, 0.002)
    error[:, 5] = -0.003
    metrics = compute_metrics(run_with_error(error, t, setpoints), steady_window=4.0)
    expected_x3 = math.sqrt(np.mean(error[:, 2] ** 2))
    assert metrics['rmse'][2] == pytest.approx(expected_x3, rel=1e-12)
    assert metrics['rmse'][5] == pytest.approx(0.003, rel=1e-12)
    assert metrics['rmse_steady'][2] == pytest.approx(0.002, rel=1e-12)
    assert metrics['rmse_steady'][5] == pytest.approx(0.003, rel=1e-12)


def test_segments_shorter_than_the_steady_window_are_named_and_not_called_steady():
    t = np.arange(0, 6001) * 1e-3
    setpoints = [Setpoint(0.0, THETA_A), Setpoint(3.0, THETA_B)]
    metrics = compute_metrics(run_with_error([0.01, 0, 0, 0, 0, 0], t, setpoints))
    assert metrics['steady_window_s'] == pytest.approx([3.0, 3.0])
    assert metrics['rmse_steady'] == metrics['rmse'], 'the whole segments: no steady figure'
    table = analyze.format_metrics_table(metrics)
    assert 'RMSE steady           not measured: every setpoint segment (3.0, 3.0 s) is shorter ' \
           'than the 10 s steady window' in table, table
    long_run = compute_metrics(run_with_error([0.01, 0, 0, 0, 0, 0], np.arange(0, 12001) * 1e-3))
    assert long_run['steady_window_s'] == [10.0]
    assert '(last 10 s of each segment)' in analyze.format_metrics_table(long_run)


def test_passive_joint_line_gives_the_figures_behind_yes_or_no():
    metrics = compute_metrics(run_with_error([0, 0, 0, 0, 0.002, 0.03]))
    assert metrics['unactuated_converged'] is False
    assert metrics['unactuated_last_second'] == pytest.approx(
        {'angle_error_max': 0.002, 'rate_max': 0.03})
    assert 'passive joint at rest no: over the last 1 s |θ3 − θ3d| ≤ 2.0e-03 rad, |θ̇3| ≤ ' \
           '3.0e-02 rad/s' in analyze.format_metrics_table(metrics)


def test_a_run_with_a_reference_is_judged_against_it_not_the_setpoints():
    t = np.arange(0, 2001) * 1e-3
    run = run_with_error([0.5, 0, 0.5, 0, 0.5, 0], t)   # 0.5 rad off the (hang) setpoint
    reference = run.x[:, 0::2] - [0.01, 0.02, 0.0]        # the target the controller had
    reference[:100] = np.nan                              # no controller status yet
    run.reference = reference
    metrics = compute_metrics(run)
    assert metrics['judged_against'] == 'reference'
    assert metrics['rmse'] == pytest.approx([0.01, None, 0.02, None, 0.0, None])
    assert metrics['rmse_steady'] == [None] * 6 and metrics['settling_time_s'] == []
    assert metrics['unactuated_converged'] is None
    metrics.update(swings_completed=1, cost_of_transport=0.4, swings=[
        {'index': 0, 'from_bar': 0, 'to_bar': 1, 'success': True, 'failure': '',
         'duration_s': 1.52, 'peak_torque': 37.5, 'impact_loss_j': 0.3, 'tracking_rmse': 0.02}])
    table = analyze.format_metrics_table(metrics)
    assert "judged against the controller's reference trajectory" in table
    assert 'tracking RMSE' in table and 'RMSE steady' not in table and 'segment 1' not in table
    assert 'swings completed: 1 of 1; cost of transport 0.400' in table
    assert '0->1' in table and 'caught' in table and 'passive joint' not in table


def test_settling_time_of_known_exponentials_per_segment():
    # e(t) = 0.1 exp(-(t - t0)/tau) on theta1 after each switch: |e| <= 0.01 from t0 + tau ln 10.
    dt, tau = 1e-3, 0.3
    t = np.arange(0, 6001) * dt
    setpoints = [Setpoint(0.0, THETA_A), Setpoint(3.0, THETA_B)]
    since_switch = np.where(t < 3.0, t, t - 3.0)
    error = np.zeros((len(t), 6))
    error[:, 0] = 0.1 * np.exp(-since_switch / tau)
    error[:, 4] = -0.5 * error[:, 0]  # stays inside the band whenever theta1 does
    metrics = compute_metrics(run_with_error(error, t, setpoints))
    exact = tau * math.log(10.0)  # 0.6907... s, not on a sample
    first_inside = math.ceil(exact / dt) * dt
    assert metrics['settling_time_s'] == [pytest.approx(first_inside, abs=1e-9)] * 2
    assert all(abs(s - exact) < dt for s in metrics['settling_time_s'])


def test_never_settling_segment_is_none_and_settled_from_start_is_zero():
    t = np.arange(0, 4001) * 1e-3
    setpoints = [Setpoint(0.0, THETA_A), Setpoint(2.0, THETA_B)]
    error = np.zeros((len(t), 6))
    error[t >= 2.0, 2] = 0.05  # second segment stays 0.05 rad off
    metrics = compute_metrics(run_with_error(error, t, setpoints))
    assert metrics['settling_time_s'] == [0.0, None]


def test_chatter_fraction_of_known_sequences():
    limits = (200.0, 300.0)  # a jump counts above 0.1 * 2 * limit = 40, 60 N*m
    alternating = np.column_stack([np.tile([50.0, -50.0], 50), np.zeros(100)])
    assert chatter_fraction(alternating, limits) == 1.0
    # Jumps of 45 on T1 in 3 of 9 steps, of 55 (below 60) on T2 in all steps.
    u1 = np.array([0, 45, 45, 45, 0, 0, 0, 45, 45, 45], dtype=float)
    u2 = np.tile([0.0, 55.0], 5)
    assert chatter_fraction(np.column_stack([u1, u2]), limits) == pytest.approx(3 / 9)
    run = run_with_error(np.zeros(6), t=np.arange(10) * 1e-3, u=np.column_stack([u1, u2]),
                         torque_limits=limits)
    assert compute_metrics(run)['chatter_fraction'] == pytest.approx(3 / 9)


def test_torque_peak_and_energy():
    t = np.arange(0, 1001) * 1e-3
    u = np.column_stack([np.full(len(t), 3.0), np.where(t < 0.5, -8.0, 2.0)])
    metrics = compute_metrics(run_with_error(np.zeros(6), t, u=u))
    assert metrics['u_peak'] == [3.0, 8.0]
    # sum of u^2 dt with dt[0] = 0: 1000 intervals of 1 ms
    assert metrics['u_effort'][0] == pytest.approx(9.0, rel=1e-12)
    n_low = np.count_nonzero(t[1:] < 0.5)
    assert metrics['u_effort'][1] == pytest.approx((64.0 * n_low + 4.0 * (1000 - n_low)) * 1e-3,
                                                   rel=1e-12)


def test_estimation_rmse_at_estimate_stamps_between_truth_samples():
    # Truth is linear in time, so interpolation at mid-sample estimate stamps is exact.
    t = np.arange(0, 1001) * 1e-3
    x = np.column_stack([0.1 + 0.2 * t, np.full(len(t), 0.2), 1.0 - t, -np.ones(len(t)),
                         0.3 * t, np.full(len(t), 0.3)])
    t_est = t[:-1] + 0.5e-3
    truth = np.column_stack([0.1 + 0.2 * t_est, np.full(len(t_est), 0.2), 1.0 - t_est,
                             -np.ones(len(t_est)), 0.3 * t_est, np.full(len(t_est), 0.3)])
    offset = np.array([0.001, -0.002, 0.0, 0.004, -0.0005, 0.0])
    run = RunData(t=t, x=x, u=np.zeros((len(t), 2)), setpoints=[Setpoint(0.0, THETA_A)],
                  t_est=t_est, x_est=truth + offset)
    assert compute_metrics(run)['estimation_rmse'] == pytest.approx(np.abs(offset).tolist(),
                                                                    abs=1e-12)
    assert compute_metrics(run_with_error(np.zeros(6)))['estimation_rmse'] is None


def test_riccati_statistics_and_unactuated_convergence():
    solve = 100.0 + np.arange(200)
    ok = np.arange(200) % 50 != 0
    run = run_with_error([0, 0, 0, 0, 0.009, -0.009], solve_time_us=solve, riccati_ok=ok)
    metrics = compute_metrics(run)
    assert metrics['riccati'] == {'solves': 200, 'failures': 4, 'solve_time_us_p50': 199.5,
                                  'solve_time_us_p99': pytest.approx(100 + 0.99 * 199)}
    assert metrics['unactuated_converged'] is True
    assert compute_metrics(run_with_error([0, 0, 0, 0, 0.011, 0]))['unactuated_converged'] is False
    assert compute_metrics(run_with_error([0, 0, 0, 0, 0, 0.02]))['unactuated_converged'] is False
    assert compute_metrics(run_with_error(np.zeros(6)))['riccati'] is None


# --- (b) the same numbers through a bag ---------------------------------------------------
DT_NS = 1_000_000                    # 1 ms ground-truth period
ORIGIN_NS = 1000 * 10**9 + 500_000_000  # first ground-truth stamp: 1000.5 s (real-time stamps)
N_TRUTH = 3001                        # 0 .. 3 s
SWITCH_K = 1500                       # setpoint B from t = 1.5 s
ERROR_A = np.array([0.01, -0.02, 0.03, 0.0, -0.004, 0.005])
ERROR_B = np.array([-0.002, 0.001, 0.0, 0.006, 0.001, -0.0005])
ESTIMATE_OFFSET = np.array([0.001, -0.002, 0.003, 0.0, 0.0005, -0.001])
SOLVE_TIMES = 100.0 + np.arange(200)
SOLVE_OK = np.arange(200) % 50 != 0
GT_NAMES = ['joint3', 'joint1', 'joint2']  # not in state order: values are taken by name
GT_ORDER = [2, 0, 1]


def expected_rmse():
    n_b = N_TRUTH - SWITCH_K
    return np.sqrt((SWITCH_K * ERROR_A ** 2 + n_b * ERROR_B ** 2) / N_TRUTH)


def truth_state(k):
    theta = THETA_A if k < SWITCH_K else THETA_B
    x = np.zeros(6)
    x[0::2] = theta
    return x + (ERROR_A if k < SWITCH_K else ERROR_B)


def truth_effort(k):
    return [10.0 * math.sin(2 * math.pi * k * 1e-3), -5.0 + 1e-3 * k, 0.0]


class BagBuilder:
    """Writes rosbags messages of our topics, with receive time = stamp (or a given time)."""

    def __init__(self, path, storage):
        self.store = typestore()
        self.writer = open_writer(path, storage)
        self.connections = {}

    def header(self, stamp_ns):
        t = self.store.types
        return t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=stamp_ns // 10**9,
                                                   nanosec=stamp_ns % 10**9), frame_id='')

    def write(self, topic, msgtype, msg, time_ns):
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(topic, msgtype,
                                                                 typestore=self.store)
        self.writer.write(self.connections[topic], time_ns, self.store.serialize_cdr(msg, msgtype))

    def joint_state(self, topic, stamp_ns, names, position, velocity=(), effort=(), time_ns=None):
        msg = self.store.types['sensor_msgs/msg/JointState'](
            header=self.header(stamp_ns), name=list(names),
            position=np.array(position, dtype=float), velocity=np.array(velocity, dtype=float),
            effort=np.array(effort, dtype=float))
        self.write(topic, 'sensor_msgs/msg/JointState', msg,
                   stamp_ns if time_ns is None else time_ns)

    def estimate(self, stamp_ns, x):
        msg = self.store.types['brachiation_msgs/msg/StateEstimate'](
            header=self.header(stamp_ns), name=['joint1', 'joint2', 'joint3'],
            position=np.array(x[0::2], dtype=float), velocity=np.array(x[1::2], dtype=float),
            covariance=np.eye(6).ravel(), innovation=np.zeros(3), health=0, healthy=True,
            theta=0.1, step=0, message='')
        self.write('/state_estimate', 'brachiation_msgs/msg/StateEstimate', msg, stamp_ns)

    def status(self, stamp_ns, mode, solve_time_us, riccati_ok, tick):
        msg = self.store.types['brachiation_msgs/msg/ControllerStatus'](
            header=self.header(stamp_ns), mode=mode, controller_type='hinf', tick=tick,
            rejected_inputs=0,
            riccati_ok=riccati_ok, gain_reused=not riccati_ok, riccati_failures=0,
            riccati_residual=1e-12, solve_time_us=solve_time_us, solver_iterations=0,
            p_min_eigenvalue=1.0, rho=2.0, gain=np.zeros(12), gain_rows=2, gain_cols=6,
            lyapunov_value=0.0, tracking_error=np.zeros(6), effort_unclipped=np.zeros(2),
            effort=np.zeros(2), saturated=np.zeros(2, dtype=bool), message='')
        self.write('/controller_status', 'brachiation_msgs/msg/ControllerStatus', msg, stamp_ns)

    def close(self):
        self.writer.close()


def write_run_bag(path, storage, with_setpoint=True, with_truth=True, with_optional=True):
    bag = BagBuilder(path, storage)
    if with_setpoint:
        # A stamped 0 (= from the start), B when it takes effect; both re-sent identically.
        bag.joint_state('/setpoint', 0, ['joint1', 'joint2', 'joint3'], THETA_A,
                        time_ns=ORIGIN_NS - 10**9)
        bag.joint_state('/setpoint', ORIGIN_NS + SWITCH_K * DT_NS, ['joint1', 'joint2', 'joint3'],
                        THETA_B, time_ns=ORIGIN_NS - 10**9 + 1)
        bag.joint_state('/setpoint', 0, ['joint1', 'joint2', 'joint3'], THETA_A,
                        time_ns=ORIGIN_NS + 5)
        bag.joint_state('/setpoint', ORIGIN_NS + SWITCH_K * DT_NS, ['joint1', 'joint2', 'joint3'],
                        THETA_B, time_ns=ORIGIN_NS + 6)
    if with_optional:
        # Stamped before the first truth sample: outside the run, ignored.
        bag.estimate(ORIGIN_NS - 5 * DT_NS, np.full(6, 99.0))
        for k in range(5):  # idle ticks before the first estimate: not solves
            bag.status(0, 0, 0.0, False, k)
    tick = 5
    for k in range(N_TRUTH):
        stamp = ORIGIN_NS + k * DT_NS
        x = truth_state(k)
        if with_truth:
            copies = 2 if k == 0 else 1  # lockstep re-sends the first sample: counted once
            for _ in range(copies):
                bag.joint_state('/ground_truth/joint_states', stamp, GT_NAMES,
                                x[0::2][GT_ORDER], x[1::2][GT_ORDER],
                                np.array(truth_effort(k))[GT_ORDER])
        bag.joint_state('/joint_states', stamp, ['joint1', 'joint2', 'joint3'], x[0::2])
        if with_optional and k % 10 == 0:
            bag.estimate(stamp, x + ESTIMATE_OFFSET)
        if with_optional and k < len(SOLVE_TIMES):
            bag.status(stamp, 1, float(SOLVE_TIMES[k]), bool(SOLVE_OK[k]), tick)
            tick += 1
    if with_optional:
        bag.status(ORIGIN_NS + N_TRUTH * DT_NS, 2, 5.0, False, tick)  # a fault tick: not a solve
    bag.close()


def expected_checks(metrics):
    rmse = expected_rmse()
    assert metrics['samples'] == N_TRUTH
    assert metrics['rmse'] == pytest.approx(rmse.tolist(), abs=1e-12)
    assert metrics['rmse_steady'] == pytest.approx(rmse.tolist(), abs=1e-12)  # 10 s window
    assert metrics['estimation_rmse'] == pytest.approx(np.abs(ESTIMATE_OFFSET).tolist(), abs=1e-12)
    assert metrics['settling_time_s'] == [None, 0.0]  # A: 0.03 rad off on theta2; B: in band
    assert metrics['riccati'] == {
        'solves': 200, 'failures': 4,
        'solve_time_us_p50': pytest.approx(float(np.percentile(SOLVE_TIMES, 50)), abs=1e-12),
        'solve_time_us_p99': pytest.approx(float(np.percentile(SOLVE_TIMES, 99)), abs=1e-12)}
    efforts = np.array([truth_effort(k)[:2] for k in range(N_TRUTH)])
    assert metrics['u_peak'] == pytest.approx(np.max(np.abs(efforts), axis=0).tolist(), abs=1e-12)
    assert metrics['u_effort'] == pytest.approx(
        (np.sum(efforts[1:] ** 2, axis=0) * 1e-3).tolist(), rel=1e-12)
    assert metrics['duration_s'] == pytest.approx(3.0, abs=1e-12)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_bag_round_trip_gives_the_known_metrics(tmp_path, storage):
    bag = tmp_path / 'run'
    write_run_bag(bag, storage)
    run = run_data_from_bag(bag)
    assert run.setpoints == [Setpoint(0.0, THETA_A), Setpoint(1.5, THETA_B)]
    assert run.t[0] == 0.0 and run.t[-1] == pytest.approx(3.0, abs=1e-12)
    assert np.all(np.diff(run.t) > 0)
    np.testing.assert_allclose(run.x[SWITCH_K], truth_state(SWITCH_K), atol=1e-15)
    np.testing.assert_array_equal(run.u[7], truth_effort(7)[:2])
    assert len(run.t_est) == (N_TRUTH + 9) // 10 and run.t_est[0] == 0.0
    assert run.torque_limits == (200.0, 300.0)
    expected_checks(compute_metrics(run))


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_analyze_cli_prints_the_same_numbers_as_json(tmp_path, storage, capsys):
    bag = tmp_path / 'run'
    write_run_bag(bag, storage)
    assert analyze.main([str(bag), '--json', '--torque-limits', '20', '30']) == 0
    metrics = json.loads(capsys.readouterr().out)
    expected_checks(metrics)
    # 10 sin(2 pi t) never jumps 4 N*m in 1 ms, the ramp on T2 never 6 N*m
    assert metrics['chatter_fraction'] == 0.0
    # with limits of 0.1 N*m a jump counts above 0.02 N*m: most steps of the sine on T1
    assert analyze.main([str(bag), '--json', '--torque-limits', '0.1', '0.1']) == 0
    efforts = np.array([truth_effort(k)[:2] for k in range(N_TRUTH)])
    expected = np.mean(np.abs(np.diff(efforts[:, 0])) > 0.02)
    assert 0.3 < expected < 0.9
    assert json.loads(capsys.readouterr().out)['chatter_fraction'] == pytest.approx(expected)
    assert analyze.main([str(bag)]) == 0
    table = capsys.readouterr().out
    assert analyze.main([str(bag.parent)]) == 2, 'tmp_path holds no bag/ directory'
    assert 'is not a bag directory' in capsys.readouterr().err
    write_run_bag(tmp_path / 'run_dir' / 'bag', storage)   # brachiation-run's layout
    assert analyze.main([str(tmp_path / 'run_dir'), '--json']) == 0, 'the run directory works'
    expected_checks(json.loads(capsys.readouterr().out))
    for text in ('RMSE steady', 'estimation RMSE', 'segment 1:', 'segment 2:', 'u_peak',
                 'u_effort', '200 solves, 4 failures', 'passive joint at rest', 'chatter'):
        assert text in table, f'{text!r} missing from the table:\n{table}'
    assert f'{expected_rmse()[0]:.3e}' in table


def test_missing_optional_topics_give_none_fields(tmp_path):
    bag = tmp_path / 'run'
    write_run_bag(bag, 'mcap', with_optional=False)
    run = run_data_from_bag(bag)
    assert run.t_est is None and run.x_est is None
    assert run.solve_time_us is None and run.riccati_ok is None
    metrics = compute_metrics(run)
    assert metrics['estimation_rmse'] is None and metrics['riccati'] is None
    assert metrics['rmse'] == pytest.approx(expected_rmse().tolist(), abs=1e-12)
    assert 'no state estimates' in analyze.format_metrics_table(metrics)


@pytest.mark.parametrize('missing', REQUIRED_TOPICS)
def test_missing_required_topic_exits_2_naming_it(tmp_path, missing, capsys):
    bag = tmp_path / 'run'
    write_run_bag(bag, 'sqlite3', with_setpoint=missing != topics.SETPOINT,
                  with_truth=missing != topics.GROUND_TRUTH)
    with pytest.raises(BagError, match=f'/{missing}'):
        run_data_from_bag(bag)
    assert analyze.main([str(bag), '--json']) == 2
    captured = capsys.readouterr()
    assert f'/{missing}' in captured.err and captured.out == ''


def test_unreadable_bag_exits_2(tmp_path, capsys):
    assert analyze.main([str(tmp_path / 'no_such_bag')]) == 2
    assert 'cannot open bag' in capsys.readouterr().err
    (tmp_path / 'broken').mkdir()
    (tmp_path / 'broken' / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    assert analyze.main([str(tmp_path / 'broken')]) == 2
    assert 'brachiation-analyze:' in capsys.readouterr().err


def test_topics_constant_and_read_messages_filtering(tmp_path):
    assert set(REQUIRED_TOPICS) <= set(TOPICS)
    assert {topics.JOINT_STATES, topics.STATE_ESTIMATE, topics.ESTIMATED_JOINT_STATES,
            topics.CONTROLLER_STATUS, topics.EFFORT_COMMANDS, topics.ROBOT_MARKERS} <= set(TOPICS)
    bag = tmp_path / 'run'
    write_run_bag(bag, 'mcap', with_optional=False)
    assert list(read_messages(bag, ['no_such_topic'])) == []
    setpoints = list(read_messages(bag, [topics.SETPOINT]))  # relative name: from the root
    assert [topic for topic, _, _ in setpoints] == ['/' + topics.SETPOINT] * 4
