"""The player: plays a bag (rosbag2 folder or ``.mcap``) into the live graph.

:class:`Player` is a node that publishes the recorded messages as they were recorded: the
serialized (CDR) bytes unchanged, at the recorded log-time spacing divided by the rate, on
publishers whose QoS is the recorded offered QoS of the topic (:func:`debris_bag.qos.
publisher_qos`: reliability, durability and depth; a topic recorded as ``transient_local``
is replayed latched, so late subscribers get the last message). What to play and how is a
:class:`ReplayOptions`; the command line is :mod:`debris_bag.replay_node`.

Playback in [bag start + start, bag start + start + duration] publishes first, at the start,
the last message before the start of each latched topic. With ``clock_hz`` it publishes
``/clock`` (rosgraph_msgs/Clock) at that rate with the playback position in the bag's log
time (the recorded ``/clock`` topic is then not replayed).

Open-loop regression (``odom_only_out``): play only ``/chaser/odom`` and the latched world and
plan topics (``/debris/targets``, ``/debris/obstacles``, ``/planner/path``,
``/mission/status``; plus the recorded ``/clock`` unless ``clock_hz``) into a live NMPC node
and record what it answers (``/chaser/accel_cmd`` and ``/nmpc/status``, or
``record_topics``), with the QoS adaptation of the recorder, together with the replayed
inputs into a new bag. Before playing it waits for a subscriber of the odometry and then
until its answer subscriptions matched the publishers the graph has on their topics (an
answer sent before the match would be lost: seen under load, the first command missing);
after the last message it waits ``settle_s`` (wall) for the last answers. The comparison of the new
commands with the recorded ones is :mod:`debris_analysis.regression` (``regress``).

:meth:`Player.run` plays in the calling thread; someone else must spin the node (its
subscriptions record the answers meanwhile). :meth:`Player.request_stop` (thread-safe) ends
the playback at the next message or wait.
"""
from __future__ import annotations

from dataclasses import dataclass
import functools
import math
import threading
import time
from typing import Callable

from mcap.reader import make_reader
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock

from debris_core import topics
from debris_core.ros import contract
from debris_core.ros.remap import parse_remap_rule
from debris_bag.definitions import message_class, normalize_type_name
from debris_bag.metadata import BagInfo, BagTopic, read_bag_info
from debris_bag.qos import (message_times, publisher_profiles, publisher_qos, qos_record,
                            subscription_qos)
from debris_bag.writer import BagWriter, BagWriterConfig
from debris_core.units import NS_PER_S

NODE_NAME = 'replay'
DEFAULT_CLOCK_HZ = 40.0          # Hz, as ros2 bag play --clock
MAX_SLEEP_S = 0.05               # s, wall: longest sleep between checks for a stop
POLL_S = 0.02                    # s, wall
ODOM_ONLY_LATCHED = (topics.TARGETS_TOPIC, topics.OBSTACLES_TOPIC, topics.PATH_TOPIC,
                     topics.MISSION_STATUS_TOPIC)
ODOM_ONLY_RECORDED = (topics.ACCEL_CMD_TOPIC, topics.NMPC_STATUS_TOPIC)
ODOM_ONLY_RECORDED_TYPES = {  # used when the controller has not advertised the topic yet
    topic: topics.TOPIC_TYPES[topic] for topic in ODOM_ONLY_RECORDED}


def parse_remap(spec: str) -> tuple[str, str]:
    """Split ``'/from:=/to'`` (:func:`debris_core.ros.remap.parse_remap_rule`)."""
    try:
        return parse_remap_rule(spec)
    except ValueError as exc:
        raise ValueError(f'--remap {exc}') from None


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


def playback_window(options: ReplayOptions, info: BagInfo) -> tuple[int, int]:
    """Return the log-time range [start, end] (ns) that --start/--duration select."""
    start = info.start_ns + int(round(options.start_s * NS_PER_S))
    if start > info.end_ns:
        raise ValueError(f'--start {options.start_s:g} s is after the end of the bag '
                         f'({(info.end_ns - info.start_ns) / NS_PER_S:.3f} s)')
    if options.duration_s is None:
        return start, info.end_ns
    return start, min(info.end_ns, start + int(round(options.duration_s * NS_PER_S)))


