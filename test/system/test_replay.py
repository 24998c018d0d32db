"""replay: a bag written with known log times comes back with its bytes, QoS and timing.

The rate-1 and rate-10 cases run the player in this process (spun with the test's
subscribers: no discovery between processes); the open-loop regression runs ``regress`` as a
process, which runs ``replay --odom-only`` as another.

Timing tolerance (the machine is 2 shared, noisy cores): every message's arrival time after
the first one's must be within TIMING_ABS_S + TIMING_REL * expected of the expected
(log-time offset / rate). The rate-10 case is chosen so that playing at rate 1, or without
any timing (a burst), would fall outside it.
"""
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from debris_core.ros import contract
from debris_analysis.regression import main as regress_main
from debris_bag.player import Player
from debris_bag.qos_profiles import QosProfileRecord
from debris_bag.replay_node import main as replay_main, parse_options
from debris_bag.writer import BagWriter
from debris_testing.fixtures import DEADLINE_S, wait_for


POLL_S = 0.01                # s, wall
IN_FLIGHT_S = 1.0            # s, wall: after the replay exits, wait this long for messages
TIMING_ABS_S = 0.1           # s, absolute timing tolerance
TIMING_REL = 0.1             # relative timing tolerance
T0_NS = 1_700_000_000_000_000_000
# log-time offsets of /test/chatter, s: uneven gaps, so the spacing (not only the rate) counts
OFFSETS_S = (0.0, 0.1, 0.2, 0.6, 0.7, 1.2, 1.3, 1.4, 2.0)
LATCHED_AT_S = 0.05
N_ODOM = 10
ODOM_DT_S = 0.1
STREAM = QosProfileRecord(history='unknown', depth=0, reliability='reliable',
                          durability='volatile', liveliness='automatic')
LATCHED = QosProfileRecord(history='unknown', depth=0, reliability='reliable',
                           durability='transient_local', liveliness='automatic')
VOLATILE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
STORE = get_typestore(Stores.ROS2_JAZZY)


def ns(offset_s: float) -> int:
    return T0_NS + int(round(offset_s * 1e9))


def chatter(i: int) -> bytes:
    return serialize_message(String(data=f'chatter {i}'))


def text(data: bytes) -> str:
    return deserialize_message(data, String).data


def odom(i: int) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 100, i * 100_000_000
    msg.header.frame_id = 'map'
    msg.pose.pose.position.x = float(i)
    return msg


def accel(stamp, ax: float) -> AccelStamped:
    msg = AccelStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = 'map'
    msg.accel.linear.x = ax
    return msg


@pytest.fixture(scope='module')
def bag(tmp_path_factory) -> Path:
    """Chatter at OFFSETS_S, one latched message, a topic to exclude and a small flight."""
    path = tmp_path_factory.mktemp('replay') / 'bag'
    events = [(ns(t), '/test/chatter', chatter(i)) for i, t in enumerate(OFFSETS_S)]
    events += [(ns(t) + 1000, '/test/skip', serialize_message(String(data='skip')))
               for t in OFFSETS_S]
    events.append((ns(LATCHED_AT_S), '/test/latched',
                   serialize_message(String(data='latched'))))
    obstacles = MarkerArray(markers=[Marker(ns='obstacles', id=0, type=Marker.SPHERE)])
    events.append((ns(0.0) + 10, '/debris/obstacles', serialize_message(obstacles)))
    for i in range(N_ODOM):
        t = ns(i * ODOM_DT_S) + 20
        msg = odom(i)
        events.append((t, '/chaser/odom', serialize_message(msg)))
        # the old controller's answers: never replayed in --odom-only mode
        events.append((t + 5, '/chaser/accel_cmd',
                       serialize_message(accel(msg.header.stamp, 0.01 * i))))
    with BagWriter(path) as writer:
        for topic, type_name, qos in (
                ('/test/chatter', 'std_msgs/msg/String', STREAM),
                ('/test/skip', 'std_msgs/msg/String', STREAM),
                ('/test/latched', 'std_msgs/msg/String', LATCHED),
                ('/debris/obstacles', 'visualization_msgs/msg/MarkerArray', LATCHED),
                ('/chaser/odom', 'nav_msgs/msg/Odometry', STREAM),
                ('/chaser/accel_cmd', 'geometry_msgs/msg/AccelStamped', STREAM)):
            writer.add_topic(topic, type_name, [qos])
        for t, topic, data in sorted(events):
            writer.write(topic, data, t)
    return path


