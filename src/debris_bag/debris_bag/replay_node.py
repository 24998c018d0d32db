"""Replay node: plays a bag (rosbag2 folder or ``.mcap``) into the live graph.

``ros2 run debris_bag replay BAG [options] [--ros-args ...]`` publishes the recorded
messages as they were recorded: the serialized (CDR) bytes unchanged, at the recorded
log-time spacing divided by ``--rate``, on publishers whose QoS is the recorded offered QoS
of the topic (reliability, durability and depth; a topic recorded as ``transient_local``
is replayed latched, so late subscribers get the last message). Options:

* ``--rate R``: playback speed (2 = twice as fast); ``--loop``: play again until stopped.
* ``--start S`` / ``--duration D``: play log times in [bag start + S, bag start + S + D]
  (s); the last message before the start of each latched topic is published at the start.
* ``--topics A B ...`` (only these) and ``--exclude C ...`` (never these).
* ``--remap /a:=/b``: publish topic ``/a`` of the bag as ``/b`` (repeatable).
* ``--clock [HZ]``: publish ``/clock`` (rosgraph_msgs/Clock) at HZ (default 40) with the
  playback position in the bag's log time, so nodes with ``use_sim_time`` follow the
  playback (the recorded ``/clock`` topic is then not replayed).
* ``--wait-for-subscribers``: start only when every publisher has a subscriber
  (``--wait-timeout`` s at most); ``--delay S``: wait S s (wall) before the first message;
  ``--wait-for-all-acked S``: at the end, wait up to S s for reliable subscribers to
  acknowledge everything.

Open-loop regression (``--odom-only OUT``): replay only ``/chaser/odom`` and the latched
world and plan topics (``/debris/targets``, ``/debris/obstacles``, ``/planner/path``,
``/mission/status``; plus the recorded ``/clock`` unless ``--clock``) into a live NMPC node,
record what it answers (``/chaser/accel_cmd`` and ``/nmpc/status``, or ``--record-topics``)
together with the replayed inputs into the new bag ``OUT``, and print how the new commands
differ from the recorded ones at equal odometry stamps. It waits for a subscriber of the
odometry before playing and ``--settle`` s (wall) after the last message for the last
answers. Exit status: 0; 1 if ``--odom-only`` recorded no command; 2 on a bad argument or
bag.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import functools
import math
import sys
import threading
import time

from mcap.exceptions import McapError
from mcap.reader import make_reader
import numpy as np
import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from debris_core.ros import contract
from debris_bag.bag import (BagWriter, BagWriterConfig, CHANNEL_QOS_KEY,
                            CHANNEL_TYPE_HASH_KEY, QosProfileRecord, find_mcap_file,
                            normalize_type_name, parse_qos_profiles)
from debris_bag.recorder_node import (RECORD_QOS, adapted_qos_key, message_class,
                                      qos_record)

PROG = 'replay'
NODE_NAME = 'replay'
EXIT_OK = 0
EXIT_NO_COMMANDS = 1
EXIT_ERROR = 2
NS_PER_S = 1_000_000_000
DEFAULT_CLOCK_HZ = 40.0          # Hz, as ros2 bag play --clock
DEFAULT_DEPTH = 10               # publisher depth when the recorded depth is unknown (0)
LATCHED_DEFAULT_DEPTH = 1        # ... for a latched topic: the last message
MAX_SLEEP_S = 0.05               # s, wall: longest sleep between checks for a shutdown
JOIN_TIMEOUT_S = 2.0             # s, wall: for the spinning thread at exit
POLL_S = 0.02                    # s, wall
ODOM_ONLY_LATCHED = (contract.TARGETS_TOPIC, contract.OBSTACLES_TOPIC, contract.PATH_TOPIC,
                     contract.MISSION_STATUS_TOPIC)
ODOM_ONLY_RECORDED = (contract.ACCEL_CMD_TOPIC, contract.NMPC_STATUS_TOPIC)
ODOM_ONLY_RECORDED_TYPES = {  # used when the controller has not advertised the topic yet
    topic: contract.TOPIC_TYPES[topic] for topic in ODOM_ONLY_RECORDED}


def parse_remap(spec: str) -> tuple[str, str]:
    """Split ``'/from:=/to'``; ValueError unless both are absolute topic names."""
    source, sep, target = str(spec).partition(':=')
    if not sep or not source.startswith('/') or not target.startswith('/') \
            or len(source) < 2 or len(target) < 2:
        raise ValueError(f'remap {spec!r} must be "/from/topic:=/to/topic"')
    return source, target


@dataclass(frozen=True)
class ReplayOptions:
    """What to play and how (the command-line options)."""

    bag: str
    """Bag folder (metadata.yaml + .mcap) or .mcap file."""
    rate: float = 1.0
    """Playback speed factor (> 0): 2 plays twice as fast."""
    start_s: float = 0.0
    """Start of playback, s after the bag's first log time (>= 0)."""
    duration_s: float | None = None
    """Log-time span played from the start, s (> 0); None: to the end."""
    loop: bool = False
    """Play again from the start until stopped."""
    topics: tuple[str, ...] = ()
    """Only these topics (empty: every topic)."""
    exclude: tuple[str, ...] = ()
    """Never these topics."""
    remap: tuple[tuple[str, str], ...] = ()
    """(bag topic, published topic) pairs."""
    clock_hz: float = 0.0
    """Rate of the /clock publisher, Hz (0: none)."""
    wait_for_subscribers: bool = False
    """Start playing once every publisher has at least one subscriber."""
    wait_timeout_s: float = 30.0
    """Longest wait for subscribers, s (wall)."""
    delay_s: float = 0.0
    """Wall time between creating the publishers and the first message, s (>= 0)."""
    odom_only_out: str | None = None
    """Open-loop regression: bag folder to record the controller's answers to (must not exist
    or be empty); None: normal playback."""
    record_topics: tuple[str, ...] = ODOM_ONLY_RECORDED
    """Topics recorded in --odom-only mode (the controller's outputs)."""
    settle_s: float = 2.0
    """--odom-only: wall time after the last message to wait for the last answers, s."""
    ack_timeout_s: float = 0.0
    """At the end, wait up to this long (s, wall) for reliable subscribers to acknowledge
    every message (0: do not wait, as ros2 bag play)."""

    def __post_init__(self) -> None:
        """Validate every option; ValueError names the option."""
        def positive(name: str, value: float) -> None:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')

        def non_negative(name: str, value: float) -> None:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')

        positive('--rate', self.rate)
        non_negative('--start', self.start_s)
        if self.duration_s is not None:
            positive('--duration', self.duration_s)
        non_negative('--clock', self.clock_hz)
        positive('--wait-timeout', self.wait_timeout_s)
        non_negative('--delay', self.delay_s)
        non_negative('--settle', self.settle_s)
        non_negative('--wait-for-all-acked', self.ack_timeout_s)
        for option, names in (('--topics', self.topics), ('--exclude', self.exclude),
                              ('--record-topics', self.record_topics)):
            for name in names:
                if not isinstance(name, str) or not name.startswith('/') or len(name) < 2:
                    raise ValueError(f'{option}: {name!r} is not an absolute topic name')
        targets = [t for _, t in self.remap]
        if len({s for s, _ in self.remap}) != len(self.remap):
            raise ValueError('--remap: a topic is remapped twice')
        if len(set(targets)) != len(targets):
            raise ValueError('--remap: two topics are remapped to the same name')
        if self.odom_only_out is not None and not self.record_topics:
            raise ValueError('--record-topics: --odom-only needs at least one topic')
        if self.odom_only_out is not None and self.loop:
            raise ValueError('--loop cannot be combined with --odom-only')


