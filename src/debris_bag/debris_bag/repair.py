"""``repair BAG``: rebuild the summary, indexes and ``metadata.yaml`` of a truncated bag.

A recorder killed with SIGKILL (or a power cut) leaves ``<name>_0.mcap`` without its summary
section and the bag folder without ``metadata.yaml``: ``ros2 bag info`` and indexed readers
refuse it. Every chunk the recorder wrote before it died is complete on disk (the recorder
closes chunks at a bounded size and fsyncs them, see :mod:`debris_bag.writer`). This
command reads the data section record by record with the ``mcap`` library's record parsers,
keeps every complete record whose bytes are all present (a chunk must also decompress and
match its CRC) and stops cleanly at the first incomplete or damaged one. It then writes a
new, complete bag with :class:`~debris_bag.writer.BagWriter`, the schemas (the recorded
definition texts), channels (topic, type, type hash, offered QoS) and metadata records of the
original, every recovered message with its log time, publish time and sequence, plus the
summary, statistics, chunk indexes and ``metadata.yaml``. The original file is kept as
``<name>_0.mcap.damaged`` (and an old ``metadata.yaml`` as ``metadata.yaml.damaged``).

Exit status: 0 repaired (or nothing to repair), 2 on a bad argument or an unreadable bag.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import io
import os
from pathlib import Path
import shutil
import struct
import sys
from typing import BinaryIO, Callable, Iterator

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import (Attachment, Channel, Chunk, DataEnd, Footer, Header, McapRecord,
                          Message, Metadata, Schema)
from mcap.stream_reader import breakup_chunk
import zstandard

from debris_bag.definitions import MessageDefinitionSource, normalize_type_name
from debris_bag.metadata import (CHANNEL_QOS_KEY, CHANNEL_TYPE_HASH_KEY, find_mcap_file,
                                 METADATA_FILE)
from debris_bag.qos_profiles import parse_qos_profiles
from debris_bag.writer import (BagWriter, BagWriterConfig, MCAP_METADATA_NAME, MESSAGE_ENCODING,
                               SCHEMA_ENCODING)

PROG = 'repair'
EXIT_OK = 0
EXIT_ERROR = 2
MAGIC = b'\x89MCAP0\r\n'
RECORD_PREFIX = struct.Struct('<BQ')       # opcode (uint8), record length (uint64)
DAMAGED_SUFFIX = '.damaged'
TMP_DIR_PREFIX = '.repair-'
MCAP_NAME_TAIL = '_0.mcap'                 # BagWriter names the file <name>_0.mcap
MAX_RECORD_BYTES = 4 * 2 ** 30             # bytes; larger lengths are garbage, not records
MESSAGE_PREFIX_BYTES = 22                  # channel id, sequence, log and publish time
# A record or chunk that does not parse, decompress or match its CRC is damaged.
CHUNK_ERRORS = (McapError, ValueError, struct.error, RuntimeError, zstandard.ZstdError,
                MemoryError)
_PARSERS = {Opcode.HEADER: Header.read, Opcode.SCHEMA: Schema.read,
            Opcode.CHANNEL: Channel.read, Opcode.CHUNK: Chunk.read,
            Opcode.METADATA: Metadata.read, Opcode.ATTACHMENT: Attachment.read,
            Opcode.DATA_END: DataEnd.read, Opcode.FOOTER: Footer.read}
_COMPRESSION_NAMES = {'zstd': 'zstd', 'lz4': 'lz4', '': 'none'}


class TruncatedMcapReader:
    """Reads the complete records of the data section of a possibly truncated MCAP file.

    :meth:`records` yields Header, Schema, Channel, Message, Metadata and Attachment records
    in file order (the content of each chunk in place of the chunk) and stops at the first
    record that is incomplete, cannot be parsed or whose chunk fails to decompress or to
    match its CRC, or at the end of the data section. Afterwards :attr:`complete` tells
    whether the whole data section was read, :attr:`stop_reason` why reading stopped and
    :attr:`valid_bytes` how many leading bytes of the file were used.
    """

    def __init__(self, stream: BinaryIO, size: int) -> None:
        """Read from ``stream`` (positioned at the file start) of ``size`` bytes."""
        self._stream = stream
        self.size = size
        self.valid_bytes = 0
        self.complete = False
        self.stop_reason = ''
        self.chunks = 0
        self.compressions: set[str] = set()

    def records(self) -> Iterator[McapRecord]:
        """Yield the complete records (see the class docstring)."""
        magic = self._stream.read(len(MAGIC))
        if magic != MAGIC:
            raise ValueError('not an MCAP file (no MCAP magic at the start)'
                             if len(magic) == len(MAGIC) else
                             'the file is shorter than the MCAP magic: nothing was recorded')
        offset = self.valid_bytes = len(MAGIC)
        while True:
            record, contents, end = self._next(offset)
            if end is None:
                return
            if isinstance(record, Chunk):
                self.chunks += 1
                self.compressions.add(record.compression)
            if isinstance(record, (DataEnd, Footer)):
                self.valid_bytes, self.complete = end, True
                self.stop_reason = 'end of the data section (the file is complete)'
                return
            for item in contents:
                if item is not None:
                    yield item
            offset = self.valid_bytes = end

    def _next(self, offset: int) -> tuple[McapRecord | None, list, int | None]:
        """Read the record at ``offset``: (record, what it holds, offset after it).

        The record is None for indexes and unknown records; the end offset is None (and
        :attr:`stop_reason` set) when the record is incomplete or damaged.
        """
        prefix = self._stream.read(RECORD_PREFIX.size)
        if len(prefix) < RECORD_PREFIX.size:
            self.stop_reason = (f'end of file at byte {offset} (no summary)' if not prefix
                                else f'incomplete record header at byte {offset}')
            return None, [], None
        opcode, length = RECORD_PREFIX.unpack(prefix)
        if opcode == 0 or length > MAX_RECORD_BYTES:   # e.g. the zeros of a power cut
            self.stop_reason = f'no valid record at byte {offset} (opcode {opcode:#04x})'
            return None, [], None
        end = offset + RECORD_PREFIX.size + length
        body = self._stream.read(length) if end <= self.size else b''
        if end > self.size or len(body) < length:
            self.stop_reason = (f'record at byte {offset} is cut off '
                                f'({max(end - self.size, 0)} of {length} bytes missing)')
            return None, [], None
        try:
            record = self._parse(opcode, body)
            contents = (breakup_chunk(record, validate_crc=True)
                        if isinstance(record, Chunk) else [record])
        except CHUNK_ERRORS as exc:
            what = 'chunk' if opcode == Opcode.CHUNK else f'record (opcode {opcode:#04x})'
            self.stop_reason = f'damaged {what} at byte {offset}: {exc}'
            return None, [], None
        return record, contents, end

    @staticmethod
    def _parse(opcode: int, body: bytes) -> McapRecord | None:
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.MESSAGE:
            if len(body) < MESSAGE_PREFIX_BYTES:
                raise ValueError('message record is shorter than its fixed fields')
            return Message.read(stream, len(body))
        parser = _PARSERS.get(opcode)
        if parser is None:
            return None  # indexes, statistics and unknown records: rebuilt or skipped
        record = parser(stream)
        if stream.count > len(body):
            raise ValueError('record fields run past the record length')
        return record


class RecordedDefinitions(MessageDefinitionSource):
    """Definition texts taken from a damaged file's schemas first, else the installed ones.

    A repair only writes types whose schema it read; a resumed recording (:func:`resume_bag`)
    also records live topics, whose definitions come from the ament index.
    """

    def __init__(self) -> None:
        super().__init__()
        self.recorded: dict[str, str] = {}

    def full_text(self, type_name: str) -> str:
        key = normalize_type_name(type_name)
        if key in self.recorded:
            return self.recorded[key]
        try:
            return super().full_text(key)
        except ValueError:
            raise ValueError(f'no recorded schema for {key}') from None

    def type_hash(self, type_name: str) -> str:
        try:
            return super().type_hash(type_name)
        except ValueError:
            return ''  # the file did not carry one and the type is not installed


@dataclass
class RepairReport:
    """What :func:`repair_bag` found and wrote."""

    bag_dir: Path
    """The bag folder."""
    mcap_path: Path
    """The MCAP file of the bag (the repaired one after a repair)."""
    damaged_path: Path | None = None
    """Where the original file was moved (None if nothing was rewritten)."""
    complete: bool = False
    """Whether the original data section was complete (only the summary/metadata missing)."""
    stop_reason: str = ''
    """Why reading the original stopped."""
    valid_bytes: int = 0
    """Leading bytes of the original that were used."""
    file_bytes: int = 0
    """Size of the original file, bytes."""
    chunks: int = 0
    """Complete chunks read."""
    message_counts: dict[str, int] = field(default_factory=dict)
    """Recovered messages per topic."""
    skipped_messages: int = 0
    """Messages of channels without a channel record (cannot be placed)."""
    skipped_attachments: int = 0
    """Attachments (not copied)."""
    rewritten: bool = False
    """Whether a new bag was written."""

    @property
    def message_count(self) -> int:
        """Recovered messages in total."""
        return sum(self.message_counts.values())

    def summary(self) -> str:
        """Return a few lines for a person."""
        if not self.rewritten:
            return (f'{self.mcap_path}: complete, with summary and {METADATA_FILE}: nothing '
                    'to repair (--force rewrites it anyway)')
        lines = [f'{self.damaged_path.name}: {self.valid_bytes} of {self.file_bytes} bytes '
                 f'usable, {self.chunks} complete chunks; stopped at {self.stop_reason}']
        counts = ', '.join(f'{t}: {n}' for t, n in sorted(self.message_counts.items()))
        lines.append(f'recovered {self.message_count} messages ({counts or "none"})')
        if self.skipped_messages:
            lines.append(f'skipped {self.skipped_messages} messages of unknown channels')
        if self.skipped_attachments:
            lines.append(f'did not copy {self.skipped_attachments} attachments')
        lines.append(f'wrote {self.mcap_path} and {self.bag_dir / METADATA_FILE}; '
                     f'the original is {self.damaged_path}')
        return '\n'.join(lines)


def _locate(bag: Path) -> tuple[Path, Path]:
    """Return (bag folder, MCAP file) of a bag folder or an ``.mcap`` path."""
    if bag.is_file():
        if bag.suffix != '.mcap':
            raise ValueError(f'{bag}: not an .mcap file or a bag folder')
        return bag.parent, bag
    if not bag.is_dir():
        raise ValueError(f'{bag}: no such bag folder')
    return bag, find_mcap_file(bag, trust_metadata=False)  # metadata.yaml may be damaged


def _has_summary(path: Path) -> bool:
    try:
        with open(path, 'rb') as stream:
            return make_reader(stream).get_summary() is not None
    except (McapError, ValueError, struct.error, OSError):
        return False


def _first_compression(path: Path, size: int) -> str:
    """Return the writer compression name of the file's first chunk ('zstd' if none)."""
    try:
        with open(path, 'rb') as stream:
            reader = TruncatedMcapReader(stream, size)
            for _ in reader.records():
                if reader.compressions:
                    break
    except OSError as exc:
        raise ValueError(f'cannot read: {exc.strerror}') from None
    return _COMPRESSION_NAMES.get(next(iter(reader.compressions), 'zstd'), 'zstd')


