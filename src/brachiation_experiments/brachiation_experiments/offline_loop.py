"""One in-process closed loop: the nodes' own cores, wired the way the lockstep graph wires them.

The simulator core and its loop policy (:class:`~brachiation_sim.simulator.Simulator` driven by
:class:`~brachiation_sim.sim_loop.SimLoop`), the estimator core
(:class:`~brachiation_estimator.estimator.StateEstimator`) and the controller with its loop
policy (:class:`~brachiation_control.controller_loop.ControllerLoop`: setpoints, references,
estimate checks, hold ticks) are built from the same parameter values the nodes get for a
scenario (:func:`~.scenario_parameters.node_parameters`), through the same functions the nodes
use; the nodes drive the same policy objects, so this loop calls the policy instead of copying
it. It imports no rclpy. One tick ``k`` (time ``t_k = k Ts``, a stamp rounded to whole ns
as a message carries it) is exactly what the three nodes do in a lockstep run:

1. the simulator publishes the measurement ``y_k`` (and the ground truth ``x_k`` with the torque
   applied over the last period);
2. the estimator advances to ``t_k`` with the torque the simulator was commanded over the last
   period (``joint_states``' efforts; clipped to the limits);
3. the controller loop takes the estimate (:meth:`ControllerLoop.on_estimate`): it applies a
   setpoint due at ``t_k`` and computes ``u_k``;
4. the simulator loop takes ``u_k`` (:meth:`SimLoop.on_command`: clipped, held, one step to
   ``t_{k+1}``); :func:`run_offline` stops after ``duration`` (``N = round(duration / Ts)``
   steps, ``N + 1`` samples).

On the hybrid plant (``bars``) each sample carries the holding gripper's frame, as the simulator
node's ``gripper_states`` and ``joint_states`` do: the estimator hands over to it
(:meth:`StateEstimator.hand_over`) and the controller loop gets the frame and the fall flag
(the one hand-over of :mod:`brachiation_model.hybrid`); a state machine and the grips are the
caller's stage between the ticks (:func:`~.traverse.run_traverse`).

This is the one in-process plant loop: the traverse adds its grip stage between the ticks, and
an estimation study (:func:`~.estimation_study.run_estimation`) replaces the controller loop by
a :class:`CommandStage` of its own (a held torque, a feedback of the estimate).

A measurement the simulator does not have (a dropout fault) is a missing one: the estimator
predicts through it, as the node does with the empty positions the simulator node publishes. A
measurement the estimator gates is answered with the last command held (``MODE_HOLD``):
:meth:`ControllerLoop.on_gated_estimate`, what the controller node calls for a ``HEALTH_GATED``
estimate. The scenario's offline-only faults
(:data:`~.scenario.OFFLINE_FAULTS`) are injected here, each into the core it concerns:

- ``estimator_divergence (t, offset)``: after the tick at ``t`` the estimate jumps by ``offset``
  (as a corrupted filter state would);
- ``riccati_failure (start, duration)``: every Riccati solve in the window is made at
  ``rho = 1e-3``, far below the attainable level, so it really fails (the controller then raises
  rho, and reuses the last good gain);
- ``stale_commands (start, count, torque)``: ``count`` ticks from ``start`` whose command is
  overtaken by a stale ``torque`` (it arrives last: the simulator and the estimator hold it).

The result is the :class:`~.analysis.RunData` a bag of the same run gives, so one
:func:`~.analysis.compute_metrics` serves both (a test proves the two loops equal to 1e-12). It
runs about as fast as the numerics allow, with no ROS in the loop: this is what the tuning
studies and the robustness benchmark use.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, NamedTuple, Optional, Protocol

import numpy as np

from brachiation_common.parameter_specs import full_values
from brachiation_common.topics import GRIPPER_FRAMES
from brachiation_control import controller_settings
from brachiation_control.controller_base import Controller, ControlOutput
from brachiation_control.controller_config import ControllerConfig
from brachiation_control.controller_factory import make_controller
from brachiation_control.controller_loop import ControllerLoop, TickResult
from brachiation_control.controller_settings import ControllerNodeSettings
from brachiation_control.reference import ReferenceTrajectory
from brachiation_estimator import estimator_settings
from brachiation_estimator.estimator import (EstimateStep, EstimatorConfig, RejectReason,
                                              StateEstimator)
from brachiation_experiments.analysis import RunData
from brachiation_experiments.scenario import Faults, Scenario, ScenarioError
from brachiation_experiments.scenario_parameters import node_parameters
from brachiation_model.paper import Setpoint
from brachiation_sim import sim_settings
from brachiation_sim.sim_loop import SimLoop
from brachiation_sim.sim_settings import SimNodeSettings
from brachiation_sim.contact import HybridStatus
from brachiation_sim.sim_config import SimConfig, TimeMode
from brachiation_sim.simulator import PlantDivergedError, Simulator

__all__ = ['CommandStage', 'LoopConfigs', 'OfflineLoop', 'OfflineRun', 'Tick', 'loop_configs', 'message_time',
           'run_offline']

FAILING_RHO = 1e-3
"""Attenuation level of the solves of a ``riccati_failure`` fault: far below the attainable one."""


@dataclass(frozen=True)
class LoopConfigs:
    """The configurations the three nodes of a scenario run with."""

    sim: SimConfig
    estimator: EstimatorConfig
    controller: ControllerConfig
    controller_settings: ControllerNodeSettings
    sim_settings: SimNodeSettings

    @property
    def setpoint_policy(self) -> str:
        """The controller's rule for a setpoint off the passive equilibrium."""
        return self.controller_settings.setpoint_policy


