"""Who writes a topic that must have one writer: the decision, ROS-free (standard library only).

A loop topic such as ``joint_states`` or ``effort_controller/commands`` has one writer by design
(``topics.Topic.single_writer``). A second one (a rogue or mis-launched sensor, a second
controller) is not an error DDS reports: both streams are delivered interleaved and the loop
acts on the mixture (issue 22: a second ``joint_states`` publisher drove the robot 2.6 rad off;
two controllers fought for 20 s, visible only as counters). :class:`SingleWriterCheck` turns
the writers a node sees on each such topic (from the ROS graph, see
``brachiation_common.writer_watch``) into a decision:

- ``count <= allowed`` writers: fine (``allowed`` is 1, or 0 other writers for a topic the node
  writes itself, e.g. a controller on its command topic);
- more: a *duplicate*, reported once when it starts (with the writers' names) and once when it
  ends; :meth:`SingleWriterCheck.duplicates` holds the current ones for a status message.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Optional, Sequence

__all__ = ['WriterChange', 'SingleWriterCheck']


@dataclass(frozen=True)
class WriterChange:
    """A topic's duplicate-writer state changed: ``duplicate`` now, the ``writers`` seen (node
    names, this node's own excluded) and a log line."""

    topic: str
    duplicate: bool
    writers: tuple
    message: str


class SingleWriterCheck:
    """Duplicate-writer state of single-writer topics (module docstring).

    Parameters
    ----------
    topics : iterable of str
        Topics that must have at most one writer.
    own : iterable of str
        Those of ``topics`` this node writes itself: no *other* writer is allowed.
    """

    def __init__(self, topics: Iterable[str], own: Iterable[str] = ()) -> None:
        topics = list(topics)
        self.own = frozenset(own) & set(topics)
        self.allowed = {topic: 0 if topic in self.own else 1 for topic in topics}
        self._writers: dict[str, tuple] = {topic: () for topic in self.allowed}
        self.changes = 0

    def update(self, topic: str, writers: Sequence[str]) -> Optional[WriterChange]:
        """Record the writers of ``topic`` seen now (other than this node); a change or None."""
        writers = tuple(sorted(writers))
        allowed = self.allowed[topic]
        was = len(self._writers[topic]) > allowed
        self._writers[topic] = writers
        now = len(writers) > allowed
        if now == was:
            return None
        self.changes += 1
        if now:
            what = (f'another writer on {topic}, which this node writes' if allowed == 0 else
                    f'{len(writers)} writers on {topic}, which must have one')
            return WriterChange(topic, True, writers, f'{what}: {", ".join(writers)} '
                                '(a rogue or mis-launched node? its messages mix with the '
                                "loop's)")
        return WriterChange(topic, False, writers, f'{topic}: one writer again '
                            f'({", ".join(writers) or "none besides this node"})')

    def duplicates(self) -> dict:
        """``{topic: writers}`` of the topics with a duplicate writer now."""
        return {topic: writers for topic, writers in self._writers.items()
                if len(writers) > self.allowed[topic]}

    def writers(self, topic: str) -> tuple:
        """The writers of ``topic`` seen at the last update (this node's own excluded)."""
        return self._writers.get(topic, ())

    def others_write(self, topic: str) -> bool:
        """True while a writer other than this node writes ``topic`` (one of :attr:`own`)."""
        return len(self._writers.get(topic, ())) > 0 if topic in self.own else False
