"""Trajectory tracking: the reference's interpolation, the underactuated inverse dynamics, and the
H-infinity controller following a feasible swing in the offline loop."""
import math

import numpy as np
import pytest

from brachiation_control.controller_config import ControllerConfig, ControllerInputError
from brachiation_control.controller_factory import make_controller
from brachiation_control.reference import ReferenceTrajectory, TrajectoryError
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import validate_scenario
from brachiation_model import (RobotParams, coriolis, friction, gravity, mass_matrix,
                               rk4_step, x_dot)
from brachiation_model.inverse_dynamics import underactuated_inverse_dynamics

PARAMS = RobotParams()
HANGING = (math.pi / 2, 0.0, 0.0)


def test_inverse_dynamics_satisfy_the_model():
    rng = np.random.default_rng(3)
    for _ in range(200):
        x = rng.uniform(-3.0, 3.0, 6)
        a12 = rng.uniform(-20.0, 20.0, 2)
        u, acc = underactuated_inverse_dynamics(x, a12, PARAMS)
        theta, rates = x[0::2], x[1::2]
        residual = (mass_matrix(theta, PARAMS) @ acc + coriolis(theta, rates, PARAMS)
                    + gravity(theta, PARAMS) + friction(rates, PARAMS)
                    - np.array((u[0], u[1], 0.0)))
        assert np.max(np.abs(residual)) < 1e-9, residual
        np.testing.assert_allclose(acc[:2], a12, rtol=0, atol=0)
        # the forward model, independently, gives back the same accelerations
        np.testing.assert_allclose(x_dot(x, u, PARAMS)[1::2], acc, rtol=0, atol=1e-9)


def test_inverse_dynamics_at_rest_are_the_gravity_torques():
    theta = (math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5)   # passive equilibrium
    u, acc = underactuated_inverse_dynamics(np.array((theta[0], 0, theta[1], 0, theta[2], 0)),
                                            (0.0, 0.0), PARAMS)
    np.testing.assert_allclose(u, gravity(theta, PARAMS)[:2], atol=1e-12)
    assert abs(acc[2]) < 1e-12


def _polynomial_reference(n=11, duration=1.0):
    """Knots of a cubic in time on every angle: Hermite interpolation reproduces it exactly."""
    t = np.linspace(0.0, duration, n)
    c = np.array([[0.3, -0.2, 0.5, 1.0], [0.1, 0.4, -0.3, 0.2], [-0.5, 0.2, 0.1, -0.4]])
    angles = np.stack([np.polyval(ci, t) for ci in c], axis=1)
    rates = np.stack([np.polyval(np.polyder(ci), t) for ci in c], axis=1)
    accel = np.stack([np.polyval(np.polyder(ci, 2), t) for ci in c], axis=1)
    states = np.empty((n, 6))
    states[:, 0::2], states[:, 1::2] = angles, rates
    return t, states, accel, c


def test_hermite_reproduces_a_cubic_and_its_rates():
    t, states, accel, c = _polynomial_reference()
    ref = ReferenceTrajectory(t, states, accelerations=accel, params=PARAMS)
    for tq in np.linspace(0.0, 1.0, 37):
        x, acc = ref.sample_motion(tq)
        np.testing.assert_allclose(x[0::2], [np.polyval(ci, tq) for ci in c], atol=1e-12)
        # the rates' Hermite on (rate, acceleration) of a quadratic rate is exact too
        np.testing.assert_allclose(x[1::2], [np.polyval(np.polyder(ci), tq) for ci in c],
                                   atol=1e-12)
        np.testing.assert_allclose(acc, [np.polyval(np.polyder(ci, 2), tq) for ci in c],
                                   atol=1e-10)