@dataclass
class BagTopic:
    """One topic of the bag being played."""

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
        return bool(self.offered) and all(p.durability == 'transient_local'
                                          for p in self.offered)


@dataclass
class BagInfo:
    """What the summary of the bag to play says."""

    mcap_path: str
    """The MCAP file."""
    topics: dict[str, BagTopic]
    """Topics by name."""
    start_ns: int
    """First log time, ns."""
    end_ns: int
    """Last log time, ns."""


def read_bag_info(bag: str) -> BagInfo:
    """Read the topics and the log-time range of a bag from its MCAP summary."""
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


def playback_window(options: ReplayOptions, info: BagInfo) -> tuple[int, int]:
    """Return the log-time range [start, end] (ns) that --start/--duration select."""
    start = info.start_ns + int(round(options.start_s * NS_PER_S))
    if start > info.end_ns:
        raise ValueError(f'--start {options.start_s:g} s is after the end of the bag '
                         f'({(info.end_ns - info.start_ns) / NS_PER_S:.3f} s)')
    if options.duration_s is None:
        return start, info.end_ns
    return start, min(info.end_ns, start + int(round(options.duration_s * NS_PER_S)))


def publisher_qos(offered: list[QosProfileRecord], latched: bool) -> QoSProfile:
    """QoS to replay a topic with: the recorded offer, depth defaulted when unknown."""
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


