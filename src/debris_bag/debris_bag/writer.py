"""The bag writer: one rosbag2-compatible bag folder, as ROS 2 Jazzy writes it.

A bag written here is the folder layout ``ros2 bag record -s mcap`` produces on Jazzy
(see :mod:`debris_bag.metadata`) and is read by ``ros2 bag info/play``, the ``rosbags``
library, Foxglove and ``mcap_ros2``. What each part holds, following rosbag2 (jazzy)
``rosbag2_storage`` and ``rosbag2_storage_mcap``:

* Schema per message type: name ``pkg/msg/Type``, encoding ``ros2msg``, data = the full
  definition text (:class:`~debris_bag.definitions.MessageDefinitionSource`).
* Channel per topic: message encoding ``cdr``, metadata ``offered_qos_profiles`` (the YAML
  sequence of the publishers' offered QoS, policy names as strings: version 9,
  :mod:`debris_bag.qos_profiles`) and ``topic_type_hash`` (``RIHS01_...``).
* A metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag metadata (rosbag2's
  mcap plugin reads the metadata version from it to parse the QoS strings).
* Messages: ``log_time`` = receive time, ``publish_time`` = send time (receive time if unknown).

Chunks are closed at a bounded uncompressed size and flushed (optionally fsync'ed) to the
file as soon as they are written, so a killed process loses at most the open chunk.
This module does not import rclpy: callers pass serialized (CDR) bytes.
"""
from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import re
from typing import Mapping, Sequence

from mcap.writer import CompressionType, IndexType, Writer

from debris_bag.definitions import MessageDefinitionSource, normalize_type_name
from debris_bag.metadata import (CHANNEL_QOS_KEY, CHANNEL_TYPE_HASH_KEY, METADATA_FILE,
                                 METADATA_ROOT_KEY)
from debris_bag.qos_profiles import (check_choice, check_ns, dump_yaml, QosProfileRecord,
                                     qos_profiles_yaml)

METADATA_VERSION = 9  # rosbag2_storage::BagMetadata::version written by ROS 2 Jazzy
STORAGE_IDENTIFIER = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
MCAP_PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
MCAP_METADATA_NAME = 'rosbag2'           # metadata record rosbag2's mcap plugin reads
MCAP_METADATA_KEY = 'serialized_metadata'
DEFAULT_ROS_DISTRO = 'jazzy'
# The MCAP header's library field: the writer's first module name, kept so that the bytes of
# a bag do not depend on where the writer lives in the package.
LIBRARY_NAME = 'debris_bag.bag'
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}
DEFAULT_CHUNK_SIZE_BYTES = 768 * 1024    # bytes, libmcap's (and so rosbag2's) default
MIN_CHUNK_SIZE_BYTES = 1024              # bytes
MAX_SEQUENCE = 2 ** 32 - 1               # MCAP message sequence is uint32

_TOPIC_RE = re.compile(r'^(/[A-Za-z0-9_]+)+$')  # absolute, expanded ROS topic name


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
        check_choice('compression', self.compression, tuple(COMPRESSIONS))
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
        check_ns('log_time_ns', log_time_ns)
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        check_ns('publish_time_ns', publish)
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
