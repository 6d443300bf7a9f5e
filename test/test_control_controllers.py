"""brachiation_control controllers: configuration, interface, gain law, failure policy."""
import math

import numpy as np
import pytest
import scipy.linalg as sla

from brachiation_control.baselines import LqrController, PdGravityController
from brachiation_control.controller_base import ControlOutput
from brachiation_control.controller_factory import make_controller
from brachiation_control.controller_config import (ControllerConfig, ControllerConfigError,
                                                   ControllerInputError, LinearizeAt)
from brachiation_control.hinf_are_solvers import solve_hinf_are_schur
from brachiation_control.riccati_types import RiccatiStatus, SolveMethod
from brachiation_control.mpc_controller import MpcController
from brachiation_control.hinf_controller import HInfinityController
from brachiation_experiments.analysis import chatter_fraction
from brachiation_control.riccati_solver import RiccatiResult
from brachiation_model import RobotParams, equilibrium_torque, linearize


def _law_config(**fields) -> ControllerConfig:
    """A configuration whose setpoints go straight to the feedback law (``approach_shaping``
    off): these tests pin the law at a fixed setpoint; the shaping is test_control_approach.py's."""
    return ControllerConfig(**{'approach_shaping': False, **fields})

PAPER_1 = [math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5]


def _x(theta, rates=(0.0, 0.0, 0.0)):
    return np.array([theta[0], rates[0], theta[1], rates[1], theta[2], rates[2]])


@pytest.mark.parametrize('field, value', [
    ('q_diag', (1.0, 1.0, 1.0)),
    ('q_diag', (1.0, 1.0, -1.0, 1.0, 1.0, 1.0)),
    ('q_diag', 'abcdef'),
    ('r', 0.0),
    ('r', float('nan')),
    ('rho', -1.0),
    ('rho', True),
    ('use_feedforward', 'yes'),
    ('linearize_at', 'somewhere'),
    ('controller_type', 'ilqr'),
    ('mpc_intervals', 1),
    ('mpc_horizon', 0.0),
    ('pd_kp', (-1.0, 1.0)),
    ('pd_kd', (1.0, float('inf'))),
    ('rho_raise_factor', 1.0),
    ('rho_max_raises', -1),
    ('rho_max_raises', 1.5),
    ('nk_max_iter', 0),
    ('max_angle_error', -0.1),
    ('warm_start', 1),
    ('model', {'m1': 1.0}),
])
def test_bad_config_raises_naming_the_field(field, value):
    with pytest.raises(ControllerConfigError) as info:
        ControllerConfig(**{field: value})
    assert info.value.field.split('[')[0] == field
    assert field in str(info.value)
    assert isinstance(info.value, ValueError)


def test_config_from_mapping_and_replace():
    cfg = ControllerConfig.from_mapping({'r': 0.02, 'linearize_at': 'last_control',
                                         'model': {'m3': 0.6}, 'q_diag': [1, 2, 3, 4, 5, 6]})
    assert cfg.r == 0.02 and cfg.linearize_at is LinearizeAt.LAST_CONTROL
    assert cfg.model.m3 == 0.6 and cfg.q_diag == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert np.array_equal(cfg.Q, np.diag(cfg.q_diag))
    with pytest.raises(ControllerConfigError) as info:
        ControllerConfig.from_mapping({'gain': 1.0})
    assert info.value.field == 'gain'
    with pytest.raises(ControllerConfigError):
        cfg.replace(rho=-2.0)
    assert cfg.replace(rho=50.0).rho == 50.0
    with pytest.raises(AttributeError):
        cfg.r = 1.0     # frozen


def test_at_the_setpoint_the_output_is_the_feedforward():
    ctrl = HInfinityController(_law_config())
    ctrl.set_setpoint(PAPER_1)
    out = ctrl.compute(_x(PAPER_1))
    assert isinstance(out, ControlOutput)
    assert np.allclose(out.u, equilibrium_torque(PAPER_1, RobotParams()), atol=1e-12)
    assert np.allclose(out.e, 0) and out.V == 0.0 and out.riccati_ok
    assert out.K.shape == (2, 6) and out.P_min_eig > 0 and out.residual <= 1e-8
    assert out.message == '' and ctrl.setpoint_is_passive_equilibrium


