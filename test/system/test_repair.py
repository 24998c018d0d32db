"""repair: a killed recorder's bag is rebuilt from every complete chunk, readable by rosbags.

(SIGTERM/SIGINT losing nothing is test_recorder_node.py's
test_recorder_captures_latched_and_discovered_topics_and_finalizes: exact counts.)
"""
from pathlib import Path
import signal
import struct

from geometry_msgs.msg import Pose, PoseArray
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.exceptions import EndOfFile
from mcap.records import Chunk, Message
from nav_msgs.msg import Odometry
import pytest
import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import get_typestore, Stores
import yaml

from debris_core.ros import contract
from debris_bag.metadata import find_mcap_file, read_metadata
from debris_bag.qos_profiles import QosProfileRecord
from debris_bag.writer import BagWriter, BagWriterConfig
from debris_testing.processes import start_recorder
from debris_bag.repair import main as repair_main, repair_bag
from debris_testing.fixtures import DEADLINE_S, wait_for

CHUNK_BYTES = 4096         # small chunks: a kill loses at most this much uncompressed data
FOOTER_CUT_BYTES = 40      # bytes cut off the end: into the footer record
N_PUBLISHED = 123          # odometry messages published before the kill
T0_NS = 1_700_000_000_000_000_000
STORE = get_typestore(Stores.ROS2_JAZZY)
LATCHED = QosProfileRecord(durability='transient_local', depth=1)
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=N_PUBLISHED,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


def odom(i: int) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = i // 10, (i % 10) * 100_000_000
    msg.header.frame_id = 'map'
    msg.pose.pose.position.x = 0.5 * i
    return msg


def targets() -> PoseArray:
    msg = PoseArray()
    msg.header.frame_id = 'map'
    for x in (0.0, 2.0, 0.0):
        pose = Pose()
        pose.position.x = x
        msg.poses.append(pose)
    return msg


def rosbags_messages(bag_dir: Path) -> dict[str, list]:
    """Every message decoded by the independent reader, per topic."""
    out: dict[str, list] = {}
    with Reader(bag_dir) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(STORE.deserialize_cdr(raw, conn.msgtype))
    return out


def complete_chunk_message_count(path: Path) -> int:
    """Messages in the complete chunks of a killed recorder's file, by mcap's stream reader."""
    count = 0
    with open(path, 'rb') as f:
        try:
            for record in StreamReader(f, emit_chunks=True, validate_crcs=True).records:
                if isinstance(record, Chunk):
                    try:
                        count += sum(isinstance(r, Message)
                                     for r in breakup_chunk(record, validate_crc=True))
                    except (RuntimeError, ValueError):   # a cut chunk does not decompress
                        break
        except (EndOfFile, struct.error):   # the file ends without a summary
            pass
    return count


# --- a bag cut at arbitrary bytes (power cut) ------------------------------------------------

def write_reference_bag(bag_dir: Path, n: int) -> list[int]:
    """Write targets + n odometry messages (log time = T0 + i ms); return the log times."""
    config = BagWriterConfig(compression='zstd', chunk_size_bytes=CHUNK_BYTES,
                             fsync_chunks=False)
    times = []
    with BagWriter(bag_dir, config) as bag:
        bag.add_topic('/debris/targets', 'geometry_msgs/msg/PoseArray', [LATCHED])
        bag.add_topic('/chaser/odom', 'nav_msgs/msg/Odometry', [QosProfileRecord()])
        bag.write('/debris/targets', serialize_message(targets()), T0_NS)
        for i in range(n):
            t = T0_NS + (i + 1) * 1_000_000
            bag.write('/chaser/odom', serialize_message(odom(i)), t, t - 500, sequence=i)
            times.append(t)
    return times


def test_cut_anywhere_keeps_exactly_the_complete_chunks(tmp_path):
    reference = tmp_path / 'ref'
    write_reference_bag(reference, 300)
    mcap_file = find_mcap_file(reference)
    data = mcap_file.read_bytes()
    with open(mcap_file, 'rb') as f:
        summary = make_reader(f).get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 6

    def expected_odom(cut: int) -> int:
        # messages (all but the first, the targets) of the chunks wholly before the cut
        whole = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= cut]
        n = 0
        for c in whole:
            with open(mcap_file, 'rb') as f:
                n += sum(1 for _, ch, m in make_reader(f).iter_messages(
                    starting_at=c.message_start_time, ending_at=c.message_end_time)
                    if ch.topic == '/chaser/odom')
        return n

    third = chunks[2]
    cuts = {'inside chunk 3': third.chunk_start_offset + third.chunk_length // 2,
            'right after chunk 3': third.chunk_start_offset + third.chunk_length,
            'inside the record header of chunk 4': chunks[3].chunk_start_offset + 4,
            'inside the footer (data section complete)': len(data) - FOOTER_CUT_BYTES}
    for what, cut in cuts.items():
        for zeros in (0, 4096):   # a power cut can leave allocated, zero-filled blocks
            bag = tmp_path / f'cut_{cut}_{zeros}'
            bag.mkdir()
            (bag / mcap_file.name).write_bytes(data[:cut] + bytes(zeros))
            report = repair_bag(bag)
            assert report.rewritten, what
            got = rosbags_messages(bag)
            n = expected_odom(cut)
            assert n > 0, what
            assert [m.pose.pose.position.x for m in got['/chaser/odom']] == \
                [0.5 * i for i in range(n)], what
            assert len(got['/debris/targets']) == 1
            meta = read_metadata(bag)
            assert meta['message_count'] == n + 1
            assert (bag / (mcap_file.name + '.damaged')).read_bytes() == \
                data[:cut] + bytes(zeros)
    # the repaired file keeps log time, publish time, sequence and the channel's QoS
    with open(find_mcap_file(bag), 'rb') as f:
        reader = make_reader(f)
        msgs = [m for _, ch, m in reader.iter_messages() if ch.topic == '/chaser/odom']
        channels = {ch.topic: ch for ch in reader.get_summary().channels.values()}
    assert [(m.log_time - T0_NS, m.log_time - m.publish_time, m.sequence) for m in msgs[:3]] \
        == [(1_000_000, 500, 0), (2_000_000, 500, 1), (3_000_000, 500, 2)]
    qos = yaml.safe_load(channels['/debris/targets'].metadata['offered_qos_profiles'])
    assert [q['durability'] for q in qos] == ['transient_local']