def select_topics(options: ReplayOptions, topics: dict[str, BagTopic]) -> list[str]:
    """Return the bag topics to play (sorted), after --topics/--exclude/--odom-only/--clock."""
    names = set(topics)
    if options.odom_only_out is not None:
        wanted = {contract.ODOM_TOPIC, *ODOM_ONLY_LATCHED}
        if options.clock_hz == 0:
            wanted.add(contract.CLOCK_TOPIC)
        if contract.ODOM_TOPIC not in names:
            raise ValueError(f'the bag has no {contract.ODOM_TOPIC}: nothing to replay')
        names &= wanted
        names -= set(options.record_topics)
    if options.topics:
        missing = sorted(set(options.topics) - set(topics))
        if missing:
            raise ValueError(f'--topics: not in the bag: {", ".join(missing)}')
        names &= set(options.topics)
    names -= set(options.exclude)
    if options.clock_hz > 0:
        names.discard(contract.CLOCK_TOPIC)   # one clock source: the playback position
    return sorted(names)


def command_differences(old_bag: str, new_bag: str) -> dict:
    """Compare the commands of two bags at equal stamps (|a_new - a_old|, m/s^2)."""
    from debris_analysis.recording import load_recording
    old, new = load_recording(old_bag), load_recording(new_bag)
    common, i_old, i_new = np.intersect1d(np.round(old.cmd_t * NS_PER_S).astype(np.int64),
                                          np.round(new.cmd_t * NS_PER_S).astype(np.int64),
                                          return_indices=True)
    diff = np.linalg.norm(new.cmd_a[i_new] - old.cmd_a[i_old], axis=1) if len(common) else \
        np.zeros(0)
    return {'recorded_commands': int(len(old.cmd_t)), 'new_commands': int(len(new.cmd_t)),
            'matched': int(len(common)),
            'max_diff_mps2': float(np.max(diff)) if len(diff) else None,
            'rms_diff_mps2': float(np.sqrt(np.mean(diff ** 2))) if len(diff) else None}


