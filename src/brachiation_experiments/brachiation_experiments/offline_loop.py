"""One in-process closed loop: the nodes' own cores, wired the way the lockstep graph wires them.

The simulator core (:class:`~brachiation_sim.simulator.Simulator`), the estimator core
(:class:`~brachiation_estimator.estimator.StateEstimator`), the controller
(:func:`~brachiation_control.controller_base.make_controller`) and the setpoint rule
(:class:`~brachiation_control.setpoint_queue.SetpointQueue`) are built from the same parameter
values the nodes get for a scenario (:func:`~.scenario_parameters.node_parameters`), through the
same functions the nodes use. One tick ``k`` (time ``t_k = k Ts``, a stamp rounded to whole ns
as a message carries it) is exactly what the three nodes do in a lockstep run:

1. the simulator publishes the measurement ``y_k`` (and the ground truth ``x_k`` with the torque
   applied over the last period);
2. the estimator advances to ``t_k`` with the last command it received (clipped to the limits);
3. the controller applies a setpoint due at ``t_k`` and computes ``u_k`` from the estimate;
4. the simulator clips and holds ``u_k`` and steps the plant to ``t_{k+1}``; it stops after
   ``duration`` (``N = round(duration / Ts)`` steps, ``N + 1`` samples).

The result is the :class:`~.analysis.RunData` a bag of the same run gives, so one
:func:`~.analysis.compute_metrics` serves both (a test proves the two loops equal to 1e-12). It
runs about as fast as the numerics allow, with no ROS in the loop: this is what the tuning
studies and the robustness benchmark use.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from brachiation_common.parameters import config_from_values
from brachiation_control.controller_base import Controller, ControlOutput
from brachiation_control.controller_factory import make_controller
from brachiation_control.controller_config import ControllerConfig
from brachiation_control.setpoint_queue import SetpointQueue
from brachiation_estimator.estimator import EstimatorConfig, StateEstimator
from brachiation_experiments.analysis import RunData
from brachiation_experiments.scenario import Scenario
from brachiation_experiments.scenario_parameters import node_parameters
from brachiation_model.paper import Setpoint
from brachiation_sim.simulator import SimConfig, Simulator

__all__ = ['LoopConfigs', 'OfflineRun', 'loop_configs', 'run_offline']


@dataclass(frozen=True)
class LoopConfigs:
    """The configurations the three nodes of a scenario run with."""

    sim: SimConfig
    estimator: EstimatorConfig
    controller: ControllerConfig
    setpoint_policy: str


@dataclass
class OfflineRun:
    """An offline run: the bag-equivalent :class:`RunData` plus every tick's controller output."""

    run: RunData
    outputs: list[ControlOutput]
    configs: LoopConfigs
    stopped: bool = False
    """True when ``stop_when`` ended the run before ``duration`` (``run`` is then shorter)."""


def _full_values(specs, overrides: dict) -> dict:
    values = {spec.name: spec.default for spec in specs}
    values.update(overrides)
    return values


def loop_configs(scenario: Scenario) -> LoopConfigs:
    """The configurations of the sim, estimator and controller nodes for ``scenario``.

    Built from the parameter values the runner gives the nodes, by the nodes' own functions.
    """
    from brachiation_control import controller_node
    from brachiation_estimator import estimator_node
    from brachiation_sim import sim_node

    params = node_parameters(scenario)
    sim = config_from_values(SimConfig, _full_values(sim_node.PARAMETER_SPECS,
                                                     params['sim_node']))
    estimator = estimator_node.configs_from_values(
        _full_values(estimator_node.PARAMETER_SPECS, params['estimator_node']))
    controller, settings = controller_node.configs_from_values(
        _full_values(controller_node.PARAMETER_SPECS, params['controller_node']))
    return LoopConfigs(sim, estimator, controller, settings.setpoint_policy)


def _stamp_ns(seconds: float) -> int:
    """The whole nanoseconds a stamp of ``seconds`` carries (as ``seconds_to_stamp`` rounds)."""
    return int(round(seconds * 1e9))


