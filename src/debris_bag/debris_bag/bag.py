"""rosbag2-compatible bag folders: ``metadata.yaml`` plus one MCAP file, as ROS 2 Jazzy writes.

A bag written here is the folder layout ``ros2 bag record -s mcap`` produces on Jazzy::

    <bag_dir>/metadata.yaml          # rosbag2_bagfile_information, metadata version 9
    <bag_dir>/<name>_0.mcap          # profile 'ros2', chunked, summary + statistics + indexes

and is read by ``ros2 bag info/play``, the ``rosbags`` library, Foxglove and ``mcap_ros2``.
What each part holds, following rosbag2 (jazzy) ``rosbag2_storage`` and
``rosbag2_storage_mcap``:

* Schema per message type: name ``pkg/msg/Type``, encoding ``ros2msg``, data = the ``.msg``
  text of the type followed by every dependency, each after a line of 80 ``=`` and a line
  ``MSG: pkg/Type`` (depth first, dependencies of one file in sorted order, each type once),
  exactly as ``rosbag2_cpp::LocalMessageDefinitionSource`` builds it from the ``.msg`` files
  found through the ament index.
* Channel per topic: message encoding ``cdr``, metadata ``offered_qos_profiles`` (the YAML
  sequence of the publishers' offered QoS, policy names as strings: version 9) and
  ``topic_type_hash`` (``RIHS01_...``).
* A metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag metadata (rosbag2's
  mcap plugin reads the metadata version from it to parse the QoS strings).
* Messages: ``log_time`` = receive time, ``publish_time`` = send time (receive time if unknown).

Chunks are closed at a bounded uncompressed size and flushed (optionally fsync'ed) to the
file as soon as they are written, so a killed process loses at most the open chunk.
This module does not import rclpy: callers pass serialized (CDR) bytes.
"""
from __future__ import annotations

from dataclasses import dataclass
import json
import os
from pathlib import Path
import re
from typing import Mapping, Sequence

from mcap.writer import CompressionType, IndexType, Writer
import yaml

METADATA_VERSION = 9  # rosbag2_storage::BagMetadata::version written by ROS 2 Jazzy
METADATA_FILE = 'metadata.yaml'
METADATA_ROOT_KEY = 'rosbag2_bagfile_information'
STORAGE_IDENTIFIER = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
MCAP_PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
MCAP_METADATA_NAME = 'rosbag2'           # metadata record rosbag2's mcap plugin reads
MCAP_METADATA_KEY = 'serialized_metadata'
CHANNEL_QOS_KEY = 'offered_qos_profiles'
CHANNEL_TYPE_HASH_KEY = 'topic_type_hash'
DEFINITION_SEPARATOR = '=' * 80
DEFAULT_ROS_DISTRO = 'jazzy'
LIBRARY_NAME = 'debris_bag.bag'
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}
DEFAULT_CHUNK_SIZE_BYTES = 768 * 1024    # bytes, libmcap's (and so rosbag2's) default
MIN_CHUNK_SIZE_BYTES = 1024              # bytes
MAX_DEFINITION_DEPTH = 50                # rosbag2's recursion limit for nested definitions
INFINITE_DURATION_NS = 2 ** 63 - 1       # RMW_DURATION_INFINITE, {9223372036 s, 854775807 ns}
NS_PER_S = 1_000_000_000
MAX_SEQUENCE = 2 ** 32 - 1               # MCAP message sequence is uint32

QOS_HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
QOS_RELIABILITY = ('system_default', 'reliable', 'best_effort', 'best_available', 'unknown')
QOS_DURABILITY = ('system_default', 'transient_local', 'volatile', 'best_available', 'unknown')
QOS_LIVELINESS = ('system_default', 'automatic', 'manual_by_topic', 'best_available',
                  'unknown')

# Field types in .msg text: "pkg/Type[] name" -> pkg/Type (rosbag2's MSG_FIELD_TYPE_REGEX).
_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string'})
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_RE = re.compile(rf'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')
_TOPIC_RE = re.compile(r'^(/[A-Za-z0-9_]+)+$')  # absolute, expanded ROS topic name


