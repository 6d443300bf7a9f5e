"""The default controller in closed loop (the offline loop: the nodes' cores, noise-free).

Each case is a scenario run through :func:`brachiation_experiments.offline_loop.run_offline`, the
loop that equals the DDS lockstep graph tick for tick (test_offline_loop.py); the metrics are the
ones the bag analysis computes.
"""
import math

import numpy as np
import pytest

from brachiation_experiments.analysis import compute_metrics, settling_time
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import validate_scenario
from brachiation_model import paper

HANGING = ['pi/2', 0.0, 0.0, 0.0, 0.0, 0.0]


def _run(setpoints, duration, initial_state=None, **extra):
    raw = {'name': 'closed_loop_case', 'duration': duration, 'setpoints': setpoints, **extra}
    if initial_state is not None:
        raw['initial_state'] = initial_state
    result = run_offline(validate_scenario(raw))
    return result, compute_metrics(result.run, steady_window=2.0)


def _setpoints(schedule):
    return [{'t': s.t, 'theta': list(s.theta)} for s in schedule]


def test_paper_schedules():
    assert set(paper.PAPER_SCHEDULE_A) == set(range(1, 9))
    for k in range(1, 9):
        for setpoint in paper.paper_schedule(k):
            assert setpoint.theta[0] + setpoint.theta[2] == pytest.approx(math.pi / 2)
    s5 = paper.paper_schedule(5)
    assert [s.t for s in s5] == [0.0, 20.0]
    assert np.allclose(s5[1].theta, paper.paper_setpoint(5.0))
    # the step takes effect at t = T/2 itself, as the controller node applies stamped setpoints
    assert paper.active_setpoint(s5, 19.999) == 0 and paper.active_setpoint(s5, 20.0) == 1
    with pytest.raises(ValueError):
        paper.paper_schedule(9)


def test_settling_time_edges():
    t = np.arange(10) * 0.5
    err = np.zeros((10, 3))
    err[:4, 1] = 0.5
    assert settling_time(t, err, 0.0, 4.5, 0.01) == 2.0
    assert settling_time(t, np.zeros((10, 3)), 0.0, 4.5, 0.01) == 0.0
    err[-1, 0] = 1.0
    assert settling_time(t, err, 0.0, 4.5, 0.01) is None, 'outside the band at the end: never'


@pytest.mark.slow
def test_from_hanging_at_rest_to_setpoint_1_within_10_s():
    result, m = _run(_setpoints(paper.paper_schedule(1)), 12.0, HANGING)
    assert m['settling_time_s'][0] <= 10.0, m
    assert max(m['rmse_steady'][0::2]) < 1e-5, m
    x_end = result.run.x[-1]
    assert abs(x_end[0] + x_end[4] - math.pi / 2) < 1e-5 and abs(x_end[5]) < 1e-4
    assert np.max(np.abs(x_end[[1, 3, 5]])) < 1e-4, 'holding it, at rest'
    assert m['riccati']['failures'] == 0
    assert np.all(np.abs(result.run.u) <= np.array([200.0, 300.0]))
    assert m['chatter_fraction'] < 0.01


@pytest.mark.slow
def test_feedforward_removes_the_steady_state_offset():
    """The paper's law (no integral action): without u_d gravity leaves an offset ~ G/K."""
    theta = paper.SETPOINT_1
    x0 = [theta[0] + 0.1, 0.0, theta[1] + 0.1, 0.0, theta[2] + 0.1, 0.0]
    offsets = {}
    for feedforward in (True, False):
        result, _ = _run(_setpoints(paper.paper_schedule(1)), 10.0, x0, controller={
            'use_feedforward': feedforward, 'integral_gain': [0.0, 0.0]})
        error = result.run.x[:, 0::2] - np.array(theta)
        offsets[feedforward] = np.abs(error[-1]).max()
        assert np.abs(error[-1] - error[-1000]).max() < 1e-5, 'not yet steady'
    assert offsets[True] < 1e-5             # only the slow passive-link decay is left
    assert offsets[False] > 1e-3            # gravity not compensated -> offset ~ G/K


@pytest.mark.slow
def test_paper_schedule_8_step_settles_within_5_s():
    schedule = paper.paper_schedule(8, duration=16.0)        # a = 3 -> 5 at t = 8 s
    theta = schedule[0].theta
    x0 = [theta[0] + 0.1, 0.0, theta[1] + 0.1, 0.0, theta[2] + 0.1, 0.0]
    result, m = _run(_setpoints(schedule), 16.0, x0)
    assert all(s is not None and s <= 5.0 for s in m['settling_time_s']), m['settling_time_s']
    assert max(m['rmse_steady'][0::2]) < 1e-3
    x_end = result.run.x[-1]
    assert abs(x_end[0] + x_end[4] - math.pi / 2) < 1e-3
    assert m['chatter_fraction'] < 0.01 and m['riccati']['failures'] == 0
    assert max(m['u_peak'][0] / 200.0, m['u_peak'][1] / 300.0) <= 1.0


def test_robust_500hz_heavier_plant_settles_within_8_s():
    """Untuned case: +30 % mass plant, nominal controller model, 500 Hz, from hanging at rest."""
    _, m = _run([{'t': 0.0, 'theta': [0.6, -0.6, 'pi/2 - 0.6']}], 10.0, HANGING,
                control_period=0.002, sim_substeps=2, plant={'mass_scale': [1.3, 1.3, 1.3]})
    assert m['settling_time_s'][0] <= 8.0, m
    assert max(m['rmse_steady'][0::2]) < 0.01
    assert m['chatter_fraction'] < 0.01 and m['riccati']['failures'] == 0


@pytest.mark.slow
def test_integral_action_removes_the_offset_of_a_heavier_plant():
    """+30 % mass in the plant only: without integral action the nominal u_d leaves an offset
    ΔG/K of a few mrad; the integral action (the default) drives it below 1e-4 rad."""
    theta = (0.519, 0.359, math.pi / 2 - 0.519)
    x0 = [theta[0] + 0.05, 0.0, theta[1] + 0.05, 0.0, theta[2], 0.0]
    steady = {}
    for name, gain in (('off', [0.0, 0.0]), ('default', [1500.0, 750.0])):
        _, m = _run([{'t': 0.0, 'theta': list(theta)}], 10.0, x0,
                    plant={'mass_scale': [1.3, 1.3, 1.3]}, controller={'integral_gain': gain})
        steady[name] = max(m['rmse_steady'][0::2])
    assert steady['off'] > 2e-3, steady
    assert steady['default'] < 1e-4, steady
