"""``brachiation-run SCENARIO --out DIR``: one closed-loop experiment, recorded and analysed.

Starts the simulator, estimator and controller nodes (one process with a SingleThreadedExecutor by
default; ``--processes`` runs each node as its own process, the way ``ros2 run`` would), plays the
scenario's setpoint schedule, records every loop topic to ``DIR/bag`` (rosbag2, MCAP), stops at
the scenario's end, then analyses the bag: ``DIR/metrics.json``, ``DIR/report.md``, ``DIR/*.png``
and the animation of the robot ``DIR/animation.gif``.

Examples::

    brachiation-run setpoint_4 --out out/demo        # the demo (make run)
    brachiation-run --list                           # the shipped scenarios
    brachiation-run my_scenario.yaml --out out/mine --processes
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

from brachiation_common.conversions import stamp_to_seconds
from brachiation_experiments.scenario import Scenario, ScenarioError, load_scenario

SCENARIO_DIR_ENV = 'BRACHIATION_SCENARIOS'
NODE_MODULES = {
    'sim_node': 'brachiation_sim.sim_node',
    'estimator_node': 'brachiation_estimator.estimator_node',
    'controller_node': 'brachiation_control.controller_node',
}
# What a run records: topic -> type.
TOPIC_TYPES = {
    'ground_truth/joint_states': 'sensor_msgs/msg/JointState',
    'joint_states': 'sensor_msgs/msg/JointState',
    'state_estimate': 'brachiation_msgs/msg/StateEstimate',
    'estimated_joint_states': 'sensor_msgs/msg/JointState',
    'controller_status': 'brachiation_msgs/msg/ControllerStatus',
    'effort_controller/commands': 'std_msgs/msg/Float64MultiArray',
    'setpoint': 'sensor_msgs/msg/JointState',
    'robot_markers': 'visualization_msgs/msg/MarkerArray',
    'robot_description': 'std_msgs/msg/String',
}
# Published once (transient local) by a node that starts after the recorder.
LATCHED_TOPICS = ('robot_description',)
# Matched subscribers each loop topic needs before the simulation starts (recorder included).
REQUIRED_SUBSCRIBERS = {'joint_states': 2, 'ground_truth/joint_states': 1, 'state_estimate': 2,
                        'effort_controller/commands': 3, 'controller_status': 1,
                        'estimated_joint_states': 1, 'setpoint': 2}


class RunError(RuntimeError):
    """The experiment could not be run to its end (a node failed, the loop stalled)."""


class RunInterrupted(RunError):
    """Ctrl-C / SIGTERM during a run: the nodes were stopped and the bag closed (readable)."""


class _StopRequest:
    """SIGINT/SIGTERM set a flag instead of raising, so that the clean-up is never cut short."""

    def __init__(self) -> None:
        self.requested = False
        self._previous = {}

    def __enter__(self) -> '_StopRequest':
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._request)
        return self

    def _request(self, *_) -> None:
        self.requested = True

    def check(self, where: str) -> None:
        if self.requested:
            raise RunInterrupted(f'interrupted {where}')

    def __exit__(self, *_) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def scenario_dirs() -> list[Path]:
    """Where bare scenario names are looked up: ``$BRACHIATION_SCENARIOS``, the repository's
    ``config/scenarios``, the installed package's share directory (in this order)."""
    candidates = []
    if os.environ.get(SCENARIO_DIR_ENV):
        candidates.append(Path(os.environ[SCENARIO_DIR_ENV]))
    candidates.append(Path(__file__).resolve().parents[3] / 'config' / 'scenarios')
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('brachiation_experiments'))
                          / 'config' / 'scenarios')
    except (ImportError, LookupError, ValueError, OSError):  # no ament index (plain venv)
        pass
    return candidates


