#!/usr/bin/env python3
"""Benchmark of the closed loop over DDS: lockstep throughput and the real-time loop.

Run: ``.venv/bin/python bench/bench_loop.py [--quick] [--only lockstep|realtime]`` (about 18
minutes; ``--quick``: shorter runs, for a smoke check). Writes its figures into ``bench/results.json`` (read-modify-write: other
benchmarks add their own keys) and prints them.

Lockstep (sim → estimator → controller, recorder on, the runner of ``brachiation-run``):
ticks per second of wall time over the loop itself (first to last ground-truth sample, from the
recorder's receive times), with rclpy's SingleThreadedExecutor (the baseline: what the suite used
before) and the EventsExecutor (the default), in one process and with ``--processes``. In one
process the numeric calls (controller ``compute``, filter ``predict``/``update``, plant ``step``
and ``measure``) are timed in place, so that the ROS overhead per tick = wall time per tick −
time inside the numerics can be judged separately from the numerics' speed.

Real time (issue 18): the README's start -- the node executables with their
``config/<node>.yaml`` (``processes``), or ``brachiation-stack`` with the same files
(``composed``) -- with ``brachiation-record`` beside it, ``REALTIME_WARMUP_S`` s of warm-up then a
``REALTIME_S`` s window, at controller rates of 1 kHz, 500 Hz and 250 Hz; then the shipped default
with two busy loops beside it, the real-time option on and off. From the bag and /proc:

- late ticks: ticks that started more than one period after they were due, counted by the
  controller on its own monotonic clock (``overdue_ticks`` on its /diagnostics), in percent;
  cross-checked at the recorder (gaps between ``controller_status`` receive times > 2 periods);
- degraded: the share of ticks in ``MODE_DEGRADED`` (the loop was late and used the
  conservative law);
- simulator real-time factor: simulated time advanced / wall time (ground-truth stamps against
  the recorder's receive times), and the late / dropped steps of its wall-clock lock;
- angle error after settling: max wrapped |θ − θ_d| over the window after ``SETTLE_S``;
- command age: receive time of ``controller_status`` (published with the command, stamped with
  the measurement it answers) − receive time of that measurement, both at the recorder (p50, p99,
  microseconds);
- CPU per process: (utime + stime) from /proc/<pid>/stat over the window / window length, percent
  of one core.

``--only realtime`` runs only this part (about 10 x 75 s = 13 min; ``--quick``: 8 s windows after
4 s, about 2.5 min, written nowhere unless ``--results FILE``).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_io import merge_results  # noqa: E402

from brachiation_model.angles import wrap_angle  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
# Outside the tests' domains (10-209) and the demo's (230).
DOMAIN_ID = int(os.environ.get('BENCH_ROS_DOMAIN_ID', '231'))
LOCKSTEP_S = 4.0      # simulated seconds per lockstep run
REALTIME_S = 60.0     # wall seconds per real-time trial (measurement window; issue 18: 60 s)
REALTIME_WARMUP_S = 10.0   # wall seconds before it (discovery, settling; issue 18: 10 s)
SETTLE_S = 10.0       # the error after settling is taken over the window after this
RECORDED = ['joint_states', 'ground_truth/joint_states', 'state_estimate',
            'effort_controller/commands', 'controller_status']
SETPOINT_1 = np.array([np.pi / 5, 2 * np.pi / 5, np.pi / 2 - np.pi / 5])


# --- lockstep ---------------------------------------------------------------------------------
class NumericsTimer:
    """Wall time spent inside the numeric calls of the nodes (patched in place, this process)."""

    def __init__(self) -> None:
        from brachiation_control.hinf_controller import HInfinityController
        from brachiation_estimator.hinf_filter import HInfinityKalmanFilter
        from brachiation_sim.simulator import Simulator

        self.seconds = 0.0
        self._patched = []
        for cls, names in ((HInfinityController, ('compute',)),
                           (HInfinityKalmanFilter, ('predict', 'update')),
                           (Simulator, ('step', 'measure'))):
            for name in names:
                self._patch(cls, name)

    def _patch(self, cls, name: str) -> None:
        original = getattr(cls, name)
        timer = self

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                timer.seconds += time.perf_counter() - start

        setattr(cls, name, timed)
        self._patched.append((cls, name, original))

    def restore(self) -> None:
        for cls, name, original in self._patched:
            setattr(cls, name, original)


def _receive_times(bag_path: Path, topic: str) -> np.ndarray:
    from rosbags.rosbag2 import Reader

    with Reader(bag_path) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return np.array([t for _, t, _ in reader.messages(connections=connections)]) * 1e-9


def lockstep_run(executor_kind: str, processes: bool, duration: float, substeps: int = 1) -> dict:
    """One lockstep run; ticks/s over the loop, and (in one process) the numerics' share."""
    from brachiation_experiments.run import run_scenario
    from brachiation_experiments.scenario import validate_scenario

    scenario = validate_scenario({
        'name': 'bench_loop', 'duration': duration, 'control_period': 0.001,
        'time_mode': 'lockstep', 'sim_substeps': substeps,
        'setpoints': [{'t': 0.0, 'theta': ['pi/5', '2*pi/5', 'pi/2 - pi/5']},
                      {'t': duration / 2, 'theta': ['pi/4', '2*pi/4', 'pi/2 - pi/4']}]})
    timer = None if processes else NumericsTimer()
    cpu0 = time.process_time()
    try:
        with tempfile.TemporaryDirectory(prefix='bench_loop_') as out:
            run_scenario(scenario, Path(out) / 'run', processes=processes, progress=False,
                         domain_id=DOMAIN_ID, analyse=False, executor_kind=executor_kind)
            t = _receive_times(Path(out) / 'run' / 'bag', '/ground_truth/joint_states')
    finally:
        if timer is not None:
            timer.restore()
    ticks = len(t) - 1
    loop_s = t[-1] - t[0]
    result = {'ticks_per_s': ticks / loop_s, 'wall_us_per_tick': 1e6 * loop_s / ticks}
    if timer is not None:
        # the numerics run inside the loop only: their total is their share of the window
        result['numerics_us_per_tick'] = 1e6 * timer.seconds / ticks
        result['ros_overhead_us_per_tick'] = result['wall_us_per_tick'] - \
            result['numerics_us_per_tick']
        result['process_cpu_s'] = time.process_time() - cpu0
    return result


