"""The estimator's disturbance-torque state (a disturbance observer inside the H-infinity filter):
the augmented model's Jacobian, that it is off by default, that it takes up a torque the model
does not know (on an actuated and on the passive joint), and its resets and hand-over."""
import math

import numpy as np

from brachiation_estimator import (EstimatorConfig, FilterConfig, HInfinityKalmanFilter,
                                   StateEstimator)
from brachiation_estimator.disturbance_model import augmented_prediction
from brachiation_estimator.estimator import StepEvent
from brachiation_model import (JOINT_NAMES, RobotParams, equilibrium_torque, gravity, linearize,
                               mass_matrix, rk4_step, x_dot)
from brachiation_model.hybrid import handover_state

NOMINAL = RobotParams()
SETPOINT_1 = np.array([math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5])
U_HOLD = equilibrium_torque(SETPOINT_1, NOMINAL)
DT = 1e-3   # s
LOW_Q = dict(Q=(1e-8, 1e-2) * 3, R=(1e-3,) * 3, theta=0.0, parameter_Q=0.0)
WITH_D = dict(LOW_Q, disturbance_Q=(10.0,) * 3)


def _augmented_rhs(xa, u):
    """``[x_dot(x, u + d_12) + (0, M^-1 e3 d3); 0]``: the augmented model written independently
    of :func:`augmented_prediction` (the model's own x_dot plus the passive joint's column)."""
    x, d = xa[:6], xa[6:]
    rhs = np.zeros(9)
    rhs[:6] = x_dot(x, u + d[:2], NOMINAL)
    rhs[1:6:2] += np.linalg.solve(mass_matrix(x[0::2], NOMINAL), [0.0, 0.0, d[2]])
    return rhs


def test_augmented_jacobian_is_the_derivative_of_the_augmented_model():
    xa = np.array([0.7, 0.3, 1.1, -0.4, 0.6, 0.2, 3.0, -2.0, 4.0])
    u = np.array([-8.0, 2.5])
    _, A = augmented_prediction(xa, u, DT, NOMINAL, 1, 3, 0)
    h = 1e-6
    numeric = np.column_stack([(_augmented_rhs(xa + h * e, u) - _augmented_rhs(xa - h * e, u))
                               / (2 * h) for e in np.eye(9)])
    np.testing.assert_allclose(A, numeric, atol=1e-6)


def test_augmented_prediction_integrates_the_disturbed_model_and_holds_d():
    xa = np.array([0.7, 0.3, 1.1, -0.4, 0.6, 0.2, 3.0, -2.0, 4.0])
    u = np.array([-8.0, 2.5])
    x_pred, _ = augmented_prediction(xa, u, DT, NOMINAL, 1, 3, 0)
    # RK4 of the independent right-hand side, d constant
    k1 = _augmented_rhs(xa, u)
    k2 = _augmented_rhs(xa + 0.5 * DT * k1, u)
    k3 = _augmented_rhs(xa + 0.5 * DT * k2, u)
    k4 = _augmented_rhs(xa + DT * k3, u)
    np.testing.assert_allclose(x_pred, xa + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4), atol=1e-14)
    np.testing.assert_array_equal(x_pred[6:], xa[6:])


def test_a_zero_passive_torque_is_the_model_bitwise():
    x = np.array([0.7, 0.3, 1.1, -0.4, 0.6, 0.2])
    u = np.array([-8.0, 2.5])
    np.testing.assert_array_equal(rk4_step(x, u, DT, NOMINAL, 2, 0.0),
                                  rk4_step(x, u, DT, NOMINAL, 2))
    for a, b in zip(linearize(x, u, NOMINAL, 0.0), linearize(x, u, NOMINAL)):
        np.testing.assert_array_equal(a, b)


