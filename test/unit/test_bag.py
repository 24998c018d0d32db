"""The rosbag2-compatible MCAP writer, read back by independent readers (rosbags, mcap_ros2)."""
from pathlib import Path
import shutil

from ament_index_python.packages import get_package_share_directory
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, Pose, PoseArray, PoseStamped
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Message
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry, Path as PathMsg
import pytest
from rclpy.serialization import serialize_message
from rosbags.interfaces import QosDurability, QosHistory, QosReliability
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import Marker, MarkerArray
import yaml

from debris_bag.definitions import (DEFINITION_SEPARATOR, MessageDefinitionSource,
                                    normalize_type_name)
from debris_bag.metadata import find_mcap_file, read_metadata
from debris_bag.qos_profiles import INFINITE_DURATION_NS, QosProfileRecord, qos_profiles_yaml
from debris_bag.writer import BagWriter, BagWriterConfig

T0_NS = 1_700_000_000_000_000_000   # ns, an arbitrary epoch time for log times
N_ODOM = 40
LATCHED = QosProfileRecord(history='unknown', depth=0, reliability='reliable',
                           durability='transient_local', deadline_ns=INFINITE_DURATION_NS,
                           lifespan_ns=INFINITE_DURATION_NS, liveliness='automatic',
                           liveliness_lease_duration_ns=INFINITE_DURATION_NS)
STREAM = QosProfileRecord(history='unknown', depth=0, reliability='reliable',
                          durability='volatile', liveliness='automatic')