# --- real time --------------------------------------------------------------------------------
def _cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _diagnostic_counts(messages, name: str) -> list[tuple[float, dict]]:
    """``(receive time, {key: value})`` of every /diagnostics status called ``name``."""
    found = []
    for t, array in messages:
        for status in array.status:
            if status.name == name:
                found.append((t, {kv.key: kv.value for kv in status.values}))
    return found


def _write_params(path: Path, rate: float, realtime: bool) -> Path:
    """A params file: the loop's rate for all three nodes, the real-time option for every node."""
    import yaml
    content = {name: {'ros__parameters': values} for name, values in (
        ('sim_node', {'step_size': 1.0 / rate}), ('estimator_node', {'rate': float(rate)}),
        ('controller_node', {'rate': float(rate)}))}
    if not realtime:
        content['/**'] = {'ros__parameters': {'realtime': {'priority': 0}}}
    path.write_text(yaml.safe_dump(content))
    return path


def realtime_trial(rate: float, window: float, settle: float, deployment: str = 'processes',
                   realtime: bool = True, hogs: int = 0, warmup: float = 4.0) -> dict:
    """The README's start at a controller rate of ``rate`` Hz, ``brachiation-record`` beside it.

    ``deployment``: ``'processes'`` (the three node executables, each with its
    ``config/<node>.yaml``) or ``'composed'`` (``brachiation-stack`` with the same files).
    ``realtime``: the nodes' ``realtime.*`` at their defaults (and the recorder below them), or
    ``realtime.priority: 0`` everywhere. ``hogs``: busy-loop processes started beside it.
    """
    from brachiation_experiments.bagio import typestore

    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID))
    config = REPO / 'config'
    files = []
    for name in ('sim', 'estimator', 'controller'):
        files += ['--params-file', str(config / f'{name}.yaml')]
    with tempfile.TemporaryDirectory(prefix='bench_rt_') as out:
        overrides = ['--params-file', str(_write_params(Path(out) / 'override.yaml', rate,
                                                        realtime))]
        if deployment == 'composed':
            commands = {'brachiation-stack': [str(BIN / 'brachiation-stack'), '--ros-args',
                                              *files, *overrides]}
        elif deployment == 'processes':
            commands = {name: [str(BIN / name), '--ros-args', *files[2 * k:2 * k + 2],
                               *overrides]
                        for k, name in enumerate(('sim_node', 'estimator_node',
                                                  'controller_node'))}
        else:
            raise ValueError(f'deployment must be processes or composed, got {deployment!r}')
        bag = Path(out) / 'bag'
        logs = {name: open(Path(out) / f'{name}.log', 'w') for name in [*commands, 'recorder']}
        hog_procs = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
                     for _ in range(hogs)]
        procs = {'recorder': subprocess.Popen(
            [str(BIN / 'brachiation-record'), *RECORDED, '/diagnostics', '--out', str(bag),
             '--realtime-priority', '40' if realtime else '0'],
            stdout=logs['recorder'], stderr=subprocess.STDOUT, env=env)}
        time.sleep(1.0)  # the recorder first: it subscribes as soon as each topic has a publisher
        for name, command in commands.items():
            procs[name] = subprocess.Popen(command, stdout=logs[name], stderr=subprocess.STDOUT,
                                           env=env)
        try:
            time.sleep(warmup)  # discovery, matching, the first commands (not measured)
            for name, proc in procs.items():
                if proc.poll() is not None:
                    raise RuntimeError(f'{name} exited: {(Path(out) / f"{name}.log").read_text()}')
            cpu0 = {name: _cpu_seconds(p.pid) for name, p in procs.items()}
            wall0 = time.time()
            time.sleep(window)
            cpu1 = {name: _cpu_seconds(p.pid) for name, p in procs.items()}
            wall1 = time.time()
        finally:
            for proc in [*procs.values(), *hog_procs]:
                if proc.poll() is None:
                    proc.send_signal(signal.SIGINT)
            for proc in [*procs.values(), *hog_procs]:
                try:
                    proc.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    proc.kill()
            for log in logs.values():
                log.close()
        cpu = {name: 100.0 * (cpu1[name] - cpu0[name]) / (wall1 - wall0) for name in procs}
        refused = sum(Path(out, f'{name}.log').read_text().count('real-time option refused')
                      for name in logs)
        undecodable = []

        def in_window(topic, margin=0.0):
            """(receive time, message) in the window; an undecodable message is counted (seen
            once at 500 Hz at load ~18, not reproduced) instead of ending the benchmark."""
            from rosbags.rosbag2 import Reader

            store = typestore()
            found = []
            with Reader(bag) as reader:
                connections = [c for c in reader.connections if c.topic == '/' + topic.lstrip('/')]
                for connection, t, raw in reader.messages(connections=connections):
                    if wall0 - margin <= t * 1e-9 <= wall1 + margin:
                        try:
                            found.append((t * 1e-9, store.deserialize_cdr(raw, connection.msgtype)))
                        except Exception:  # rosbags raises several types for a bad message
                            undecodable.append(topic)
            return found

        status = in_window('controller_status')
        truth = in_window('ground_truth/joint_states')
        measured_at = {}
        for t, m in in_window('joint_states'):
            measured_at.setdefault((m.header.stamp.sec, m.header.stamp.nanosec), t)
        # by their nodes' stamps (wall0's clock), not by when the recorder got them: at 1 kHz,
        # starved below the SCHED_FIFO nodes, it got them late or never (NaN late counts)
        diagnostics = [(stamp, m) for _, m in in_window('/diagnostics', margin=float('inf'))
                       if wall0 <= (stamp := m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
                       <= wall1]
    period = 1.0 / rate
    tick_times = np.array([t for t, _ in status])
    gaps = np.diff(tick_times)
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in truth])
    received = np.array([t for t, _ in truth])
    theta = np.array([m.position for _, m in truth])
    settled = received >= wall0 + settle
    error = wrap_angle(theta[settled] - SETPOINT_1)
    ages = [t - measured_at[key] for t, m in status
            if (key := (m.header.stamp.sec, m.header.stamp.nanosec)) in measured_at]
    modes = np.array([m.mode for _, m in status])
    # The controller's own count (its monotonic clock), first to last report in the window.
    timing = _diagnostic_counts(diagnostics, 'brachiation_control: loop timing')
    plant = _diagnostic_counts(diagnostics, 'brachiation_sim: plant')

    def delta(reports, key):
        return int(reports[-1][1][key]) - int(reports[0][1][key]) if len(reports) >= 2 else 0

    ticks = delta(timing, 'ticks')
    sim_rtf = ((float(plant[-1][1]['sim_time_s']) - float(plant[0][1]['sim_time_s']))  # own
               / (plant[-1][0] - plant[0][0])) if len(plant) >= 2 else float('nan')
    return {
        'deployment': deployment, 'realtime_option': realtime, 'hogs': hogs, 'rate_hz': rate,
        'ticks': len(tick_times),
        'expected_ticks': int(round((wall1 - wall0) * rate)),
        'late_pct': 100.0 * delta(timing, 'overdue_ticks') / ticks if ticks else float('nan'),
        'late_pct_at_recorder': 100.0 * float(np.mean(gaps > 2 * period)) if len(gaps) else 100.0,
        'degraded_pct': 100.0 * float(np.mean(modes == 5)) if len(modes) else float('nan'),
        'realtime_factor': float((stamps[-1] - stamps[0]) / (received[-1] - received[0])),
        'realtime_factor_at_sim': sim_rtf,
        # below 100: a starved recorder, its receive-time figures above are not the loop's
        'recorder_status_pct': 100.0 * (len(tick_times) / (wall1 - wall0))
        / (ticks / (timing[-1][0] - timing[0][0])) if ticks else float('nan'),
        'sim_late_steps': delta(plant, 'late_steps'),
        'sim_dropped_steps': delta(plant, 'dropped_steps'),
        'max_error_rad': float(np.max(np.abs(error))) if error.size else float('nan'),
        'command_age_us_p50': float(np.percentile(ages, 50) * 1e6),
        'command_age_us_p99': float(np.percentile(ages, 99) * 1e6),
        'cpu_pct': {name: round(value, 1) for name, value in cpu.items()},
        'realtime_refused_warnings': refused,
        'undecodable_messages': len(undecodable),
    }


