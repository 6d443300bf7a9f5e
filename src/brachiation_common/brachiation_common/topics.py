"""Every topic of the graph, declared once: name, type, who publishes it, who subscribes.

The nodes create their publishers and subscriptions with these names, the runner records
:func:`recorded_types` and waits for :func:`required_subscribers` before it starts a run, and the
bag analysis reads the same names. Relative names resolve in the node's namespace.

ROS-free (message types are named as strings); the standard library only.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ['Topic', 'TOPICS', 'JOINT_STATES', 'GROUND_TRUTH', 'STATE_ESTIMATE',
           'ESTIMATED_JOINT_STATES', 'EFFORT_COMMANDS', 'CONTROLLER_STATUS', 'SETPOINT',
           'ROBOT_MARKERS', 'ROBOT_DESCRIPTION', 'CLOCK', 'DIAGNOSTICS', 'REFERENCE_TRAJECTORY',
           'GRIPPER_STATES', 'GRIPPER_COMMANDS', 'GRIPPER_FRAMES', 'SWING_REQUEST',
           'PLANNER_STATUS', 'BRACHIATION_STATE', 'BRACHIATION_TOPICS', 'by_name',
           'recorded_types', 'latched_topics', 'required_subscribers', 'single_writer_topics']


@dataclass(frozen=True)
class Topic:
    """One topic of the graph.

    Attributes
    ----------
    name : str
        Topic name (relative unless it starts with ``/``).
    type : str
        Message type, ``package/msg/Type``.
    publishers, subscribers : tuple of str
        Node names (the loop's default configuration).
    recorded : bool
        Part of a run's bag.
    latched : bool
        Published once, transient local (a late subscriber still gets it).
    description : str
        What it carries, with units.
    single_writer : bool
        Must have one publisher: a second one is a rogue (``brachiation_common.writer_watch``).
    """

    name: str
    type: str
    publishers: tuple
    subscribers: tuple
    recorded: bool
    latched: bool
    description: str
    single_writer: bool = False


JOINT_STATES = 'joint_states'
GROUND_TRUTH = 'ground_truth/joint_states'
STATE_ESTIMATE = 'state_estimate'
ESTIMATED_JOINT_STATES = 'estimated_joint_states'
EFFORT_COMMANDS = 'effort_controller/commands'
CONTROLLER_STATUS = 'controller_status'
SETPOINT = 'setpoint'
ROBOT_MARKERS = 'robot_markers'
ROBOT_DESCRIPTION = 'robot_description'
CLOCK = '/clock'
DIAGNOSTICS = '/diagnostics'
REFERENCE_TRAJECTORY = 'reference_trajectory'
GRIPPER_STATES = 'gripper_states'
GRIPPER_COMMANDS = 'gripper_commands'
SWING_REQUEST = 'swing_request'
PLANNER_STATUS = 'planner_status'
BRACHIATION_STATE = 'brachiation_state'
GRIPPER_FRAMES = {'A': 'gripper_a', 'B': 'gripper_b'}
"""``header.frame_id`` of ``joint_states`` (and of the estimates made from them) on the hybrid
plant: the gripper the model hangs from, i.e. the frame the joint angles are in ('' without
bars: gripper A, the paper's frame)."""

_SIM, _EST, _CTRL = 'sim_node', 'estimator_node', 'controller_node'

TOPICS = (
    Topic(JOINT_STATES, 'sensor_msgs/msg/JointState', (_SIM,), (_EST,), True, False,
          'measured joint angles joint1..3 [rad] and the torque commanded over the last step '
          '[N m] (no rates)', single_writer=True),
    Topic(GROUND_TRUTH, 'sensor_msgs/msg/JointState', (_SIM,), (), True, False,
          'true angles [rad], rates [rad/s] and applied torques [N*m] (evaluation only)'),
    Topic(STATE_ESTIMATE, 'brachiation_msgs/msg/StateEstimate', (_EST,), (_CTRL,), True, False,
          'the H-infinity filter estimate, covariance, innovation, health', single_writer=True),
    Topic(ESTIMATED_JOINT_STATES, 'sensor_msgs/msg/JointState', (_EST,), (), True, False,
          'the estimate as positions [rad] + velocities [rad/s], for any ROS tool'),
    Topic(EFFORT_COMMANDS, 'std_msgs/msg/Float64MultiArray', (_CTRL,), (_SIM, _EST), True, False,
          'torques [T1, T2] [N*m] (the JointGroupEffortController contract)', single_writer=True),
    Topic(CONTROLLER_STATUS, 'brachiation_msgs/msg/ControllerStatus', (_CTRL,), (), True, False,
          'every tick: mode, Riccati solve, gain, errors, torques'),
    Topic(SETPOINT, 'sensor_msgs/msg/JointState', ('setpoint_player',), (_CTRL,), True, True,
          'joint-angle setpoints [rad], stamped with the time they take effect'),
    Topic(REFERENCE_TRAJECTORY, 'trajectory_msgs/msg/JointTrajectory', ('planner_node',),
          (_CTRL,), True, True, 'a reference x_d(t) to track: positions [rad], velocities '
          '[rad/s], accelerations [rad/s^2], efforts [N*m] per point; stamp = start time'),
    Topic(GRIPPER_STATES, 'brachiation_msgs/msg/GripperState', (_SIM,), (_CTRL,), True, False,
          'hybrid plant: which gripper holds which bar, commanded grips, fall, last event, '
          'impact loss [J] (with every joint_states sample)', single_writer=True),
    Topic(GRIPPER_COMMANDS, 'brachiation_msgs/msg/GripperCommand', ('state_machine_node',),
          (_SIM,), True, False, 'open / close gripper A or B'),
    # The planner and the state machine are not part of the default loop: no subscribers there.
    Topic(SWING_REQUEST, 'geometry_msgs/msg/PointStamped', ('state_machine_node',), (), True,
          False, 'plan a swing to the bar at (x, y) [m] relative to the holding bar'),
    Topic(PLANNER_STATUS, 'diagnostic_msgs/msg/DiagnosticStatus', ('planner_node',), (), True,
          False, 'one per swing request: planned (method, duration, defect) or why not'),
    Topic(BRACHIATION_STATE, 'diagnostic_msgs/msg/DiagnosticStatus', ('state_machine_node',), (),
          True, True, 'the state machine: phase, bar held, swings attempted / completed'),
    Topic(ROBOT_MARKERS, 'visualization_msgs/msg/MarkerArray', (_SIM,), (), True, False,
          'the robot in frame world, for Foxglove / RViz'),
    Topic(ROBOT_DESCRIPTION, 'std_msgs/msg/String', (_SIM,), (), True, True,
          "the plant's URDF"),
    Topic(CLOCK, 'rosgraph_msgs/msg/Clock', (_SIM,), (), False, False, 'simulated time'),
    Topic(DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray', (_SIM, _CTRL), (), False, False,
          'node health, once per second'),
)

BRACHIATION_TOPICS = (REFERENCE_TRAJECTORY, GRIPPER_STATES, GRIPPER_COMMANDS, SWING_REQUEST,
                      PLANNER_STATUS, BRACHIATION_STATE)
"""Recorded topics that carry messages only in a brachiation run (the hybrid plant, the state
machine, the planner, a reference): silent in the paper's regulation runs."""


def by_name(name: str) -> Topic:
    """The :class:`Topic` called ``name`` (KeyError if there is none)."""
    for topic in TOPICS:
        if topic.name == name:
            return topic
    raise KeyError(name)


def single_writer_topics() -> tuple:
    """Names of the topics that must have one publisher."""
    return tuple(topic.name for topic in TOPICS if topic.single_writer)


def recorded_types() -> dict:
    """``{name: type}`` of every topic a run records."""
    return {topic.name: topic.type for topic in TOPICS if topic.recorded}


def latched_topics() -> tuple:
    """Names of the recorded topics that are published once, transient local."""
    return tuple(topic.name for topic in TOPICS if topic.recorded and topic.latched)


def required_subscribers() -> dict:
    """Matched subscribers each recorded topic needs before a run starts: its subscribers in the
    loop's default configuration, plus the recorder."""
    return {topic.name: len(topic.subscribers) + 1 for topic in TOPICS if topic.recorded}