def _copy_records(reader: TruncatedMcapReader, writer: BagWriter,
                  definitions: RecordedDefinitions, report: RepairReport,
                  on_message: Callable[[str, Message], None] | None = None) -> None:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    added: dict[int, str] = {}
    for record in reader.records():
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Metadata):
            if record.name != MCAP_METADATA_NAME:   # the rosbag2 record is written anew
                writer.add_metadata(record.name, record.metadata)
        elif isinstance(record, Attachment):
            report.skipped_attachments += 1
        elif isinstance(record, Message):
            topic = added.get(record.channel_id)
            if topic is None:
                topic = _add_channel(record.channel_id, channels, schemas, writer,
                                     definitions)
                if topic is None:
                    report.skipped_messages += 1
                    continue
                added[record.channel_id] = topic
            writer.write(topic, record.data, record.log_time, record.publish_time,
                         record.sequence)
            report.message_counts[topic] = report.message_counts.get(topic, 0) + 1
            if on_message is not None:
                on_message(topic, record)


def _add_channel(channel_id: int, channels: dict[int, Channel], schemas: dict[int, Schema],
                 writer: BagWriter, definitions: RecordedDefinitions) -> str | None:
    channel = channels.get(channel_id)
    if channel is None or channel.schema_id not in schemas:
        return None
    schema = schemas[channel.schema_id]
    if schema.encoding != SCHEMA_ENCODING or channel.message_encoding != MESSAGE_ENCODING:
        raise ValueError(f'channel {channel.topic}: schema encoding {schema.encoding!r} / '
                         f'message encoding {channel.message_encoding!r}: only '
                         f'{SCHEMA_ENCODING}/{MESSAGE_ENCODING} bags can be repaired')
    type_name = normalize_type_name(schema.name)
    definitions.recorded.setdefault(type_name, schema.data.decode('utf-8'))
    try:
        qos = parse_qos_profiles(channel.metadata.get(CHANNEL_QOS_KEY, ''))
    except ValueError as exc:
        raise ValueError(f'channel {channel.topic}: {exc}') from None
    writer.add_topic(channel.topic, type_name, qos,
                     channel.metadata.get(CHANNEL_TYPE_HASH_KEY) or None)
    return channel.topic


