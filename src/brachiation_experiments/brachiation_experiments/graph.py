"""The graph of one run: its nodes in this process or as processes, connected, spun, stopped.

``Loop`` starts the simulator, estimator and controller (in the caller's executor, or each as a
child process the way ``ros2 run`` would); ``wait_for_graph`` waits until every loop topic has its
subscriber nodes (by name: :func:`missing_readers`); ``call_start`` starts the simulation;
``spin_until_end`` spins until the scenario's end in simulated time (or a stall); ``StopRequest`` turns SIGINT/SIGTERM into a clean stop.
"""
from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
import yaml
from std_srvs.srv import Trigger

from brachiation_common import topics
from brachiation_experiments.child_process import start_child
from brachiation_experiments.progress import Progress, ProgressWatch
from brachiation_experiments.scenario import Scenario
from brachiation_experiments.scenario_parameters import nested_parameters, parameter_overrides

NODE_MODULES = {
    'sim_node': 'brachiation_sim.sim_node',
    'estimator_node': 'brachiation_estimator.estimator_node',
    'controller_node': 'brachiation_control.controller_node',
    'state_machine_node': 'brachiation_planner.state_machine_node',   # ladder scenarios only
}
STACK = 'brachiation-stack'   # the composed deployment
STACK_MODULE = 'brachiation_experiments.stack'
STACK_NODES = ('sim_node', 'estimator_node', 'controller_node')   # what it composes
# What a run records (topic -> type), and what must be connected before it starts.
TOPIC_TYPES = topics.recorded_types()
LATCHED_TOPICS = topics.latched_topics()
REQUIRED_SUBSCRIBERS = topics.required_subscribers()
RECORDER_NODE = 'bag_recorder'
REQUIRED_READERS = {topic.name: tuple(topic.subscribers) + (RECORDER_NODE,)
                    for topic in topics.TOPICS if topic.recorded}
"""``{topic: names of the nodes that must subscribe to it}`` before a run starts: the topic's
subscribers in the loop's default configuration (:mod:`brachiation_common.topics`), and the
recorder."""


def missing_readers(readers_of) -> dict[str, tuple]:
    """``{topic: the required nodes not yet subscribed}`` of :data:`REQUIRED_READERS`.

    ``readers_of(topic)`` gives the names of the nodes subscribed to ``topic`` now. Counted by
    node, not by subscription: a count would be met by subscriptions that are not the loop's
    (the recorder's own, the live-metrics collector's, the controller's two subscriptions of
    one latched topic) before a loop node has subscribed.
    """
    missing = {}
    for topic, needed in REQUIRED_READERS.items():
        present = set(readers_of(topic))
        absent = tuple(name for name in needed if name not in present)
        if absent:
            missing[topic] = absent
    return missing


class RunError(RuntimeError):
    """The experiment could not be run to its end (a node failed, the loop stalled)."""


class RunInterrupted(RunError):
    """Ctrl-C / SIGTERM during a run: the nodes were stopped and the bag closed (readable)."""


class StopRequest:
    """SIGINT/SIGTERM set a flag instead of raising, so that the clean-up is never cut short."""

    def __init__(self) -> None:
        self.requested = False
        self._previous = {}

    def __enter__(self) -> 'StopRequest':
        from brachiation_common.cli import interrupted

        self.requested = interrupted()   # a signal before this (e.g. one a library swallowed)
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


def collector_node(context):
    """A node that keeps every message of the analysed topics, as received (rclpy types)."""
    from brachiation_common.qos import SETPOINT_QOS
    from brachiation_experiments.recorder import RECORD_QOS, message_class

    node = rclpy.create_node('run_collector', context=context)
    node.messages = {}
    for topic in (topics.GROUND_TRUTH, topics.SETPOINT, topics.STATE_ESTIMATE,
                  topics.CONTROLLER_STATUS):
        node.messages[topic] = []
        node.create_subscription(message_class(TOPIC_TYPES[topic]), topic,
                                 node.messages[topic].append,
                                 SETPOINT_QOS if topic == 'setpoint' else RECORD_QOS)
    return node