def test_disturbance_and_parameter_states_are_off_by_default():
    assert FilterConfig().disturbance_states == 0 and FilterConfig().parameter_states == 0
    flt = HInfinityKalmanFilter()
    assert flt.x.shape == (6,) and flt.P.shape == (6, 6) and flt.n_disturbances == 0
    np.testing.assert_array_equal(flt.disturbance, 0.0)
    np.testing.assert_array_equal(flt.parameter_errors, 0.0)
    flt = HInfinityKalmanFilter(FilterConfig.mismatch())
    assert flt.x.shape == (12,) and flt.n_parameters == 6 and flt.n_disturbances == 0


def _held(config, y, told, seconds=6.0):
    """A robot at rest at the angles ``y`` while the estimator is told the torque ``told``."""
    estimator = StateEstimator(config)
    steps = [estimator.advance(k * DT, y, told) for k in range(int(seconds / DT))]
    return estimator, steps[-1]


def test_disturbance_state_takes_up_an_unmodelled_actuator_torque():
    """Told 5 N m more on joint 1 than holds the robot: the low-Q filter alone is biased by
    more than 1e-2 rad; with d it estimates d1 = -5 N m and the pose and rest exactly."""
    told = U_HOLD + np.array([5.0, 0.0])
    _, biased = _held(EstimatorConfig(filter=FilterConfig(**LOW_Q)), SETPOINT_1, told)
    bias = np.abs(biased.x[0::2] - SETPOINT_1).max()
    assert bias > 1e-2, f'the low-Q filter should be biased by 5 N m, got {bias:.3g} rad'
    estimator, step = _held(EstimatorConfig(filter=FilterConfig(**WITH_D)), SETPOINT_1, told)
    assert step.x.shape == (6,) and step.P.shape == (6, 6)
    np.testing.assert_allclose(step.x[0::2], SETPOINT_1, atol=1e-3 * bias)
    np.testing.assert_allclose(step.x[1::2], 0.0, atol=1e-4)
    np.testing.assert_allclose(estimator.filter.disturbance, [-5.0, 0.0, 0.0], atol=1e-2)


def test_disturbance_state_takes_up_a_passive_joint_torque():
    """At rest 0.2 rad off the passive equilibrium (a link heavier than the model, say): only a
    torque on the passive joint explains it; the filter finds d = G(theta) - S u."""
    y = SETPOINT_1 + np.array([0.0, 0.0, 0.2])
    told = equilibrium_torque(y, NOMINAL)            # what the actuated joints hold
    expected = gravity(y, NOMINAL) - np.array([told[0], told[1], 0.0])
    assert abs(expected[2]) > 0.1
    estimator, step = _held(EstimatorConfig(filter=FilterConfig(**WITH_D)), y, told)
    np.testing.assert_allclose(estimator.filter.disturbance, expected, atol=1e-2)
    np.testing.assert_allclose(step.x[0::2], y, atol=1e-5)
    np.testing.assert_allclose(step.x[1::2], 0.0, atol=1e-4)


def test_disturbance_restarts_at_zero_with_the_filter_and_on_a_hand_over():
    told = U_HOLD + np.array([5.0, 0.0])
    estimator, _ = _held(EstimatorConfig(filter=FilterConfig(**WITH_D)), SETPOINT_1, told, 0.5)
    assert np.abs(estimator.filter.disturbance).max() > 0.1
    state = estimator.filter.state.copy()
    estimator.hand_over('B')
    np.testing.assert_allclose(estimator.filter.state, handover_state(state), atol=1e-15)
    np.testing.assert_array_equal(estimator.filter.disturbance, 0.0)
    np.testing.assert_array_equal(estimator.filter.P[6:, 6:], np.diag([1e2] * 3))
    step = estimator.advance(10.0, SETPOINT_1, told)         # a gap > max_gap: restart
    assert step.event is StepEvent.RESTARTED
    np.testing.assert_array_equal(estimator.filter.disturbance, 0.0)


