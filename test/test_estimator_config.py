"""FilterConfig validation and the filter class's safety behaviour (no ROS needed)."""

import math
import subprocess
import sys

import numpy as np
import pytest

from brachiation_model import paper, RobotParams, equilibrium_torque, rk4_step
from brachiation_estimator import (
    FilterConfig, FilterConfigError, FilterHealth, FilterInputError, HInfinityKalmanFilter)

SETPOINT_1 = np.array(paper.SETPOINT_1)
DT = 1e-3  # s


# --------------------------------------------------------------------------- config
def test_defaults_are_valid_and_full_shape():
    cfg = FilterConfig()
    assert cfg.W.shape == cfg.Q.shape == cfg.P0.shape == (6, 6)
    assert cfg.R.shape == (3, 3) and cfg.x0.shape == (6,)
    assert cfg.theta >= 0.0 and cfg.measured_indices == (0, 2, 4)
    assert isinstance(cfg.params, RobotParams)
    np.testing.assert_array_equal(cfg.C, np.eye(6)[[0, 2, 4]])
    # the default is the paper's H-infinity filter on 6 states (FilterConfig.paper() names it)
    for paper in (cfg, FilterConfig.paper()):
        np.testing.assert_array_equal(np.diag(paper.Q), [1e-8, 1.0] * 3)
        np.testing.assert_array_equal(np.diag(paper.R), [1e-6] * 3)
        assert paper.theta == 10.0 and paper.parameter_states == paper.disturbance_states == 0
    # the filter for noise and a wrong model (docs/estimator.md, "A model that is wrong")
    mismatch = FilterConfig.mismatch()
    np.testing.assert_array_equal(np.diag(mismatch.Q), [1e-8, 1e-2] * 3)
    np.testing.assert_array_equal(np.diag(mismatch.R), [1e-5] * 3)
    assert mismatch.theta == 0.0 and mismatch.parameter_states == 6
    with pytest.raises(ValueError):
        cfg.Q[0, 0] = 1.0                       # stored read-only
    with pytest.raises(AttributeError):
        cfg.theta = 2.0                         # frozen


def test_scalar_diagonal_and_full_forms_are_equivalent():
    full = np.diag([1e-6, 2e-6, 3e-6])
    a = FilterConfig(R=[1e-6, 2e-6, 3e-6])
    b = FilterConfig(R=full)
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(FilterConfig(W=2.0).W, 2.0 * np.eye(6))


@pytest.mark.parametrize('field, value', [
    ('theta', -1.0),
    ('theta', math.nan),
    ('theta', 'big'),
    ('theta', True),
    ('W', -np.eye(6)),                           # not PSD
    ('W', np.ones(5)),                           # wrong length
    ('Q', np.diag([1.0, -1e-3, 1, 1, 1, 1])),    # not PSD
    ('Q', np.triu(np.ones((6, 6)))),             # not symmetric
    ('R', np.zeros(3)),                          # PSD but not PD
    ('R', np.eye(2)),                            # wrong shape
    ('R', [1e-6, np.inf, 1e-6]),                 # not finite
    ('P0', np.diag([1, 1, 1, 1, 1, 0.0])),       # singular
    ('P0', np.ones((6, 6, 1))),                  # wrong rank
    ('x0', np.zeros(5)),
    ('x0', [0, 0, 0, 0, 0, math.nan]),
    ('params', {'m1': 1.0}),
    ('measured_indices', (0, 2, 6)),
    ('measured_indices', (0, 0)),
    ('measured_indices', (0.0, 2.0)),
    ('phi_method', 'euler'),
    ('substeps', 0),
    ('existence_margin', 1.0),
    ('existence_margin', -0.1),
])
def test_bad_config_raises_naming_the_field(field, value):
    with pytest.raises(FilterConfigError) as excinfo:
        FilterConfig(**{field: value})
    assert excinfo.value.field == field
    assert str(excinfo.value).startswith(field)
    assert isinstance(excinfo.value, ValueError)


def test_from_mapping_and_replace():
    cfg = FilterConfig.from_mapping({'theta': 0.0, 'R': [1e-4] * 3, 'params': {'m3': 0.6}})
    assert cfg.theta == 0.0 and cfg.params.m3 == 0.6
    assert cfg.replace(theta=3.0).theta == 3.0
    with pytest.raises(FilterConfigError) as excinfo:
        FilterConfig.from_mapping({'thetta': 1.0})
    assert excinfo.value.field == 'thetta'
    with pytest.raises(FilterConfigError) as excinfo:
        FilterConfig.from_mapping({'params': {'m1': -1.0}})
    assert excinfo.value.field == 'params'
    with pytest.raises(FilterConfigError):
        cfg.replace(Rr=1.0)


def test_filter_setters_validate():
    filt = HInfinityKalmanFilter(FilterConfig.paper())
    filt.R = [4e-6] * 3
    np.testing.assert_allclose(filt._R_inv, np.eye(3) / 4e-6)
    with pytest.raises(FilterConfigError) as excinfo:
        filt.theta = -2.0
    assert excinfo.value.field == 'theta'
    with pytest.raises(FilterConfigError):
        filt.R = np.zeros((3, 3))
    with pytest.raises(FilterConfigError):
        filt.Q = -np.eye(6)