class ReplayNode(Node):
    """Publishes a bag's messages with their recorded timing (see the module docstring)."""

    def __init__(self, options: ReplayOptions, info: BagInfo | None = None) -> None:
        """Create the publishers (and the --odom-only bag); ``info`` defaults to the bag's."""
        super().__init__(NODE_NAME)
        self.options = options
        info = info if info is not None else read_bag_info(options.bag)
        self.mcap_path, self.topics = info.mcap_path, info.topics
        self.bag_start_ns = info.start_ns
        self.start_ns, self.end_ns = playback_window(options, info)
        selected = select_topics(options, self.topics)
        remap = dict(options.remap)
        self.played: dict[str, str] = {}          # bag topic -> published topic
        self.publishers_by_topic = {}
        for name in selected:
            topic = self.topics[name]
            try:
                msg_type = message_class(topic.type_name)
            except ValueError as exc:
                self.get_logger().warning(f'not replaying {name}: {exc}')
                continue
            out = remap.get(name, name)
            self.played[name] = out
            self.publishers_by_topic[name] = self.create_publisher(
                msg_type, out, publisher_qos(topic.offered, topic.latched))
        if not self.played:
            raise ValueError('no topic of the bag is selected for playback')
        self.clock_pub = (self.create_publisher(Clock, contract.CLOCK_TOPIC,
                                                contract.CLOCK_QOS)
                          if options.clock_hz > 0 else None)
        self.published = 0
        self.recorder: BagWriter | None = None
        self._lock = threading.Lock()            # the BagWriter is written from two threads
        self._recorded = {}
        if options.odom_only_out is not None:
            self.recorder = BagWriter(options.odom_only_out,
                                      BagWriterConfig(compression='zstd'))
            for name in self.played:
                topic = self.topics[name]
                self.recorder.add_topic(self.played[name], topic.type_name, topic.offered,
                                        topic.type_hash or None)
            for name in options.record_topics:
                self._recorded[name] = 0
        self.get_logger().info(
            f'playing {len(self.played)} topics of {self.mcap_path} at rate '
            f'{options.rate:g}, log time {(self.start_ns - self.bag_start_ns) / NS_PER_S:.3f}'
            f' .. {(self.end_ns - self.bag_start_ns) / NS_PER_S:.3f} s'
            + (', looping' if options.loop else '')
            + (f', /clock at {options.clock_hz:g} Hz' if self.clock_pub else ''))

    # --- recording (--odom-only) -----------------------------------------------------------

    def start_recording(self) -> None:
        """Subscribe (raw) to the controller's outputs, QoS adapted to their publishers."""
        if self.recorder is None:
            return
        for name in self.options.record_topics:
            types = dict(self.get_topic_names_and_types()).get(name)
            infos = self.get_publishers_info_by_topic(name)
            type_name = types[0] if types else ODOM_ONLY_RECORDED_TYPES.get(name)
            if type_name is None:
                raise ValueError(f'--record-topics: {name} has no publisher: type unknown')
            type_name = normalize_type_name(type_name)
            offered = [qos_record(i.qos_profile) for i in infos]
            with self._lock:
                self.recorder.add_topic(name, type_name, offered)
            self.create_subscription(
                message_class(type_name), name, functools.partial(self._on_answer, name),
                RECORD_QOS[adapted_qos_key([i.qos_profile for i in infos])], raw=True)

    def _on_answer(self, topic: str, data: bytes, info: dict) -> None:
        log_ns = int(info.get('received_timestamp') or time.time_ns())
        publish_ns = int(info.get('source_timestamp') or log_ns)
        with self._lock:
            if not self.recorder.closed:
                self.recorder.write(topic, data, log_ns, publish_ns)
                self._recorded[topic] += 1

    @property
    def recorded_counts(self) -> dict[str, int]:
        """Messages recorded per output topic (--odom-only)."""
        return dict(self._recorded)

    def close_recording(self) -> str | None:
        """Finalize the --odom-only bag; return its folder."""
        if self.recorder is None:
            return None
        with self._lock:
            self.recorder.close()
        return str(self.recorder.path)

    # --- playback --------------------------------------------------------------------------

    def wait_for_subscribers(self, names: list[str]) -> None:
        """Block until each named bag topic's publisher has a subscriber; ValueError if not."""
        deadline = time.monotonic() + self.options.wait_timeout_s
        while rclpy.ok():
            missing = [n for n in names if self.publishers_by_topic[n].get_subscription_count()
                       == 0]
            if not missing:
                return
            if time.monotonic() > deadline:
                raise ValueError(f'no subscriber on {", ".join(self.played[n] for n in missing)}'
                                 f' within {self.options.wait_timeout_s:g} s')
            time.sleep(POLL_S)

    def _sleep_until(self, wall_ns: int, t0_wall: int, t0_bag: int, clock: list) -> bool:
        """Sleep to ``wall_ns`` (monotonic), publishing /clock on the way; False if stopped."""
        period_ns = int(NS_PER_S / self.options.clock_hz) if self.clock_pub else 0
        while True:
            if not rclpy.ok():
                return False
            now = time.monotonic_ns()
            if self.clock_pub is not None:
                clock[0] = max(clock[0], now - period_ns)   # after a stall: no burst
            if self.clock_pub is not None and clock[0] <= min(now, wall_ns):
                bag_ns = t0_bag + int((clock[0] - t0_wall) * self.options.rate)
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = divmod(max(bag_ns, 0), NS_PER_S)
                self.clock_pub.publish(msg)
                clock[0] += period_ns
                continue
            if now >= wall_ns:
                return True
            until = min(wall_ns, clock[0]) if self.clock_pub is not None else wall_ns
            time.sleep(min(MAX_SLEEP_S, max(0, until - now) / NS_PER_S))

    def _publish(self, name: str, data: bytes) -> None:
        self.publishers_by_topic[name].publish(data)
        self.published += 1
        if self.recorder is not None:
            now = time.time_ns()
            with self._lock:
                self.recorder.write(self.played[name], data, now, now)

    def play_once(self) -> bool:
        """Play [start, end] once with the recorded timing; False if stopped early.

        Playback ends with the last selected message (with --loop, the next round starts
        right after it).
        """
        rate = self.options.rate
        names = list(self.played)
        latched = [n for n in names if self.topics[n].latched]
        with open(self.mcap_path, 'rb') as stream:
            reader = make_reader(stream)
            before = {}
            if latched and self.start_ns > self.bag_start_ns:
                for _, channel, message in reader.iter_messages(
                        topics=latched, ending_before=self.start_ns, reverse=True):
                    before.setdefault(channel.topic, message.data)
                    if len(before) == len(latched):
                        break
            t0_wall = time.monotonic_ns()
            clock = [t0_wall]
            for name in sorted(before):
                self._publish(name, before[name])
            for _, channel, message in reader.iter_messages(
                    topics=names, starting_at=self.start_ns, ending_at=self.end_ns):
                due = t0_wall + int((message.log_time - self.start_ns) / rate)
                if not self._sleep_until(due, t0_wall, self.start_ns, clock):
                    return False
                self._publish(channel.topic, message.data)
        return rclpy.ok()   # ends with the last message played, as ros2 bag play does

    def wait_for_acks(self) -> None:
        """Wait up to --wait-for-all-acked s for reliable subscribers to acknowledge."""
        if self.options.ack_timeout_s <= 0:
            return
        for pub in self.publishers_by_topic.values():
            if rclpy.ok():
                pub.wait_for_all_acked(Duration(seconds=self.options.ack_timeout_s))


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface (ROS arguments follow ``--ros-args``)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('bag', help='bag folder (metadata.yaml + .mcap) or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0, help='playback speed (default 1)')
    parser.add_argument('--start', type=float, default=0.0, dest='start_s',
                        help='start, s after the first message of the bag (default 0)')
    parser.add_argument('--duration', type=float, default=None, dest='duration_s',
                        help='log-time span to play, s (default: to the end)')
    parser.add_argument('--loop', action='store_true', help='play again until stopped')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                        help='play only these topics')
    parser.add_argument('--exclude', nargs='+', default=[], metavar='TOPIC',
                        help='never play these topics')
    parser.add_argument('--remap', action='append', default=[], metavar='/FROM:=/TO',
                        help='publish bag topic /FROM as /TO (repeatable)')
    parser.add_argument('--clock', nargs='?', type=float, const=DEFAULT_CLOCK_HZ, default=0.0,
                        metavar='HZ', dest='clock_hz',
                        help=f'publish /clock from the playback position (default '
                             f'{DEFAULT_CLOCK_HZ:g} Hz)')
    parser.add_argument('--wait-for-subscribers', action='store_true',
                        help='start once every publisher has a subscriber')
    parser.add_argument('--wait-timeout', type=float, default=30.0, dest='wait_timeout_s',
                        help='longest wait for subscribers, s (default 30)')
    parser.add_argument('--delay', type=float, default=0.0, dest='delay_s',
                        help='wall time before the first message, s (default 0)')
    parser.add_argument('--wait-for-all-acked', type=float, default=0.0, metavar='S',
                        dest='ack_timeout_s',
                        help='at the end, wait up to S s for reliable subscribers to '
                             'acknowledge every message (default 0: no wait)')
    parser.add_argument('--odom-only', default=None, metavar='OUT', dest='odom_only_out',
                        help='open-loop regression: replay odometry and the latched world '
                             'and plan into a live controller, record its answers to bag OUT')
    parser.add_argument('--record-topics', nargs='+', default=list(ODOM_ONLY_RECORDED),
                        metavar='TOPIC', help='--odom-only: topics to record (default: '
                        + ' '.join(ODOM_ONLY_RECORDED) + ')')
    parser.add_argument('--settle', type=float, default=2.0, dest='settle_s',
                        help='--odom-only: wall time to wait for the last answers, s')
    return parser


