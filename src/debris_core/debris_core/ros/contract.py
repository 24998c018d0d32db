"""The topic contract of the mission graph: default names and QoS profiles (see README).

Every name here is a default; each node takes its topics as relative-free absolute names that
users remap with ``--ros-args -r /chaser/odom:=/fc/nav/odom``.
"""
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

# /mission/status states, defined once in the ROS-free core and part of the contract.
from debris_core.mission import (STATE_COMPLETE, STATE_EXECUTING, STATE_FAILED,  # noqa: F401
                                 STATE_PLANNING, STATE_WAITING)

TARGETS_TOPIC = '/debris/targets'      # geometry_msgs/PoseArray, dock first and last
OBSTACLES_TOPIC = '/debris/obstacles'  # visualization_msgs/MarkerArray, SPHERE, scale = diameter
PATH_TOPIC = '/planner/path'           # nav_msgs/Path, one leg
ODOM_TOPIC = '/chaser/odom'            # nav_msgs/Odometry, frame map, child chaser
ACCEL_CMD_TOPIC = '/chaser/accel_cmd'  # geometry_msgs/AccelStamped, map frame, m/s^2
MISSION_STATUS_TOPIC = '/mission/status'  # diagnostic_msgs/DiagnosticArray
NMPC_STATUS_TOPIC = '/nmpc/status'     # diagnostic_msgs/DiagnosticArray, one per control step
CLOCK_TOPIC = '/clock'                 # rosgraph_msgs/Clock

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
}

# World description and plans: late joiners (a restarted node, the recorder) get the last one.
LATCHED_QOS = QoSProfile(durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, depth=1)
# Streams: odometry, commands, per-step controller status.
STREAM_QOS = QoSProfile(durability=DurabilityPolicy.VOLATILE,
                        reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST, depth=10)
# Odometry subscriptions accept best-effort publishers (a flight computer's navigation filter)
# as well as reliable ones: a best-effort subscription matches both.
SENSOR_QOS = QoSProfile(durability=DurabilityPolicy.VOLATILE,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        history=HistoryPolicy.KEEP_LAST, depth=10)
# /clock as rclpy's TimeSource subscribes to it (best effort, depth 1) matches a reliable writer.
CLOCK_QOS = QoSProfile(durability=DurabilityPolicy.VOLATILE,
                       reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST, depth=1)

DIAGNOSTICS_TOPIC = '/diagnostics'     # diagnostic_msgs/DiagnosticArray, ROS convention, 1 Hz