# --------------------------------------------------------------------------- class behaviour
def _running_filter(**kwargs):
    params = RobotParams()
    filt = HInfinityKalmanFilter(FilterConfig.paper(**kwargs))
    x = np.zeros(6)
    x[[0, 2, 4]] = SETPOINT_1 + 0.1
    filt.reset(x)
    return filt, x, equilibrium_torque(SETPOINT_1, params), params


@pytest.mark.parametrize('bad', [None, [np.nan, np.nan, np.nan], [0.7, np.nan, 0.9]])
def test_missing_measurement_keeps_predicting(bad):
    filt, x, u, params = _running_filter()
    for _ in range(20):
        filt.update(x[[0, 2, 4]])
        filt.predict(u, DT)
        x = rk4_step(x, u, DT, params)
    x_prior, P_prior = filt.x.copy(), filt.P.copy()
    assert filt.update(bad) == FilterHealth.NO_MEASUREMENT
    assert filt.health == FilterHealth.NO_MEASUREMENT and filt.n_missing == 1
    np.testing.assert_array_equal(filt.x, x_prior)
    np.testing.assert_array_equal(filt.P, P_prior)
    # prediction continues: the covariance grows, the state follows the model
    assert filt.predict(u, DT) == FilterHealth.OK
    assert np.trace(filt.P) > np.trace(P_prior)
    np.testing.assert_allclose(filt.x, rk4_step(x_prior, u, DT, params), rtol=0, atol=1e-15)
    # 50 ms of dropped samples, then measurements return and the estimate is still good
    x = rk4_step(x, u, DT, params)
    for _ in range(50):
        assert filt.update(bad) == FilterHealth.NO_MEASUREMENT
        filt.predict(u, DT)
        x = rk4_step(x, u, DT, params)
    assert np.abs(filt.x - x).max() < 1e-6
    assert filt.update(x[[0, 2, 4]]) == FilterHealth.OK


def test_huge_theta_falls_back_every_step_and_stays_finite():
    filt, x, u, params = _running_filter(theta=1e9)
    ref, _, _, _ = _running_filter(theta=0.0)
    for _ in range(100):
        assert filt.update(x[[0, 2, 4]]) == FilterHealth.THETA_FALLBACK
        assert filt.last_info.theta_used == 0.0
        ref.update(x[[0, 2, 4]])
        filt.predict(u, DT)
        ref.predict(u, DT)
        x = rk4_step(x, u, DT, params)
    assert filt.n_theta_fallbacks == 100 and filt.n_resets == 0
    np.testing.assert_array_equal(filt.x, ref.x)      # the fallback is exactly a Kalman step
    np.testing.assert_array_equal(filt.P, ref.P)


def test_non_finite_state_resets_and_reports():
    filt, x, u, _ = _running_filter()
    filt.update(x[[0, 2, 4]])
    filt.x = np.full(6, np.nan)                       # e.g. a corrupted estimate
    assert filt.predict(u, DT) == FilterHealth.DIVERGED
    np.testing.assert_array_equal(filt.x, filt.config.x0)
    np.testing.assert_array_equal(filt.P, filt.config.P0)
    assert filt.n_resets == 1
    filt.P = np.full((6, 6), np.nan)
    assert filt.update(x[[0, 2, 4]]) == FilterHealth.DIVERGED
    assert filt.n_resets == 2 and np.isfinite(filt.P).all()
    # a runaway estimate the model cannot evaluate is a divergence, not an exception
    filt.x = np.array([1e308, 1e308, 0, 0, 0, 0])
    assert filt.predict(u, DT) == FilterHealth.DIVERGED
    assert filt.n_resets == 3


def test_step_returns_posterior_and_worst_health():
    filt, x, u, _ = _running_filter()
    x_post = filt.step(x[[0, 2, 4]], u, DT)
    assert filt.health == FilterHealth.OK
    np.testing.assert_allclose(x_post[[0, 2, 4]], x[[0, 2, 4]], atol=1e-5)
    filt.step(None, u, DT)
    assert filt.health == FilterHealth.NO_MEASUREMENT


@pytest.mark.parametrize('u, dt', [([1.0], DT), ([np.nan, 0.0], DT), ([0.0, 0.0], 0.0),
                                   ([0.0, 0.0], math.inf), ([0.0, 0.0], -1e-3)])
def test_predict_rejects_bad_arguments(u, dt):
    filt = HInfinityKalmanFilter(FilterConfig.paper())
    with pytest.raises(FilterInputError):
        filt.predict(u, dt)


def test_update_rejects_wrong_shape():
    with pytest.raises(FilterInputError):
        HInfinityKalmanFilter().update([0.1, 0.2])


def test_core_imports_without_ros():
    code = ('import sys; sys.modules["rclpy"] = None; '
            'import brachiation_estimator.hinf_filter, brachiation_estimator.filter_config, '
            'brachiation_experiments.estimation_study, brachiation_estimator.estimator; '
            'assert not any(m.startswith("rclpy") and sys.modules[m] for m in sys.modules)')
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)