def find_scenario(name_or_path: str) -> Path:
    """A scenario file from a path or a bare name in the shipped ``config/scenarios``."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    candidates = scenario_dirs()
    for directory in candidates:
        for candidate in (directory / name_or_path, directory / f'{name_or_path}.yaml'):
            if candidate.is_file():
                return candidate
    raise ScenarioError(f'scenario {name_or_path!r} not found (looked in '
                        f'{[str(c) for c in candidates]}); brachiation-run --list shows the '
                        'shipped ones, or give a path to a YAML file')


def list_scenarios() -> list[tuple[str, str, Path]]:
    """``(name, one-line description, file)`` of every scenario found by name, first dir wins."""
    found: dict[str, tuple[str, str, Path]] = {}
    for directory in scenario_dirs():
        for path in sorted(directory.glob('*.yaml')) if directory.is_dir() else []:
            if path.stem in found:
                continue
            try:
                scenario = load_scenario(path)
                found[path.stem] = (path.stem, scenario.description.splitlines()[0]
                                    if scenario.description else '', path)
            except ScenarioError as error:
                found[path.stem] = (path.stem, f'INVALID: {error}', path)
    return sorted(found.values())


def node_parameters(scenario: Scenario) -> dict[str, dict]:
    """Parameter values of every node for ``scenario`` (validated against their declarations)."""
    from brachiation_control.controller_node import PARAMETER_SPECS as CONTROLLER_SPECS
    from brachiation_estimator.estimator_node import PARAMETER_SPECS as ESTIMATOR_SPECS

    lockstep = scenario.time_mode == 'lockstep'
    sim = {
        'time_mode': scenario.time_mode, 'step_size': scenario.control_period,
        'substeps': scenario.sim_substeps, 'initial_state': list(scenario.initial_state),
        'angle_noise_sigma': scenario.angle_sigma, 'seed': scenario.seed,
        'autostart': False, 'end_time': scenario.duration,
    }
    for key, value in scenario.plant.items():
        sim[f'plant.{key}'] = list(value) if isinstance(value, tuple) else float(value)
    if scenario.disturbance is not None:
        sim['disturbance.torque'] = list(scenario.disturbance.torque)
        sim['disturbance.start'] = scenario.disturbance.start
        sim['disturbance.end'] = scenario.disturbance.end
    estimator = {'rate': 1.0 / scenario.control_period}
    controller = {'tick_mode': 'on_estimate' if lockstep else 'timer',
                  'rate': 1.0 / scenario.control_period, 'use_default_setpoint': False}
    for section, target, specs in (('estimator', estimator, ESTIMATOR_SPECS),
                                   ('controller', controller, CONTROLLER_SPECS)):
        declared = {spec.name: spec for spec in specs}
        for key, value in getattr(scenario, section).items():
            if key not in declared:
                raise ScenarioError(f'unknown key {section}.{key} (not a parameter of the '
                                    f'{section} node; see the README)')
            default = declared[key].default
            target[key] = float(value) if isinstance(default, float) else \
                ([float(v) for v in value] if isinstance(default, list) else value)
    return {'sim_node': sim, 'estimator_node': estimator, 'controller_node': controller}


def _overrides(values: dict) -> list[Parameter]:
    return [Parameter(name, value=value) for name, value in values.items()]


@dataclass
class RunResult:
    """Where a run wrote its outputs, and its metrics.

    ``live_metrics`` (with ``collect=True``) are computed from the messages a subscriber received
    live during the run, independently of the bag: they must equal ``metrics``.
    """

    out_dir: Path
    bag_path: Path
    metrics: dict
    wall_time_s: float
    live_metrics: dict | None = None


def _collector(context):
    """A node that keeps every message of the analysed topics, as received (rclpy types)."""
    from brachiation_common.qos import SETPOINT_QOS
    from brachiation_experiments.recorder import RECORD_QOS, message_class

    node = rclpy.create_node('run_collector', context=context)
    node.messages = {}
    for topic in ('ground_truth/joint_states', 'setpoint', 'state_estimate', 'controller_status'):
        node.messages[topic] = []
        node.create_subscription(message_class(TOPIC_TYPES[topic]), topic,
                                 node.messages[topic].append,
                                 SETPOINT_QOS if topic == 'setpoint' else RECORD_QOS)
    return node


class _Loop:
    """The nodes of one run, in this process or as child processes."""

    def __init__(self, scenario: Scenario, params: dict, context, executor, processes: bool,
                 out_dir: Path, domain_id: int | None) -> None:
        self.processes: list[subprocess.Popen] = []
        self.nodes = []
        if processes:
            env = dict(os.environ)
            if domain_id is not None:
                env['ROS_DOMAIN_ID'] = str(domain_id)
            param_dir = out_dir / 'params'
            param_dir.mkdir(parents=True, exist_ok=True)
            for name, module in NODE_MODULES.items():
                path = param_dir / f'{name}.yaml'
                path.write_text(yaml.safe_dump({name: {'ros__parameters': _nested(params[name])}}))
                log = open(out_dir / f'{name}.log', 'w')
                self.processes.append(subprocess.Popen(
                    [sys.executable, '-m', module, '--ros-args', '--params-file', str(path)],
                    stdout=log, stderr=subprocess.STDOUT, env=env))
        else:
            from brachiation_control.controller_node import ControllerNode
            from brachiation_estimator.estimator_node import EstimatorNode
            from brachiation_sim.sim_node import SimNode

            for cls, name in ((EstimatorNode, 'estimator_node'),
                              (ControllerNode, 'controller_node'), (SimNode, 'sim_node')):
                node = cls(context=context, parameter_overrides=_overrides(params[name]))
                executor.add_node(node)
                self.nodes.append(node)

    def check_alive(self) -> None:
        for process in self.processes:
            if process.poll() is not None:
                raise RunError(f'{process.args[2]} exited with code {process.returncode} '
                               '(see its log in the output directory)')

    def stop(self, executor) -> None:
        for process in self.processes:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in self.processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        for node in self.nodes:
            executor.remove_node(node)
            node.destroy_node()


def _nested(flat: dict) -> dict:
    """``{'plant.m1': 1.0}`` → ``{'plant': {'m1': 1.0}}`` for a params file."""
    tree: dict = {}
    for key, value in flat.items():
        *groups, leaf = key.split('.')
        node = tree
        for group in groups:
            node = node.setdefault(group, {})
        node[leaf] = value
    return tree


def run_scenario(scenario: Scenario, out_dir: Path, processes: bool = False,
                 progress: bool = True, domain_id: int | None = None,
                 analyse: bool = True, executor_kind: str = 'single',
                 collect: bool = False, animate: bool = True) -> RunResult:
    """Run ``scenario`` end to end; write the bag and (``analyse``) the metrics and report.

    ``animate`` (with ``analyse``) also writes ``animation.gif``. ``progress`` shows a progress
    bar on a terminal and plain lines otherwise.

    ``executor_kind`` is ``'single'`` (rclpy's SingleThreadedExecutor) or ``'events'`` (rclpy's
    experimental EventsExecutor, about 1.4x faster here).
    """
    from brachiation_experiments.recorder import BagRecorder
    from brachiation_experiments.setpoint_player import SetpointPlayer

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bag_path = out_dir / 'bag'
    if bag_path.exists():
        raise RunError(f'{bag_path} exists: choose a new output directory')
    params = node_parameters(scenario)
    (out_dir / 'scenario.json').write_text(json.dumps(
        {'scenario': scenario.name, 'parameters': params}, indent=2, default=str))

    with _StopRequest() as stop:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain_id,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        if executor_kind == 'events':
            from rclpy.experimental import EventsExecutor
            executor = EventsExecutor(context=context)
        else:
            executor = SingleThreadedExecutor(context=context)
        recorder = BagRecorder(bag_path, TOPIC_TYPES, context=context, latched=LATCHED_TOPICS)
        executor.add_node(recorder)
        collector = _collector(context) if collect else None
        if collector is not None:
            executor.add_node(collector)
        loop = None
        started = time.monotonic()
        sim_time = [0.0]
        try:
            loop = _Loop(scenario, params, context, executor, processes, out_dir, domain_id)
            player = SetpointPlayer(list(scenario.setpoints), context=context,
                                    sim_time_origin=scenario.time_mode == 'lockstep')
            executor.add_node(player)
            player.create_subscription(
                ClockMsg, '/clock', lambda m: sim_time.__setitem__(0, stamp_to_seconds(m.clock)),
                10)
            _wait_for_graph(recorder, executor, loop, timeout=30.0, stop=stop)
            # The controller must hold the schedule before the first measurement goes out
            # (otherwise it commands zero torque until the transient-local delivery lands).
            if not player.wait_delivered(timeout=10.0):
                raise RunError('the setpoint schedule was not acknowledged by the controller')
            _call_start(recorder, executor)
            _spin_until_end(scenario, executor, loop, sim_time, progress, stop)
            settle = time.monotonic() + 0.5  # let the last estimate/command/status arrive
            while time.monotonic() < settle:
                executor.spin_once(timeout_sec=0.02)
        finally:
            if loop is not None:
                loop.stop(executor)
            recorder.close()
            # Destroy every node of this run explicitly: a node that outlived its run (e.g. the
            # setpoint player, whose schedule is transient-local) would reach the next run's
            # controller in the same process.
            for node in list(executor.get_nodes()):
                executor.remove_node(node)
                node.destroy_node()
            executor.shutdown()
            context.try_shutdown()
        wall = time.monotonic() - started
        live_metrics = None
        if collector is not None:
            from brachiation_experiments.analysis import compute_metrics
            from brachiation_experiments.bag_analysis import run_data_from_messages

            live_metrics = compute_metrics(run_data_from_messages(collector.messages))
        metrics = {}
        if analyse:
            from brachiation_experiments.report import write_run_outputs

            metrics = write_run_outputs(scenario, bag_path, out_dir, wall_time_s=wall,
                                        animate=animate)
        return RunResult(out_dir, bag_path, metrics, wall, live_metrics)


def _wait_for_graph(recorder, executor, loop: _Loop, timeout: float, stop: _StopRequest) -> None:
    deadline = time.monotonic() + timeout
    while True:
        stop.check('while the nodes were connecting')
        loop.check_alive()
        missing = {topic: need for topic, need in REQUIRED_SUBSCRIBERS.items()
                   if recorder.count_subscribers(topic) < need}
        if not any(info.node_name == 'controller_node'
                   for info in recorder.get_subscriptions_info_by_topic('/setpoint')):
            missing['setpoint (controller_node)'] = 1
        if not missing and recorder.count_publishers('joint_states') >= 1:
            break
        if time.monotonic() > deadline:
            raise RunError(f'the nodes did not connect within {timeout} s: {missing}')
        executor.spin_once(timeout_sec=0.05)
    settle = time.monotonic() + 0.3  # discovery seen → let the matching finish
    while time.monotonic() < settle:
        executor.spin_once(timeout_sec=0.02)


def _call_start(node, executor) -> None:
    client = node.create_client(Trigger, '/sim_node/start')
    if not client.wait_for_service(timeout_sec=10.0):
        raise RunError('sim_node/start service not available')
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=10.0)
    if not future.done() or not future.result().success:
        raise RunError('sim_node did not start')
    node.destroy_client(client)


def _spin_until_end(scenario: Scenario, executor, loop: _Loop, sim_time: list,
                    progress: bool, stop: _StopRequest) -> None:
    end = scenario.duration - 0.5 * scenario.control_period
    started = time.monotonic()
    last_change, last_time = started, -1.0
    bar = _Progress(scenario.name, scenario.duration) if progress else None
    while sim_time[0] < end:
        stop.check(f'at t = {sim_time[0]:.3f} s')
        executor.spin_once(timeout_sec=0.05)
        now = time.monotonic()
        if sim_time[0] != last_time:
            last_change, last_time = now, sim_time[0]
        elif now - last_change > 10.0:
            loop.check_alive()
            raise RunError(f'the loop stalled at t = {sim_time[0]:.3f} s')
        if bar is not None:
            bar.update(sim_time[0], now - started)
        if loop.processes and int(now) != int(now - 0.05):
            loop.check_alive()
    if bar is not None:
        bar.close()


class _Progress:
    """Simulated time, real-time factor and ETA: a tqdm bar on a terminal, else a plain line at
    every tenth of the run (logs and pipes stay readable)."""

    def __init__(self, name: str, duration: float, stream=None) -> None:
        self.name, self.duration = name, duration
        self.stream = stream or sys.stdout
        self._next_line = 0.1
        self._bar = None
        if self.stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=duration, desc=name, unit='s', file=self.stream, leave=True,
                             bar_format='{desc}: {percentage:3.0f}%|{bar}| t = {n:.2f} / '
                                        '{total:g} s [{elapsed} < {remaining}{postfix}]',
                             mininterval=0.2, postfix='x0.00 real time')

    def update(self, sim_time: float, wall: float) -> None:
        """Show the run at ``sim_time`` [s] after ``wall`` [s] of wall time."""
        factor = sim_time / max(wall, 1e-9)
        if self._bar is not None:
            if sim_time > self._bar.n:
                self._bar.set_postfix_str(f'x{factor:.2f} real time', refresh=False)
                self._bar.update(sim_time - self._bar.n)
        elif sim_time >= self._next_line * self.duration:
            eta = (self.duration - sim_time) / factor if factor > 0 else float('inf')
            print(f'  {self.name}: t = {sim_time:6.2f} / {self.duration:g} s '
                  f'({wall:5.1f} s wall, x{factor:.2f} real time, ETA {eta:4.0f} s)',
                  file=self.stream, flush=True)
            self._next_line += 0.1

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``brachiation-run``."""
    from brachiation_common.cli import command_parser

    parser = command_parser('brachiation-run', __doc__, [
        ('brachiation-run setpoint_4 --out out/demo', 'the demo of make run'),
        ('brachiation-run --list', 'the shipped scenarios'),
        ('brachiation-run my.yaml --out out/mine --processes', 'each node its own process')])
    parser.add_argument('scenario', nargs='?',
                        help='scenario YAML, or the name of a shipped one (see --list)')
    parser.add_argument('--out', type=Path, help='output directory (required for a run)')
    parser.add_argument('--list', action='store_true',
                        help='list the scenarios found by name, with their descriptions, and exit')
    parser.add_argument('--no-animation', action='store_true',
                        help='do not render animation.gif (saves about 10-20 s for 40 s runs)')
    parser.add_argument('--processes', action='store_true',
                        help='run each node in its own process (as ros2 run would)')
    parser.add_argument('--executor', choices=['single', 'events'], default='single',
                        help="'single': SingleThreadedExecutor; 'events': rclpy's experimental "
                             'EventsExecutor (faster)')
    parser.add_argument('--quiet', action='store_true', help='no progress bar or lines')
    args = parser.parse_args(argv)
    if args.list:
        scenarios = list_scenarios()
        width = max((len(name) for name, _, _ in scenarios), default=0)
        for name, description, _ in scenarios:
            print(f'{name:<{width}}  {description}')
        return 0
    if args.scenario is None or args.out is None:
        parser.print_usage(sys.stderr)
        print('brachiation-run: give a SCENARIO and --out DIR, e.g. brachiation-run setpoint_4 '
              '--out out/demo (brachiation-run --list shows the scenarios)', file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(find_scenario(args.scenario))
        result = run_scenario(scenario, args.out, processes=args.processes,
                              progress=not args.quiet, executor_kind=args.executor,
                              animate=not args.no_animation)
    except RunInterrupted as error:
        print(f'brachiation-run: {error}; the nodes were stopped and {args.out / "bag"} closed '
              '(readable with brachiation-analyze)', file=sys.stderr)
        return 130
    except (ScenarioError, RunError) as error:
        print(f'brachiation-run: {error}', file=sys.stderr)
        return 2
    from brachiation_experiments.analyze import format_metrics_table

    print(format_metrics_table(result.metrics))
    print(f'wrote {result.out_dir}/ (bag/, metrics.json, report.md, plots'
          f'{"" if args.no_animation else ", animation.gif"}) in {result.wall_time_s:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
