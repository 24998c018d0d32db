"""The recorder as a process: latched topics, discovery, SIGTERM/SIGINT finalize the bag."""
import os
import signal
import subprocess

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseArray
from mcap.reader import make_reader
from nav_msgs.msg import Odometry
import pytest
import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from std_msgs.msg import String
import yaml

from debris_bag.metadata import find_mcap_file, read_metadata
from debris_bringup.processes import executable
from debris_core import topics
from debris_core.ros import contract, convert
from debris_testing.fixtures import DEADLINE_S, wait_for
from debris_testing.processes import start_recorder
from debris_testing.worlds import SMALL_WORLD, write_world

pytestmark = pytest.mark.usefixtures('ros_domain')

N_ODOM = 50
N_EXTRA = 7

STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=N_ODOM,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


def stop_recorder(proc: subprocess.Popen, log, stop_signal: int = signal.SIGINT) -> None:
    """Stop the recorder with ``stop_signal``: it drains, finalizes the bag and exits 0."""
    proc.send_signal(stop_signal)
    assert proc.wait(timeout=DEADLINE_S) == 0, log.read_text()


def reap(proc: subprocess.Popen | None) -> None:
    """Kill a recorder a failed test left running."""
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait()


def decode_bag(bag_dir) -> dict[str, list]:
    """Every message of the bag decoded (rosbags, the Jazzy type store), per topic."""
    store = get_typestore(Stores.ROS2_JAZZY)
    decoded: dict[str, list] = {}
    with Reader(bag_dir) as reader:
        for conn, _, raw in reader.messages():
            decoded.setdefault(conn.topic, []).append(store.deserialize_cdr(raw, conn.msgtype))
    return decoded


def watch_recorder_status(node) -> dict[str, str]:
    """The recorder's latest /recorder/status values (topic -> newest publish time held),
    updated whenever ``node`` is spun."""
    held: dict[str, str] = {}
    node.create_subscription(
        DiagnosticArray, topics.RECORDER_STATUS_TOPIC,
        lambda m: held.update(convert.diagnostic_values(m, topics.RECORDER_STATUS_NAME) or {}),
        contract.LATCHED_QOS)
    return held


def targets_msg() -> PoseArray:
    msg = PoseArray()
    msg.header.frame_id = 'map'
    for x, y in ((0.0, 0.0), (2.0, 7.5), (0.0, 0.0)):
        pose = Pose()
        pose.position.x, pose.position.y = x, y
        msg.poses.append(pose)
    return msg


@pytest.mark.parametrize('stop_signal', [signal.SIGTERM, signal.SIGINT])
def test_recorder_captures_latched_and_discovered_topics_and_finalizes(
        tmp_path, ros_domain, stop_signal):
    node = rclpy.create_node('recorder_test_publisher')
    bag_dir = tmp_path / 'bag'
    proc = None
    try:
        # Latched BEFORE the recorder exists: it must still be recorded.
        targets_pub = node.create_publisher(PoseArray, '/debris/targets', contract.LATCHED_QOS)
        targets_pub.publish(targets_msg())
        proc, log = start_recorder(work=tmp_path, domain=ros_domain, params={
            'output_dir': str(bag_dir), 'discovery_period_s': 0.1, 'compression': 'lz4',
            'topics': ['/debris/targets:geometry_msgs/msg/PoseArray',
                       '/chaser/odom:nav_msgs/msg/Odometry'],
            'exclude_topics': ['/rosout', '/parameter_events']})
        odom_pub = node.create_publisher(Odometry, '/chaser/odom', STREAM_QOS)
        extra_pub = node.create_publisher(String, '/test/extra', STREAM_QOS)
        for pub, what in ((targets_pub, 'targets'), (odom_pub, 'odometry'),
                          (extra_pub, 'the discovered topic')):
            wait_for(lambda p=pub: p.get_subscription_count() >= 1 or proc.poll() is not None,
                     f'the recorder to subscribe to {what}')
            assert proc.poll() is None, log.read_text()
        for i in range(N_ODOM):
            msg = Odometry()
            msg.header.stamp.sec = i
            msg.pose.pose.position.x = 0.5 * i
            odom_pub.publish(msg)
        for i in range(N_EXTRA):
            extra_pub.publish(String(data=f'extra {i}'))
        for pub in (targets_pub, odom_pub, extra_pub):   # the recorder holds every sample
            assert pub.wait_for_all_acked(Duration(seconds=DEADLINE_S))
        stop_recorder(proc, log, stop_signal)
    finally:
        reap(proc)
        node.destroy_node()

    output = log.read_text()
    assert 'Traceback' not in output
    assert f'/chaser/odom: {N_ODOM}' in output     # the counts are logged at close
    meta = read_metadata(bag_dir)
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts == {'/debris/targets': 1, '/chaser/odom': N_ODOM, '/test/extra': N_EXTRA}
    assert meta['message_count'] == 1 + N_ODOM + N_EXTRA
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
           for t in meta['topics_with_message_count']}
    assert [q['durability'] for q in qos['/debris/targets']] == ['transient_local']
    assert [q['durability'] for q in qos['/chaser/odom']] == ['volatile']

    with open(find_mcap_file(bag_dir), 'rb') as f:
        summary = make_reader(f).get_summary()
    topic_of = {cid: ch.topic for cid, ch in summary.channels.items()}
    assert {topic_of[c]: n for c, n in summary.statistics.channel_message_counts.items()} == \
        counts
    assert {ci.compression for ci in summary.chunk_indexes} == {'lz4'}

    decoded = decode_bag(bag_dir)
    assert [(p.position.x, p.position.y) for p in decoded['/debris/targets'][0].poses] == \
        [(0.0, 0.0), (2.0, 7.5), (0.0, 0.0)]
    assert [m.pose.pose.position.x for m in decoded['/chaser/odom']] == \
        [0.5 * i for i in range(N_ODOM)]
    assert [m.data for m in decoded['/test/extra']] == [f'extra {i}' for i in range(N_EXTRA)]


