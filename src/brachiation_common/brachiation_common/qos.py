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


class TwinDeliveries:
    """Passes on each sample once when it can arrive on two subscriptions (ROS-free decision).

    A transient-local publisher's sample reaches both the transient-local and the volatile
    subscription of :func:`subscribe_any_durability`, within milliseconds of each other (the
    same DDS delivery, or the same history replay to a late joiner); a volatile publisher's
    reaches only the volatile one. :meth:`first` is called with the subscription (0 or 1) and
    the sample's serialized bytes: a sample equal to one the *other* subscription passed on
    less than ``window`` seconds ago is its twin (dropped, and the pair forgotten); any other is
    passed on. At most ``size`` unmatched samples are remembered per subscription.

    (rclpy's ``MessageInfo`` would identify a sample exactly, but the EventsExecutor cannot
    deliver it: a callback taking it fails there.)
    """

    def __init__(self, window: float = 2.0, size: int = 400, clock=None) -> None:
        import time
        from collections import Counter, deque

        self._clock = clock or time.monotonic
        self._window, self._size = window, size
        self._pending = (deque(), deque())        # (time, key) per subscription, oldest first
        self._counts = (Counter(), Counter())

    def _expire(self, source: int, now: float) -> None:
        pending, counts = self._pending[source], self._counts[source]
        while pending and (now - pending[0][0] > self._window or len(pending) > self._size):
            _, key = pending.popleft()
            counts[key] -= 1
            if counts[key] <= 0:
                del counts[key]

    def first(self, source: int, key: bytes) -> bool:
        """True: pass the sample on; False: it is the twin of one already passed on."""
        now = self._clock()
        for side in (0, 1):
            self._expire(side, now)
        other = 1 - source
        if self._counts[other].get(key):
            self._counts[other][key] -= 1      # matched: the oldest equal entry is consumed
            pending = self._pending[other]
            for index, (_, pending_key) in enumerate(pending):
                if pending_key == key:
                    del pending[index]
                    break
            if self._counts[other][key] <= 0:
                del self._counts[other][key]
            return False
        self._pending[source].append((now, key))
        self._counts[source][key] += 1
        self._expire(source, now)
        return True


def subscribe_any_durability(node, msg_type, topic: str, callback, qos: QoSProfile,
                             raw: bool = False):
    """Subscribe ``callback(msg)`` to ``topic`` from transient-local *and* volatile publishers.

    A transient-local subscription (``qos``: a latched schedule reaches a late joiner) is
    incompatible with a volatile publisher (what ``ros2 topic pub`` and a default publisher
    offer): DDS reports the mismatch and delivers nothing. So two subscriptions are made,
    ``qos`` and its :func:`volatile` copy, both raw; a transient-local publisher matches both,
    and its samples are passed on once (:class:`TwinDeliveries`). The expected mismatch of the
    transient-local subscription with volatile publishers is not logged. ``raw``: ``callback``
    gets the serialized bytes (the caller reads them itself, e.g. in bounded steps).
    Returns the two subscriptions.
    """
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.serialization import deserialize_message

    twins = TwinDeliveries(size=4 * max(qos.depth, 10))

    def deliver(source: int):
        def on_raw(data: bytes) -> None:
            key = bytes(data)
            if twins.first(source, key):
                callback(key if raw else deserialize_message(data, msg_type))
        return on_raw

    quiet = SubscriptionEventCallbacks(incompatible_qos=lambda _event: None)
    latched = node.create_subscription(msg_type, topic, deliver(0), qos, raw=True,
                                       event_callbacks=quiet)
    plain = node.create_subscription(msg_type, topic, deliver(1), volatile(qos), raw=True)
    return latched, plain
