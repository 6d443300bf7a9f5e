"""``brachiation-record``: a rosbag2 recorder node (raw CDR from subscriptions, MCAP or sqlite3).

Any ROS graph can use it: ``brachiation-record joint_states controller_status --out run1``. Topic
types are discovered from the graph. Messages are written as the raw bytes the subscription
received, stamped with the receive time. SIGINT/SIGTERM (Ctrl-C) stop it cleanly: the bag is
closed with its metadata and every message received before the signal.

A crash cannot take more than the last quarter second with it: the MCAP chunk being filled is
written out at least every ``bagio.FLUSH_PERIOD_NS`` (0.25 s), and ``brachiation-record
--reindex BAG`` (or ``brachiation-analyze --reindex BAG``) rebuilds a bag whose recorder died
before closing it (``kill -9``, power loss of the process): its index and ``metadata.yaml``.

QoS: reliable, volatile, a deep history (:data:`RECORD_QOS`), adapted per topic to what its
publishers offer, as rosbag2 does: best effort when any publisher is best effort, transient local
when all are (so a latched setpoint schedule published before the recorder started is recorded).
A topic given by name is subscribed once it has a publisher.

Scheduling: ``SCHED_FIFO`` at ``--realtime-priority`` (default
:data:`~brachiation_common.realtime.RECORDER_PRIORITY`, below the loop nodes' default) where the
OS allows it: above normal processes, so that a busy machine does not make it drop messages, and
below the loop, so that recording never delays a tick.
"""
from __future__ import annotations

import copy
import importlib
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from brachiation_common.cli import command_parser
from brachiation_common.executors import make_executor
from brachiation_common.realtime import (DEFAULT_PRIORITY, RECORDER_PRIORITY, RealtimeSettings,
                                        apply_realtime)
from brachiation_experiments.bagio import (FLUSH_PERIOD_NS, BagError, flush_writer,
                                           open_writer, reindex_bag, typestore)

