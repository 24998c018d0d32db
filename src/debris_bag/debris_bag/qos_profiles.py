"""Offered QoS profiles as a bag records them (rosbag2 metadata version 9), and the YAML.

:class:`QosProfileRecord` is one publisher's offered profile, policies named as strings;
:func:`qos_profiles_yaml` and :func:`parse_qos_profiles` turn a list of them into the
``offered_qos_profiles`` text of a channel's metadata and back (the parser also reads the
integer policies of metadata versions <= 8). :func:`dump_yaml` writes YAML in yaml-cpp's
block style, as rosbag2 does (``metadata.yaml`` too). This module does not import rclpy; the
conversion from and to rclpy profiles is :mod:`debris_bag.qos`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import yaml
from debris_core.units import NS_PER_S
from debris_core.yaml_input import parse_yaml_text

INFINITE_DURATION_NS = 2 ** 63 - 1       # RMW_DURATION_INFINITE, {9223372036 s, 854775807 ns}

QOS_HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
QOS_RELIABILITY = ('system_default', 'reliable', 'best_effort', 'best_available', 'unknown')
QOS_DURABILITY = ('system_default', 'transient_local', 'volatile', 'best_available', 'unknown')
QOS_LIVELINESS = ('system_default', 'automatic', 'manual_by_topic', 'best_available',
                  'unknown')


def check_choice(field: str, value: object, choices: Sequence[str]) -> None:
    """ValueError naming ``field`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ValueError(f'{field} must be one of {", ".join(choices)}, got {value!r}')


def check_ns(field: str, value: object) -> None:
    """ValueError naming ``field`` unless ``value`` is an integer ns in [0, 2^63-1]."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 2 ** 63 - 1:
        raise ValueError(f'{field} must be an integer number of ns in [0, 2^63-1]')


@dataclass(frozen=True)
class QosProfileRecord:
    """One offered QoS profile as rosbag2 (metadata version 9) records it."""

    history: str = 'keep_last'
    """History policy name: system_default, keep_last, keep_all or unknown."""
    depth: int = 10
    """History depth (0 when the middleware does not report it)."""
    reliability: str = 'reliable'
    """Reliability: system_default, reliable, best_effort, best_available or unknown."""
    durability: str = 'volatile'
    """Durability: system_default, transient_local, volatile, best_available or unknown."""
    deadline_ns: int = 0
    """Deadline in ns (0 = unspecified, INFINITE_DURATION_NS = infinite)."""
    lifespan_ns: int = 0
    """Lifespan in ns (0 = unspecified, INFINITE_DURATION_NS = infinite)."""
    liveliness: str = 'system_default'
    """Liveliness: system_default, automatic, manual_by_topic, best_available or unknown."""
    liveliness_lease_duration_ns: int = 0
    """Liveliness lease duration in ns (0 = unspecified)."""
    avoid_ros_namespace_conventions: bool = False
    """Whether the topic name bypasses the ROS name mangling."""

    def __post_init__(self) -> None:
        """Validate every policy; ValueError names the field."""
        check_choice('history', self.history, QOS_HISTORY)
        check_choice('reliability', self.reliability, QOS_RELIABILITY)
        check_choice('durability', self.durability, QOS_DURABILITY)
        check_choice('liveliness', self.liveliness, QOS_LIVELINESS)
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 0:
            raise ValueError(f'depth must be a non-negative integer, got {self.depth!r}')
        check_ns('deadline_ns', self.deadline_ns)
        check_ns('lifespan_ns', self.lifespan_ns)
        check_ns('liveliness_lease_duration_ns', self.liveliness_lease_duration_ns)
        if not isinstance(self.avoid_ros_namespace_conventions, bool):
            raise ValueError('avoid_ros_namespace_conventions must be a bool')

    def to_dict(self) -> dict:
        """Return the profile as rosbag2 serializes it (durations as {sec, nsec})."""
        def duration(ns: int) -> dict:
            return {'sec': ns // NS_PER_S, 'nsec': ns % NS_PER_S}
        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': duration(self.deadline_ns),
            'lifespan': duration(self.lifespan_ns),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': duration(self.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }


def all_transient_local(profiles: Sequence[QosProfileRecord]) -> bool:
    """Whether a topic was latched: at least one profile, and every one transient_local."""
    return bool(profiles) and all(p.durability == 'transient_local' for p in profiles)


class _RosbagDumper(yaml.SafeDumper):
    """YAML in yaml-cpp's block style: indented sequences, ``~`` for null."""

    def increase_indent(self, flow: bool = False, indentless: bool = False):  # noqa: D102
        return super().increase_indent(flow, False)


_RosbagDumper.add_representer(
    type(None), lambda dumper, _: dumper.represent_scalar('tag:yaml.org,2002:null', '~'))


def dump_yaml(data: object) -> str:
    """Serialize ``data`` as block YAML, keys in insertion order."""
    return yaml.dump(data, Dumper=_RosbagDumper, default_flow_style=False, sort_keys=False,
                     allow_unicode=True)


def qos_profiles_yaml(profiles: Sequence[QosProfileRecord]) -> str:
    """Return the ``offered_qos_profiles`` channel metadata text (a YAML sequence)."""
    if not profiles:
        return '[]'  # what yaml-cpp's Dump gives for an empty sequence
    return dump_yaml([p.to_dict() for p in profiles]).rstrip('\n')


_RMW_POLICY_NAMES = {  # rmw enum values, as metadata versions <= 8 stored the policies
    'history': ('system_default', 'keep_last', 'keep_all', 'unknown'),
    'reliability': ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available'),
    'durability': ('system_default', 'transient_local', 'volatile', 'unknown',
                   'best_available'),
    'liveliness': ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic',
                   'unknown', 'best_available'),
}


def _policy_name(field: str, value: object) -> str:
    if isinstance(value, int) and not isinstance(value, bool):
        names = _RMW_POLICY_NAMES[field]
        if not 0 <= value < len(names):
            raise ValueError(f'{field} policy value {value} is not an rmw policy')
        value = names[value]
    if value == 'manual_by_node':   # deprecated, and not representable in version 9
        return 'unknown'
    return str(value)


def _duration_ns(field: str, value: object) -> int:
    if not isinstance(value, Mapping) or not {'sec', 'nsec'} <= set(value):
        raise ValueError(f'{field} must be a mapping with sec and nsec')
    try:
        return min(int(value['sec']) * NS_PER_S + int(value['nsec']), INFINITE_DURATION_NS)
    except (TypeError, ValueError):
        raise ValueError(f'{field} sec and nsec must be integers') from None


def parse_qos_profiles(text: str) -> list[QosProfileRecord]:
    """Parse an ``offered_qos_profiles`` text (channel metadata) into profile records.

    The inverse of :func:`qos_profiles_yaml`; also reads the integer policies of metadata
    versions <= 8. ValueError with a one-line message on anything else.
    """
    data = (parse_yaml_text(text, 'offered_qos_profiles', 'QoS profile list')
            if text and text.strip() else [])  # ConfigError (a ValueError): one line
    if data is None:
        data = []
    if not isinstance(data, list):
        raise ValueError('offered_qos_profiles must be a YAML sequence')
    profiles = []
    for n, entry in enumerate(data):
        if not isinstance(entry, Mapping):
            raise ValueError(f'offered_qos_profiles[{n}] must be a mapping')
        try:
            profiles.append(QosProfileRecord(
                history=_policy_name('history', entry.get('history', 'unknown')),
                depth=int(entry.get('depth', 0)),
                reliability=_policy_name('reliability', entry.get('reliability', 'unknown')),
                durability=_policy_name('durability', entry.get('durability', 'unknown')),
                deadline_ns=_duration_ns('deadline', entry.get('deadline',
                                                               {'sec': 0, 'nsec': 0})),
                lifespan_ns=_duration_ns('lifespan', entry.get('lifespan',
                                                               {'sec': 0, 'nsec': 0})),
                liveliness=_policy_name('liveliness', entry.get('liveliness', 'unknown')),
                liveliness_lease_duration_ns=_duration_ns(
                    'liveliness_lease_duration',
                    entry.get('liveliness_lease_duration', {'sec': 0, 'nsec': 0})),
                avoid_ros_namespace_conventions=bool(
                    entry.get('avoid_ros_namespace_conventions', False))))
        except (TypeError, ValueError) as exc:
            raise ValueError(f'offered_qos_profiles[{n}]: {exc}') from None
    return profiles
