"""QoS profiles of the control loop's topics.

All loop topics are RELIABLE with a short KEEP_LAST history: in lockstep mode every message is a
step of the loop and must not be dropped; in real time a depth of 10 bounds the latency a slow
subscriber can accumulate. Status topics use the same profile so that a recorder sees every tick.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

# Setpoints are rare, may be stamped in the future (a schedule published at once), and must reach
# a controller that starts later: transient-local with room for a whole schedule.
MAX_SETPOINT_SCHEDULE = 100
SETPOINT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=MAX_SETPOINT_SCHEDULE,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
