"""QoS profiles of the control loop's topics.

All loop topics are RELIABLE: in lockstep mode every message is a step of the loop and must not
be dropped. Subscriptions keep a short history (depth 10), which bounds the latency a slow loop
node can accumulate in real time. Publishers keep a long one (depth 1000): a reliable writer
drops a sample for a reader that has not acknowledged it once its history is full, so a recorder
in another process that falls a few hundred messages behind still receives every message.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

LOOP_PUBLISHER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

# Setpoints are rare, may be stamped in the future (a schedule published at once), and must reach
# a controller that starts later: transient-local with room for a whole schedule.
MAX_SETPOINT_SCHEDULE = 100
SETPOINT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=MAX_SETPOINT_SCHEDULE,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Published once and kept for late joiners, as robot_state_publisher does for robot_description.
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def volatile(qos: QoSProfile) -> QoSProfile:
    """``qos`` with VOLATILE durability (what ``ros2 topic pub`` and a default publisher offer)."""
    return QoSProfile(history=qos.history, depth=qos.depth, reliability=qos.reliability,
                      durability=DurabilityPolicy.VOLATILE)


class RecentSamples:
    """Remembers the last ``size`` sample identities; :meth:`first` is True once per identity.

    A sample's identity is ``(source_timestamp, publication_sequence_number)`` from its
    ``MessageInfo``: the same sample delivered to two subscriptions has the same one; two samples
    of one writer never do (the sequence number grows), and two writers would need the same
    source time to the nanosecond *and* the same sequence number.
    """

    def __init__(self, size: int) -> None:
        from collections import deque

        self._order = deque()
        self._seen: set = set()
        self._size = size

    def first(self, key) -> bool:
        if key in self._seen:
            return False
        self._seen.add(key)
        self._order.append(key)
        if len(self._order) > self._size:
            self._seen.discard(self._order.popleft())
        return True


def subscribe_any_durability(node, msg_type, topic: str, callback, qos: QoSProfile):
    """Subscribe ``callback(msg)`` to ``topic`` from transient-local *and* volatile publishers.

    A transient-local subscription (``qos``: a latched schedule reaches a late joiner) is
    incompatible with a volatile publisher: DDS reports the mismatch and delivers nothing. So two
    subscriptions are made, ``qos`` and its :func:`volatile` copy; a transient-local publisher
    matches both, and its samples are passed on once (:class:`RecentSamples`). Returns the two
    subscriptions.
    """
    seen = RecentSamples(4 * max(qos.depth, 10))

    def deliver(msg, info) -> None:
        key = (info.get('source_timestamp'), info.get('publication_sequence_number'))
        if seen.first(key):
            callback(msg)

    latched = node.create_subscription(msg_type, topic, deliver, qos)
    plain = node.create_subscription(msg_type, topic, deliver, volatile(qos))
    return latched, plain