# Depth bounds the messages a subscription buffers while the writer is busy (an MCAP chunk or
# sqlite commit, GC): 1 s of a 1 kHz loop. Depth does not affect QoS compatibility.
RECORD_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def message_class(type_name: str):
    """The Python class of a ROS type name like ``sensor_msgs/msg/JointState``."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class BagRecorder(Node):
    """Subscribe to topics with ``raw=True`` and write every message to a rosbag2 bag.

    Parameters
    ----------
    bag_path : Path
        New bag directory.
    topics : dict[str, str] or list[str]
        ``{topic: type}`` to record (subscribed at once); a list of names is subscribed by
        :meth:`discover` once each has a publisher, with the type found in the graph.
    storage : str
        ``'mcap'`` (Jazzy's default) or ``'sqlite3'``.
    qos : QoSProfile
        Base subscription QoS, adapted per topic to the publishers (see the module docstring).
    latched : iterable of str
        Topics subscribed transient local whatever the graph shows now (e.g. ``robot_description``,
        published once by a node that may start after the recorder).
    """

    def __init__(self, bag_path: Path, topics, storage: str = 'mcap',
                 qos: QoSProfile = RECORD_QOS, latched=(), **kwargs) -> None:
        super().__init__('bag_recorder', **kwargs)
        self._writer = open_writer(bag_path, storage)
        self._store = typestore()
        self._qos = qos
        self._latched = {self.resolve_topic_name(topic) for topic in latched}
        self._connections = {}
        self._listeners: dict[str, tuple] = {}
        self.counts: dict[str, int] = {}
        self.bag_path = Path(bag_path)
        self._pending = list(topics) if not isinstance(topics, dict) else []
        self._flushed_ns = time.time_ns()
        for topic, type_name in (topics.items() if isinstance(topics, dict) else []):
            self._subscribe(topic, type_name)
        # a quiet topic's last messages reach the disk too (not only when the next one arrives)
        self.create_timer(FLUSH_PERIOD_NS * 1e-9, self.flush)

    def _subscribe(self, topic: str, type_name: str) -> None:
        name = self.resolve_topic_name(topic)
        self._connections[name] = self._writer.add_connection(name, type_name,
                                                              typestore=self._store)
        self.counts[name] = 0
        qos = self.qos_for(name)
        if name in self._latched:
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
        self.create_subscription(message_class(type_name), topic,
                                 lambda raw, n=name: self._write(n, raw), qos, raw=True)

    def qos_for(self, topic: str) -> QoSProfile:
        """The base QoS adapted to the publishers ``topic`` has now (none: unchanged)."""
        qos = copy.copy(self._qos)
        offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
        if offered:
            if any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered):
                qos.reliability = ReliabilityPolicy.BEST_EFFORT
            qos.durability = (DurabilityPolicy.TRANSIENT_LOCAL if all(
                p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
                else DurabilityPolicy.VOLATILE)
        return qos

    def discover(self) -> list[str]:
        """Subscribe to the pending topics that now have a publisher; return the others."""
        if self._pending:
            known = dict(self.get_topic_names_and_types())
            for topic in list(self._pending):
                name = self.resolve_topic_name(topic)
                types = known.get(name)
                if types and self.count_publishers(name) > 0:
                    self._subscribe(topic, types[0])
                    self._pending.remove(topic)
        return list(self._pending)

    def add_listener(self, topic: str, callback) -> None:
        """Also call ``callback(raw)`` with every message of ``topic`` once it is written.

        For a component of the same process that needs a recorded topic too (the runner's
        simulated clock): no second subscription, so no second delivery per message.
        """
        name = self.resolve_topic_name(topic)
        self._listeners[name] = (*self._listeners.get(name, ()), callback)

    def _write(self, topic: str, raw: bytes) -> None:
        if self._writer is None:
            return  # closed: a callback still spinning in someone's executor
        now = time.time_ns()
        self._writer.write(self._connections[topic], now, raw)
        self.counts[topic] += 1
        if now - self._flushed_ns >= FLUSH_PERIOD_NS:
            self.flush(now)
        for listener in self._listeners.get(topic, ()):
            listener(raw)

    def flush(self, now_ns: int | None = None) -> None:
        """Put every message written so far into the file (``bagio.flush_writer``)."""
        if self._writer is not None:
            flush_writer(self._writer)
            self._flushed_ns = time.time_ns() if now_ns is None else now_ns

    def close(self) -> None:
        """Close the bag (writes its metadata); safe to call twice."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``brachiation-record``."""
    parser = command_parser('brachiation-record', __doc__, [
        ('brachiation-record joint_states ground_truth/joint_states --out /tmp/bag',
         'record two topics'),
        ('brachiation-record controller_status --out /tmp/bag --storage sqlite3', 'sqlite3')])
    parser.add_argument('topics', nargs='*', help='topics to record (types are discovered)')
    parser.add_argument('--out', type=Path, help='new bag directory')
    parser.add_argument('--reindex', type=Path, metavar='BAG',
                        help='rebuild the index and metadata.yaml of a bag whose recorder died '
                             'before closing it, and exit')
    parser.add_argument('--storage', choices=['mcap', 'sqlite3'], default='mcap')
    parser.add_argument('--duration', type=float, default=0.0,
                        help='stop after this many seconds (0: until Ctrl-C)')
    parser.add_argument('--realtime-priority', type=int, default=RECORDER_PRIORITY,
                        metavar='P', help='SCHED_FIFO priority where the OS allows it (default '
                        f'{RECORDER_PRIORITY}: below the loop nodes\' {DEFAULT_PRIORITY}, so that '
                        'recording never delays a tick); 0: normal scheduling')
    args, ros_args = parser.parse_known_args(argv)
    if args.reindex is not None:
        return reindex_main('brachiation-record', args.reindex)
    if not args.topics or args.out is None:
        parser.print_usage(sys.stderr)
        print('brachiation-record: give TOPICS and --out DIR (or --reindex BAG)',
              file=sys.stderr)
        return 2
    if args.out.exists():
        print(f'brachiation-record: {args.out} exists; choose a new directory', file=sys.stderr)
        return 2
    rclpy.init(args=ros_args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    try:
        recorder = BagRecorder(args.out, args.topics, args.storage)
    except BagError as error:
        print(f'brachiation-record: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = make_executor()
    executor.add_node(recorder)
    report = apply_realtime(RealtimeSettings(priority=args.realtime_priority, lock_memory=False))
    recorder.get_logger().info(report.summary())
    for reason in report.refused:
        recorder.get_logger().warning(f'real-time option refused: {reason}')
    deadline = time.monotonic() + args.duration if args.duration > 0 else None
    last_report = 0.0
    try:
        while not stop and (deadline is None or time.monotonic() < deadline):
            missing = recorder.discover()
            if missing and time.monotonic() - last_report > 5.0:
                recorder.get_logger().info(f'waiting for topics {missing}')
                last_report = time.monotonic()
            executor.spin_once(timeout_sec=0.05)
    finally:
        recorder.close()
        summary = ', '.join(f'{t}: {n}' for t, n in recorder.counts.items())
        print(f'brachiation-record: closed {args.out} ({summary})', flush=True)
        executor.shutdown()
        recorder.destroy_node()
        rclpy.try_shutdown()
    return 0


def reindex_main(prog: str, bag: Path) -> int:
    """``--reindex BAG`` of ``brachiation-record`` and ``brachiation-analyze``: exit 0, or 2
    with one line."""
    try:
        result = reindex_bag(bag)
    except (BagError, OSError) as error:
        print(f'{prog}: {error}', file=sys.stderr)
        return 2
    span = (result.end_ns - result.start_ns) * 1e-9
    print(f'{prog}: reindexed {bag}: {sum(result.counts.values())} messages over {span:.3f} s '
          f'({", ".join(f"{t}: {n}" for t, n in result.counts.items())}); '
          f'{result.discarded_bytes} bytes of an unfinished chunk dropped')
    return 0


if __name__ == '__main__':
    sys.exit(main())
