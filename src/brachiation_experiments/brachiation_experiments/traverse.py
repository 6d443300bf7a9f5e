r"""In-process brachiation traverse: the nodes' cores ticked like the lockstep loop, along a ladder.

The offline loop (:class:`~.offline_loop.OfflineLoop`: the simulator with the hybrid plant, the
estimator, the controller and their loop policies, as the nodes run them) plus two stages the
state machine node and the simulator's grip commands add to the graph: per tick, measure →
estimate (with the last command) → control (:class:`~brachiation_control.controller_loop.
ControllerLoop`) → the state machine (:class:`~brachiation_planner.state_machine.
BrachiationMachine`, plans by :func:`~brachiation_planner.collocation.plan_swing`) on the same
estimate, whose reference and setpoints go to the controller loop as the node's messages do (they
take effect from the next tick) → grip commands (they reach the simulator before the controller's
command in the graph) → the plant holds the command and steps. This is the graph's order: a test
runs one traverse both ways and finds them equal tick for tick. At a
hand-over the estimator and the controller switch to the holding gripper's model and frame
(``hand_over``, :mod:`brachiation_model.hybrid`): the estimate, its covariance and the controller
are carried over, nothing is rebuilt; the setpoint the machine sends for the new frame waits in
the controller loop until the estimates switch.

Per swing (:func:`swing_metrics`): ``success``, ``duration_s`` (reference start to catch),
``cycle_s`` (to the next swing's start), ``work_j`` :math:`= \int |\tau\cdot\dot\theta|\,dt`
over the cycle, ``cost_of_transport`` = ``work_j / (m_total g d)`` with ``d`` the bar spacing
covered, ``peak_torque`` [N m], ``impact_loss_j`` (the catch's kinetic energy loss) and
``tracking_rmse`` (RMS over the swing of :math:`\|\theta - \theta_d\|` [rad]).

``brachiation-traverse`` runs one traverse or the randomised study (:func:`run_study`).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from brachiation_common.topics import GRIPPER_FRAMES
from brachiation_control.controller_config import ControllerConfig
from brachiation_control.controller_settings import ControllerNodeSettings
from brachiation_control.reference import ReferenceTrajectory
from brachiation_estimator.estimator import EstimatorConfig
from brachiation_model import RobotParams, wrap_angle
from brachiation_model.hybrid import other_gripper
from brachiation_model.ladder import ladder_bars
from brachiation_model.sampling import SAMPLE_PERIOD
from brachiation_planner.collocation import SwingProblem, plan_swing
from brachiation_planner.quasi_static import quasi_static_swing
from brachiation_planner.state_machine import (BrachiationMachine, MachineConfig, Phase,
                                               PlantStatus)
from brachiation_sim.sim_config import SimConfig
from brachiation_sim.sim_settings import SimNodeSettings

__all__ = ['TraverseConfig', 'TraverseResult', 'run_traverse', 'swing_metrics', 'traverse_configs',
           'run_study', 'main', 'RICMONK_COST_OF_TRANSPORT']

RICMONK_COST_OF_TRANSPORT = 0.28
"""RicMonk's reported cost of transport on hardware (ICRA 2024), for comparison."""


@dataclass(frozen=True)
class TraverseConfig:
    """One traverse: ladder, plant perturbations, planner and machine settings."""

    swings: int = 10
    spacing: float = 1.4
    irregular: bool = False
    ladder_seed: int = 0
    model: RobotParams = dataclasses.field(default_factory=RobotParams)
    mass_scale: tuple = (1.0, 1.0, 1.0)
    inertia_scale: tuple = (1.0, 1.0, 1.0)
    angle_noise_sigma: float = 0.0
    measurement_delay: float = 0.0
    seed: int = 0
    step_size: float = SAMPLE_PERIOD.paper   # Ts of the three cores (the paper's; checked by SimConfig)
    swing_duration: float = 1.6
    first_swing_duration: float = 1.6
    nodes: int = 31
    approach_speed: float = 0.05
    rate_limit: float = 4.0
    capture_radius: float = 0.03
    machine: MachineConfig = dataclasses.field(default_factory=MachineConfig)
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    plan_cache: Optional[str] = None
    planner: str = 'collocation'   # or 'quasi_static' (the baseline, quasi_static_duration long)
    quasi_static_duration: float = 6.0
    time_limit: float = 0.0     # simulated seconds; 0: (longest swing + 4 s) per swing