def parse_options(argv: list[str]) -> ReplayOptions:
    """Parse the command line (without ROS arguments) into validated options."""
    args = build_parser().parse_args(argv)
    remap = tuple(parse_remap(spec) for spec in args.remap)
    return ReplayOptions(
        bag=args.bag, rate=args.rate, start_s=args.start_s, duration_s=args.duration_s,
        loop=args.loop, topics=tuple(args.topics), exclude=tuple(args.exclude), remap=remap,
        clock_hz=args.clock_hz, wait_for_subscribers=args.wait_for_subscribers,
        wait_timeout_s=args.wait_timeout_s, delay_s=args.delay_s,
        odom_only_out=args.odom_only_out, record_topics=tuple(args.record_topics),
        settle_s=args.settle_s, ack_timeout_s=args.ack_timeout_s)


def run(node: ReplayNode) -> int:
    """Play as the options say (wait, play, loop, --odom-only recording); return the status.

    Someone must spin ``node`` meanwhile (``main`` does it in a thread).
    """
    options = node.options
    if options.odom_only_out is not None:
        node.wait_for_subscribers([contract.ODOM_TOPIC])
        node.start_recording()
    elif options.wait_for_subscribers:
        node.wait_for_subscribers(list(node.played))
    if options.delay_s > 0:
        time.sleep(options.delay_s)
    while node.play_once() and options.loop:
        pass
    node.wait_for_acks()
    if options.odom_only_out is None:
        node.get_logger().info(f'published {node.published} messages')
        return EXIT_OK
    deadline = time.monotonic() + options.settle_s
    while rclpy.ok() and time.monotonic() < deadline:
        time.sleep(POLL_S)
    out = node.close_recording()
    counts = ', '.join(f'{t}: {n}' for t, n in sorted(node.recorded_counts.items()))
    print(f'recorded to {out}: {counts}', flush=True)
    if not node.recorded_counts.get(options.record_topics[0]):
        print(f'{PROG}: error: the controller published nothing on '
              f'{options.record_topics[0]}', file=sys.stderr, flush=True)
        return EXIT_NO_COMMANDS
    if contract.ACCEL_CMD_TOPIC in options.record_topics:
        try:
            d = command_differences(options.bag, out)
        except ValueError as exc:
            print(f'{PROG}: cannot compare the commands: {exc}', flush=True)
        else:
            fmt = (lambda v: '-' if v is None else f'{v:.6g}')
            print(f'commands: {d["new_commands"]} new, {d["recorded_commands"]} recorded, '
                  f'{d["matched"]} at equal stamps: |a_new - a_old| max '
                  f'{fmt(d["max_diff_mps2"])}, rms {fmt(d["rms_diff_mps2"])} m/s^2',
                  flush=True)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point: argparse for the options, then rclpy."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = []
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        argv, ros_args = argv[:i], argv[i:]
    try:   # every check that needs no middleware, before rclpy starts
        options = parse_options(argv)
        info = read_bag_info(options.bag)
        playback_window(options, info)
        if not select_topics(options, info.topics):
            raise ValueError('no topic of the bag is selected for playback')
    except ValueError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr, flush=True)
        return EXIT_ERROR
    rclpy.init(args=[PROG] + ros_args)
    node = None
    executor = SingleThreadedExecutor()
    spinner = None
    code = EXIT_OK
    try:
        node = ReplayNode(options, info)  # a ValueError: the one-line error below
        executor.add_node(node)
        spinner = threading.Thread(target=_spin, args=(executor,), daemon=True)
        spinner.start()
        code = run(node)
    except ValueError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr, flush=True)
        code = EXIT_ERROR
    except (KeyboardInterrupt, ExternalShutdownException):
        code = EXIT_OK
    finally:
        if node is not None:
            node.close_recording()
        rclpy.try_shutdown()
        if spinner is not None:
            spinner.join(timeout=JOIN_TIMEOUT_S)
        if node is not None:
            node.destroy_node()
    return code


def _spin(executor: SingleThreadedExecutor) -> None:
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == '__main__':
    sys.exit(main())