class Loop:
    """The nodes of one run, in this process or as child processes."""

    def __init__(self, scenario: Scenario, params: dict, context, executor, processes,
                 out_dir: Path, domain_id: int | None) -> None:
        """``processes``: False (the nodes in this process, in ``executor``), True (each node its
        own process, as ``ros2 run``) or :data:`STACK` (sim, estimator and controller as one
        ``brachiation-stack`` process; a state machine in its own)."""
        self.processes: list[subprocess.Popen] = []
        self.process_names: dict[int, str] = {}
        self.nodes = []
        if processes:
            env = dict(os.environ)
            if domain_id is not None:
                env['ROS_DOMAIN_ID'] = str(domain_id)
            param_dir = out_dir / 'params'
            param_dir.mkdir(parents=True, exist_ok=True)
            commands: dict[str, tuple[str, list[str]]] = {}   # name -> (module, args)
            for name, module in NODE_MODULES.items():
                if name not in params:
                    continue
                path = param_dir / f'{name}.yaml'
                path.write_text(yaml.safe_dump({name: {'ros__parameters': nested_parameters(params[name])}}))
                if processes == STACK and name in STACK_NODES:
                    stack = commands.setdefault(STACK, (STACK_MODULE, ['--ros-args']))
                    stack[1].extend(['--params-file', str(path)])
                else:
                    commands[name] = (module, ['--ros-args', '--params-file', str(path)])
            if STACK in commands and scenario.time_mode == 'lockstep':
                # one process runs the whole lockstep loop as fast as it can: never at RT
                # priority (the estimator alone does not know it is in lockstep)
                commands[STACK][1].extend(['-p', 'realtime.priority:=0'])
            for name, (module, args) in commands.items():
                log = open(out_dir / f'{name}.log', 'w')
                # killed with the runner (kill -9 too), in its own process group: child_process
                self.processes.append(start_child(module, args, stdout=log,
                                                  stderr=subprocess.STDOUT, env=env))
                self.process_names[self.processes[-1].pid] = name
        else:
            from brachiation_control.controller_node import ControllerNode
            from brachiation_estimator.estimator_node import EstimatorNode
            from brachiation_sim.sim_node import SimNode

            classes = [(EstimatorNode, 'estimator_node'), (ControllerNode, 'controller_node'),
                       (SimNode, 'sim_node')]
            if 'state_machine_node' in params:
                from brachiation_planner.state_machine_node import StateMachineNode

                classes.insert(0, (StateMachineNode, 'state_machine_node'))
            for cls, name in classes:
                node = cls(context=context,
                           parameter_overrides=parameter_overrides(params[name]))
                executor.add_node(node)
                self.nodes.append(node)

    def check_alive(self) -> None:
        for process in self.processes:
            if process.poll() is not None:
                raise RunError(f'{self.process_names[process.pid]} exited with code {process.returncode} '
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


GRAPH_PATIENCE = 30.0      # [s] wall without any progress of the graph or the starting nodes
GRAPH_CPU_BUDGET = 120.0   # [s] CPU the node processes may use before the graph must be up


def wait_for_graph(recorder, executor, loop: Loop, stop: StopRequest,
                   patience: float = GRAPH_PATIENCE,
                   cpu_budget: float = GRAPH_CPU_BUDGET) -> None:
    """Wait until every node of the loop is connected; bounded by progress, not wall time.

    Progress: the set of missing connections changes, or the node processes use CPU (starting
    up: a loaded machine gives them less of it, and the wait lasts longer, without failing).
    Fails (:class:`RunError`) after ``patience`` s without any progress or ``cpu_budget`` s of
    CPU used by the node processes (:class:`~.progress.ProgressWatch`).
    """
    watch = ProgressWatch(patience, [p.pid for p in loop.processes], cpu_budget)
    while True:
        stop.check('while the nodes were connecting')
        loop.check_alive()
        missing = missing_readers(lambda topic: {
            info.node_name for info in recorder.get_subscriptions_info_by_topic(
                recorder.resolve_topic_name(topic))})
        publishers = recorder.count_publishers('joint_states')
        if not missing and publishers >= 1:
            break
        watch.update((tuple(sorted(missing)), publishers))
        failure = watch.failure()
        if failure is not None:
            raise RunError(f'the nodes did not connect ({failure}): {missing}')
        executor.spin_once(timeout_sec=0.05)
    settle = time.monotonic() + 0.3  # discovery seen → let the matching finish
    while time.monotonic() < settle:
        executor.spin_once(timeout_sec=0.02)


def call_start(node, executor) -> None:
    client = node.create_client(Trigger, '/sim_node/start')
    if not client.wait_for_service(timeout_sec=10.0):
        raise RunError('sim_node/start service not available')
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=10.0)
    if not future.done() or not future.result().success:
        raise RunError('sim_node did not start')
    node.destroy_client(client)


def header_stamp_seconds(raw: bytes) -> float:
    """The ``header.stamp`` [s] of a serialized message that begins with a ``std_msgs/Header``.

    CDR (the rmw's serialization): a 4-byte encapsulation header whose second byte is 1 for little
    endian, then ``stamp.sec`` (int32) and ``stamp.nanosec`` (uint32), 4-byte aligned.
    """
    sec, nanosec = struct.unpack_from('<iI' if raw[1] == 1 else '>iI', raw, 4)
    return sec + nanosec * 1e-9