def realtime_table(window: float, settle: float, warmup: float, rates=(1000.0, 500.0, 250.0)
                   ) -> dict:
    """Every real-time key of issue 18 (item 7): deployments x rates, the default start, loaded.

    The default start is the README's (three processes, shipped defaults, recorder beside it);
    ``realtime_loaded_*`` the same with two busy loops on the two cores, the real-time option
    on, and ``realtime_loaded_off_*`` with it off (the degraded mode must carry the loop).
    """
    from brachiation_control.controller_settings import ControllerNodeSettings

    default_rate = ControllerNodeSettings().rate
    figures, trials = {}, {}

    def run(label, **kwargs):
        trial = realtime_trial(window=window, settle=settle, warmup=warmup, **kwargs)
        trials[label] = trial
        print(f'  {label:28s} late {trial["late_pct"]:6.2f} % (recorder {trial["late_pct_at_recorder"]:.2f} %), '
              f'degraded {trial["degraded_pct"]:.1f} %, RTF {trial["realtime_factor"]:.3f} '
              f'(late steps {trial["sim_late_steps"]}, dropped {trial["sim_dropped_steps"]}), max error '
              f'{trial["max_error_rad"]:.1e} rad, age p50/p99 {trial["command_age_us_p50"]:.0f}/'
              f'{trial["command_age_us_p99"]:.0f} us, CPU {trial["cpu_pct"]}', flush=True)
        return trial

    for deployment in ('processes', 'composed'):
        for rate in rates:
            trial = run(f'{deployment} {rate:g} Hz', rate=rate, deployment=deployment)
            figures[f'realtime_{deployment}_{rate:g}_late_pct'] = round(trial['late_pct'], 3)
            figures[f'realtime_{deployment}_{rate:g}_rtf'] = round(trial['realtime_factor'], 4)
    default = trials.get(f'processes {default_rate:g} Hz') or \
        run(f'processes {default_rate:g} Hz', rate=default_rate)
    loaded = run('loaded, option on', rate=default_rate, hogs=2)
    loaded_off = run('loaded, option off', rate=default_rate, hogs=2, realtime=False)
    figures.update({
        'realtime_default_late_pct': round(default['late_pct'], 3),
        'realtime_default_rtf': round(default['realtime_factor'], 4),
        'realtime_default_max_error_rad': default['max_error_rad'],
        'realtime_loaded_late_pct': round(loaded['late_pct'], 3),
        'realtime_loaded_rtf': round(loaded['realtime_factor'], 4),
        'realtime_loaded_max_error_rad': loaded['max_error_rad'],
        'realtime_loaded_off_max_error_rad': loaded_off['max_error_rad'],
        'realtime_loaded_off_degraded_pct': round(loaded_off['degraded_pct'], 2),
        'cpu_pct_per_process_default': default['cpu_pct'],
        'command_age_us_p50': round(default['command_age_us_p50'], 1),
        'command_age_us_p99': round(default['command_age_us_p99'], 1),
        'realtime_default_rate_hz': default_rate,
        'realtime_trials': trials,
        'realtime_window_s': window, 'realtime_warmup_s': warmup,
    })
    return figures


