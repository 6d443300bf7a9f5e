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
