"""``brachiation-run SCENARIO --out DIR``: one closed-loop experiment, recorded and analysed.

Starts the simulator, estimator and controller nodes (one process with a SingleThreadedExecutor by
default; ``--processes`` runs each node as its own process, the way ``ros2 run`` would), plays the
scenario's setpoint schedule, records every loop topic to ``DIR/bag`` (rosbag2, MCAP), stops at
the scenario's end, then analyses the bag: ``DIR/metrics.json``, ``DIR/report.md``, ``DIR/*.png``
and the animation of the robot ``DIR/animation.gif`` and ``DIR/animation.mp4``.

Examples::

    brachiation-run setpoint_4 --out out/demo        # the demo (make run)
    brachiation-run --list                           # the shipped scenarios
    brachiation-run my_scenario.yaml --out out/mine --processes
"""
from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import rclpy

from brachiation_common import topics
from brachiation_common.executors import EXECUTOR_KINDS, make_executor
from brachiation_common.parameters import NodeParameterError
from brachiation_experiments.graph import (LATCHED_TOPICS, REQUIRED_SUBSCRIBERS, STACK,
                                           TOPIC_TYPES, Loop, RunError, RunInterrupted, SimClock,
                                           StopRequest, call_start, collector_node,
                                           spin_until_end, wait_for_graph)
from brachiation_experiments.scenario import Scenario, ScenarioError, load_scenario
from brachiation_experiments.scenario_parameters import node_parameters

__all__ = ['RunError', 'RunInterrupted', 'RunResult', 'find_scenario', 'main', 'node_parameters',
           'run_scenario']

SCENARIO_DIR_ENV = 'BRACHIATION_SCENARIOS'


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


def run_scenario(scenario: Scenario, out_dir: Path, processes: bool | str = False,
                 progress: bool = True, domain_id: int | None = None,
                 analyse: bool = True, executor_kind: str = 'events',
                 collect: bool = False, animate: bool = True) -> RunResult:
    """Run ``scenario`` end to end; write the bag and (``analyse``) the metrics and report.

    ``animate`` (with ``analyse``) also writes ``animation.gif`` and ``animation.mp4``. ``progress`` shows a progress
    bar on a terminal and plain lines otherwise.

    ``executor_kind`` is ``'events'`` (rclpy's experimental EventsExecutor: the default, several
    times faster here) or ``'single'`` (rclpy's SingleThreadedExecutor, the reference: both give
    the same bag, message for message).

    ``processes``: False (the nodes in this process), True (each node its own process) or
    ``'brachiation-stack'`` (:data:`~.graph.STACK`: the three loop nodes composed in one process;
    in lockstep, the same bag as the three processes, message for message).
    """
    offline_only = scenario.faults.offline_only
    if offline_only:
        raise ScenarioError(f'faults.{offline_only[0]}: injected by the offline loop only '
                            '(brachiation_experiments.offline_loop.run_offline), not in a run of '
                            'the nodes')
    params = node_parameters(scenario)
    if scenario.time_mode == 'lockstep':
        # No command before its readers (simulator, estimator, recorder) have matched: one lost
        # at the start would stall the lockstep loop for good (brachiation_control.command_gate).
        readers = REQUIRED_SUBSCRIBERS[topics.EFFORT_COMMANDS]
        params['controller_node']['command_readers'] = readers
    check_node_configs(scenario)    # every value checked as the nodes will, before any write
    out_dir = Path(out_dir)
    bag_path = out_dir / 'bag'
    created = prepare_out_dir(out_dir)
    try:
        (out_dir / 'scenario.json').write_text(json.dumps(
            {'scenario': scenario.name, 'parameters': params}, indent=2, default=str))
        created.append(out_dir / 'scenario.json')
        return _run(scenario, params, out_dir, bag_path, processes, progress, domain_id, analyse,
                    executor_kind, collect, animate, created)
    except (RunInterrupted, KeyboardInterrupt):
        raise                      # the bag of an interrupted run is kept, closed and readable
    except BaseException:
        remove_created(created)    # an error leaves nothing partial behind
        raise


def check_node_configs(scenario: Scenario) -> None:
    """Build the nodes' configs from the scenario's parameters as the nodes will (the same
    declared ranges): a bad value is a :class:`ScenarioError` before anything starts."""
    from brachiation_experiments.offline_loop import loop_configs

    try:
        loop_configs(scenario)
    except (NodeParameterError, ValueError, TypeError) as error:
        raise ScenarioError(f'{scenario.name}: {error}') from None