@dataclass
class OfflineRun:
    """An offline run: the bag-equivalent :class:`RunData` plus every tick's controller output."""

    run: RunData
    outputs: list[ControlOutput]
    configs: LoopConfigs
    stopped: bool = False
    """True when ``stop_when`` ended the run before ``duration`` (``run`` is then shorter)."""


def loop_configs(scenario: Scenario) -> LoopConfigs:
    """The configurations of the sim, estimator and controller nodes for ``scenario``.

    Built from the parameter values the runner gives the nodes, by the nodes' own functions.
    """
    params = node_parameters(scenario)
    sim, sim_loop = sim_settings.configs_from_values(
        full_values(sim_settings.PARAMETER_SPECS, params['sim_node']))
    estimator = estimator_settings.configs_from_values(
        full_values(estimator_settings.PARAMETER_SPECS, params['estimator_node']))
    controller, settings = controller_settings.configs_from_values(
        full_values(controller_settings.PARAMETER_SPECS, params['controller_node']))
    return LoopConfigs(sim, estimator, controller, settings, sim_loop)


def _stamp_ns(seconds: float) -> int:
    """The whole nanoseconds a stamp of ``seconds`` carries (as ``seconds_to_stamp`` rounds)."""
    return int(round(seconds * 1e9))


def message_time(seconds: float) -> float:
    """``seconds`` as a message carries it: a stamp or duration of whole nanoseconds, read back
    as ``sec + nanosec * 1e-9`` (``seconds_to_stamp`` then ``stamp_to_seconds``)."""
    ns = _stamp_ns(seconds)
    return ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9


def _inject_riccati_failure(controller: Controller, window: tuple, clock: dict) -> None:
    """Make every Riccati solve of ``controller`` fail while ``clock['t']`` is in ``window``."""
    solver = getattr(controller, '_solver', None)
    if solver is None:
        raise ScenarioError('faults.riccati_failure: the controller has no Riccati solver')
    solve = solver.solve
    start, duration = window

    def solve_or_fail(A, B, *args, rho=None, **kwargs):
        failing = start <= clock['t'] < start + duration
        return solve(A, B, *args, rho=FAILING_RHO if failing else rho, **kwargs)
    solver.solve = solve_or_fail


def _stale_torque(faults: Faults, t: float, period: float):
    """The stale command overtaking the controller's at ``t``, or None."""
    if faults.stale_commands is None:
        return None
    start, count, torque = faults.stale_commands
    if start - 0.5 * period <= t < start + (count - 0.5) * period:
        return np.array(torque, dtype=float)
    return None


class Tick(NamedTuple):
    """One tick of :class:`OfflineLoop`: the sample at ``t_k`` and what the loop did with it."""

    ns: int                            # stamp of t_k [ns]
    x: np.ndarray                      # true state x_k (a copy)
    u: np.ndarray                      # torque applied over the last period [N m]
    x_est: np.ndarray                  # the estimate after the measurement y_k (a copy)
    output: Optional[ControlOutput]    # the controller's output (None: no compute this tick)
    y: Optional[np.ndarray] = None     # the measurement y_k [rad] (None: missing)
    estimate: Optional[EstimateStep] = None   # the estimator's step (P, health, event)