@pytest.mark.parametrize('mode', ['setpoint_torque', 'last_control'])
def test_gain_is_one_over_r_bt_p_at_the_configured_linearization_point(mode):
    cfg = _law_config(linearize_at=mode, max_angle_error=0.0,
                           integral_gain=(0.0, 0.0))  # the paper's law exactly
    ctrl = HInfinityController(cfg)
    ctrl.set_setpoint(PAPER_1)
    u_eq = equilibrium_torque(PAPER_1, cfg.model)
    x1 = _x(np.add(PAPER_1, 0.02), (0.1, -0.2, 0.3))
    first = ctrl.compute(x1)
    x2 = x1 + 0.01
    second = ctrl.compute(x2)
    u_star = u_eq if mode == 'setpoint_torque' else first.u      # the paper: last applied control
    A, B = linearize(x2, u_star, cfg.model)
    P = solve_hinf_are_schur(A, B, cfg.Q, cfg.r, cfg.rho)
    K = B.T @ P / cfg.r
    assert np.allclose(second.K, K, rtol=1e-8, atol=1e-8 * np.abs(K).max())
    e = x2 - _x(PAPER_1)
    assert np.allclose(second.u_unclipped, u_eq - K @ e, rtol=1e-8, atol=1e-6)
    assert second.V == pytest.approx(0.5 * e @ P @ e, rel=1e-8)


def test_error_limit_scales_only_the_angle_part():
    cfg = _law_config(max_angle_error=0.05)
    ctrl = HInfinityController(cfg)
    ctrl.set_setpoint(PAPER_1)
    x = _x(np.add(PAPER_1, [0.3, -0.4, 0.0]), (0.5, 0.0, -0.5))
    out = ctrl.compute(x)
    e = x - _x(PAPER_1)
    e_fb = e.copy()
    e_fb[[0, 2, 4]] *= 0.05 / np.linalg.norm(e[[0, 2, 4]])
    assert np.allclose(out.u_unclipped, ctrl.u_d - out.K @ e_fb)
    assert np.allclose(out.e, e)      # the reported error is the true one


def test_saturation_is_clipped_and_flagged():
    cfg = _law_config(max_angle_error=0.0,
                           model=RobotParams(torque_limits=(20.0, 30.0)))
    ctrl = HInfinityController(cfg)
    ctrl.set_setpoint(PAPER_1)
    out = ctrl.compute(_x(np.add(PAPER_1, [0.5, -0.5, 0.3])))
    assert out.any_saturated and all(out.saturated)
    assert np.all(np.abs(out.u) <= [20.0, 30.0]) and np.all(np.abs(out.u_unclipped) > [20.0, 30.0])
    assert np.allclose(np.abs(out.u), [20.0, 30.0])


def test_setpoint_off_the_passive_equilibrium_is_flagged_not_rejected():
    ctrl = HInfinityController(_law_config())
    ctrl.set_setpoint([0.5, 0.5, 0.5])
    assert not ctrl.setpoint_is_passive_equilibrium
    assert 'equilibrium of the passive joint' in ctrl.setpoint_warning
    out = ctrl.compute(_x([0.5, 0.5, 0.5]))
    assert 'equilibrium of the passive joint' in out.message
    with pytest.raises(ControllerInputError):
        ctrl.set_setpoint([0.1, 0.2])
    with pytest.raises(ControllerInputError):
        ctrl.set_setpoint([0.1, float('nan'), 0.2])


@pytest.mark.parametrize('cls', [HInfinityController, LqrController, PdGravityController])
def test_bad_tick_inputs_give_zero_torque_without_raising(cls):
    ctrl = cls(_law_config())
    out = ctrl.compute(_x(PAPER_1))
    assert np.array_equal(out.u, [0.0, 0.0]) and 'setpoint' in out.message
    ctrl.set_setpoint(PAPER_1)
    for bad in (np.full(6, np.nan), [1.0, 2.0], 'state', None):
        out = ctrl.compute(bad)
        assert np.array_equal(out.u, [0.0, 0.0]) and not out.riccati_ok and out.message
    assert np.all(np.isfinite(ctrl.compute(_x(PAPER_1)).u))


def _failed(rho):
    nan = math.nan
    return RiccatiResult(None, False, RiccatiStatus.NOT_POSITIVE_DEFINITE, 'injected failure',
                         SolveMethod.SCHUR, 0, True, nan, nan, nan, nan, rho)