class SimClock:
    """The simulated time of a run, from the recorded ground truth; futures for the end and for
    wall-time slices.

    The time is the stamp of the latest ``ground_truth/joint_states`` message, read from the raw
    bytes the recorder receives anyway (:meth:`BagRecorder.add_listener`): the simulator publishes
    it with every step, as it publishes ``/clock``, so the runner needs no ``/clock`` subscription
    of its own (which would cost the simulator a publish, and the executor a delivery, per tick).

    :attr:`time` is measured from the plant's time 0, :attr:`origin`. In lockstep the stamps
    start at 0 (``origin`` 0). In real time they are on the simulator's clock (seconds since the
    epoch), and the robot is held on its stand with advancing stamps until the first command
    (``hold_until_first_command``): ``origin`` is then the stamp of the last sample before the
    first ``effort_controller/commands`` message the recorder gets, and :attr:`time` stays 0
    until then. (Compared with raw stamps, a real-time run of 10 s ended at its first sample,
    after the 0.5 s settle: issue 22.)

    Spinning until a future is done lets the executor serve every message of the loop without
    returning to Python in between (with the EventsExecutor, the whole lockstep loop runs in C++
    apart from the nodes' callbacks). ``reached`` is done once the time reaches ``end``. The
    EventsExecutor's ``spin_until_future_complete`` honours its timeout only when its event queue
    runs empty, which a lockstep loop never lets happen: :meth:`slice` gives a future that the
    clock's own callback completes once ``seconds`` of wall time have passed, so the runner gets
    control back to check for a stop request, a stall and progress.

    Parameters
    ----------
    recorder : BagRecorder (anything with ``add_listener(topic, callback)``)
    end : float
        Simulated time [s] from ``origin`` at which the run is over.
    lockstep : bool
        Stamps from 0 (True) or on the simulator's clock, origin at the first command (False).
    monotonic : callable
        The wall clock of the slices [s] (``time.monotonic``; a test passes its own).
    """

    def __init__(self, recorder, end: float, topic: str = topics.GROUND_TRUTH,
                 lockstep: bool = True, monotonic=time.monotonic) -> None:
        from rclpy.task import Future

        self.time = 0.0  # [s] from origin
        self.stamp = None   # [s] latest ground-truth stamp
        self.origin = 0.0 if lockstep else None   # [s] stamp of the plant's time 0
        self.end = end   # [s]
        self.reached = Future()
        self._future = Future
        self._slice = Future()
        self._monotonic = monotonic
        self._slice_end = 0.0  # [s] monotonic wall time
        self._commanded = False
        recorder.add_listener(topic, self._on_stamped)
        if not lockstep:
            recorder.add_listener(topics.EFFORT_COMMANDS, self._on_command)

    def slice(self, seconds: float):
        """A future done at the first clock message after ``seconds`` of wall time, or at the end."""
        self._slice = self._future()
        self._slice_end = self._monotonic() + seconds
        if self.reached.done():
            self._slice.set_result(self.time)
        return self._slice

    def _on_command(self, raw: bytes) -> None:
        self._commanded = True
        if self.origin is None and self.stamp is not None:
            self.origin = self.stamp      # held on its stand until now

    def _on_stamped(self, raw: bytes) -> None:
        self.stamp = header_stamp_seconds(raw)
        if self.origin is None and self._commanded:   # the command came before any sample
            self.origin = self.stamp
        if self.origin is not None:
            self.time = self.stamp - self.origin
        if self.time >= self.end and not self.reached.done():
            self.reached.set_result(self.time)
            if not self._slice.done():
                self._slice.set_result(self.time)
        elif not self._slice.done() and self._monotonic() >= self._slice_end:
            self._slice.set_result(self.time)


SPIN_SLICE = 0.05  # [s] wall: how often the runner checks for a stop, a stall or a dead process
# [s] wall without simulated-time progress before a run is declared stalled. A live lockstep loop
# advances every few ms even on a loaded machine, and recovers a message lost at the start within
# a re-send period (sim_node lockstep_resend_period, 0.2 s) of the simulator; 10 s is far beyond
# both (and beyond a process descheduled by the load), yet ends a dead loop before a test timeout.
STALL_PATIENCE = 10.0


def spin_until_end(scenario: Scenario, executor, loop: Loop, sim_clock: SimClock,
                   progress: bool, stop: StopRequest) -> None:
    started = time.monotonic()
    last_change, last_time = started, -1.0
    bar = Progress(scenario.name, scenario.duration) if progress else None
    try:
        while not sim_clock.reached.done():
            stop.check(f'at t = {sim_clock.time:.3f} s')
            executor.spin_until_future_complete(sim_clock.slice(SPIN_SLICE),
                                             timeout_sec=SPIN_SLICE)
            now = time.monotonic()
            if sim_clock.time != last_time:
                last_change, last_time = now, sim_clock.time
            elif now - last_change > STALL_PATIENCE:
                loop.check_alive()
                raise RunError(f'the loop stalled at t = {sim_clock.time:.3f} s')
            if bar is not None:
                bar.update(sim_clock.time, now - started)
            if loop.processes and int(now) != int(now - SPIN_SLICE):
                loop.check_alive()
    finally:
        if bar is not None:
            bar.close()