# --- results ----------------------------------------------------------------------------------
def machine() -> dict:
    model = 'unknown'
    for line in Path('/proc/cpuinfo').read_text().splitlines():
        if line.startswith('model name'):
            model = line.split(':', 1)[1].strip()
            break
    return {'cores': os.cpu_count(), 'cpu_model': model, 'python': platform.python_version(),
            'load_average_1min_at_start': os.getloadavg()[0]}


def make_run_seconds() -> dict:
    """Wall time of the demo ``make run`` runs (``brachiation-run setpoint_4``, analysis too):
    ``{'total': s, 'loop': s, 'rest': s}``, the loop's share from ``metrics.json``
    (``wall_time_s``: start of the nodes to the end of the loop), the rest being the start-up
    of the interpreter and the analysis (bag reading, metrics, plots, animation)."""
    with tempfile.TemporaryDirectory(prefix='bench_make_run_') as out:
        start = time.monotonic()
        subprocess.run([str(BIN / 'brachiation-run'), 'setpoint_4', '--out', f'{out}/demo',
                        '--quiet'], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID)))
        total = time.monotonic() - start
        loop = json.loads((Path(out) / 'demo' / 'metrics.json').read_text())['wall_time_s']
        return {'total': total, 'loop': loop, 'rest': total - loop}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='short runs (smoke check)')
    parser.add_argument('--skip-make-run', action='store_true', help='do not time make run')
    parser.add_argument('--only', choices=('all', 'lockstep', 'realtime', 'default'),
                        default='all', help='run only the lockstep part, the real-time table, or '
                        'one start of the README (default rate; with --window, --hogs, --off)')
    parser.add_argument('--window', type=float, default=None, help='real-time window [s]')
    parser.add_argument('--hogs', type=int, default=0, help='--only default: busy loops beside')
    parser.add_argument('--off', action='store_true', help='--only default: realtime.priority 0')
    parser.add_argument('--results', type=Path, default=None,
                        help='merge the figures into this JSON file (default: bench/results.json; '
                        'with --quick: none unless given)')
    args = parser.parse_args(argv)
    lockstep_s, window, warmup = (1.0, 8.0, 4.0) if args.quick else \
        (LOCKSTEP_S, REALTIME_S, REALTIME_WARMUP_S)
    window = args.window or window
    settle = min(SETTLE_S, window / 2)
    info = machine()
    figures: dict = {}
    if args.only == 'default':
        from brachiation_control.controller_settings import ControllerNodeSettings

        trial = realtime_trial(ControllerNodeSettings().rate, window, settle, hogs=args.hogs,
                               realtime=not args.off, warmup=warmup)
        print(json.dumps(trial, indent=1))
        figures[f'realtime_start_{window:g}s_hogs{args.hogs}_{"off" if args.off else "on"}'] = trial
    if args.only in ('all', 'lockstep'):
        lockstep_part(figures, info, lockstep_s)
    if args.only in ('all', 'realtime'):
        print(f'real time, the README\'s start + brachiation-record, {window:g} s each after '
              f'{warmup:g} s (load {os.getloadavg()[0]:.2f}):', flush=True)
        table = realtime_table(window, settle, warmup)
        figures.update(table)
        one_khz = table['realtime_trials']['processes 1000 Hz']
        figures.update({   # the keys of issue 9, from the same trials
            'realtime_1khz_late_pct': table['realtime_processes_1000_late_pct'],
            'realtime_500hz_late_pct': table['realtime_processes_500_late_pct'],
            'realtime_factor_1khz': table['realtime_processes_1000_rtf'],
            'realtime_1khz_max_error_rad': one_khz['max_error_rad'],
            'cpu_pct_per_node': one_khz['cpu_pct'],
        })
    if not args.skip_make_run and args.only == 'all':
        make_run = make_run_seconds()
        figures['make_run_s'] = round(make_run['total'], 1)
        figures['make_run_loop_s'] = round(make_run['loop'], 1)
        figures['make_run_startup_and_analysis_s'] = round(make_run['rest'], 1)
        print(f'make run (brachiation-run setpoint_4, 40 s simulated): {figures["make_run_s"]} s '
              f'(loop {make_run["loop"]:.1f} s, start-up and analysis {make_run["rest"]:.1f} s)')
    info['load_average_1min_at_end'] = os.getloadavg()[0]
    figures['machine'] = {'cores': info['cores'], 'cpu_model': info['cpu_model']}
    figures['date'] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')
    figures['loop_load_average_1min'] = [info['load_average_1min_at_start'],
                                         info['load_average_1min_at_end']]
    target = args.results if args.results is not None else (None if args.quick else
                                                             merge_results.__defaults__[0])
    if target is not None:
        merge_results(figures, target)
        print(f'wrote {target}')
    return 0