def stamp(i: int) -> Time:
    return Time(sec=i // 10, nanosec=(i % 10) * 100_000_000)


def odom(i: int) -> Odometry:
    m = Odometry()
    m.header.stamp = stamp(i)
    m.header.frame_id = 'map'
    m.child_frame_id = 'chaser'
    m.pose.pose.position.x = 0.25 * i
    m.pose.pose.position.y = -0.5 * i
    m.twist.twist.linear.x = 2.5
    return m


def make_messages() -> list[tuple[str, str, object, list[QosProfileRecord]]]:
    """(topic, type, message, offered qos) in log order; several types, one latched."""
    targets = PoseArray()
    targets.header.frame_id = 'map'
    for x, y in ((0.0, 0.0), (2.0, 7.5), (0.0, 0.0)):
        p = Pose()
        p.position.x, p.position.y = x, y
        targets.poses.append(p)
    markers = MarkerArray()
    for i, r in enumerate((0.6, 0.4)):
        mk = Marker(ns='obstacles', id=i, type=Marker.SPHERE, action=Marker.ADD)
        mk.pose.position.x = 3.0 + i
        mk.scale.x = mk.scale.y = mk.scale.z = 2 * r
        markers.markers.append(mk)
    path = PathMsg()
    path.header.frame_id = 'map'
    for k in range(5):
        ps = PoseStamped()
        ps.pose.position.x = 0.1 * k
        path.poses.append(ps)
    status = DiagnosticArray()
    status.status.append(DiagnosticStatus(name='mission', values=[
        KeyValue(key='state', value='EXECUTING'), KeyValue(key='leg', value='1')]))
    out = [('/debris/targets', 'geometry_msgs/msg/PoseArray', targets, [LATCHED]),
           ('/debris/obstacles', 'visualization_msgs/msg/MarkerArray', markers, [LATCHED]),
           ('/planner/path', 'nav_msgs/msg/Path', path, [LATCHED]),
           ('/mission/status', 'diagnostic_msgs/msg/DiagnosticArray', status, [LATCHED])]
    for i in range(N_ODOM):
        out.append(('/chaser/odom', 'nav_msgs/msg/Odometry', odom(i), [STREAM]))
        cmd = AccelStamped()
        cmd.header.stamp = stamp(i)
        cmd.accel.linear.x = 0.01 * i
        out.append(('/chaser/accel_cmd', 'geometry_msgs/msg/AccelStamped', cmd, [STREAM]))
        out.append(('/clock', 'rosgraph_msgs/msg/Clock', Clock(clock=stamp(i)), [STREAM]))
    return out


def write_bag(bag_dir: Path, config: BagWriterConfig | None = None) -> list:
    messages = make_messages()
    with BagWriter(bag_dir, config) as bag:
        for k, (topic, type_name, msg, qos) in enumerate(messages):
            bag.add_topic(topic, type_name, qos)
            bag.write(topic, serialize_message(msg), T0_NS + 1000 * k, T0_NS + 1000 * k - 7)
    return messages


def expected_counts(messages) -> dict[str, int]:
    counts: dict[str, int] = {}
    for topic, *_ in messages:
        counts[topic] = counts.get(topic, 0) + 1
    return counts


@pytest.fixture
def bag(tmp_path):
    bag_dir = tmp_path / 'run_bag'
    messages = write_bag(bag_dir)
    return bag_dir, messages


def test_folder_layout_and_metadata_yaml(bag):
    bag_dir, messages = bag
    assert sorted(p.name for p in bag_dir.iterdir()) == ['metadata.yaml', 'run_bag_0.mcap']
    meta = read_metadata(bag_dir)
    assert meta['version'] == 9
    assert meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == ['run_bag_0.mcap']
    assert meta['message_count'] == len(messages)
    assert meta['starting_time']['nanoseconds_since_epoch'] == T0_NS
    assert meta['duration']['nanoseconds'] == 1000 * (len(messages) - 1)
    assert meta['files'][0]['message_count'] == len(messages)
    assert meta['ros_distro'] == 'jazzy'
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts == expected_counts(messages)
    by_name = {t['topic_metadata']['name']: t['topic_metadata']
               for t in meta['topics_with_message_count']}
    targets = by_name['/debris/targets']
    assert targets['serialization_format'] == 'cdr'
    assert targets['type'] == 'geometry_msgs/msg/PoseArray'
    assert targets['type_description_hash'].startswith('RIHS01_')
    qos = targets['offered_qos_profiles']
    assert qos == [{'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
                    'durability': 'transient_local',
                    'deadline': {'sec': 9223372036, 'nsec': 854775807},
                    'lifespan': {'sec': 9223372036, 'nsec': 854775807},
                    'liveliness': 'automatic',
                    'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
                    'avoid_ros_namespace_conventions': False}]
    assert find_mcap_file(bag_dir) == bag_dir / 'run_bag_0.mcap'


def test_rosbags_reads_every_message_with_the_right_type_and_values(bag):
    bag_dir, messages = bag
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag_dir) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == expected_counts(messages)
        conns = {c.topic: c for c in reader.connections}
        assert conns['/debris/targets'].ext.offered_qos_profiles[0].durability == \
            QosDurability.TRANSIENT_LOCAL
        assert conns['/chaser/odom'].ext.offered_qos_profiles[0].reliability == \
            QosReliability.RELIABLE
        assert conns['/chaser/odom'].ext.offered_qos_profiles[0].history == QosHistory.UNKNOWN
        decoded = [(c.topic, c.msgtype, t, store.deserialize_cdr(raw, c.msgtype))
                   for c, t, raw in reader.messages()]
    assert len(decoded) == len(messages)
    for k, ((topic, type_name, original, _), (rtopic, rtype, t, msg)) in enumerate(
            zip(messages, decoded)):
        assert (rtopic, rtype, t) == (topic, type_name, T0_NS + 1000 * k)
        assert type(msg).__name__ == type_name.replace('/', '__')
    odoms = [m for topic, _, _, m in decoded if topic == '/chaser/odom']
    assert [o.pose.pose.position.x for o in odoms] == [0.25 * i for i in range(N_ODOM)]
    assert [o.pose.pose.position.y for o in odoms] == [-0.5 * i for i in range(N_ODOM)]
    assert odoms[13].header.stamp.sec == 1 and odoms[13].header.stamp.nanosec == 300_000_000
    assert odoms[0].child_frame_id == 'chaser'
    markers = next(m for topic, _, _, m in decoded if topic == '/debris/obstacles')
    assert [(mk.ns, mk.id, mk.type, mk.scale.x) for mk in markers.markers] == \
        [('obstacles', 0, 2, 1.2), ('obstacles', 1, 2, 0.8)]
    targets = next(m for topic, _, _, m in decoded if topic == '/debris/targets')
    assert [(p.position.x, p.position.y) for p in targets.poses] == \
        [(0.0, 0.0), (2.0, 7.5), (0.0, 0.0)]
    status = next(m for topic, _, _, m in decoded if topic == '/mission/status')
    assert [(kv.key, kv.value) for kv in status.status[0].values] == \
        [('state', 'EXECUTING'), ('leg', '1')]
    clocks = [m for topic, _, _, m in decoded if topic == '/clock']
    assert clocks[-1].clock.sec == 3 and clocks[-1].clock.nanosec == 900_000_000