def run_offline(scenario: Scenario,
                make: Optional[Callable[[ControllerConfig], Controller]] = None,
                estimator: Optional[Callable[[EstimatorConfig], object]] = None,
                stop_when: Optional[Callable[[np.ndarray, np.ndarray], bool]] = None
                ) -> OfflineRun:
    """Run ``scenario`` in this process through the nodes' cores (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        Any scenario (its ``time_mode`` is ignored: the loop is the lockstep one).
    make : callable, optional
        ``make(config) -> Controller``: a controller of the user's own behind the same interface
        (default :func:`make_controller`, what the controller node runs).
    estimator : callable, optional
        ``estimator(config) -> object`` with the :class:`StateEstimator` interface
        (``advance(t, y, u)`` returning an ``EstimateStep``), e.g. a
        :class:`~brachiation_estimator.finite_difference.FiniteDifferenceEstimator`
        (default :class:`StateEstimator`, what the estimator node runs).
    stop_when : callable, optional
        ``stop_when(x, x_hat) -> bool`` on the true state and the estimate of every tick: True
        ends the run after that tick's sample (the benchmark stops a run that has diverged,
        whose outcome is then known, instead of integrating a spinning robot to the end). The
        ticks before the stop are exactly those of the full run.
    """
    configs = loop_configs(scenario)
    sim = Simulator(configs.sim)
    estimator = (estimator or StateEstimator)(configs.estimator)
    controller = (make or make_controller)(configs.controller)
    setpoints = SetpointQueue(configs.controller.model, configs.setpoint_policy)
    for setpoint in scenario.setpoints:
        ns = _stamp_ns(setpoint.t)
        setpoints.push(ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9, setpoint.theta)
    limits = np.array(configs.estimator.filter.params.torque_limits)
    steps = int(round(scenario.duration / configs.sim.step_size))
    truth_ns = np.empty(steps + 1, dtype=np.int64)
    x = np.empty((steps + 1, 6))
    u = np.empty((steps + 1, 2))
    x_est = np.empty((steps + 1, 6))
    outputs: list[ControlOutput] = []
    held = np.zeros(2)          # the estimator's copy of the last command
    stopped = False
    for k in range(steps + 1):
        ns = _stamp_ns(sim.time)
        t = ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9   # as stamp_to_seconds reads it
        y = sim.measure()
        truth_ns[k], x[k], u[k] = ns, sim.state, sim.applied_torque
        step = estimator.advance(t, y, held)
        x_est[k] = step.x
        due = setpoints.pop_due(t)
        if due is not None:
            controller.set_setpoint(due)
        if controller.setpoint is None:
            command = np.zeros(2)
        else:
            output = controller.compute(step.x.copy(), t)
            outputs.append(output)
            command = np.asarray(output.u, dtype=float)
        held = np.clip(command, -limits, limits)
        if k < steps and stop_when is not None and stop_when(x[k], x_est[k]):
            stopped = True
            truth_ns, x, u, x_est = truth_ns[:k + 1], x[:k + 1], u[:k + 1], x_est[:k + 1]
            break
        if k < steps:
            sim.set_command(command)
            sim.step()
    t_rel = (truth_ns - truth_ns[0]) * 1e-9
    schedule = [Setpoint(max(_stamp_ns(s.t) - int(truth_ns[0]), 0) * 1e-9, tuple(s.theta))
                for s in scenario.setpoints]
    active = [o for o in outputs if o.K is not None or o.riccati_ok]   # MODE_ACTIVE ticks
    run = RunData(t=t_rel, x=x, u=u, setpoints=schedule,
                  torque_limits=tuple(configs.sim.plant.torque_limits), t_est=t_rel.copy(),
                  x_est=x_est,
                  solve_time_us=np.array([o.solve_time_us for o in active], dtype=float),
                  riccati_ok=np.array([bool(o.riccati_ok) for o in active], dtype=bool))
    return OfflineRun(run, outputs, configs, stopped)