def select_topics(options: ReplayOptions, bag_topics: dict[str, BagTopic]) -> list[str]:
    """Return the bag topics to play (sorted), after --topics/--exclude/--odom-only/--clock."""
    names = set(bag_topics)
    if options.odom_only_out is not None:
        wanted = {topics.ODOM_TOPIC, *ODOM_ONLY_LATCHED}
        if options.clock_hz == 0:
            wanted.add(topics.CLOCK_TOPIC)
        if topics.ODOM_TOPIC not in names:
            raise ValueError(f'the bag has no {topics.ODOM_TOPIC}: nothing to replay')
        names &= wanted
        names -= set(options.record_topics)
    if options.topics:
        missing = sorted(set(options.topics) - set(bag_topics))
        if missing:
            raise ValueError(f'--topics: not in the bag: {", ".join(missing)}')
        names &= set(options.topics)
    names -= set(options.exclude)
    if options.clock_hz > 0:
        names.discard(topics.CLOCK_TOPIC)   # one clock source: the playback position
    return sorted(names)


def plan_playback(options: ReplayOptions, info: BagInfo) -> tuple[tuple[int, int], list[str]]:
    """Return the log-time window and the topics to play; ValueError if there is nothing."""
    window = playback_window(options, info)
    selected = select_topics(options, info.topics)
    if not selected:
        raise ValueError('no topic of the bag is selected for playback')
    return window, selected