def test_riccati_failure_mid_run_keeps_last_good_gain(monkeypatch):
    # no integral action, so that equal gains give equal torques tick after tick
    ctrl = HInfinityController(_law_config(integral_gain=(0.0, 0.0)))
    ctrl.set_setpoint(PAPER_1)
    x = _x(np.add(PAPER_1, 0.01))
    good = ctrl.compute(x)
    assert good.riccati_ok and not good.riccati_reused and good.failures == 0
    monkeypatch.setattr(ctrl.solver, 'solve', lambda A, B, rho=None, **kw: _failed(rho))
    for k in range(1, 4):
        out = ctrl.compute(x)
        assert not out.riccati_ok and out.riccati_reused and out.failures == k
        assert np.array_equal(out.K, good.K) and out.P_min_eig == good.P_min_eig
        assert np.allclose(out.u, good.u) and 'reusing last good gain' in out.message
        assert out.status is RiccatiStatus.NOT_POSITIVE_DEFINITE
    monkeypatch.undo()
    back = ctrl.compute(x)
    assert back.riccati_ok and not back.riccati_reused and back.failures == 3
    ctrl.reset()
    assert ctrl.failures == 0


def test_internal_error_in_the_tick_does_not_raise(monkeypatch):
    ctrl = HInfinityController(_law_config())
    ctrl.set_setpoint(PAPER_1)

    def boom(*args, **kw):
        raise RuntimeError('boom')
    monkeypatch.setattr(ctrl.solver, 'solve', boom)
    out = ctrl.compute(_x(PAPER_1))
    assert np.array_equal(out.u, [0.0, 0.0]) and 'boom' in out.message and out.failures == 1


def test_rho_far_too_small_fails_safely_then_rho_raise_recovers():
    strict = HInfinityController(_law_config(rho=0.01, rho_max_raises=0))
    strict.set_setpoint(PAPER_1)
    out = strict.compute(_x(np.add(PAPER_1, 0.01)))
    assert not out.riccati_ok and out.K is None and np.array_equal(out.u, [0.0, 0.0])
    assert out.failures == 1 and 'no good gain yet' in out.message
    raising = HInfinityController(_law_config(rho=1.0, rho_raise_factor=10.0,
                                                   rho_max_raises=3))
    raising.set_setpoint(PAPER_1)
    out = raising.compute(_x(np.add(PAPER_1, 0.01)))
    assert out.riccati_ok and out.rho in (10.0, 100.0, 1000.0) and 'rho raised' in out.message
    assert out.failures == 0


def test_same_interface_for_all_controller_types():
    kinds = (('hinf', HInfinityController), ('lqr', LqrController), ('pd', PdGravityController),
             ('mpc', MpcController))
    for kind, cls in kinds:
        ctrl = make_controller(_law_config(controller_type=kind))
        assert isinstance(ctrl, cls)
        ctrl.reset()
        ctrl.set_setpoint(PAPER_1)
        out = ctrl.compute(_x(np.add(PAPER_1, 0.01)))
        assert out.u.shape == (2,) and out.K.shape == (2, 6) and np.all(np.isfinite(out.u))
        assert out.riccati_ok and not out.riccati_reused
        # restoring torque: pushing th1 down (positive error) asks for a negative T1 change
        assert out.u[0] < ctrl.u_d[0] or kind == 'pd'


def test_pd_law():
    cfg = _law_config(controller_type='pd', pd_kp=(100.0, 50.0), pd_kd=(10.0, 5.0),
                           max_angle_error=0.0)
    ctrl = make_controller(cfg)
    ctrl.set_setpoint(PAPER_1)
    th = np.add(PAPER_1, [0.01, -0.02, 0.03])
    out = ctrl.compute(_x(th, (0.1, 0.2, 0.3)))
    g = equilibrium_torque(th, cfg.model)     # gravity at the current angles
    assert np.allclose(out.u, g - [100.0 * 0.01 + 10.0 * 0.1, 50.0 * -0.02 + 5.0 * 0.2])