@dataclass
class TraverseResult:
    """Samples of the run (true state in the holding frame) and the per-swing metrics."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    theta_d: np.ndarray
    holding: list
    pivot: np.ndarray
    phase: list
    bars: np.ndarray
    swings: list
    events: list
    swings_completed: int
    success: bool
    wall_s: float

    def summary(self) -> dict:
        """JSON-ready summary: ``swings`` (per-swing metrics), ``swings_completed``, totals."""
        done = [s for s in self.swings if s['success']]
        work = sum(s['work_j'] for s in self.swings)
        distance = sum(s['distance_m'] for s in done)
        weight = self.total_weight
        return {'swings': self.swings, 'swings_completed': self.swings_completed,
                'success': self.success, 'work_j': work,
                'cost_of_transport': work / (weight * distance) if distance else math.nan,
                'ricmonk_cost_of_transport': RICMONK_COST_OF_TRANSPORT,
                'mean_swing_s': float(np.mean([s['duration_s'] for s in done])) if done
                else math.nan,
                'max_swing_s': max((s['duration_s'] for s in done), default=math.nan),
                'simulated_s': float(self.t[-1]), 'wall_s': self.wall_s}

    total_weight: float = 0.0
    final_contact: tuple = ()
    """``(gripper, bar, pivot)`` holding at the end of the run."""


def _planner(config: TraverseConfig):
    if config.planner == 'quasi_static':
        return lambda start, target, params: quasi_static_swing(
            start[0::2], target, params, config.quasi_static_duration, 121)
    if config.planner != 'collocation':
        raise ValueError(f"planner must be 'collocation' or 'quasi_static', got "
                         f"{config.planner!r}")

    def plan(start, target, params):
        first = abs(start[0] - 0.5 * math.pi) < 1e-12 and not any(start[1:])
        problem = SwingProblem(start=tuple(round(v, 12) for v in start),
                               target=tuple(round(v, 12) for v in target), params=params,
                               duration=config.first_swing_duration if first
                               else config.swing_duration, nodes=config.nodes,
                               approach_speed=config.approach_speed,
                               rate_limit=config.rate_limit)
        return plan_swing(problem, cache_dir=config.plan_cache)
    return plan


def traverse_configs(config: TraverseConfig, bars: np.ndarray):
    """The :class:`~.offline_loop.LoopConfigs` of a traverse: the hybrid plant on ``bars``, the
    estimator and the controller with their declared defaults on the nominal model, lockstep."""
    from brachiation_experiments.offline_loop import LoopConfigs

    model = config.model
    sim = SimConfig(
        model=model, time_mode='lockstep', step_size=config.step_size,
        initial_state=(0.5 * math.pi, 0.0, 0.0, 0.0, 0.0, 0.0), bars=tuple(bars.ravel()),
        capture_radius=config.capture_radius, angle_noise_sigma=config.angle_noise_sigma,
        measurement_delay=config.measurement_delay, seed=config.seed,
        mass_scale=config.mass_scale, inertia_scale=config.inertia_scale)
    estimator = dataclasses.replace(
        EstimatorConfig(), rate=1.0 / config.step_size,
        filter=dataclasses.replace(EstimatorConfig().filter, params=model))
    controller = dataclasses.replace(config.controller, model=model,
                                     control_period=config.step_size)
    settings = ControllerNodeSettings(tick_mode='on_estimate', rate=1.0 / config.step_size,
                                      use_default_setpoint=False)
    return LoopConfigs(sim, estimator, controller, settings, SimNodeSettings())


def _send_actions(loop, actions, holding: str) -> None:
    """The state machine's actions to the controller loop, as the node's messages carry them:
    a reference stamped with its start in the holding frame (stamp and times in whole ns),
    setpoints at once, in the frame they are in (after a hand-over: the other gripper's)."""
    from brachiation_experiments.offline_loop import message_time

    frame = GRIPPER_FRAMES[holding]
    if actions.reference is not None:
        plan = actions.reference
        start = float(plan.times[0])
        times = [message_time(float(t)) for t in plan.times - start]   # time_from_start [ns]
        loop.controller_loop.on_reference(
            message_time(start), ReferenceTrajectory(times, plan.states, plan.torques), frame)
    if actions.setpoint is not None:
        target = GRIPPER_FRAMES[other_gripper(holding)] if actions.handover else frame
        loop.controller_loop.on_setpoint(0.0, actions.setpoint, target)


def run_traverse(config: TraverseConfig = TraverseConfig()) -> TraverseResult:
    """Traverse the ladder of ``config`` in this process (module docstring)."""
    from brachiation_experiments.offline_loop import OfflineLoop

    wall = time.perf_counter()
    bars = ladder_bars(config.swings, config.spacing, irregular=config.irregular,
                       seed=config.ladder_seed)
    model = config.model
    loop = OfflineLoop(None, configs=traverse_configs(config, bars))
    sim = loop.sim
    machine = BrachiationMachine(bars, model, _planner(config), config.machine)
    longest = (config.quasi_static_duration if config.planner == 'quasi_static'
               else max(config.swing_duration, config.first_swing_duration))
    limit = config.time_limit or (longest + 4.0) * config.swings
    steps = int(round(limit / config.step_size))
    t_log, x_log, u_log, d_log, hold_log, pivot_log, phase_log = [], [], [], [], [], [], []
    for k in range(steps + 1):
        t = loop.stamp
        contact, status = sim.contact, sim.status.value
        tick = loop.tick(step_plant=False)
        actions = machine.step(t, PlantStatus(status, contact.gripper, contact.pivot, tick.x_est))
        _send_actions(loop, actions, contact.gripper)
        desired = loop.controller.setpoint
        t_log.append(t)
        x_log.append(tick.x)
        u_log.append(tick.u)
        d_log.append(desired[0::2] if desired is not None else np.full(3, np.nan))
        hold_log.append(contact.gripper)
        pivot_log.append(contact.pivot)
        phase_log.append(machine.phase.value)
        last = k == steps or machine.phase in (Phase.DONE, Phase.FAILED)
        for gripper, closed in actions.grips:
            sim.grip(gripper, closed)
        if not last:
            loop.step_plant()
        if last:
            break
    result = TraverseResult(
        t=np.array(t_log), x=np.array(x_log), u=np.array(u_log), theta_d=np.array(d_log),
        holding=hold_log, pivot=np.array(pivot_log), phase=phase_log, bars=bars, swings=[],
        events=[dataclasses.asdict(e) for e in sim.events],
        swings_completed=sum(1 for s in machine.swings if s.success),
        success=machine.phase is Phase.DONE, wall_s=time.perf_counter() - wall,
        final_contact=(sim.contact.gripper, sim.contact.bar, sim.contact.pivot),
        total_weight=(model.m1 + model.m2 + model.m3) * model.g)
    for record in machine.swings:
        if not record.success and not record.failure:
            record.failure = 'time limit'
    result.swings = swing_metrics(result, machine.swings, sim.events)
    return result


def swing_metrics(result: TraverseResult, records, events) -> list:
    """Per-swing metrics of a traverse (module docstring), one dict per attempted swing."""
    catches = [e for e in events if e.kind == 'catch']
    out = []
    t = result.t
    power = np.abs(np.einsum('ij,ij->i', result.u, result.x[:, 1:4:2]))
    for i, record in enumerate(records):
        end_cycle = records[i + 1].start_time if i + 1 < len(records) else t[-1]
        end_swing = record.catch_time if record.catch_time is not None else end_cycle
        cycle = (t >= record.start_time) & (t <= end_cycle)
        swing = (t >= record.start_time) & (t <= end_swing)
        work = float(np.trapezoid(power[cycle], t[cycle])) if cycle.sum() > 1 else 0.0
        distance = float(abs(result.bars[record.to_bar, 0] - result.bars[record.from_bar, 0]))
        err = result.x[swing][:, 0::2] - result.theta_d[swing]
        err = wrap_angle(err)
        loss = next((e.energy_lost_j for e in catches if e.bar == record.to_bar), math.nan)
        out.append({
            'index': record.index, 'from_bar': record.from_bar, 'to_bar': record.to_bar,
            'success': bool(record.success), 'failure': record.failure,
            'duration_s': float(end_swing - record.start_time),
            'cycle_s': float(end_cycle - record.start_time),
            'planned_s': float(record.plan_duration), 'work_j': work, 'distance_m': distance,
            'cost_of_transport': work / (result.total_weight * distance),
            'peak_torque': float(np.abs(result.u[cycle]).max()) if cycle.any() else 0.0,
            'impact_loss_j': float(loss),
            'tracking_rmse': float(np.sqrt(np.nanmean(np.sum(err ** 2, axis=1))))
            if swing.any() else math.nan,
        })
    return out


def _study_case(base: TraverseConfig, seed: int) -> TraverseConfig:
    rng = np.random.default_rng(seed)
    return dataclasses.replace(base, seed=seed,
                               mass_scale=tuple(float(v) for v in rng.uniform(0.8, 1.2, 3)),
                               inertia_scale=tuple(float(v) for v in rng.uniform(0.8, 1.2, 3)),
                               angle_noise_sigma=1e-3, measurement_delay=0.005)


def run_study(base: TraverseConfig, runs: int = 100, first_seed: int = 0,
              progress=None) -> dict:
    """The randomised study: ``runs`` traverses, each seeded ``first_seed + i``: angle noise
    σ = 1e-3 rad, masses and inertias each scaled by U(0.8, 1.2) in the plant (the estimator,
    controller and planner keep the nominal model), a 5 ms measurement delay."""
    cases = []
    for i in range(runs):
        config = _study_case(base, first_seed + i)
        result = run_traverse(config)
        summary = result.summary()
        cases.append({'seed': config.seed, 'mass_scale': [float(v) for v in config.mass_scale],
                      'inertia_scale': [float(v) for v in config.inertia_scale],
                      'success': summary['success'],
                      'swings_completed': summary['swings_completed'],
                      'cost_of_transport': summary['cost_of_transport'],
                      'max_swing_s': summary['max_swing_s'],
                      'failures': [s['failure'] for s in result.swings if not s['success']]})
        if progress is not None:
            progress(i, cases[-1])
    successes = sum(c['success'] for c in cases)
    return {'runs': runs, 'successes': successes, 'success_rate': successes / runs,
            'swings': base.swings, 'cases': cases}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``brachiation-traverse``: one in-process traverse, or the randomised study."""
    parser = argparse.ArgumentParser(
        prog='brachiation-traverse', description=__doc__.split('\n')[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='examples:\n  brachiation-traverse --swings 10 --out out/traverse.json\n'
               '  brachiation-traverse --irregular --swings 10\n'
               '  brachiation-traverse --planner quasi_static --swings 3\n'
               '  brachiation-traverse --study 100 --out out/study.json')
    parser.add_argument('--swings', type=int, default=10, help='bars to swing to (default 10)')
    parser.add_argument('--spacing', type=float, default=1.4, help='bar spacing [m]')
    parser.add_argument('--irregular', action='store_true',
                        help='spacing 1.1-1.7 m and ±0.2 m height steps (seeded)')
    parser.add_argument('--study', type=int, default=0, metavar='N',
                        help='run the randomised study of N traverses instead')
    parser.add_argument('--planner', choices=('collocation', 'quasi_static'),
                        default='collocation', help='swing planner (default collocation)')
    parser.add_argument('--plan-cache', default='out/plan_cache', help='disk cache of plans')
    parser.add_argument('--out', help='write the JSON result here')
    args = parser.parse_args(argv)
    base = TraverseConfig(swings=args.swings, spacing=args.spacing, irregular=args.irregular,
                          plan_cache=args.plan_cache, planner=args.planner)
    if args.study:
        def progress(i, case):
            print(f'[{i + 1}/{args.study}] seed {case["seed"]}: '
                  f'{"ok" if case["success"] else "FAILED"} '
                  f'({case["swings_completed"]} swings)', flush=True)
        output = run_study(base, args.study, progress=progress)
        print(f'success rate {output["successes"]}/{output["runs"]}')
    else:
        output = run_traverse(base).summary()
        for s in output['swings']:
            print(f'swing {s["index"]}: {"ok" if s["success"] else "FAILED " + s["failure"]} '
                  f'{s["duration_s"]:.2f} s (cycle {s["cycle_s"]:.2f} s) '
                  f'W {s["work_j"]:.1f} J CoT {s["cost_of_transport"]:.3f} '
                  f'peak {s["peak_torque"]:.1f} N m impact {s["impact_loss_j"]:.4f} J '
                  f'rmse {s["tracking_rmse"]:.4f} rad')
        print(f'{output["swings_completed"]}/{args.swings} swings, cost of transport '
              f'{output["cost_of_transport"]:.3f} (RicMonk {RICMONK_COST_OF_TRANSPORT})')
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(output, indent=1, default=float))
    return 0


if __name__ == '__main__':
    sys.exit(main())