def normalize_type_name(type_name: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type``; ValueError otherwise."""
    match = _TYPE_RE.match(type_name) if isinstance(type_name, str) else None
    if match is None:
        raise ValueError(f'message type {type_name!r} is not of the form pkg/msg/Type')
    package, namespace, name = match.groups()
    return f'{package}/{namespace or "msg"}/{name}'


class MessageDefinitionSource:
    """Full message definition texts and type hashes from the installed ``.msg`` files.

    Packages are found with ``ament_index_python`` (``AMENT_PREFIX_PATH`` must list the
    prefix holding ``share/<pkg>/msg/<Type>.msg``). Results are cached per type.
    """

    def __init__(self) -> None:
        """Create an empty cache."""
        self._texts: dict[str, str] = {}
        self._full: dict[str, str] = {}
        self._hashes: dict[str, str] = {}

    @staticmethod
    def _share_file(type_name: str, suffix: str) -> Path:
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)
        package, namespace, name = normalize_type_name(type_name).split('/')
        try:
            share = get_package_share_directory(package)
        except (PackageNotFoundError, ValueError, LookupError):
            raise ValueError(f'package {package!r} of {type_name} is not in the ament index '
                             '(is AMENT_PREFIX_PATH set?)') from None
        return Path(share) / namespace / f'{name}{suffix}'

    def message_text(self, type_name: str) -> str:
        """Return the text of the ``.msg`` file of ``type_name`` (``pkg/Type`` or full)."""
        key = normalize_type_name(type_name)
        if key not in self._texts:
            path = self._share_file(key, '.msg')
            try:
                self._texts[key] = path.read_text(encoding='utf-8')
            except OSError:
                raise ValueError(f'no .msg definition for {key} ({path})') from None
        return self._texts[key]

    @staticmethod
    def dependencies(text: str, package: str) -> list[str]:
        """Return the sorted ``pkg/Type`` names a ``.msg`` text refers to (rosbag2 rules)."""
        deps = set()
        for match in _MSG_FIELD_TYPE_RE.finditer(text):
            field_type = match.group(1)
            if field_type in _PRIMITIVE_TYPES:
                continue
            deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
        return sorted(deps)

    def full_text(self, type_name: str) -> str:
        """Return the concatenated definition of ``type_name`` with all its dependencies."""
        root = normalize_type_name(type_name)
        if root in self._full:
            return self._full[root]
        seen: set[str] = set()

        def append(name: str, depth: int) -> str:
            if depth <= 0:
                raise ValueError(f'definition of {root} nests deeper than '
                                 f'{MAX_DEFINITION_DEPTH} levels')
            text = self.message_text(name)
            result = text
            for dep in self.dependencies(text, name.split('/')[0]):
                if dep not in seen:
                    seen.add(dep)
                    result += f'\n{DEFINITION_SEPARATOR}\nMSG: {dep}\n'
                    result += append(dep, depth - 1)
            return result

        self._full[root] = append(root, MAX_DEFINITION_DEPTH)
        return self._full[root]

    def type_hash(self, type_name: str) -> str:
        """Return the ``RIHS01_...`` type description hash rosidl generated for the type."""
        key = normalize_type_name(type_name)
        if key not in self._hashes:
            path = self._share_file(key, '.json')
            try:
                data = json.loads(path.read_text(encoding='utf-8'))
                hashes = {h['type_name']: h['hash_string'] for h in data['type_hashes']}
                self._hashes[key] = hashes[key]
            except (OSError, ValueError, KeyError, TypeError):
                raise ValueError(f'no type description hash for {key} ({path})') from None
        return self._hashes[key]


def _check_choice(field: str, value: object, choices: Sequence[str]) -> None:
    if value not in choices:
        raise ValueError(f'{field} must be one of {", ".join(choices)}, got {value!r}')


def _check_ns(field: str, value: object) -> None:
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
        _check_choice('history', self.history, QOS_HISTORY)
        _check_choice('reliability', self.reliability, QOS_RELIABILITY)
        _check_choice('durability', self.durability, QOS_DURABILITY)
        _check_choice('liveliness', self.liveliness, QOS_LIVELINESS)
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 0:
            raise ValueError(f'depth must be a non-negative integer, got {self.depth!r}')
        _check_ns('deadline_ns', self.deadline_ns)
        _check_ns('lifespan_ns', self.lifespan_ns)
        _check_ns('liveliness_lease_duration_ns', self.liveliness_lease_duration_ns)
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
    try:
        data = yaml.safe_load(text) if text and text.strip() else []
    except yaml.YAMLError:
        raise ValueError('offered_qos_profiles is not valid YAML') from None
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


@dataclass(frozen=True)
class BagWriterConfig:
    """How a bag is written."""

    compression: str = 'zstd'
    """Chunk compression: 'zstd', 'lz4' or 'none'."""
    chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES
    """Uncompressed bytes after which the open chunk is written: bounds what a crash loses."""
    fsync_chunks: bool = True
    """fsync the file after every written chunk, so a power cut loses only the open chunk."""
    ros_distro: str = DEFAULT_ROS_DISTRO
    """ROS distribution name written to the metadata."""

    def __post_init__(self) -> None:
        """Validate the configuration; ValueError names the field."""
        _check_choice('compression', self.compression, tuple(COMPRESSIONS))
        if (isinstance(self.chunk_size_bytes, bool) or not isinstance(self.chunk_size_bytes, int)
                or self.chunk_size_bytes < MIN_CHUNK_SIZE_BYTES):
            raise ValueError(f'chunk_size_bytes must be an integer >= {MIN_CHUNK_SIZE_BYTES}, '
                             f'got {self.chunk_size_bytes!r}')
        if not isinstance(self.fsync_chunks, bool):
            raise ValueError('fsync_chunks must be a bool')
        if not isinstance(self.ros_distro, str) or not self.ros_distro:
            raise ValueError('ros_distro must be a non-empty string')


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    offered_qos: tuple[QosProfileRecord, ...]
    type_hash: str
    count: int = 0


class BagWriter:
    """Writes one rosbag2 bag folder (``metadata.yaml`` + ``<name>_0.mcap``).

    Use as a context manager or call :meth:`close`; ``close`` writes the summary, the
    ``rosbag2`` metadata record and ``metadata.yaml``. Not thread-safe: call from one thread.
    """

    def __init__(self, bag_dir: str | os.PathLike, config: BagWriterConfig | None = None,
                 definitions: MessageDefinitionSource | None = None,
                 name: str | None = None) -> None:
        """Create ``bag_dir`` (it must not exist or be empty) and open the MCAP file."""
        self.config = config if config is not None else BagWriterConfig()
        self.definitions = definitions if definitions is not None else MessageDefinitionSource()
        self.path = Path(bag_dir)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise ValueError(f'bag directory {self.path} already exists and is not empty')
        stem = name if name is not None else self.path.resolve().name
        if not stem or '/' in stem:
            raise ValueError(f'bag name {stem!r} must be a non-empty file name')
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / f'{stem}_0.mcap'
        self._file = open(self.mcap_path, 'wb')
        self._writer = Writer(self._file, chunk_size=self.config.chunk_size_bytes,
                              compression=COMPRESSIONS[self.config.compression],
                              index_types=IndexType.ALL, repeat_channels=True,
                              repeat_schemas=True, use_chunking=True, use_statistics=True,
                              use_summary_offsets=True)
        self._writer.start(profile=MCAP_PROFILE, library=LIBRARY_NAME)
        self._synced_pos = self._file.tell()
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._total = 0
        self.closed = False

    def __enter__(self) -> BagWriter:
        """Return self."""
        return self

    def __exit__(self, *exc_info) -> None:
        """Close the bag (also after an exception, so what was written stays readable)."""
        self.close()

    def has_topic(self, topic: str) -> bool:
        """Return whether ``topic`` has a channel in this bag."""
        return topic in self._topics

    def topic_type(self, topic: str) -> str:
        """Return the ``pkg/msg/Type`` of a registered topic; ValueError if unknown."""
        if topic not in self._topics:
            raise ValueError(f'topic {topic} is not in the bag')
        return self._topics[topic].type_name

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {name: t.count for name, t in self._topics.items()}

    @property
    def message_count(self) -> int:
        """Messages written in total."""
        return self._total

    def add_topic(self, topic: str, type_name: str,
                  offered_qos: Sequence[QosProfileRecord] = (),
                  type_description_hash: str | None = None) -> None:
        """Register ``topic`` of ``type_name`` (schema + channel); no-op if already there.

        ``offered_qos`` are the publishers' offered profiles (channel metadata);
        ``type_description_hash`` defaults to the hash rosidl installed for the type.
        """
        self._check_open()
        if not isinstance(topic, str) or not _TOPIC_RE.match(topic):
            raise ValueError(f'topic name {topic!r} must be absolute, e.g. /chaser/odom')
        full_type = normalize_type_name(type_name)
        if topic in self._topics:
            if self._topics[topic].type_name != full_type:
                raise ValueError(f'topic {topic} is already recorded as '
                                 f'{self._topics[topic].type_name}, not {full_type}')
            return
        for profile in offered_qos:
            if not isinstance(profile, QosProfileRecord):
                raise ValueError('offered_qos must hold QosProfileRecord values')
        text = self.definitions.full_text(full_type) if full_type not in self._schemas else ''
        type_hash = (type_description_hash if type_description_hash
                     else self.definitions.type_hash(full_type))
        if full_type not in self._schemas:
            self._schemas[full_type] = self._writer.register_schema(
                name=full_type, encoding=SCHEMA_ENCODING, data=text.encode('utf-8'))
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING,
            schema_id=self._schemas[full_type],
            metadata={CHANNEL_QOS_KEY: qos_profiles_yaml(offered_qos),
                      CHANNEL_TYPE_HASH_KEY: type_hash})
        self._topics[topic] = _Topic(topic, full_type, channel_id, tuple(offered_qos),
                                     type_hash)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Append one serialized (CDR) message of a registered topic.

        ``log_time_ns`` is the receive time, ``publish_time_ns`` the send time (ns since the
        epoch); an unknown send time is written as the receive time.
        """
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise ValueError(f'topic {topic} was not added before writing to it')
        _check_ns('log_time_ns', log_time_ns)
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        _check_ns('publish_time_ns', publish)
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise ValueError(f'message data for {topic} must be bytes')
        self._writer.add_message(channel_id=entry.channel_id, log_time=log_time_ns,
                                 data=bytes(data), publish_time=publish,
                                 sequence=int(sequence) & MAX_SEQUENCE)
        entry.count += 1
        self._total += 1
        self._start_ns = (log_time_ns if self._start_ns is None
                          else min(self._start_ns, log_time_ns))
        self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)
        position = self._file.tell()
        if position != self._synced_pos:  # a chunk was just written: get it to the disk
            self._sync()
            self._synced_pos = position

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Append an MCAP metadata record ``name`` (string to string map) to the file.

        The ``rosbag2`` record is written by :meth:`close`; passing that name is an error.
        """
        self._check_open()
        if not isinstance(name, str) or not name or name == MCAP_METADATA_NAME:
            raise ValueError(f'metadata name must be a non-empty string other than '
                             f'{MCAP_METADATA_NAME!r}, got {name!r}')
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
            raise ValueError(f'metadata {name}: keys and values must be strings')
        self._writer.add_metadata(name, dict(data))

    def metadata(self) -> dict:
        """Return the bag metadata (the mapping under ``rosbag2_bagfile_information``)."""
        start = self._start_ns if self._start_ns is not None else 0
        duration = (self._end_ns - start) if self._end_ns is not None else 0
        name = self.mcap_path.name
        return {
            'version': METADATA_VERSION,
            'storage_identifier': STORAGE_IDENTIFIER,
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self._total,
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': t.name,
                    'type': t.type_name,
                    'serialization_format': SERIALIZATION_FORMAT,
                    'offered_qos_profiles': [p.to_dict() for p in t.offered_qos],
                    'type_description_hash': t.type_hash},
                 'message_count': t.count}
                for t in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [name],
            'files': [{'path': name,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': self._total}],
            'custom_data': None,
            'ros_distro': self.config.ros_distro,
        }

    def close(self) -> dict[str, int]:
        """Finish the MCAP file (summary) and write ``metadata.yaml``; return the counts."""
        if self.closed:
            return self.message_counts
        self.closed = True
        meta = self.metadata()
        self._writer.add_metadata(MCAP_METADATA_NAME, {MCAP_METADATA_KEY: dump_yaml(meta)})
        self._writer.finish()
        self._sync()
        self._file.close()
        tmp = self.path / (METADATA_FILE + '.tmp')
        tmp.write_text(dump_yaml({METADATA_ROOT_KEY: meta}), encoding='utf-8')
        os.replace(tmp, self.path / METADATA_FILE)
        return self.message_counts

    def _sync(self) -> None:
        self._file.flush()
        if self.config.fsync_chunks:
            os.fsync(self._file.fileno())

    def _check_open(self) -> None:
        if self.closed:
            raise ValueError(f'bag {self.path} is already closed')


def read_metadata(bag_dir: str | os.PathLike) -> dict:
    """Return the ``rosbag2_bagfile_information`` mapping of a bag's ``metadata.yaml``."""
    path = Path(bag_dir) / METADATA_FILE
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError:
        raise ValueError(f'{path}: cannot read the bag metadata') from None
    except yaml.YAMLError:
        raise ValueError(f'{path}: not valid YAML') from None
    if not isinstance(data, Mapping) or not isinstance(data.get(METADATA_ROOT_KEY), Mapping):
        raise ValueError(f'{path}: no {METADATA_ROOT_KEY} mapping')
    return dict(data[METADATA_ROOT_KEY])


def find_mcap_file(bag_dir: str | os.PathLike) -> Path:
    """Return the MCAP file of a bag folder (from ``metadata.yaml``, else the only ``.mcap``).

    A path to an ``.mcap`` file is returned as is.
    """
    path = Path(bag_dir)
    if path.is_file() and path.suffix == '.mcap':
        return path
    if not path.is_dir():
        raise ValueError(f'{path}: no such bag directory')
    if (path / METADATA_FILE).is_file():
        files = read_metadata(path).get('relative_file_paths') or []
        if len(files) != 1:
            raise ValueError(f'{path}: expected one storage file in {METADATA_FILE}, '
                             f'found {len(files)}')
        candidate = path / str(files[0])
        if not candidate.is_file():
            raise ValueError(f'{path}: storage file {files[0]} is missing')
        return candidate
    found = sorted(path.glob('*.mcap'))
    if len(found) != 1:
        raise ValueError(f'{path}: expected one .mcap file, found {len(found)}')
    return found[0]