def test_chatter_fraction():
    lim = (200.0, 300.0)
    assert chatter_fraction(np.zeros((10, 2)), lim) == 0.0
    assert chatter_fraction(np.zeros((1, 2)), lim) == 0.0
    u = np.zeros((11, 2))
    u[5, 1] = 61.0                    # > 10 % of 600 -> jumps at ticks 5 and 6
    assert chatter_fraction(u, lim) == pytest.approx(2 / 10)
    u[5, 1] = 59.0
    assert chatter_fraction(u, lim) == 0.0
    alt = np.array([[200.0, 0.0], [-200.0, 0.0]] * 5)
    assert chatter_fraction(alt, lim) == 1.0


def test_angle_errors_are_wrapped_by_default():
    """A link that swung a full turn is on its setpoint again (the model is 2π-periodic)."""
    import math

    import numpy as np

    from brachiation_control.controller_factory import make_controller
    from brachiation_control.controller_config import ControllerConfig

    theta = [math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5]
    x = np.array([theta[0] + 0.01, 0.1, theta[1], 0.0, theta[2] - 0.01, 0.0])
    turned = x.copy()
    turned[4] += 2 * math.pi
    turned[0] -= 2 * math.pi
    outputs = {}
    for wrap in (True, False):
        for name, state in (('x', x), ('turned', turned)):
            ctrl = make_controller(_law_config(wrap_angles=wrap))
            ctrl.set_setpoint(theta)
            outputs[wrap, name] = ctrl.compute(state)
    np.testing.assert_allclose(outputs[True, 'turned'].e, outputs[True, 'x'].e, atol=1e-12)
    np.testing.assert_allclose(outputs[True, 'turned'].u, outputs[True, 'x'].u, atol=1e-9)
    assert abs(outputs[False, 'turned'].e[4] - 2 * math.pi) < 0.02, 'unwrapped: a full turn'


def test_integral_action_integrates_only_near_the_setpoint_and_resets_on_a_new_one():
    cfg = _law_config()
    ctrl = HInfinityController(cfg)
    ctrl.set_setpoint(PAPER_1)
    far = _x(np.add(PAPER_1, 0.2))            # |e_theta| > max_angle_error: no integration
    for _ in range(5):
        ctrl.compute(far)
    assert np.all(ctrl.integral_torque == 0.0)
    near = _x(np.add(PAPER_1, [0.01, -0.01, 0.0]))
    for _ in range(5):
        ctrl.compute(near)
    expected = 5 * np.array(cfg.integral_gain) * np.array([0.01, -0.01]) * cfg.control_period
    np.testing.assert_allclose(ctrl.integral_torque, expected, rtol=1e-12)
    ctrl.set_setpoint(PAPER_1)
    assert np.all(ctrl.integral_torque == 0.0), 'a new setpoint restarts the integral'
    limited = HInfinityController(cfg.replace(integral_limit=(0.01, 0.01)))
    limited.set_setpoint(PAPER_1)
    for _ in range(50):
        limited.compute(near)
    np.testing.assert_allclose(np.abs(limited.integral_torque), 0.01)


def _angle_error_state(theta_d, norm, rates=(0.3, -0.2, 0.1)):
    """A state whose joint-angle error has Euclidean norm ``norm`` (direction fixed)."""
    direction = np.array([3.0, -2.0, 1.0]) / math.sqrt(14.0)
    return _x(np.add(theta_d, norm * direction), rates)


@pytest.mark.parametrize('ratio', [0.5, 1.0, 1.0 + 1e-6, 1.02, 1.5, 4.0])
def test_max_angle_error_scales_the_angle_error_exactly_at_the_limit(ratio):
    """Inside the limit the gain sees e itself; outside, the angle part of e scaled to norm
    max_angle_error (direction kept), rate errors untouched. The ratios just above 1 pin the
    threshold itself (a limit applied 5 % late fails at 1.02)."""
    e_max = 0.05
    cfg = _law_config(max_angle_error=e_max, integral_gain=(0.0, 0.0),
                           model=RobotParams(torque_limits=(1e6, 1e6)))
    ctrl = HInfinityController(cfg)
    ctrl.set_setpoint(PAPER_1)
    out = ctrl.compute(_angle_error_state(PAPER_1, ratio * e_max))
    e = out.e
    norm = math.sqrt(e[0] ** 2 + e[2] ** 2 + e[4] ** 2)
    assert norm == pytest.approx(ratio * e_max, rel=1e-9)
    fed = e.copy()
    if norm > e_max:
        fed[0::2] *= e_max / norm
        assert math.sqrt(np.sum(fed[0::2] ** 2)) == pytest.approx(e_max, rel=1e-12)
    expected = ctrl.u_d - out.K @ fed
    np.testing.assert_allclose(out.u_unclipped, expected, rtol=1e-12, atol=1e-9)
    if ratio >= 1.5:   # and it really is different from the unscaled law
        assert np.max(np.abs(out.u_unclipped - (ctrl.u_d - out.K @ e))) > 1.0