def test_mcap_ros2_decodes_every_message_and_counts_match_statistics(bag):
    bag_dir, messages = bag
    with open(find_mcap_file(bag_dir), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        decoded = list(reader.iter_decoded_messages(log_time_order=True))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == 'ros2'
    assert len(decoded) == len(messages)
    pairs = zip(messages, decoded)
    for (topic, type_name, original, _), (schema, channel, message, msg) in pairs:
        assert channel.topic == topic
        assert channel.message_encoding == 'cdr'
        assert schema.name == type_name and schema.encoding == 'ros2msg'
        assert message.publish_time == message.log_time - 7
    accels = [m.accel.linear.x for _, c, _, m in decoded if c.topic == '/chaser/accel_cmd']
    assert accels == [0.01 * i for i in range(N_ODOM)]
    paths = [m for _, c, _, m in decoded if c.topic == '/planner/path']
    assert [p.pose.position.x for p in paths[0].poses] == [0.1 * k for k in range(5)]

    stats = summary.statistics
    topic_of = {cid: ch.topic for cid, ch in summary.channels.items()}
    assert {topic_of[cid]: n for cid, n in stats.channel_message_counts.items()} == \
        expected_counts(messages)
    assert stats.message_count == len(messages) == read_metadata(bag_dir)['message_count']
    assert stats.chunk_count == len(summary.chunk_indexes) >= 1
    assert all(ci.compression == 'zstd' for ci in summary.chunk_indexes)
    assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
    for ch in summary.channels.values():
        assert set(ch.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        assert ch.metadata['topic_type_hash'].startswith('RIHS01_')
        assert yaml.safe_load(ch.metadata['offered_qos_profiles'])[0]['reliability'] == \
            'reliable'
    serialized = yaml.safe_load(metadata['rosbag2']['serialized_metadata'])
    assert serialized['version'] == 9
    assert serialized['message_count'] == len(messages)


def test_odometry_schema_holds_every_dependency_after_separators(bag):
    bag_dir, _ = bag
    with open(find_mcap_file(bag_dir), 'rb') as f:
        summary = make_reader(f).get_summary()
    schema = next(s for s in summary.schemas.values() if s.name == 'nav_msgs/msg/Odometry')
    text = schema.data.decode()
    sections = text.split('\n' + DEFINITION_SEPARATOR + '\n')
    names = [s.splitlines()[0] for s in sections[1:]]
    assert sorted(names) == sorted(f'MSG: {t}' for t in (
        'std_msgs/Header', 'builtin_interfaces/Time', 'geometry_msgs/PoseWithCovariance',
        'geometry_msgs/TwistWithCovariance', 'geometry_msgs/Pose', 'geometry_msgs/Point',
        'geometry_msgs/Quaternion', 'geometry_msgs/Twist', 'geometry_msgs/Vector3'))
    assert len(names) == len(set(names))  # every dependency once
    assert sections[0] == (Path(get_package_share_directory('nav_msgs'))
                           / 'msg' / 'Odometry.msg').read_text()


def test_definition_text_is_built_depth_first_in_sorted_order():
    def msg_file(pkg, name):
        return (Path(get_package_share_directory(pkg)) / 'msg' / f'{name}.msg').read_text()
    sep = '\n' + DEFINITION_SEPARATOR + '\n'
    expected = (msg_file('geometry_msgs', 'PointStamped')
                + sep + 'MSG: geometry_msgs/Point\n' + msg_file('geometry_msgs', 'Point')
                + sep + 'MSG: std_msgs/Header\n' + msg_file('std_msgs', 'Header')
                + sep + 'MSG: builtin_interfaces/Time\n' + msg_file('builtin_interfaces',
                                                                    'Time'))
    source = MessageDefinitionSource()
    assert source.full_text('geometry_msgs/msg/PointStamped') == expected
    assert source.full_text('geometry_msgs/PointStamped') == expected
    assert source.full_text('builtin_interfaces/msg/Time') == msg_file('builtin_interfaces',
                                                                       'Time')


def test_dependencies_follow_rosbag2_rules():
    text = ('# comment Pose mentioned\nHeader header\nPoint[] points\nfloat64[36] cov\n'
            'string<=5 name\nother_pkg/Thing thing  # trailing\nuint8 FLAG=1\n')
    assert MessageDefinitionSource.dependencies(text, 'my_pkg') == \
        ['my_pkg/Header', 'my_pkg/Point', 'other_pkg/Thing']


@pytest.mark.parametrize('compression,expected', [('zstd', 'zstd'), ('lz4', 'lz4'),
                                                  ('none', '')])
def test_compression_option_and_bounded_chunks(tmp_path, compression, expected):
    chunk = 2048
    messages = write_bag(tmp_path / 'b', BagWriterConfig(compression=compression,
                                                         chunk_size_bytes=chunk,
                                                         fsync_chunks=False))
    source = MessageDefinitionSource()
    largest = max([len(serialize_message(m)) for _, _, m, _ in messages]
                  + [len(source.full_text(t)) for _, t, _, _ in messages]) + 256  # + headers
    with open(find_mcap_file(tmp_path / 'b'), 'rb') as f:
        summary = make_reader(f).get_summary()
    assert len(summary.chunk_indexes) > 3
    assert {ci.compression for ci in summary.chunk_indexes} == {expected}
    assert all(ci.uncompressed_size <= chunk + largest for ci in summary.chunk_indexes)
    with Reader(tmp_path / 'b') as reader:
        assert sum(1 for _ in reader.messages()) == len(messages)


def test_chunks_written_before_a_crash_stay_readable(tmp_path):
    """A copy of the file taken while the writer is open holds every completed chunk."""
    bag = BagWriter(tmp_path / 'live', BagWriterConfig(chunk_size_bytes=4096))
    bag.add_topic('/chaser/odom', 'nav_msgs/msg/Odometry', [STREAM])
    sizes = []
    for i in range(300):
        data = serialize_message(odom(i))
        sizes.append(len(data))
        bag.write('/chaser/odom', data, T0_NS + i)
    crashed = tmp_path / 'crashed.mcap'
    shutil.copyfile(bag.mcap_path, crashed)   # what a SIGKILL now would leave on disk
    bag.close()
    recovered = []
    try:
        for record in StreamReader(str(crashed)).records:
            if isinstance(record, Message):
                recovered.append(record.log_time - T0_NS)
    except Exception as exc:  # the stream ends inside the truncated file
        assert 'EndOfFile' in type(exc).__name__ or isinstance(exc, EOFError)
    open_chunk_max = 4096 // min(sizes) + 1
    assert 300 - open_chunk_max <= len(recovered) < 300
    assert recovered == list(range(len(recovered)))


def test_qos_yaml_matches_rosbag2_form():
    assert qos_profiles_yaml([]) == '[]'
    text = qos_profiles_yaml([STREAM, LATCHED])
    assert text.startswith('- history: unknown\n  depth: 0\n  reliability: reliable\n')
    parsed = yaml.safe_load(text)
    assert [p['durability'] for p in parsed] == ['volatile', 'transient_local']
    assert parsed[1]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}


def test_bad_input_is_rejected_with_a_clear_error(tmp_path):
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('x')
    with pytest.raises(ValueError, match='not empty'):
        BagWriter(tmp_path / 'full')
    with pytest.raises(ValueError, match='compression'):
        BagWriterConfig(compression='gzip')
    with pytest.raises(ValueError, match='chunk_size_bytes'):
        BagWriterConfig(chunk_size_bytes=10)
    with pytest.raises(ValueError, match='durability'):
        QosProfileRecord(durability='forever')
    with pytest.raises(ValueError, match='depth'):
        QosProfileRecord(depth=-1)
    with pytest.raises(ValueError, match='pkg/msg/Type'):
        normalize_type_name('Odometry')
    bag = BagWriter(tmp_path / 'b')
    with pytest.raises(ValueError, match='not in the ament index'):
        bag.add_topic('/x', 'no_such_pkg/msg/Thing')
    with pytest.raises(ValueError, match='no .msg definition'):
        bag.add_topic('/x', 'nav_msgs/msg/NoSuchType')
    with pytest.raises(ValueError, match='absolute'):
        bag.add_topic('relative', 'nav_msgs/msg/Odometry')
    bag.add_topic('/odom', 'nav_msgs/msg/Odometry')
    bag.add_topic('/odom', 'nav_msgs/Odometry')  # same type: no-op
    with pytest.raises(ValueError, match='already recorded as nav_msgs/msg/Odometry'):
        bag.add_topic('/odom', 'nav_msgs/msg/Path')
    with pytest.raises(ValueError, match='not added'):
        bag.write('/other', b'\x00', 1)
    with pytest.raises(ValueError, match='log_time_ns'):
        bag.write('/odom', serialize_message(odom(0)), -5)
    bag.close()
    with pytest.raises(ValueError, match='closed'):
        bag.write('/odom', serialize_message(odom(0)), 1)
    assert read_metadata(tmp_path / 'b')['topics_with_message_count'][0]['message_count'] == 0
