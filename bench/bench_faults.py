#!/usr/bin/env python3
"""Faults injected into the real-time loop of the three nodes (each its own process, default
parameters, as the README starts them): what happens, and how long the loop takes to recapture.

Usage: ``ROS_DOMAIN_ID=226 .venv/bin/python bench/bench_faults.py [--outage 1.0]``

The loop first settles on the default setpoint (the paper's setpoint 1). Then, one after another:

- ``estimator_restart``: ``estimator_node`` stopped (SIGTERM) for ``--outage`` s, then started again;
- ``controller_restart``: ``controller_node`` stopped for ``--outage`` s, then started again;
- ``stale_command_burst``: 200 stale commands (zero torque, as an old recording would replay) sent
  at once on ``effort_controller/commands``;

``--only offline``: no ROS; every fault of the catalogue (dropout, delay, stuck sensor, noise
spikes, estimator divergence, actuator 2 stuck at zero, Riccati failure, stale commands)
injected from its scenario into the offline loop of the nodes' cores
(:mod:`brachiation_experiments.fault_study`: deterministic, independent of the load), merged
under ``faults_offline``; ``--only dds``: the node restarts and the burst only.

For each: the controller modes seen during the fault, the largest angle error [rad] from the
setpoint (ground truth), and the recapture time [s]: from the end of the fault (restart, or the
burst) until every angle is within ``TOLERANCE`` of the setpoint and stays there for ``HOLD`` s.
A wall-clock measurement: it depends on the machine's load (reported with the numbers). Results
are merged into ``bench/results.json`` under ``faults``.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from brachiation_common.qos import LOOP_PUBLISHER_QOS, LOOP_QOS
from brachiation_model.paper import SETPOINT_1
from brachiation_msgs.msg import ControllerStatus
from results_io import merge_results

TOLERANCE = 0.02  # rad
HOLD = 0.5        # s
TIMEOUT = 40.0    # s per phase
BIN = Path(sys.executable).parent
MODE_NAMES = {ControllerStatus.MODE_IDLE: 'idle', ControllerStatus.MODE_ACTIVE: 'active',
              ControllerStatus.MODE_FAULT: 'fault', ControllerStatus.MODE_HOLD: 'hold',
              ControllerStatus.MODE_FALLBACK: 'fallback'}


class Observer:
    def __init__(self) -> None:
        self.node = rclpy.create_node('fault_bench')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.error = np.inf
        self.modes: set = set()
        self.node.create_subscription(JointState, 'ground_truth/joint_states', self._truth,
                                      LOOP_QOS)
        self.node.create_subscription(ControllerStatus, 'controller_status',
                                      lambda s: self.modes.add(s.mode), LOOP_QOS)
        self.commands = self.node.create_publisher(Float64MultiArray, 'effort_controller/commands',
                                                   LOOP_PUBLISHER_QOS)
        self.peak = 0.0

    def _truth(self, msg: JointState) -> None:
        self.error = float(np.max(np.abs(np.subtract(msg.position, SETPOINT_1))))
        self.peak = max(self.peak, self.error)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def settle(self) -> float:
        """Seconds until the error stays below TOLERANCE for HOLD s (inf: not within TIMEOUT)."""
        start = time.monotonic()
        inside = None
        while time.monotonic() - start < TIMEOUT:
            self.executor.spin_once(timeout_sec=0.01)
            if self.error < TOLERANCE:
                inside = inside or time.monotonic()
                if time.monotonic() - inside >= HOLD:
                    return inside - start
            else:
                inside = None
        return float('inf')


def _seconds(value: float):
    """Rounded seconds, or None (valid JSON) for "not within TIMEOUT"."""
    return round(value, 3) if np.isfinite(value) else None


def start(name: str) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / name)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=dict(os.environ))


def stop(process: subprocess.Popen) -> None:
    process.send_signal(signal.SIGTERM)
    process.wait(timeout=20)


def restart_fault(observer: Observer, processes: dict, name: str, outage: float) -> dict:
    observer.modes.clear()
    observer.peak = observer.error
    process = processes[name]
    process.send_signal(signal.SIGTERM)
    while process.poll() is None:       # spinning: the statuses of the outage are all seen
        observer.spin_for(0.01)
    observer.spin_for(outage)
    processes[name] = start(name)
    recapture = observer.settle()
    return {'modes_seen': sorted(MODE_NAMES[m] for m in observer.modes),
            'peak_angle_error_rad': round(observer.peak, 4), 'recapture_s': _seconds(recapture)}


def burst_fault(observer: Observer) -> dict:
    observer.modes.clear()
    observer.peak = observer.error
    for _ in range(200):
        observer.commands.publish(Float64MultiArray(data=[0.0, 0.0]))
    recapture = observer.settle()
    return {'peak_angle_error_rad': round(observer.peak, 4), 'recapture_s': _seconds(recapture)}


def offline_faults() -> dict:
    """Every fault of the catalogue through the offline loop (``fault_study``)."""
    import dataclasses

    from brachiation_experiments.fault_study import FAULT_CASES, TOLERANCE, run_fault

    results = {'tolerance_rad': TOLERANCE}
    for name, case in FAULT_CASES.items():
        started = time.perf_counter()
        results[name] = dataclasses.asdict(run_fault(case))
        print(f'{name:<22} {results[name]}  ({time.perf_counter() - started:.1f} s)', flush=True)
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--outage', type=float, default=1.0, help='seconds a node is down')
    parser.add_argument('--only', choices=['offline', 'dds'],
                        help='only the offline catalogue, or only the real-time node faults')
    args = parser.parse_args()
    if args.only != 'dds':
        merge_results({'faults_offline': offline_faults()})
        if args.only == 'offline':
            return 0
    rclpy.init()
    observer = Observer()
    processes = {name: start(name) for name in ('sim_node', 'estimator_node', 'controller_node')}
    results: dict = {'outage_s': args.outage, 'tolerance_rad': TOLERANCE, 'hold_s': HOLD,
                     'load_average_1min': round(os.getloadavg()[0], 2),
                     'note': f'recapture_s null: not recaptured within {TIMEOUT:g} s'}
    try:
        results['initial_settle_s'] = _seconds(observer.settle())
        results['estimator_restart'] = restart_fault(observer, processes, 'estimator_node',
                                                     args.outage)
        results['controller_restart'] = restart_fault(observer, processes, 'controller_node',
                                                      args.outage)
        results['stale_command_burst'] = burst_fault(observer)
    finally:
        for process in processes.values():
            if process.poll() is None:
                stop(process)
        observer.node.destroy_node()
        rclpy.try_shutdown()
    for key, value in results.items():
        print(f'{key:<22} {value}')
    merge_results({'faults': results})
    return 0


if __name__ == '__main__':
    sys.exit(main())