def repair_bag(bag: str | os.PathLike, force: bool = False) -> RepairReport:
    """Rebuild the bag at ``bag`` (folder or ``.mcap``) from its complete records.

    Nothing is rewritten when the file is complete, has a summary and the folder has its
    ``metadata.yaml``, unless ``force``. ValueError with a one-line message on failure; the
    original files are left untouched then.
    """
    bag_dir, mcap_path = _locate(Path(bag))
    damaged = mcap_path.with_name(mcap_path.name + DAMAGED_SUFFIX)
    meta_path = bag_dir / METADATA_FILE
    meta_damaged = meta_path.with_name(METADATA_FILE + DAMAGED_SUFFIX)
    try:
        size = mcap_path.stat().st_size
    except OSError as exc:
        raise ValueError(f'{mcap_path}: cannot read: {exc.strerror}') from None
    report = RepairReport(bag_dir=bag_dir, mcap_path=mcap_path, file_bytes=size)
    if not force and meta_path.is_file() and _has_summary(mcap_path):
        report.complete, report.valid_bytes = True, size
        return report   # finished by its writer: summary and metadata are there
    for path in (damaged, meta_damaged):
        if path.exists():
            raise ValueError(f'{path} already exists: move it away first')
    try:
        compression = _first_compression(mcap_path, size)
    except ValueError as exc:
        raise ValueError(f'{mcap_path}: {exc}') from None
    stem = (mcap_path.name[:-len(MCAP_NAME_TAIL)] if mcap_path.name.endswith(MCAP_NAME_TAIL)
            else mcap_path.stem)
    tmp = bag_dir / f'{TMP_DIR_PREFIX}{os.getpid()}'
    definitions = RecordedDefinitions()
    try:
        writer = BagWriter(tmp, BagWriterConfig(compression=compression),
                           definitions=definitions, name=stem)
        with writer, open(mcap_path, 'rb') as stream:
            reader = TruncatedMcapReader(stream, size)
            try:
                _copy_records(reader, writer, definitions, report)
            except ValueError as exc:
                raise ValueError(f'{mcap_path}: {exc}') from None
        report.complete, report.stop_reason = reader.complete, reader.stop_reason
        report.valid_bytes, report.chunks = reader.valid_bytes, reader.chunks
        new_mcap = writer.mcap_path
        target = bag_dir / new_mcap.name
        if target.exists() and target != mcap_path:
            raise ValueError(f'{target} already exists: move it away first')
        os.replace(mcap_path, damaged)
        if meta_path.exists():
            os.replace(meta_path, meta_damaged)
        os.replace(new_mcap, target)
        os.replace(tmp / METADATA_FILE, meta_path)
    except OSError as exc:
        raise ValueError(f'{bag_dir}: cannot write the repaired bag: {exc}') from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    report.mcap_path, report.damaged_path, report.rewritten = target, damaged, True
    return report


