"""The topic contract of the mission graph without ROS: names, types, status names and states.

Every name is a default that users remap (``--ros-args -r /chaser/odom:=/fc/nav/odom``). The
names below are the contract in the root namespace; the nodes use them relative to their
namespace (:func:`relative`), so ``-r __ns:=/c1`` moves a whole graph under ``/c1`` (two
chasers share a domain) while ``/clock`` and ``/diagnostics`` stay global as ROS has them
(a namespaced run remaps ``/clock`` onto its own: see the launcher). The
QoS profiles of the contract are ROS objects and live in :mod:`debris_core.ros.contract`; the
``/mission/status`` and ``/nmpc/status`` key-values are :mod:`debris_core.status`.
"""
from __future__ import annotations

TARGETS_TOPIC = '/debris/targets'      # geometry_msgs/PoseArray, dock first and last
OBSTACLES_TOPIC = '/debris/obstacles'  # visualization_msgs/MarkerArray, SPHERE, scale = diameter
PATH_TOPIC = '/planner/path'           # nav_msgs/Path, one leg
ODOM_TOPIC = '/chaser/odom'            # nav_msgs/Odometry, frame map, child chaser
ACCEL_CMD_TOPIC = '/chaser/accel_cmd'  # geometry_msgs/AccelStamped, map frame, m/s^2
MISSION_STATUS_TOPIC = '/mission/status'  # diagnostic_msgs/DiagnosticArray, status 'mission'
NMPC_STATUS_TOPIC = '/nmpc/status'     # diagnostic_msgs/DiagnosticArray, one per control step
DIAGNOSTICS_TOPIC = '/diagnostics'     # diagnostic_msgs/DiagnosticArray, ROS convention, 1 Hz
CLOCK_TOPIC = '/clock'                 # rosgraph_msgs/Clock
# TF is namespaced with the graph, as multi-robot ROS systems (Nav2) remap it: one tree each
TF_TOPIC = '/tf'                       # tf2_msgs/TFMessage, map -> chaser at the odometry rate
TF_STATIC_TOPIC = '/tf_static'         # tf2_msgs/TFMessage, latched map -> dock, map -> targets
RECORDER_STATUS_TOPIC = '/recorder/status'  # diagnostic_msgs/DiagnosticArray, 'recorder'

GLOBAL_TOPICS = (CLOCK_TOPIC, DIAGNOSTICS_TOPIC)  # absolute in every node (ROS conventions)


def relative(name: str) -> str:
    """``name`` as a node creates it: relative to the node's namespace, but the global ones."""
    return name if name in GLOBAL_TOPICS else name.lstrip('/')


def in_namespace(name: str, namespace: str) -> str:
    """The absolute name of contract topic ``name`` for a graph in ``namespace``."""
    if name in GLOBAL_TOPICS or namespace in ('', '/'):
        return name
    return namespace.rstrip('/') + name


# The message type of every topic of the graph (the recorder's defaults, the replay's
# controller outputs), as rosbag2 names them.
TOPIC_TYPES = {
    TARGETS_TOPIC: 'geometry_msgs/msg/PoseArray',
    OBSTACLES_TOPIC: 'visualization_msgs/msg/MarkerArray',
    PATH_TOPIC: 'nav_msgs/msg/Path',
    ODOM_TOPIC: 'nav_msgs/msg/Odometry',
    ACCEL_CMD_TOPIC: 'geometry_msgs/msg/AccelStamped',
    MISSION_STATUS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    NMPC_STATUS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
    TF_TOPIC: 'tf2_msgs/msg/TFMessage',
    TF_STATIC_TOPIC: 'tf2_msgs/msg/TFMessage',
}

# The nodes of the graph that consume each stream (node names, relative to the namespace the
# graph runs in). A publisher's start gate waits for these by name (await_consumers) before it
# publishes its first sample, so nothing is lost and no count has to be configured.
CONSUMERS = {
    ODOM_TOPIC: ('apf_planner', 'nmpc_controller'),
    MISSION_STATUS_TOPIC: ('nmpc_controller',),
    ACCEL_CMD_TOPIC: ('chaser_sim',),
    NMPC_STATUS_TOPIC: (),
    CLOCK_TOPIC: (),
}

# The node that owns a stream whose absence means something (node name, relative to the
# namespace): no planner node means no mission under way. It answers the private service
# MISSION_STATUS_SERVICE (diagnostic_msgs/srv/SelfTest: the 'mission' status as it stands).
PRODUCERS = {
    MISSION_STATUS_TOPIC: 'apf_planner',
}
MISSION_STATUS_SERVICE = 'get_mission_status'

# The topics published transient_local (debris_core.ros.contract.LATCHED_QOS): a late
# subscriber (a restarted node, the recorder) gets the last message.
LATCHED_TOPICS = (TARGETS_TOPIC, OBSTACLES_TOPIC, PATH_TOPIC, MISSION_STATUS_TOPIC,
                  TF_STATIC_TOPIC)

# Names of the DiagnosticStatus entries (diagnostic_msgs/DiagnosticStatus.name).
MISSION_STATUS_NAME = 'mission'                 # on /mission/status
NMPC_STATUS_NAME = 'nmpc'                       # on /nmpc/status
NMPC_DIAGNOSTIC_NAME = 'nmpc_controller: control'  # fault counters on /diagnostics
RECORDER_STATUS_NAME = 'recorder'               # on /recorder/status
OBSTACLE_NAMESPACE = 'obstacles'                # Marker.ns of the obstacle spheres

# /mission/status states (the planner's state machine; the headless loop adds TIMEOUT).
STATE_WAITING = 'WAITING'
STATE_PLANNING = 'PLANNING'
STATE_EXECUTING = 'EXECUTING'
STATE_COMPLETE = 'COMPLETE'
STATE_FAILED = 'FAILED'
STATE_TIMEOUT = 'TIMEOUT'  # headless only: the simulator reached max_sim_time_s
MISSION_STATES = (STATE_WAITING, STATE_PLANNING, STATE_EXECUTING, STATE_COMPLETE,
                  STATE_FAILED)
TERMINAL_STATES = (STATE_COMPLETE, STATE_FAILED)
