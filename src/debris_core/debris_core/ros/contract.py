"""The QoS profiles of the topic contract (README), every policy spelled out.

Topic names, types, status names and states are ROS-free and live in
:mod:`debris_core.topics`.
"""
from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)


_UNSET = Duration(nanoseconds=0)  # RMW_DURATION_DEFAULT: deadline/lifespan/lease unspecified


def _profile(reliability: ReliabilityPolicy, durability: DurabilityPolicy,
             depth: int) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability, deadline=_UNSET, lifespan=_UNSET,
                      liveliness=LivelinessPolicy.SYSTEM_DEFAULT,
                      liveliness_lease_duration=_UNSET)


STREAM_DEPTH = 100   # samples a stream publisher keeps for a slow reliable reader

# World description and plans: late joiners (a restarted node, the recorder) get the last one.
LATCHED_QOS = _profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 1)
# Streams: odometry, commands, per-step controller status. The depth is what a reliable
# writer keeps for a reader that fell behind (a recorder under load): 100 samples, 5 s at 20 Hz.
STREAM_QOS = _profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, STREAM_DEPTH)
# /mission/status as the planner publishes it: latched (a late joiner gets the newest) and one
# per odometry sample, so as deep as a stream; its subscribers take LATCHED_QOS (the newest).
STATUS_QOS = _profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, STREAM_DEPTH)
# Odometry subscriptions accept best-effort publishers (a flight computer's navigation filter)
# as well as reliable ones: a best-effort subscription matches both.
SENSOR_QOS = _profile(ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE, 10)
# /clock as rclpy's TimeSource subscribes to it (best effort, depth 1) matches a reliable writer.
CLOCK_QOS = _profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 1)
# The planner's get_mission_status service and the simulator's client: rclpy's services
# default (rmw_qos_profile_services_default: reliable, volatile, keep last 10).
SERVICE_QOS = _profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 10)
# TF as tf2_ros broadcasts it (tf2_ros/qos.hpp, Jazzy): /tf as DynamicBroadcasterQoS (reliable,
# volatile, depth 100), /tf_static as StaticBroadcasterQoS (reliable, transient_local, depth 1:
# one message holding every static transform). tf2's listeners subscribe with depth 100
# (StaticListenerQoS: transient_local).
TF_QOS = _profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 100)
TF_STATIC_QOS = _profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 1)
TF_STATIC_LISTENER_QOS = _profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL,
                                  100)


def odom_qos(reliability: str) -> QoSProfile:
    """The odometry subscription profile of ``odom_reliability`` ('reliable', 'best_effort')."""
    return STREAM_QOS if reliability == 'reliable' else SENSOR_QOS