def unfinished_bag(bag_dir: str | os.PathLike) -> bool:
    """True if ``bag_dir`` holds a bag its writer never finished (MCAP, no metadata.yaml)."""
    path = Path(bag_dir)
    return (path.is_dir() and not (path / METADATA_FILE).exists()
            and any(path.glob('*.mcap')))


def resume_bag(bag_dir: str | os.PathLike, writer_factory: Callable[[RecordedDefinitions],
               BagWriter], on_message: Callable[[str, Message], None] | None = None
               ) -> tuple[BagWriter, RepairReport]:
    """Continue the unfinished bag at ``bag_dir``: its complete records first, then new ones.

    The unfinished folder (a recorder killed with SIGKILL) is moved aside to
    ``<bag_dir>.damaged`` (``.damaged-2``, ... if taken) and kept; ``writer_factory(defs)``
    opens the new :class:`BagWriter` on ``bag_dir`` with those definitions; every complete
    record of the old file is copied into it (``on_message(topic, record)`` for each message)
    and the open writer is returned with what was recovered, ready for the messages that
    follow. An old file that is not MCAP at all (killed before its header) or whose first
    record is damaged gives nothing back (the report's ``stop_reason`` says why); ValueError
    with a one-line message only if the folder cannot be moved.
    """
    bag_dir = Path(bag_dir)
    mcap_path = find_mcap_file(bag_dir, trust_metadata=False)
    aside = bag_dir.with_name(bag_dir.name + DAMAGED_SUFFIX)
    n = 1
    while aside.exists():
        n += 1
        aside = bag_dir.with_name(f'{bag_dir.name}{DAMAGED_SUFFIX}-{n}')
    try:
        size = mcap_path.stat().st_size
        os.replace(bag_dir, aside)
    except OSError as exc:
        raise ValueError(f'{bag_dir}: cannot move the unfinished bag aside: '
                         f'{exc.strerror}') from None
    old = aside / mcap_path.name
    report = RepairReport(bag_dir=bag_dir, mcap_path=old, damaged_path=old, file_bytes=size,
                          rewritten=True)
    definitions = RecordedDefinitions()
    writer = writer_factory(definitions)
    report.mcap_path = writer.mcap_path
    try:
        with open(old, 'rb') as stream:
            reader = TruncatedMcapReader(stream, size)
            _copy_records(reader, writer, definitions, report, on_message)
    except (OSError, ValueError) as exc:
        report.stop_reason = str(getattr(exc, 'strerror', None) or exc)
        return writer, report
    report.complete, report.stop_reason = reader.complete, reader.stop_reason
    report.valid_bytes, report.chunks = reader.valid_bytes, reader.chunks
    return writer, report


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('bag', help='bag folder (metadata.yaml may be missing) or .mcap file')
    parser.add_argument('--force', action='store_true',
                        help='rewrite the bag even if it is complete')
    args = parser.parse_args(argv)
    try:
        report = repair_bag(args.bag, force=args.force)
    except ValueError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr, flush=True)
        return EXIT_ERROR
    print(report.summary(), flush=True)
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