def test_sample_is_exact_at_the_knots_and_held_at_the_ends():
    t, states, _accel, _c = _polynomial_reference()
    torques = np.column_stack([np.linspace(0, 1, t.size), np.linspace(2, -2, t.size)])
    ref = ReferenceTrajectory(t + 5.0, states, torques=torques)
    for k in range(t.size):
        x, u = ref.sample(t[k] + 5.0)
        np.testing.assert_allclose(x, states[k], atol=1e-12)
        np.testing.assert_allclose(u, torques[k], atol=1e-12)
    x, u = ref.sample(5.05)   # halfway between knots 0 and 1: torques linear
    np.testing.assert_allclose(u, 0.5 * (torques[0] + torques[1]), atol=1e-12)
    np.testing.assert_allclose(ref.sample(0.0)[0], states[0], atol=0)
    np.testing.assert_allclose(ref.sample(100.0)[0], states[-1], atol=0)
    np.testing.assert_allclose(ref.sample(100.0)[1], torques[-1], atol=0)


def test_reference_without_torques_uses_the_inverse_dynamics():
    t, states, accel, _c = _polynomial_reference()
    ref = ReferenceTrajectory(t, states, accelerations=accel, params=PARAMS)
    x, u = ref.sample(0.37)
    _, acc = ref.sample_motion(0.37)
    np.testing.assert_allclose(u, underactuated_inverse_dynamics(x, acc[:2], PARAMS)[0],
                               atol=0)
    with pytest.raises(TrajectoryError):
        ReferenceTrajectory(t, states).sample(0.2)   # no model and no torques


@pytest.mark.parametrize('times, states, message', [
    ([], np.zeros((0, 6)), 'non-empty'),
    ([0.0, 0.0], np.zeros((2, 6)), 'increasing'),
    ([0.0, 1.0], np.zeros((2, 5)), 'shape'),
    ([0.0, float('nan')], np.zeros((2, 6)), 'finite'),
    ([0.0, 1.0], np.full((2, 6), np.inf), 'finite'),
    (['a', 'b'], np.zeros((2, 6)), 'numeric'),
])
def test_bad_references_raise_a_typed_error(times, states, message):
    with pytest.raises(TrajectoryError, match=message):
        ReferenceTrajectory(times, states, params=PARAMS)
    assert issubclass(TrajectoryError, ControllerInputError)


def test_without_a_reference_the_controller_is_unchanged():
    """A reference dropped by a new setpoint, then set_reference(None), leave every output
    bit-identical to a controller that never saw a reference."""
    t, states, accel, _c = _polynomial_reference()
    setpoint = (math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5)
    plain, touched = (make_controller(ControllerConfig()) for _ in range(2))
    plain.set_setpoint(setpoint)
    touched.set_reference(ReferenceTrajectory(t, states, accelerations=accel))
    touched.set_setpoint(setpoint)
    touched.set_reference(None)
    rng = np.random.default_rng(0)
    for k in range(20):
        x = np.array((setpoint[0], 0, setpoint[1], 0, setpoint[2], 0)) + rng.normal(0, 0.05, 6)
        a, b = plain.compute(x, k * 1e-3), touched.compute(x, k * 1e-3)
        assert np.array_equal(a.u, b.u) and np.array_equal(a.K, b.K) and a.V == b.V


def test_set_reference_none_returns_to_the_last_setpoint():
    t, states, accel, _c = _polynomial_reference()
    controller = make_controller(ControllerConfig())
    controller.set_setpoint(HANGING)
    controller.set_reference(ReferenceTrajectory(t, states, accelerations=accel))
    np.testing.assert_allclose(controller.setpoint, states[0])
    controller.compute(states[3], t[3])
    np.testing.assert_allclose(controller.setpoint, states[3], atol=1e-12)
    controller.set_reference(None)
    np.testing.assert_allclose(controller.setpoint, (math.pi / 2, 0, 0, 0, 0, 0))
    assert controller.reference is None
    with pytest.raises(ControllerInputError):
        controller.set_reference('not a trajectory')


def _actuated(t, duration):
    """θ1, θ2 of a slow swing (and two derivatives): out and back, at rest at both ends."""
    w = 2.0 * math.pi / duration
    amplitude = np.array((0.35, 0.6))
    s = (1.0 - math.cos(w * t)) / 2.0
    ds = w * math.sin(w * t) / 2.0
    dds = w * w * math.cos(w * t) / 2.0
    return (np.array(HANGING[:2]) + amplitude * s, amplitude * ds, amplitude * dds)


