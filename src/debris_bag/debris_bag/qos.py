"""QoS adaptation for recording and playback, in one place (rosbag2_transport's qos.cpp).

* Recording (:func:`subscription_qos`, rosbag2's ``adapt_request_to_offers``): a raw
  subscription is reliable only if every publisher offers reliable and transient_local only
  if every publisher offers transient_local (so latched messages published before the
  subscription existed are received); all other policies are spelled out
  (:data:`RECORD_QOS`). The publishers' offered profiles are written to the bag as
  :class:`~debris_bag.qos_profiles.QosProfileRecord` (:func:`qos_record`).
* Playback (:func:`publisher_qos`, rosbag2's ``adapt_offer_to_recorded_offers``): a topic is
  published with the recorded offer: reliable unless every recorded publisher was
  best_effort, transient_local if every one was (latched), the recorded depth (a default
  when the middleware did not report it).

The recorder node and the player's ``--odom-only`` recording both subscribe through
:func:`publisher_profiles` and :func:`subscription_qos`, and take the times of a raw message
from its message info with :func:`message_times`.
"""
from __future__ import annotations

import time
from typing import Mapping, Sequence

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from debris_bag.definitions import normalize_type_name
from debris_bag.qos_profiles import all_transient_local, QosProfileRecord

RECORD_QUEUE_DEPTH = 1000    # messages kept per subscription while the executor is busy
DEFAULT_DEPTH = 10           # playback publisher depth when the recorded depth is unknown (0)
LATCHED_DEFAULT_DEPTH = 1    # ... for a latched topic: the last message

_UNSET = Duration(nanoseconds=0)  # RMW_DURATION_DEFAULT: deadline/lifespan/lease unspecified


def _record_qos(reliability: ReliabilityPolicy, durability: DurabilityPolicy) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=RECORD_QUEUE_DEPTH, reliability=reliability,
        durability=durability, deadline=_UNSET, lifespan=_UNSET,
        liveliness=LivelinessPolicy.SYSTEM_DEFAULT, liveliness_lease_duration=_UNSET,
        avoid_ros_namespace_conventions=False)


# Subscription profiles a recording picks from (all policies spelled out).
RECORD_QOS = {  # (reliable, transient_local) -> subscription profile
    (True, False): _record_qos(ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
    (True, True): _record_qos(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
    (False, False): _record_qos(ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),
    (False, True): _record_qos(ReliabilityPolicy.BEST_EFFORT,
                               DurabilityPolicy.TRANSIENT_LOCAL),
}
DEFAULT_QOS_KEY = (True, False)  # no publisher known yet: reliable, volatile
BEST_EFFORT_QOS_KEY = (False, False)  # ... of a topic that may have best-effort writers
LATCHED_QOS_KEY = (True, True)   # ... of a topic known to be latched: reliable, transient_local


def qos_record(profile: QoSProfile) -> QosProfileRecord:
    """Convert an rclpy (offered) QoS profile to the record written to the bag."""
    return QosProfileRecord(
        history=profile.history.name.lower(), depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=int(profile.deadline.nanoseconds),
        lifespan_ns=int(profile.lifespan.nanoseconds),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=int(profile.liveliness_lease_duration.nanoseconds),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def publisher_profiles(node: Node, topic: str, type_name: str) -> list[QoSProfile]:
    """Return the QoS profiles the publishers of ``topic`` with type ``type_name`` offer."""
    full_type = normalize_type_name(type_name)
    return [i.qos_profile for i in node.get_publishers_info_by_topic(topic)
            if normalize_type_name(i.topic_type) == full_type]


def adapted_qos_key(profiles: Sequence[QoSProfile]) -> tuple[bool, bool]:
    """Return (reliable, transient_local) a subscription needs to match every publisher."""
    if not profiles:
        return DEFAULT_QOS_KEY
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return reliable, latched


def subscription_qos(profiles: Sequence[QoSProfile]) -> QoSProfile:
    """Return the recording subscription profile matching every publisher in ``profiles``."""
    return RECORD_QOS[adapted_qos_key(profiles)]


def message_times(info: Mapping[str, int]) -> tuple[int, int, int]:
    """Return (log time, publish time, sequence) of a raw subscription's message info.

    Log time is the middleware's receive time (system clock; now if unknown), publish time
    the source timestamp (the log time if unknown), ns since the epoch.
    """
    log_ns = int(info.get('received_timestamp') or time.time_ns())
    publish_ns = int(info.get('source_timestamp') or log_ns)
    sequence = int(info.get('publication_sequence_number') or 0)
    return log_ns, publish_ns, sequence


def describe_qos_key(key: tuple[bool, bool]) -> str:
    """Return e.g. ``'reliable, transient_local'`` for a (reliable, transient_local) key."""
    return (f'{"reliable" if key[0] else "best_effort"}, '
            f'{"transient_local" if key[1] else "volatile"}')


def publisher_qos(offered: Sequence[QosProfileRecord]) -> QoSProfile:
    """QoS to replay a topic with: the recorded offer, depth defaulted when unknown."""
    latched = all_transient_local(offered)
    reliable = not offered or any(p.reliability != 'best_effort' for p in offered)
    depths = [p.depth for p in offered if p.history == 'keep_last' and p.depth > 0]
    keep_all = bool(offered) and all(p.history == 'keep_all' for p in offered)
    depth = max(depths) if depths else (LATCHED_DEFAULT_DEPTH if latched else DEFAULT_DEPTH)
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                    else DurabilityPolicy.VOLATILE))