def lockstep_part(figures: dict, info: dict, lockstep_s: float) -> None:
    """The lockstep figures (throughput, numerics' share, cost by substeps) into ``figures``."""

    print(f'lockstep, {lockstep_s:g} s simulated at 1 kHz, recorder on '
          f'(load {info["load_average_1min_at_start"]:.2f}):')
    runs = {}
    for processes in (False, True):
        for kind in ('single', 'events'):
            runs[kind, processes] = run = lockstep_run(kind, processes, lockstep_s)
            extra = '' if processes else (
                f', numerics {run["numerics_us_per_tick"]:.0f} us/tick, ROS overhead '
                f'{run["ros_overhead_us_per_tick"]:.0f} us/tick')
            print(f'  {kind:6s} {"processes" if processes else "one process":11s} '
                  f'{run["ticks_per_s"]:7.0f} ticks/s ({run["wall_us_per_tick"]:.0f} us/tick{extra})')
    events, single = runs['events', False], runs['single', False]
    figures.update({
        'lockstep_ticks_per_s': round(events['ticks_per_s'], 1),
        'lockstep_ticks_per_s_processes': round(runs['events', True]['ticks_per_s'], 1),
        'lockstep_ticks_per_s_baseline_single_executor': round(single['ticks_per_s'], 1),
        'lockstep_speedup_vs_single_executor': round(events['ticks_per_s'] / single['ticks_per_s'], 2),
        'lockstep_numerics_us_per_tick': round(events['numerics_us_per_tick'], 1),
        'lockstep_ros_overhead_us_per_tick': round(events['ros_overhead_us_per_tick'], 1),
        'lockstep_ros_overhead_us_per_tick_baseline': round(single['ros_overhead_us_per_tick'], 1),
        # Wall time per tick in units of the numerics' time per tick of the same run: both are
        # stretched alike by a loaded machine, so this ratio compares runs taken at other loads.
        'lockstep_wall_per_numerics': round(events['wall_us_per_tick'] /
                                            events['numerics_us_per_tick'], 2),
        'lockstep_wall_per_numerics_baseline': round(single['wall_us_per_tick'] /
                                                     single['numerics_us_per_tick'], 2),
    })

    print('cost per tick against the simulator substeps (lockstep, one process, events):')
    substep_rows = {}
    for substeps in (1, 4, 16):
        run = lockstep_run('events', False, min(lockstep_s, 2.0), substeps=substeps)
        substep_rows[str(substeps)] = {k: round(run[k], 1) for k in (
            'wall_us_per_tick', 'numerics_us_per_tick', 'ros_overhead_us_per_tick')}
        print(f'  substeps {substeps:2d}: {run["wall_us_per_tick"]:.0f} us/tick, numerics '
              f'{run["numerics_us_per_tick"]:.0f}, ROS {run["ros_overhead_us_per_tick"]:.0f}')
    figures['lockstep_cost_by_substeps'] = substep_rows


if __name__ == '__main__':
    sys.exit(main())
