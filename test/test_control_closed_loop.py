"""Closed loop (true state, RK4 plant) with the default H-infinity controller, and the metrics."""
import math

import numpy as np
import pytest

from brachiation_control.closed_loop import (
    PAPER_SCHEDULE_A, SetpointSchedule, paper_schedule, paper_setpoint, segment_metrics,
    settling_time, simulate)
from brachiation_control.controller_base import make_controller
from brachiation_control.controller_config import ControllerConfig
from brachiation_control.hinf_controller import HInfinityController
from brachiation_model import RobotParams

NOMINAL = RobotParams()
HANGING = np.array([math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])


def _offset_start(theta, delta=0.1):
    th = np.asarray(theta) + delta
    return np.array([th[0], 0.0, th[1], 0.0, th[2], 0.0])


def test_paper_schedules():
    assert set(PAPER_SCHEDULE_A) == set(range(1, 9))
    for k in range(1, 9):
        sch = paper_schedule(k, T=40.0)
        for th in sch.thetas:
            assert th[0] + th[2] == pytest.approx(math.pi / 2)      # passive equilibria
    s5 = paper_schedule(5, T=40.0)
    assert s5.times == (0.0, 20.0)
    assert np.allclose(s5.thetas[1], paper_setpoint(5.0))
    assert s5.segment_index(20.0) == 0 and s5.segment_index(20.001) == 1   # "t > T/2"
    with pytest.raises(ValueError):
        paper_schedule(9)
    with pytest.raises(ValueError):
        SetpointSchedule((1.0,), ((0.0, 0.0, 0.0),))


def test_settling_time():
    t = np.arange(10) * 0.5
    err = np.zeros((10, 3))
    err[:4, 1] = 0.5
    assert settling_time(t, err, 0.01) == 2.0
    assert settling_time(t, np.zeros((10, 3)), 0.01) == 0.0
    err[-1, 0] = 1.0
    assert settling_time(t, err, 0.01) == math.inf


def test_from_hanging_at_rest_to_setpoint_1_within_10_s():
    ctrl = HInfinityController(ControllerConfig())
    res = simulate(ctrl, NOMINAL, HANGING, paper_schedule(1), duration=12.0)
    (m,) = segment_metrics(res, window=2.0)
    assert m.settling_time <= 10.0, m
    assert m.steady_rmse_max < 1e-5, m
    assert m.passive_error_end < 1e-5 and m.passive_rate_end < 1e-4   # unactuated joint converged
    assert np.max(np.abs(res.x_end[[1, 3, 5]])) < 1e-4                 # holding it, at rest
    assert res.failures == 0 and res.riccati_ok.all()
    assert np.all(np.abs(res.u) <= np.array([200.0, 300.0]))
    assert res.chatter() < 0.01


def test_feedforward_removes_the_steady_state_offset():
    """The paper's law (no integral action): without u_d gravity leaves an offset ~ G/K."""
    sch = paper_schedule(1)
    x0 = _offset_start(sch.thetas[0])
    offsets = {}
    for ff in (True, False):
        ctrl = HInfinityController(ControllerConfig(use_feedforward=ff, integral_gain=(0.0, 0.0)))
        res = simulate(ctrl, NOMINAL, x0, sch, duration=10.0)
        offsets[ff] = np.abs(res.angle_error[-1]).max()
        drift = np.abs(res.angle_error[-1] - res.angle_error[-1000]).max()   # over the last 1 s
        assert drift < 1e-5, 'not yet steady'
    assert offsets[True] < 1e-5             # only the slow passive-link decay is left
    assert offsets[False] > 1e-3           # gravity not compensated -> offset ~ G/K


def test_paper_schedule_8_step_settles_within_5_s():
    sch = paper_schedule(8, T=16.0)        # a = 3 -> 5 at t = 8 s
    ctrl = make_controller(ControllerConfig())
    res = simulate(ctrl, NOMINAL, _offset_start(sch.thetas[0]), sch, duration=16.0)
    m0, m1 = segment_metrics(res, window=2.0)
    assert m0.settling_time <= 5.0 and m1.settling_time <= 5.0, (m0, m1)
    assert m1.steady_rmse_max < 1e-3 and m1.passive_error_end < 1e-3
    assert res.chatter() < 0.01 and res.failures == 0
    assert max(m1.max_abs_u[0] / 200.0, m1.max_abs_u[1] / 300.0) <= 1.0


def test_robust_500hz_heavier_plant_settles_within_8_s():
    """Untuned case: +30 % mass plant, nominal controller model, 500 Hz, from hanging at rest."""
    plant = NOMINAL.scaled(mass_scale=(1.3, 1.3, 1.3))
    sp = (0.6, -0.6, math.pi / 2 - 0.6)
    ctrl = HInfinityController(ControllerConfig())
    res = simulate(ctrl, plant, HANGING, SetpointSchedule.constant(sp), duration=10.0,
                   dt=2e-3, substeps=2)
    (m,) = segment_metrics(res, window=2.0)
    assert m.settling_time <= 8.0, m
    assert 1e-4 < m.steady_rmse_max < 0.01     # mass error -> small offset, inside the band
    assert res.chatter() < 0.01 and res.failures == 0


def test_integral_action_removes_the_offset_of_a_heavier_plant():
    """+30 % mass in the plant only: without integral action the nominal u_d leaves an offset
    ΔG/K of a few mrad; the integral action (the default) drives it below 1e-4 rad."""
    import math

    import numpy as np

    from brachiation_control.closed_loop import SetpointSchedule, segment_metrics, simulate
    from brachiation_control.controller_config import ControllerConfig
    from brachiation_control.hinf_controller import HInfinityController
    from brachiation_model import RobotParams

    plant = RobotParams().scaled(mass_scale=(1.3, 1.3, 1.3))
    theta = (0.519, 0.359, math.pi / 2 - 0.519)
    x0 = [theta[0] + 0.05, 0.0, theta[1] + 0.05, 0.0, theta[2], 0.0]
    steady = {}
    for name, gain in (('off', (0.0, 0.0)), ('default', ControllerConfig().integral_gain)):
        ctrl = HInfinityController(ControllerConfig(integral_gain=gain))
        result = simulate(ctrl, plant, x0, SetpointSchedule((0.0,), (theta,)), 10.0)
        steady[name] = segment_metrics(result, window=2.0)[0].steady_rmse_max
    assert steady['off'] > 2e-3, steady
    assert steady['default'] < 1e-4, steady