class CommandStage(Protocol):
    """What the loop asks for a command: the controller loop's interface
    (:class:`~brachiation_control.controller_loop.ControllerLoop`), which a study replaces by a
    torque of its own (:func:`~.estimation_study.run_estimation`). Each handler returns a
    :class:`~brachiation_control.controller_loop.TickResult` (its ``command``: the torque to
    send, None: none) or None."""

    def on_gripper_state(self, fallen: bool) -> None: ...

    def on_estimate(self, stamp: float, x_hat: np.ndarray, frame: str = '') -> \
        Optional[TickResult]: ...

    def on_gated_estimate(self) -> Optional[TickResult]: ...


class OfflineLoop:
    """The loop of the module docstring, one :meth:`tick` at a time (no storage of its own).

    :func:`run_offline` runs it for a scenario and keeps every tick; a long-run benchmark can tick
    it for as long as it likes at constant memory. Parameters as :func:`run_offline`, and

    configs : LoopConfigs, optional
        The nodes' configurations (default: :func:`loop_configs` of ``scenario``).
    commands : CommandStage, optional
        What answers the estimates in place of the controller loop (then no controller is
        built; ``make`` and ``reference`` are not used): an estimation study's own torque.
    """

    def __init__(self, scenario: Optional[Scenario],
                 make: Optional[Callable[[ControllerConfig], Controller]] = None,
                 estimator: Optional[Callable[[EstimatorConfig], object]] = None,
                 reference: Optional[ReferenceTrajectory] = None,
                 configs: Optional[LoopConfigs] = None,
                 commands: Optional[CommandStage] = None) -> None:
        if configs is None:
            configs = loop_configs(scenario)
        self.configs = configs
        # The lockstep loop, whatever the scenario's time_mode; run_offline ends the run itself.
        self.sim = Simulator(dataclasses.replace(configs.sim, time_mode=TimeMode.LOCKSTEP))
        self.sim_loop = SimLoop(self.sim, dataclasses.replace(
            configs.sim_settings, autostart=True, end_time=0.0))
        self.estimator = (estimator or StateEstimator)(configs.estimator)
        self._faults = Faults() if scenario is None else scenario.faults
        self._hybrid = configs.sim.bars is not None
        self._clock = {'t': 0.0}
        self._period = configs.sim.step_size
        self.controller: Optional[Controller] = None
        self.controller_loop: Optional[ControllerLoop] = None
        if commands is None:
            self.controller = (make or make_controller)(configs.controller)
            self.controller_loop = commands = ControllerLoop(
                configs.controller, dataclasses.replace(configs.controller_settings,
                                                        tick_mode='on_estimate'),
                controller=self.controller)
            if self._faults.riccati_failure is not None:
                _inject_riccati_failure(self.controller, self._faults.riccati_failure,
                                        self._clock)
            for setpoint in () if scenario is None else scenario.setpoints:   # as the runner
                commands.on_setpoint(message_time(setpoint.t), setpoint.theta)
            if reference is not None:             # received before the first estimate
                commands.on_reference(0.0, reference)
        self.commands = commands
        self._limits = np.array(configs.estimator.filter.params.torque_limits)
        self._neg_limits = -self._limits
        # what the last tick commands (step_plant applies it)
        self._command = np.zeros(len(self._limits))

    @property
    def setpoints(self):
        """The controller loop's setpoint queue."""
        return self.controller_loop.setpoints

    def tick(self, step_plant: bool = True) -> Tick:
        """Steps 1-3 of the module docstring at the current ``t_k``, then (``step_plant``) 4."""
        sim, estimator = self.sim, self.estimator
        faults, period = self._faults, self._period
        ns = _stamp_ns(sim.time)
        t = self.stamp                                          # as stamp_to_seconds reads it
        y = sim.measure()
        x, u = sim.state.copy(), sim.applied_torque.copy()
        frame = ''
        if self._hybrid:   # gripper_states, then joint_states in the holding gripper's frame
            self.commands.on_gripper_state(sim.status is HybridStatus.FALL)
            estimator.hand_over(sim.contact.gripper)    # as the estimator node on a new frame
            frame = GRIPPER_FRAMES[sim.contact.gripper]
        # the torque the plant held over the last step, as joint_states' efforts carry it
        held = np.minimum(np.maximum(sim.commanded_torque, self._neg_limits), self._limits)
        step = estimator.advance(t, y, held)
        x_est = step.x.copy()
        self._clock['t'] = t
        if step.rejected is RejectReason.INNOVATION_GATE:
            result = self.commands.on_gated_estimate()
        else:
            result = self.commands.on_estimate(t, step.x.copy(), frame)
        command = np.zeros(len(self._limits)) if result is None or result.command is None \
            else result.command
        stale = _stale_torque(faults, t, period)
        if stale is not None:
            command = stale
        divergence = faults.estimator_divergence
        if divergence is not None and abs(t - divergence[0]) < 0.5 * period:
            offset = np.zeros(estimator.filter.x.shape[0])   # (augmented states: not hit)
            offset[:6] = divergence[1]
            estimator.filter.x = estimator.filter.x + offset
        self._command = command
        if step_plant:
            self.step_plant()
        return Tick(ns, x, u, x_est, None if result is None else result.output, y, step)

    @property
    def stamp(self) -> float:
        """The stamp of the current sample ``t_k`` [s], as a message carries it (whole ns)."""
        return message_time(self.sim.time)

    def step_plant(self) -> None:
        """Step 4 of the module docstring: the last tick's command applied over one period.

        Raises
        ------
        PlantDivergedError
            The step would give a non-finite state (the simulator node stops there).
        """
        self.sim_loop.on_command(self._command)
        if self.sim_loop.diverged:
            raise PlantDivergedError(self.sim_loop.diverged)