def test_parameter_jacobian_is_the_derivative_of_the_model_in_the_masses_and_inertias():
    """G_p of the augmented Jacobian against central differences of x_dot with the masses and
    inertias really changed (a RobotParams per perturbation: independent of the coefficient
    basis)."""
    import dataclasses
    xa = np.concatenate(([0.7, 0.3, 1.1, -0.4, 0.6, 0.2], [3.0, -2.0, 4.0],
                         [0.1, -0.2, 0.3, 0.4, -0.1, 0.2]))
    u = np.array([-8.0, 2.5])
    _, A = augmented_prediction(xa, u, DT, NOMINAL, 1, 3, 6)
    names = ('m1', 'm2', 'm3', 'I1', 'I2', 'I3')

    def rhs(p):
        params = dataclasses.replace(NOMINAL, **{k: getattr(NOMINAL, k) * (1 + v)
                                                 for k, v in zip(names, p)})
        x, d = xa[:6], xa[6:9]
        out = x_dot(x, u + d[:2], params)
        out[1::2] += np.linalg.solve(mass_matrix(x[0::2], params), [0.0, 0.0, d[2]])
        return out

    h = 1e-6
    numeric = np.column_stack([(rhs(xa[9:] + h * e) - rhs(xa[9:] - h * e)) / (2 * h)
                               for e in np.eye(6)])
    np.testing.assert_allclose(A[:6, 9:], numeric, atol=1e-6)
    # and the prediction integrates the model with those masses and inertias
    x_pred, _ = augmented_prediction(xa, u, DT, NOMINAL, 1, 3, 6)
    params = dataclasses.replace(NOMINAL, **{k: getattr(NOMINAL, k) * (1 + v)
                                             for k, v in zip(names, xa[9:])})
    np.testing.assert_allclose(x_pred[:6], rk4_step(xa[:6], u + xa[6:8], DT, params, 1, xa[8]),
                               atol=1e-13)


def test_the_node_publishes_the_estimators_step_not_the_filters_raw_state():
    """With parameter states the filter's x has 12 entries and, with the angle-bias correction,
    its angles are not the estimate: the message carries the step's x (6,) and P (6, 6)."""
    from brachiation_common.loop_messages import (Header, Stamp, read_joint_state,
                                                  read_state_estimate)
    from brachiation_estimator.estimator_node import EstimateMessages
    from brachiation_estimator.hinf_recursion import FilterHealth
    config = EstimatorConfig(filter=FilterConfig(**{**LOW_Q, 'parameter_Q': 1e-3}),
                             bias_time_constant=0.2)
    told = U_HOLD + np.array([5.0, 0.0])
    estimator, step = _held(config, SETPOINT_1, told, 0.3)
    assert estimator.filter.x.shape == (12,)
    assert np.abs(step.x[0::2] - estimator.filter.x[0:6:2]).max() > 0.0
    messages = EstimateMessages(JOINT_NAMES)
    header = Header(Stamp(3, 5), 'gripper_a')
    estimate = read_state_estimate(messages.estimate(estimator.filter, step, header,
                                                     FilterHealth.OK, ''))
    joints = read_joint_state(messages.joints(step, header))
    assert estimate.header == header and joints.header == Header(Stamp(3, 5), '')
    np.testing.assert_array_equal(estimate.position, step.x[0::2])
    np.testing.assert_array_equal(estimate.velocity, step.x[1::2])
    np.testing.assert_array_equal(np.asarray(estimate.covariance).reshape(6, 6), step.P)
    np.testing.assert_array_equal(joints.position, step.x[0::2])


def _rate_error_on_a_heavier_plant(filter_config, seconds=3.0):
    """RMS rate error [rad/s] over the last second of an open-loop run, noise-free: the plant's
    inertias are 1.6x the filter's, the torques a known sinusoid about the holding torque."""
    plant = NOMINAL.scaled(inertia_scale=(1.6, 1.6, 1.6))
    estimator = StateEstimator(EstimatorConfig(filter=filter_config))
    x = np.array([SETPOINT_1[0], 0.0, SETPOINT_1[1], 0.0, SETPOINT_1[2], 0.0])
    errors = []
    steps = int(seconds / DT)
    for k in range(steps):
        t = k * DT
        u = U_HOLD + np.array([10.0 * math.sin(2 * math.pi * t), 5.0 * math.sin(3 * math.pi * t)])
        step = estimator.advance(t, x[0::2], u)
        if k >= steps - int(1.0 / DT):
            errors.append(step.x[1::2] - x[1::2])
        x = rk4_step(x, u, DT, plant)
    return float(np.sqrt(np.mean(np.square(errors))))