def test_complete_bag_is_left_alone_and_errors_are_one_line(tmp_path, capsys):
    write_reference_bag(tmp_path / 'ok', 10)
    before = sorted(p.name for p in (tmp_path / 'ok').iterdir())
    assert repair_main([str(tmp_path / 'ok')]) == 0
    assert 'nothing to repair' in capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / 'ok').iterdir()) == before
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'x_0.mcap').write_bytes(b'not an mcap file at all')
    (tmp_path / 'empty').mkdir()
    (tmp_path / 'empty' / 'x_0.mcap').write_bytes(b'')
    for bag, message in ((tmp_path / 'missing', 'no such bag folder'),
                         (tmp_path / 'junk', 'not an MCAP file'),
                         (tmp_path / 'empty', 'nothing was recorded')):
        assert repair_main([str(bag)]) == 2
        err = capsys.readouterr().err
        assert err.startswith('repair: error:') and err.count('\n') == 1, err
        assert message in err
    assert (tmp_path / 'junk' / 'x_0.mcap').exists()   # untouched on failure


# --- the recorder process killed with SIGKILL ------------------------------------------------


def test_sigkilled_recorder_is_repaired_up_to_the_last_complete_chunk(tmp_path, ros_domain):
    bag_dir = tmp_path / 'bag'
    size = len(serialize_message(odom(0)))  # bytes of one odometry message
    node = rclpy.create_node('repair_test_publisher')
    proc = None
    try:
        targets_pub = node.create_publisher(PoseArray, '/debris/targets', contract.LATCHED_QOS)
        odom_pub = node.create_publisher(Odometry, '/chaser/odom', STREAM_QOS)
        proc, log = start_recorder(work=tmp_path, domain=ros_domain, params={
            'output_dir': str(bag_dir), 'chunk_size_bytes': CHUNK_BYTES, 'compression': 'lz4',
            'discover_all_topics': False,
            'topics': ['/debris/targets:geometry_msgs/msg/PoseArray',
                       '/chaser/odom:nav_msgs/msg/Odometry']})
        for pub in (targets_pub, odom_pub):
            wait_for(lambda p=pub: p.get_subscription_count() >= 1 or proc.poll() is not None,
                     'the recorder to subscribe')
            assert proc.poll() is None, log.read_text()
        targets_pub.publish(targets())   # (latched before the recorder: test_recorder_node)
        published = []
        for i in range(N_PUBLISHED):
            msg = odom(i)
            odom_pub.publish(msg)
            published.append(msg.pose.pose.position.x)
        for pub in (targets_pub, odom_pub):   # the recorder has received every message
            assert pub.wait_for_all_acked(Duration(seconds=DEADLINE_S))
        # every chunk but the open one is on disk (at most one chunk of messages in memory)

        def on_disk() -> int:
            try:
                return complete_chunk_message_count(find_mcap_file(bag_dir))
            except ValueError:  # no bag file yet
                return 0
        wait_for(lambda: on_disk() >= N_PUBLISHED + 1 - (CHUNK_BYTES // size + 1),
                 'the complete chunks on disk')
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=DEADLINE_S) == -signal.SIGKILL
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        node.destroy_node()

    assert not (bag_dir / 'metadata.yaml').exists()      # killed: never finalized
    mcap_file = find_mcap_file(bag_dir)
    with pytest.raises((ReaderError, FileNotFoundError)):   # rosbags refuses it as it is
        with Reader(bag_dir) as reader:
            list(reader.messages())
    in_complete_chunks = complete_chunk_message_count(mcap_file)
    original_bytes = mcap_file.read_bytes()

    assert repair_main([str(bag_dir)]) == 0
    assert (bag_dir / (mcap_file.name + '.damaged')).read_bytes() == original_bytes
    got = rosbags_messages(bag_dir)
    n = len(got['/chaser/odom'])
    # every message of every complete chunk, in order, as published
    assert n + len(got['/debris/targets']) == in_complete_chunks
    assert [m.pose.pose.position.x for m in got['/chaser/odom']] == published[:n]
    assert len(got['/debris/targets']) == 1
    # what is missing fits in the one open chunk the kill lost
    assert 0 <= (N_PUBLISHED - n) * size <= CHUNK_BYTES + size
    assert n >= N_PUBLISHED // 2
    meta = read_metadata(bag_dir)
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts == {'/debris/targets': 1, '/chaser/odom': n}
    with Reader(bag_dir) as reader:                     # statistics agree with the content
        assert reader.message_count == n + 1