def run_offline(scenario: Scenario,
                make: Optional[Callable[[ControllerConfig], Controller]] = None,
                estimator: Optional[Callable[[EstimatorConfig], object]] = None,
                reference: Optional[ReferenceTrajectory] = None,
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
    reference : ReferenceTrajectory, optional
        A reference the controller tracks from the first tick on (times on the loop's clock,
        which starts at 0): received by the controller loop after the scenario's setpoints and
        before the first estimate, as by the node on ``reference_trajectory``: it takes effect
        at the first estimate and drops the setpoints queued before it (the latest wins).
    stop_when : callable, optional
        ``stop_when(x, x_hat) -> bool`` on the true state and the estimate of every tick: True
        ends the run after that tick's sample (the benchmark stops a run that has diverged,
        whose outcome is then known, instead of integrating a spinning robot to the end). The
        ticks before the stop are exactly those of the full run.
    """
    loop = OfflineLoop(scenario, make, estimator, reference)
    configs = loop.configs
    steps = int(round(scenario.duration / configs.sim.step_size))
    truth_ns = np.empty(steps + 1, dtype=np.int64)
    n, m = configs.sim.model.state_dim, configs.sim.model.input_dim
    x = np.empty((steps + 1, n))
    u = np.empty((steps + 1, m))
    x_est = np.empty((steps + 1, n))
    outputs: list[ControlOutput] = []
    stopped = False
    for k in range(steps + 1):
        tick = loop.tick(step_plant=False)
        truth_ns[k], x[k], u[k], x_est[k] = tick.ns, tick.x, tick.u, tick.x_est
        if tick.output is not None:
            outputs.append(tick.output)
        if k < steps and stop_when is not None and stop_when(x[k], x_est[k]):
            stopped = True
            truth_ns, x, u, x_est = truth_ns[:k + 1], x[:k + 1], u[:k + 1], x_est[:k + 1]
            break
        if k < steps:
            loop.step_plant()
    t_rel = (truth_ns - truth_ns[0]) * 1e-9
    schedule = [Setpoint(max(_stamp_ns(s.t) - int(truth_ns[0]), 0) * 1e-9, tuple(s.theta))
                for s in scenario.setpoints]
    active = [o for o in outputs if o.K is not None or o.riccati_ok]   # MODE_ACTIVE ticks
    run = RunData(t=t_rel, x=x, u=u, setpoints=schedule,
                  torque_limits=tuple(configs.sim.plant.torque_limits), t_est=t_rel.copy(),
                  passive_joints=tuple(configs.sim.model.passive_joints),
                  x_est=x_est,
                  solve_time_us=np.array([o.solve_time_us for o in active], dtype=float),
                  riccati_ok=np.array([bool(o.riccati_ok) for o in active], dtype=bool))
    return OfflineRun(run, outputs, configs, stopped)