def prepare_out_dir(out_dir: Path) -> list[Path]:
    """Create the output directory of a run; return what was created (for :func:`remove_created`).

    Raises
    ------
    RunError
        ``out_dir`` is an existing file, holds a ``bag`` already, or cannot be created or
        written (the text says which, for a one-line error).
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise RunError(f'--out {out_dir}: exists and is not a directory')
    if (out_dir / 'bag').exists():
        raise RunError(f'{out_dir / "bag"} exists: choose a new output directory')
    missing = [parent for parent in (out_dir, *out_dir.parents) if not parent.exists()]
    created: list[Path] = list(reversed(missing[-1:]))   # the topmost directory made here
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / '.write-test'
        probe.write_bytes(b'')
        probe.unlink()
    except OSError as error:
        remove_created(created)
        raise RunError(f'--out {out_dir}: cannot write there ({error.strerror or error})') \
            from None
    return created


def remove_created(created: list[Path]) -> None:
    """Remove the files and directories a failed run created (newest first)."""
    import shutil

    for path in reversed(created):
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        elif path.exists():
            path.unlink()


def _run(scenario, params, out_dir, bag_path, processes, progress, domain_id, analyse,
         executor_kind, collect, animate, created) -> RunResult:
    from brachiation_experiments.recorder import BagRecorder
    from brachiation_experiments.setpoint_player import SetpointPlayer

    with StopRequest() as stop:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain_id,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        executor = make_executor(executor_kind, context)
        recorder = BagRecorder(bag_path, TOPIC_TYPES, context=context, latched=LATCHED_TOPICS)
        created.append(bag_path)
        executor.add_node(recorder)
        collector = collector_node(context) if collect else None
        if collector is not None:
            executor.add_node(collector)
        loop = None
        started = time.monotonic()
        try:
            loop = Loop(scenario, params, context, executor, processes, out_dir, domain_id)
            player = SetpointPlayer(list(scenario.setpoints), context=context,
                                    sim_time_origin=scenario.time_mode == 'lockstep',
                                    joint_names=scenario.plant_params().joint_names)
            executor.add_node(player)
            sim_clock = SimClock(recorder, end=scenario.duration - 0.5 * scenario.control_period,
                                 lockstep=scenario.time_mode == 'lockstep')
            wait_for_graph(recorder, executor, loop, stop=stop)
            # The controller must hold the schedule before the first measurement goes out
            # (otherwise it commands zero torque until the transient-local delivery lands).
            if not player.wait_delivered(timeout=10.0):
                raise RunError('the setpoint schedule was not acknowledged by the controller')
            call_start(recorder, executor)
            spin_until_end(scenario, executor, loop, sim_clock, progress, stop)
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

            live_metrics = compute_metrics(run_data_from_messages(
                collector.messages, params=scenario.plant_params()))
        metrics = {}
        if analyse:
            from brachiation_experiments.run_outputs import write_run_outputs

            metrics = write_run_outputs(scenario, bag_path, out_dir, wall_time_s=wall,
                                        animate=animate)
        return RunResult(out_dir, bag_path, metrics, wall, live_metrics)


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
                        help='do not render animation.gif / .mp4 (saves about 10-20 s for 40 s runs)')
    parser.add_argument('--processes', action='store_true',
                        help='run each node in its own process (as ros2 run would)')
    parser.add_argument('--stack', action='store_true',
                        help='run sim, estimator and controller composed in one brachiation-stack '
                        'process')
    parser.add_argument('--executor', choices=EXECUTOR_KINDS, default='events',
                        help="'events': rclpy's experimental EventsExecutor (default, faster); "
                             "'single': SingleThreadedExecutor (the reference)")
    parser.add_argument('--quiet', action='store_true', help='no progress bar or lines')
    args = parser.parse_args(argv)
    # outside a run's StopRequest (loading, analysis) SIGTERM stops as SIGINT does: exit 130
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, signal.default_int_handler)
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
        result = run_scenario(scenario, args.out,
                              processes=STACK if args.stack else args.processes,
                              progress=not args.quiet, executor_kind=args.executor,
                              animate=not args.no_animation)
    except (RunInterrupted, KeyboardInterrupt) as error:
        where = f' ({error})' if str(error) else ''
        print(f'brachiation-run: interrupted{where}; the nodes were stopped and '
              f'{args.out / "bag"} closed (readable with brachiation-analyze)', file=sys.stderr)
        return 130
    except (ScenarioError, RunError, NodeParameterError) as error:
        print(f'brachiation-run: {error}', file=sys.stderr)
        return 2
    from brachiation_experiments.analyze_cli import format_metrics_table

    print(format_metrics_table(result.metrics))
    written = sorted(path.name + ('/' if path.is_dir() else '')
                     for path in result.out_dir.iterdir() if not path.name.endswith('.pickle'))
    print(f'wrote {result.out_dir}/: {", ".join(written)} (start-up and loop took '
          f'{result.wall_time_s:.1f} s; report.md shows the plots)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