@pytest.mark.parametrize('limits, saturating', [((200.0, 300.0), ()), ((200.0, 5.0), (1,)),
                                                ((20.0, 300.0), (0,)), ((20.0, 5.0), (0, 1))])
def test_integral_is_frozen_while_any_torque_saturates(limits, saturating):
    """Anti-windup: K_I z does not move on a tick where either joint's torque was clipped."""
    ctrl = HInfinityController(_law_config(model=RobotParams(torque_limits=limits)))
    ctrl.set_setpoint(PAPER_1)
    near = _x(np.add(PAPER_1, [0.01, -0.01, 0.0]))      # inside max_angle_error
    for _ in range(5):
        out = ctrl.compute(near)
        assert tuple(np.flatnonzero(out.saturated)) == saturating
        assert np.all(np.abs(out.u) <= limits)
    if saturating:
        assert np.all(ctrl.integral_torque == 0.0), 'integrated while saturated'
    else:
        assert np.all(ctrl.integral_torque != 0.0), 'the unsaturated control case integrates'


def test_rho_raise_does_not_persist_to_the_next_tick(monkeypatch):
    """A tick that needed a raised rho reports it; the next tick starts from the configured rho
    again (and, when that one is feasible, uses it)."""
    cfg = _law_config(rho_raise_factor=2.0, rho_max_raises=3)
    ctrl = HInfinityController(cfg)
    ctrl.set_setpoint(PAPER_1)
    solve = ctrl.solver.solve
    calls = []
    fail_configured_rho = [True]

    def recording_solve(A, B, rho=None, **kw):
        calls.append(rho)
        if fail_configured_rho[0] and rho == cfg.rho:
            return _failed(rho)
        return solve(A, B, rho=rho, **kw)

    monkeypatch.setattr(ctrl.solver, 'solve', recording_solve)
    state = _x(np.add(PAPER_1, 0.01))
    raised = ctrl.compute(state)
    assert calls == [cfg.rho, 2.0 * cfg.rho]
    assert raised.riccati_ok and raised.rho == 2.0 * cfg.rho and 'rho raised' in raised.message
    fail_configured_rho[0] = False
    calls.clear()
    nxt = ctrl.compute(state)
    assert calls == [cfg.rho], 'the next tick must start from the configured rho'
    assert nxt.riccati_ok and nxt.rho == cfg.rho and 'rho raised' not in nxt.message


@pytest.mark.parametrize('a', [5.0, 3.0])
def test_lqr_gain_is_scipys_continuous_are_gain(a):
    """The LQR baseline at a setpoint: K = R^-1 B^T P with R = r I and P from
    scipy.linalg.solve_continuous_are(A, B, Q, R) at the setpoint linearization; the Riccati
    equation A^T P + P A + Q - P B R^-1 B^T P = 0 holds and A - B K is Hurwitz."""
    cfg = _law_config(controller_type='lqr')
    theta = [math.pi / a, 2 * math.pi / a, math.pi / 2 - math.pi / a]
    ctrl = make_controller(cfg)
    ctrl.set_setpoint(theta)
    out = ctrl.compute(_x(np.add(theta, 0.01)))
    A, B = linearize(_x(theta), equilibrium_torque(theta, cfg.model), cfg.model)
    R = cfg.r * np.eye(2)
    P = sla.solve_continuous_are(A, B, cfg.Q, R)
    residual = A.T @ P + P @ A + cfg.Q - P @ B @ np.linalg.solve(R, B.T) @ P
    assert np.max(np.abs(residual)) <= 1e-8 * np.max(np.abs(P @ A))
    K = np.linalg.solve(R, B.T @ P)
    np.testing.assert_allclose(out.K, K, rtol=1e-10, atol=1e-10 * np.max(np.abs(K)))
    assert np.max(np.linalg.eigvals(A - B @ out.K).real) < 0
    assert out.P_min_eig == pytest.approx(np.linalg.eigvalsh(P)[0], rel=1e-9)