def test_bad_parameter_is_one_line_error_and_exit_2(tmp_path, ros_domain):
    proc, log = start_recorder(work=tmp_path, domain=ros_domain, params={
        'output_dir': str(tmp_path / 'bag'), 'topics': ['/chaser/odom']})
    assert proc.wait(timeout=DEADLINE_S) == 2
    output = log.read_text()
    assert 'Traceback' not in output
    assert output.strip().splitlines()[-1].startswith('recorder: error: parameter topics:')
    assert not (tmp_path / 'bag').exists()


def start_queue(tmp_path, domain: int) -> subprocess.Popen:
    """The real queue node on the small world (it latches targets and obstacles at start)."""
    world = write_world(SMALL_WORLD, tmp_path / 'world.yaml')
    params = tmp_path / 'queue.yaml'
    params.write_text(yaml.safe_dump({'debris_queue': {'ros__parameters': {
        'world_file': str(world)}}}))
    return subprocess.Popen(
        [str(executable('debris_queue', 'queue_node')), '--ros-args', '--params-file',
         str(params)], stdout=open(tmp_path / 'queue.log', 'wb'), stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL, env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))


@pytest.mark.parametrize('recorder_first', [True, False], ids=['recorder_first', 'queue_first'])
def test_latched_world_is_recorded_whether_the_recorder_starts_before_or_after_the_queue(
        tmp_path, ros_domain, recorder_first):
    """Latched topics are subscribed transient_local from the start, not after discovery."""
    node = rclpy.create_node('recorder_order_probe')
    held = watch_recorder_status(node)
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    bag_dir = tmp_path / 'bag'
    procs = []

    def start_recorder_here():
        proc, log = start_recorder(work=tmp_path, domain=ros_domain,
                                   params={'output_dir': str(bag_dir)})
        procs.append(proc)
        wait_for(lambda: proc.poll() is not None or recorder_durabilities(node),
                 'the recorder to subscribe the latched topics', step=spin)
        assert proc.poll() is None, log.read_text()
        return proc, log

    try:
        if recorder_first:
            recorder, log = start_recorder_here()
            # before any publisher of them exists: already transient_local
            assert recorder_durabilities(node) == {DurabilityPolicy.TRANSIENT_LOCAL}
            procs.append(start_queue(tmp_path, ros_domain))
        else:
            procs.append(start_queue(tmp_path, ros_domain))
            wait_for(lambda: node.count_publishers(topics.OBSTACLES_TOPIC) > 0,
                     'the queue to latch the world', step=spin)
            recorder, log = start_recorder_here()
        wait_for(lambda: {topics.TARGETS_TOPIC, topics.OBSTACLES_TOPIC} <= set(held),
                 'the recorder to report the latched world', step=spin)
        stop_recorder(recorder, log)
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=DEADLINE_S)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        node.destroy_node()
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in read_metadata(bag_dir)['topics_with_message_count']}
    assert counts[topics.TARGETS_TOPIC] == 1 and counts[topics.OBSTACLES_TOPIC] == 1
    assert topics.RECORDER_STATUS_TOPIC not in counts  # its own report is not recorded


def recorder_durabilities(node) -> set:
    """Durability of the recorder's subscriptions to the contract's latched world topics."""
    infos = [i for t in (topics.TARGETS_TOPIC, topics.OBSTACLES_TOPIC)
             for i in node.get_subscriptions_info_by_topic(t) if i.node_name == 'recorder']
    return {i.qos_profile.durability for i in infos} if len(infos) == 2 else set()