def feasible_swing(duration=4.0, dt=1e-3, knot_every=10):
    """A reference that the model can follow exactly: θ1, θ2 prescribed, θ3 integrated from the
    passive joint's equation (RK4 on [θ3, θ̇3] with θ̈3 from the inverse dynamics)."""
    steps = int(round(duration / dt))
    th3 = np.zeros(2)
    knots_t, knots_x, knots_a = [], [], []
    for k in range(steps + 1):
        t = k * dt
        if k % knot_every == 0:
            q, w, a = _actuated(t, duration)
            x = np.array((q[0], w[0], q[1], w[1], th3[0], th3[1]))
            _u, acc = underactuated_inverse_dynamics(x, a, PARAMS)
            knots_t.append(t)
            knots_x.append(x)
            knots_a.append(acc)

        def passive(tau, z):
            q, w, a = _actuated(tau, duration)
            x = np.array((q[0], w[0], q[1], w[1], z[0], z[1]))
            return np.array((z[1], underactuated_inverse_dynamics(x, a, PARAMS)[1][2]))

        k1 = passive(t, th3)
        k2 = passive(t + dt / 2, th3 + dt / 2 * k1)
        k3 = passive(t + dt / 2, th3 + dt / 2 * k2)
        k4 = passive(t + dt, th3 + dt * k3)
        th3 = th3 + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(knots_t), np.array(knots_x), np.array(knots_a)


def test_the_feasible_swing_is_a_solution_of_the_model():
    """Open loop: the plant driven by the reference's own u_d stays on the reference."""
    times, states, accel = feasible_swing(duration=2.0)
    ref = ReferenceTrajectory(times, states, accelerations=accel, params=PARAMS)
    x = states[0].copy()
    dt = 1e-3
    worst = 0.0
    for k in range(int(round(2.0 / dt))):
        _, u = ref.sample(k * dt + dt / 2)   # midpoint torque of the step
        x = rk4_step(x, u, dt, PARAMS)
        worst = max(worst, float(np.max(np.abs((x - ref.sample((k + 1) * dt)[0])[0::2]))))
    assert worst < 2e-3, worst
    assert np.ptp(states[:, 4]) > 0.1   # the passive link really swings


@pytest.mark.parametrize('changes, max_error, max_rms', [
    ({}, 1e-4, 2e-5),
    # the model's masses 20 % light, angle noise 1e-3 rad
    ({'plant': {'mass_scale': [1.2, 1.2, 1.2]}, 'noise': {'angle_sigma': 1e-3, 'seed': 1}},
     1e-2, 3e-3),
])
def test_hinf_controller_tracks_a_feasible_swing_in_the_offline_loop(changes, max_error,
                                                                       max_rms):
    """The angle errors along the reference (not after it: it is held at its end state, whose
    passive rate is not zero, so link 3 swings on there)."""
    duration = 4.0
    times, states, accel = feasible_swing(duration)
    reference = ReferenceTrajectory(times, states, accelerations=accel)
    scenario = validate_scenario({
        'name': 'track_swing', 'duration': duration + 0.5, 'control_period': 0.001,
        'initial_state': list(states[0]),
        'setpoints': [{'t': 0.0, 'theta': list(HANGING)}], **changes,
    })
    result = run_offline(scenario, reference=reference)
    run = result.run
    along = run.t <= reference.end_time
    x_d = np.array([reference.sample_motion(t)[0] for t in run.t[along]])
    error = (run.x[along] - x_d)[:, 0::2]
    assert np.max(np.abs(error)) < max_error, np.max(np.abs(error), axis=0)
    assert float(np.sqrt(np.mean(error ** 2))) < max_rms
    assert all(o.riccati_ok for o in result.outputs)
    # the reference really moved the robot: θ1 swung by its amplitude, link 3 with it
    assert np.ptp(run.x[along, 0]) > 0.3 and np.ptp(run.x[along, 4]) > 0.1