class Player(Node):
    """Publishes a bag's messages with their recorded timing (see the module docstring)."""

    def __init__(self, options: ReplayOptions, info: BagInfo | None = None) -> None:
        """Create the publishers (and the --odom-only bag); ``info`` defaults to the bag's."""
        super().__init__(NODE_NAME)
        self.options = options
        info = info if info is not None else read_bag_info(options.bag)
        self.mcap_path, self.topics = info.mcap_path, info.topics
        self.bag_start_ns = info.start_ns
        (self.start_ns, self.end_ns), selected = plan_playback(options, info)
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
                msg_type, out, publisher_qos(topic.offered))
        if not self.played:
            raise ValueError('no topic of the bag is selected for playback')
        self.clock_pub = (self.create_publisher(Clock, topics.CLOCK_TOPIC,
                                                contract.CLOCK_QOS)
                          if options.clock_hz > 0 else None)
        self.published = 0
        self.recorder: BagWriter | None = None
        self.answer_subscriptions: dict[str, Subscription] = {}  # topic -> raw answers
        self._lock = threading.Lock()            # the BagWriter is written from two threads
        self._stop_requested = False
        if options.odom_only_out is not None:
            self.recorder = BagWriter(options.odom_only_out,
                                      BagWriterConfig(compression='zstd'))
            for name in self.played:
                topic = self.topics[name]
                self.recorder.add_topic(self.played[name], topic.type_name, topic.offered,
                                        topic.type_hash or None)
        self.get_logger().info(
            f'playing {len(self.played)} topics of {self.mcap_path} at rate '
            f'{options.rate:g}, log time {(self.start_ns - self.bag_start_ns) / NS_PER_S:.3f}'
            f' .. {(self.end_ns - self.bag_start_ns) / NS_PER_S:.3f} s'
            + (', looping' if options.loop else '')
            + (f', /clock at {options.clock_hz:g} Hz' if self.clock_pub else ''))

    def request_stop(self) -> None:
        """End the playback at the next message or wait (any thread, a signal handler too)."""
        self._stop_requested = True   # one store: no lock a signal handler could wait for

    @property
    def stop_requested(self) -> bool:
        """Whether :meth:`request_stop` was called."""
        return self._stop_requested

    def running(self) -> bool:
        """Whether playback goes on: no stop requested and the context is still valid."""
        return not self._stop_requested and self.context.ok()

    def _pause(self, duration_s: float) -> None:
        """Wait ``duration_s`` (wall), or less if stopped."""
        deadline = time.monotonic() + duration_s
        while self.running() and time.monotonic() < deadline:
            time.sleep(min(POLL_S, max(0.0, deadline - time.monotonic())))

    # --- recording (--odom-only) -----------------------------------------------------------

    def start_recording(self) -> None:
        """Subscribe (raw) to the controller's outputs, QoS adapted to their publishers."""
        if self.recorder is None:
            return
        for name in self.options.record_topics:
            types = dict(self.get_topic_names_and_types()).get(name)
            type_name = types[0] if types else ODOM_ONLY_RECORDED_TYPES.get(name)
            if type_name is None:
                raise ValueError(f'--record-topics: {name} has no publisher: type unknown')
            type_name = normalize_type_name(type_name)
            profiles = publisher_profiles(self, name, type_name)
            with self._lock:
                self.recorder.add_topic(name, type_name, [qos_record(p) for p in profiles])
            self.answer_subscriptions[name] = self.create_subscription(
                message_class(type_name), name, functools.partial(self._on_answer, name),
                subscription_qos(profiles), raw=True)

    def wait_for_answer_publishers(self) -> None:
        """Block until every answer subscription matched the publishers the graph has on its
        topic (a first answer sent before the match would be lost); ValueError if not."""
        self._wait_until_none_missing(
            lambda: [name for name, sub in self.answer_subscriptions.items()
                     if sub.get_publisher_count() < self.count_publishers(name)],
            lambda missing: f'the publishers of {", ".join(missing)} did not match the '
                            f'recording')

    def _on_answer(self, topic: str, data: bytes, info: dict) -> None:
        log_ns, publish_ns, _ = message_times(info)
        with self._lock:
            if not self.recorder.closed:
                self.recorder.write(topic, data, log_ns, publish_ns)

    @property
    def recorded_counts(self) -> dict[str, int]:
        """Messages recorded per output topic (--odom-only; empty otherwise)."""
        if self.recorder is None:
            return {}
        with self._lock:
            counts = self.recorder.message_counts
        return {name: counts.get(name, 0) for name in self.options.record_topics}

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
        self._wait_until_none_missing(
            lambda: [n for n in names if self.publishers_by_topic[n].get_subscription_count()
                     == 0],
            lambda missing: f'no subscriber on {", ".join(self.played[n] for n in missing)}')

    def _wait_until_none_missing(self, missing: Callable[[], list[str]],
                                 failure: Callable[[list[str]], str]) -> None:
        """Poll ``missing()`` until it is empty; ValueError ``failure(missing) within T s``
        after ``--wait-timeout`` s. Returns early after :meth:`request_stop`."""
        deadline = time.monotonic() + self.options.wait_timeout_s
        while self.running():
            left = missing()
            if not left:
                return
            if time.monotonic() > deadline:
                raise ValueError(f'{failure(left)} within {self.options.wait_timeout_s:g} s')
            time.sleep(POLL_S)

    def _sleep_until(self, wall_ns: int, t0_wall: int, t0_bag: int, clock: list) -> bool:
        """Sleep to ``wall_ns`` (monotonic), publishing /clock on the way; False if stopped."""
        period_ns = int(NS_PER_S / self.options.clock_hz) if self.clock_pub else 0
        while True:
            if not self.running():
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
        return self.running()   # ends with the last message played, as ros2 bag play does

    def wait_for_acks(self) -> None:
        """Wait up to --wait-for-all-acked s for reliable subscribers to acknowledge."""
        if self.options.ack_timeout_s <= 0:
            return
        for pub in self.publishers_by_topic.values():
            if self.running():
                pub.wait_for_all_acked(Duration(seconds=self.options.ack_timeout_s))

    def run(self) -> None:
        """Play as the options say (wait, delay, play, loop, acks; --odom-only: settle, close).

        Someone must spin the node meanwhile. Returns early after :meth:`request_stop`;
        ValueError if the subscribers to wait for do not appear.
        """
        options = self.options
        if options.odom_only_out is not None:
            self.wait_for_subscribers([topics.ODOM_TOPIC])
            self.start_recording()
            self.wait_for_answer_publishers()
        elif options.wait_for_subscribers:
            self.wait_for_subscribers(list(self.played))
        if options.delay_s > 0:
            self._pause(options.delay_s)
        while self.play_once() and options.loop:
            pass
        self.wait_for_acks()
        if options.odom_only_out is None:
            self.get_logger().info(f'published {self.published} messages')
            return
        self._pause(options.settle_s)
        self.close_recording()
