"""What a bag folder holds, read without rclpy: ``metadata.yaml``, the MCAP file, its summary.

The layout (``ros2 bag record -s mcap`` on Jazzy, written by :mod:`debris_bag.writer`)::

    <bag_dir>/metadata.yaml          # rosbag2_bagfile_information, metadata version 9
    <bag_dir>/<name>_0.mcap          # profile 'ros2', chunked, summary + statistics + indexes

* :func:`read_metadata` and :func:`find_mcap_file`: the folder (``debris_analysis`` reads
  recordings through them).
* :func:`read_bag_info`: topics, types, recorded offered QoS, type hashes, message counts and
  the log-time range from the MCAP summary (what playback needs; ``ros2 bag info``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
from typing import Mapping

from mcap.exceptions import McapError
from mcap.reader import make_reader

from debris_bag.definitions import normalize_type_name
from debris_bag.qos_profiles import all_transient_local, parse_qos_profiles, QosProfileRecord
from debris_core.yaml_input import load_yaml_file

METADATA_FILE = 'metadata.yaml'
METADATA_ROOT_KEY = 'rosbag2_bagfile_information'
CHANNEL_QOS_KEY = 'offered_qos_profiles'   # MCAP channel metadata: the offered QoS (YAML)
CHANNEL_TYPE_HASH_KEY = 'topic_type_hash'  # MCAP channel metadata: RIHS01_... hash


def read_metadata(bag_dir: str | os.PathLike) -> dict:
    """Return the ``rosbag2_bagfile_information`` mapping of a bag's ``metadata.yaml``."""
    path = Path(bag_dir) / METADATA_FILE
    data = load_yaml_file(path, 'bag metadata file')  # ConfigError (a ValueError): one line
    if not isinstance(data, Mapping) or not isinstance(data.get(METADATA_ROOT_KEY), Mapping):
        raise ValueError(f'{path}: no {METADATA_ROOT_KEY} mapping')
    return dict(data[METADATA_ROOT_KEY])


def find_mcap_file(bag_dir: str | os.PathLike, trust_metadata: bool = True) -> Path:
    """Return the MCAP file of a bag folder (from ``metadata.yaml``, else the only ``.mcap``).

    A path to an ``.mcap`` file is returned as is. With ``trust_metadata`` False (a damaged
    bag), an unreadable or wrong ``metadata.yaml`` falls back to the only ``.mcap`` file.
    """
    path = Path(bag_dir)
    if path.is_file() and path.suffix == '.mcap':
        return path
    if not path.is_dir():
        raise ValueError(f'{path}: no such bag directory')
    if (path / METADATA_FILE).is_file():
        try:
            return _listed_mcap_file(path)
        except ValueError:
            if trust_metadata:
                raise
    found = sorted(path.glob('*.mcap'))
    if len(found) != 1:
        raise ValueError(f'{path}: expected one .mcap file, found {len(found)}')
    return found[0]


def _listed_mcap_file(path: Path) -> Path:
    files = read_metadata(path).get('relative_file_paths') or []
    if len(files) != 1:
        raise ValueError(f'{path}: expected one storage file in {METADATA_FILE}, '
                         f'found {len(files)}')
    candidate = path / str(files[0])
    if not candidate.is_file():
        raise ValueError(f'{path}: storage file {files[0]} is missing')
    return candidate


@dataclass
class BagTopic:
    """One topic of a bag."""

    name: str
    """Topic name in the bag."""
    type_name: str
    """pkg/msg/Type."""
    offered: list[QosProfileRecord] = field(default_factory=list)
    """Recorded offered QoS profiles."""
    type_hash: str = ''
    """RIHS01 type hash from the channel metadata ('' if unknown)."""
    count: int = 0
    """Messages in the bag."""

    @property
    def latched(self) -> bool:
        """Every recorded publisher offered transient_local."""
        return all_transient_local(self.offered)


@dataclass
class BagInfo:
    """What the summary of a bag says."""

    mcap_path: str
    """The MCAP file."""
    topics: dict[str, BagTopic]
    """Topics by name."""
    start_ns: int
    """First log time, ns."""
    end_ns: int
    """Last log time, ns."""


def read_bag_info(bag: str | os.PathLike) -> BagInfo:
    """Read the topics and the log-time range of a bag from its MCAP summary.

    ValueError (one line) if the bag has no summary (run ``repair``) or no message.
    """
    path = find_mcap_file(bag)
    try:
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
    except OSError as exc:
        raise ValueError(f'{path}: cannot read: {exc.strerror}') from None
    except (McapError, ValueError) as exc:
        raise ValueError(f'{path}: not a readable MCAP file ({exc}); try `repair`') from None
    if summary is None or summary.statistics is None:
        raise ValueError(f'{path}: no summary (the recorder was killed?): run `repair` first')
    counts = summary.statistics.channel_message_counts
    topics: dict[str, BagTopic] = {}
    for cid, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        if schema is None:
            continue
        try:
            type_name = normalize_type_name(schema.name)
            offered = parse_qos_profiles(channel.metadata.get(CHANNEL_QOS_KEY, ''))
        except ValueError as exc:
            raise ValueError(f'{path}: channel {channel.topic}: {exc}') from None
        entry = topics.setdefault(channel.topic, BagTopic(
            channel.topic, type_name, offered, channel.metadata.get(CHANNEL_TYPE_HASH_KEY, '')))
        if entry.type_name != type_name:
            raise ValueError(f'{path}: topic {channel.topic} has two types')
        entry.count += counts.get(cid, 0)
    if summary.statistics.message_count == 0:
        raise ValueError(f'{path}: the bag holds no message')
    return BagInfo(str(path), topics, int(summary.statistics.message_start_time),
                   int(summary.statistics.message_end_time))