def test_parameter_states_make_an_inertia_error_part_of_the_model():
    """Inertias 1.6x the model's: with the mass/inertia error states the rates are estimated
    far better than by the same low-Q filter without them (which trusts the wrong model)."""
    base = dict(Q=(1e-8, 1e-2) * 3, R=(1e-5,) * 3, theta=0.0)
    without = _rate_error_on_a_heavier_plant(FilterConfig(**base, parameter_Q=0.0))
    with_p = _rate_error_on_a_heavier_plant(FilterConfig(**base, parameter_Q=1e-3))
    print(f'rate RMSE without {without:.3g}, with {with_p:.3g} rad/s')
    assert with_p < 0.1 * without


def test_compiled_augmented_model_equals_the_numpy_reference():
    """The compiled prediction and Jacobian (the regressor written out) against
    :func:`augmented_prediction` (the regressor from the model's own M, C, G), at random
    states, disturbances and parameter errors, for each combination of augmented states."""
    from brachiation_estimator import filter_kernel
    from brachiation_estimator.disturbance_model import coefficient_basis
    from brachiation_model import kernels
    rng = np.random.default_rng(5)
    k0, K = coefficient_basis(NOMINAL)
    for n_d, n_p in ((3, 6), (0, 6), (3, 0)):
        for _ in range(40):
            xa = np.concatenate((rng.uniform(-3, 3, 6), rng.uniform(-5, 5, n_d),
                                 rng.uniform(-0.5, 0.5, n_p)))
            u = rng.uniform(-20, 20, 2)
            with kernels.use('numpy'):
                x_ref, A_ref = augmented_prediction(xa, u, DT, NOMINAL, 2, n_d, n_p)
            x_c, A_c = filter_kernel.augmented_model(k0, K, xa, u, DT, 2, n_d, n_p)
            assert np.abs(x_c - x_ref).max() <= 1e-12 * np.abs(x_ref).max()
            assert np.abs(A_c - A_ref).max() <= 1e-12 * np.abs(A_ref).max()


def test_augmented_filter_runs_agree_on_both_backends():
    """A closed loop (noise, a heavier plant, parameter and disturbance states) on the numpy
    reference and on the compiled kernels: states, estimates and torques equal to 1e-9 relative
    (the torques reach 60 N m; the controller amplifies the estimate's rounding differences)."""
    from brachiation_experiments.offline_loop import run_offline
    from brachiation_experiments.scenario import validate_scenario
    from brachiation_model import kernels
    scenario = validate_scenario({
        'name': 'augmented_backends', 'duration': 1.5, 'control_period': 0.002,
        'initial_state': [math.pi / 2, 0, 0, 0, 0, 0],
        'setpoints': [{'t': 0.0, 'theta': [0.519, 0.359, math.pi / 2 - 0.519]}],
        'plant': {'inertia_scale': [1.6, 1.0, 1.3]}, 'noise': {'angle_sigma': 1e-3, 'seed': 4},
        'estimator': {'Q': [1e-8, 1e-2] * 3, 'R': [1e-5] * 3, 'theta': 0.0,
                      'parameter_Q': 1e-3, 'disturbance_Q': [1.0] * 3}})
    runs = {}
    for name in ('numpy', 'numba'):
        with kernels.use(name):
            runs[name] = run_offline(scenario).run
    for field in ('x_est', 'x', 'u'):
        reference = getattr(runs['numpy'], field)
        difference = np.abs(reference - getattr(runs['numba'], field)).max()
        assert difference <= 1e-9 * max(1.0, np.abs(reference).max()), (field, difference)
