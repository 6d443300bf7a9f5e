"""Watch the ROS graph for a second writer on single-writer topics, and say so loudly.

:class:`WriterWatch` polls the publishers of each watched topic (``get_publishers_info_by_topic``,
every ``period`` seconds of wall time: rclpy has no graph-event callback) and feeds their node
names to the ROS-free :class:`~brachiation_common.single_writer.SingleWriterCheck`. A change is
an ERROR line in the node's log (and an INFO line when it ends) and a
``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` (ERROR with the writers while a duplicate
lasts, re-sent every period; OK once when it ends). The node asks :meth:`WriterWatch.others_write`
before it acts (a controller refuses to command while another controller commands).
"""
from __future__ import annotations

from typing import Callable, Iterable, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from brachiation_common import topics as topic_names
from brachiation_common.single_writer import SingleWriterCheck

__all__ = ['WriterWatch', 'WATCH_PERIOD']

WATCH_PERIOD = 0.5   # s of wall time between two looks at the graph


class WriterWatch:
    """Duplicate-writer detection for ``node`` (module docstring).

    Parameters
    ----------
    node : rclpy Node
    watched : iterable of str
        Single-writer topics (relative names resolve in the node's namespace).
    own : iterable of str
        Those of ``watched`` the node writes itself (its own publisher is not counted).
    period : float
        Seconds of wall time between two polls.
    on_poll : callable or None
        Called with no argument after every poll (e.g. a controller's arbitration).
    """

    def __init__(self, node: Node, watched: Iterable[str], own: Iterable[str] = (),
                 period: float = WATCH_PERIOD,
                 on_poll: Optional[Callable[[], None]] = None) -> None:
        self._node = node
        self._on_poll = on_poll
        watched = list(watched)
        self._names = {topic: node.resolve_topic_name(topic) for topic in watched}
        self.check = SingleWriterCheck(self._names.values(),
                                       [self._names[t] for t in own if t in self._names])
        self._me = (node.get_name(), node.get_namespace())
        self._diagnostics = node.create_publisher(DiagnosticArray, topic_names.DIAGNOSTICS, 10)
        # wall clock: a lockstep loop's simulated time may stand still while a rogue writes
        self._timer = node.create_timer(period, self.poll,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _writers(self, name: str) -> list[str]:
        writers = []
        own_seen = False
        for info in self._node.get_publishers_info_by_topic(name):
            who = (info.node_name, info.node_namespace)
            if who == self._me and not own_seen:
                own_seen = True            # this node's own publisher (once)
                continue
            namespace = info.node_namespace.rstrip('/')
            writers.append(f'{namespace}/{info.node_name}')
        return writers

    def poll(self) -> None:
        """Look at the graph once; log and publish what changed (and any duplicate again)."""
        logger = self._node.get_logger()
        changed = False
        for name in self._names.values():
            change = self.check.update(name, self._writers(name))
            if change is None:
                continue
            changed = True
            if change.duplicate:
                logger.error(change.message)
            else:
                logger.info(change.message)
        duplicates = self.check.duplicates()
        if changed or duplicates:
            self._publish(duplicates)
        if self._on_poll is not None:
            self._on_poll()

    def _publish(self, duplicates: dict) -> None:
        status = DiagnosticStatus(
            name=f'{self._node.get_name()}: single writers',
            hardware_id=self._node.get_name(),
            level=DiagnosticStatus.ERROR if duplicates else DiagnosticStatus.OK,
            message=('duplicate writers on ' + ', '.join(duplicates)) if duplicates else
            'one writer per loop topic',
            values=[KeyValue(key=topic, value=', '.join(writers))
                    for topic, writers in duplicates.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._diagnostics.publish(array)

    def others_write(self, topic: str) -> bool:
        """True while another node writes ``topic`` (one of the node's own topics)."""
        return self.check.others_write(self._names.get(topic, topic))

    def writers(self, topic: str) -> tuple:
        """The other writers of ``topic`` seen at the last poll (node names)."""
        return self.check.writers(self._names.get(topic, topic))