class Inbox:
    """Raw subscriptions that keep (data, middleware receive time ns) per topic."""

    def __init__(self, node, topics: dict) -> None:
        self.got = {name: [] for name in topics}
        for name, (msg_type, qos) in topics.items():
            node.create_subscription(msg_type, name, self._make(name), qos, raw=True)

    def _make(self, name):
        def on_message(data, info):
            self.got[name].append((bytes(data), int(info['received_timestamp'])))
        return on_message


def run_module(node, domain: int, module: str, args: list[str], until,
               stop_when=None) -> tuple[int, str]:
    """Run ``python -m module args`` while spinning ``node``; return (exit code, output).

    ``stop_when``: once it returns True, the process gets one SIGTERM.
    """
    proc = subprocess.Popen(
        [sys.executable, '-m', module, *args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    deadline = time.monotonic() + DEADLINE_S
    exited_at = None
    try:
        while True:
            rclpy.spin_once(node, timeout_sec=POLL_S)
            if stop_when is not None and stop_when():
                proc.send_signal(signal.SIGTERM)
                stop_when = None
            finished = until()
            if proc.poll() is not None:
                exited_at = exited_at if exited_at is not None else time.monotonic()
                if finished or time.monotonic() - exited_at > IN_FLIGHT_S:
                    break
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out waiting for {module}')
        output = proc.communicate(timeout=DEADLINE_S)[0].decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, output


def replay_in_process(node, args: list[str], until) -> None:
    """Play with a Player spun together with ``node``; wait for ``until``."""
    player = Player(parse_options(args))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.add_node(player)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        player.run()
        wait_for(until, 'the replayed messages')
    finally:
        executor.shutdown()
        spinner.join()
        player.destroy_node()


def assert_timing(received_ns: list[int], offsets_s: list[float], rate: float) -> None:
    got = (np.array(received_ns) - received_ns[0]) / 1e9
    expected = (np.array(offsets_s) - offsets_s[0]) / rate
    tolerance = TIMING_ABS_S + TIMING_REL * expected
    assert np.all(np.abs(got - expected) <= tolerance), (got, expected)


def test_rate_one_replays_bytes_timing_qos_remap_and_exclude(bag, ros_domain):
    node = rclpy.create_node('replay_test_rate1')
    inbox = Inbox(node, {'/test/remapped': (String, VOLATILE_QOS),
                         '/test/chatter': (String, VOLATILE_QOS),
                         '/test/skip': (String, VOLATILE_QOS),
                         '/test/latched': (String, contract.LATCHED_QOS)})
    qos_seen = {}

    def done() -> bool:
        for topic in ('/test/remapped', '/test/latched'):
            infos = node.get_publishers_info_by_topic(topic)
            if infos and topic not in qos_seen:
                qos_seen[topic] = infos[0].qos_profile.durability
        return len(inbox.got['/test/remapped']) == len(OFFSETS_S)

    replay_in_process(node, [
        str(bag), '--rate', '1', '--topics', '/test/chatter', '/test/skip', '/test/latched',
        '--exclude', '/test/skip', '--remap', '/test/chatter:=/test/remapped',
        '--wait-for-subscribers', '--delay', '0.2'], done)
    node.destroy_node()
    # the same CDR payload (the middleware may pad the end to 4 bytes)
    assert [text(d) for d, _ in inbox.got['/test/remapped']] == \
        [f'chatter {i}' for i in range(len(OFFSETS_S))]
    assert all(d.startswith(chatter(i))
               for i, (d, _) in enumerate(inbox.got['/test/remapped']))
    assert inbox.got['/test/chatter'] == [] and inbox.got['/test/skip'] == []
    assert [text(d) for d, _ in inbox.got['/test/latched']] == ['latched']
    assert qos_seen == {'/test/remapped': DurabilityPolicy.VOLATILE,
                        '/test/latched': DurabilityPolicy.TRANSIENT_LOCAL}
    assert_timing([t for _, t in inbox.got['/test/remapped']], OFFSETS_S, 1.0)


def test_rate_ten_with_start_duration_and_clock(bag, ros_domain):
    start, duration, rate = 0.5, 1.0, 10.0
    node = rclpy.create_node('replay_test_rate10')
    inbox = Inbox(node, {'/test/chatter': (String, VOLATILE_QOS),
                         '/test/latched': (String, contract.LATCHED_QOS),
                         '/clock': (Clock, VOLATILE_QOS)})
    window = [(i, t) for i, t in enumerate(OFFSETS_S) if start <= t <= start + duration]
    replay_in_process(node, [
        str(bag), '--rate', str(rate), '--start', str(start), '--duration', str(duration),
        '--topics', '/test/chatter', '/test/latched', '--clock', '100',
        '--wait-for-subscribers', '--delay', '0.2'],
        lambda: len(inbox.got['/test/chatter']) == len(window) and inbox.got['/test/latched'])
    node.destroy_node()
    assert [text(d) for d, _ in inbox.got['/test/chatter']] == \
        [f'chatter {i}' for i, _ in window]
    # the latched message recorded before --start is published at the start
    assert [text(d) for d, _ in inbox.got['/test/latched']] == ['latched']
    assert_timing([t for _, t in inbox.got['/test/chatter']], [t for _, t in window], rate)
    clock = [deserialize_message(d, Clock).clock for d, _ in inbox.got['/clock']]
    clock_ns = [c.sec * 1_000_000_000 + c.nanosec for c in clock]
    assert len(clock_ns) >= 3
    assert clock_ns == sorted(clock_ns)
    assert ns(start) <= clock_ns[0] and clock_ns[-1] <= ns(start + duration)


def test_regress_records_the_new_controller_answers_and_compares(bag, ros_domain, tmp_path):
    node = rclpy.create_node('replay_test_controller')
    cmd_pub = node.create_publisher(AccelStamped, '/chaser/accel_cmd', VOLATILE_QOS)
    held = []   # answers before the command publisher matched the recording

    def answer_when_matched() -> None:
        # as the NMPC node's await_nodes: a volatile answer sent before the publisher matched
        # the replay's recording subscription is lost (its matching ends in this process)
        if held and cmd_pub.get_subscription_count() > 0:
            for message in held:
                cmd_pub.publish(message)
            held.clear()

    def on_odom(msg: Odometry) -> None:   # the "new controller": a_x = 0.02 * x
        held.append(accel(msg.header.stamp, 0.02 * msg.pose.pose.position.x))
        answer_when_matched()

    node.create_subscription(Odometry, '/chaser/odom', on_odom, VOLATILE_QOS)
    node.create_timer(POLL_S, answer_when_matched)
    inbox = Inbox(node, {'/test/chatter': (String, VOLATILE_QOS),
                         '/debris/obstacles': (MarkerArray, contract.LATCHED_QOS)})
    out = tmp_path / 'regression'
    code, output = run_module(node, ros_domain, 'debris_analysis.regression', [
        str(bag), str(out), '--rate', '10', '--settle', '0.5'], lambda: True)
    node.destroy_node()
    assert code == 0, output
    assert inbox.got['/test/chatter'] == []
    assert len(inbox.got['/debris/obstacles']) == 1
    recorded = {}
    with Reader(out) as reader:
        for conn, _, raw in reader.messages():
            recorded.setdefault(conn.topic, []).append(STORE.deserialize_cdr(raw, conn.msgtype))
    assert [m.accel.linear.x for m in recorded['/chaser/accel_cmd']] == \
        pytest.approx([0.02 * i for i in range(N_ODOM)], abs=1e-15)
    assert [m.header.stamp.nanosec for m in recorded['/chaser/accel_cmd']] == \
        [i * 100_000_000 for i in range(N_ODOM)]
    assert [m.pose.pose.position.x for m in recorded['/chaser/odom']] == \
        [float(i) for i in range(N_ODOM)]
    assert len(recorded['/debris/obstacles']) == 1
    assert set(recorded) == {'/chaser/accel_cmd', '/chaser/odom', '/debris/obstacles'}
    # the replay's report, then regress's comparison: new minus old command 0.01 * i,
    # largest at i = 9
    assert f'recorded to {out}: /chaser/accel_cmd: {N_ODOM}, /nmpc/status: 0' in output
    assert f'commands: {N_ODOM} new, {N_ODOM} recorded, {N_ODOM} at equal stamps' in output
    assert 'max 0.09,' in output


@pytest.mark.parametrize('module', ['debris_bag.replay_node', 'debris_analysis.regression'])
def test_sigterm_stops_the_replay_cleanly_and_finalizes_the_odom_only_bag(module, bag,
                                                                          ros_domain, tmp_path):
    node = rclpy.create_node('replay_test_sigterm')
    inbox = Inbox(node, {'/chaser/odom': (Odometry, VOLATILE_QOS)})
    out = tmp_path / 'stopped'
    args = ([str(bag), '--odom-only', str(out)] if module == 'debris_bag.replay_node'
            else [str(bag), str(out)])   # regress passes the SIGTERM on to its replay
    code, output = run_module(
        node, ros_domain, module, args + ['--rate', '0.05', '--settle', '0'],
        lambda: True, stop_when=lambda: len(inbox.got['/chaser/odom']) > 0)
    node.destroy_node()
    assert code == 0, output
    assert f'recorded to {out}:' in output and 'Traceback' not in output, output
    assert 'commands:' not in output   # a stopped regression compares nothing
    with Reader(out) as reader:   # finalized: summary and metadata.yaml
        odom = [conn for conn in reader.connections if conn.topic == '/chaser/odom']
        assert odom and 1 <= sum(conn.msgcount for conn in odom) < N_ODOM


def test_bad_arguments_are_one_line_errors(bag, tmp_path, capsys):
    for args, message in (([str(bag), '--rate', '0'], '--rate must be'),
                          ([str(bag), '--start', '99'], 'after the end of the bag'),
                          ([str(bag), '--topics', '/nope'], 'not in the bag: /nope'),
                          ([str(bag), '--remap', 'a:=/b'],
                           "--remap 'a:=/b': FROM 'a': topic name must be absolute"),
                          ([str(bag), '--remap', '/a=/b'], "--remap '/a=/b': must be FROM:=TO"),
                          ([str(tmp_path / 'missing')], 'no such bag directory')):
        assert replay_main(args) == 2
        err = capsys.readouterr().err
        assert err.startswith('replay: error:') and err.count('\n') == 1, err
        assert message in err


def test_regress_passes_the_replay_errors_on(bag, tmp_path, capfd):
    for args, code, message in (
            ([str(tmp_path / 'missing'), str(tmp_path / 'out')], 2,
             'replay: error: ' + str(tmp_path / 'missing') + ': no such bag directory'),
            ([str(bag), str(tmp_path / 'out'), '--odom-only', str(tmp_path / 'x')], 2,
             'regress: error: --odom-only is set by regress')):
        assert regress_main(args) == code
        err = capfd.readouterr().err
        assert err.count('\n') == 1 and message in err, err
    assert not (tmp_path / 'out').exists()
