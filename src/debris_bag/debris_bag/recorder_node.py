"""Recorder node: every topic of the graph, serialized, into one rosbag2-compatible MCAP bag.

Start it with ``ros2 run debris_bag recorder --ros-args -p output_dir:=runs/x/bag`` (or
``python -m debris_bag.recorder_node --ros-args ...``). Parameters:

* ``output_dir`` (string): the bag folder to create (must not exist or be empty); default
  ``rosbag2_YYYY_MM_DD-HH_MM_SS`` in the working directory, as ``ros2 bag record`` names it.
* ``topics`` (string[]): ``'name:pkg/msg/Type'`` entries subscribed at start, before any
  publisher exists; default: the topic contract of the mission graph.
* ``discover_all_topics`` (bool, default true): also record every other topic that appears.
* ``discovery_period_s`` (double, default 0.5, wall time): how often the graph is looked at.
* ``latched_topics`` (string[]): topics of ``topics`` subscribed transient_local from the
  start, before any publisher is known; default: the contract's latched topics
  (:data:`debris_core.topics.LATCHED_TOPICS`).
* ``best_effort_topics`` (string[], default none): topics of ``topics`` subscribed best
  effort (volatile) from the start, before any publisher is known, for a source that may
  publish best effort (a flight computer's odometry; the launcher sets it when the graph's
  ``odom_reliability`` is ``best_effort``): a best-effort subscription hears reliable and
  best-effort writers alike, so nothing is lost while the publisher is discovered.
* ``exclude_topics`` (string[], default none): topics never recorded.
* ``compression`` (``zstd`` | ``lz4`` | ``none``), ``chunk_size_bytes`` (int),
  ``fsync_chunks`` (bool): how the MCAP file is written (see :mod:`debris_bag.writer`).
* ``resume`` (bool, default false): if ``output_dir`` holds a bag a killed recorder left
  unfinished (no ``metadata.yaml``), continue it: the old folder is moved aside to
  ``<output_dir>.damaged``, its complete chunks are copied into the new bag, then recording
  goes on (:func:`debris_bag.repair.resume_bag`). A finished bag is never touched.

Subscriptions are raw (the CDR bytes are stored as received). Each subscription's QoS is
adapted to the publishers the way rosbag2 does it (:mod:`debris_bag.qos`): reliable only if
every publisher is, transient_local only if every publisher is (so latched messages published
before the recorder started are captured); a subscription is re-created when the publishers
change (duplicates from the overlap are dropped). A latched topic of the contract is
subscribed transient_local from the start: subscribed volatile while its publisher was not yet
discovered, the recorder would miss the one message such a topic carries if the mission ended
before the next discovery round. The publishers' offered profiles go into the channel
metadata. Log time is the middleware's receive time (system clock), publish time the source
timestamp.

What the recorder holds is published on ``/recorder/status`` (diagnostic_msgs/DiagnosticArray,
latched, status ``recorder``: one key per recorded topic whose value is the publish time in ns
of the latest message of it written to the bag, and ``messages``, the total), at most every
``REPORT_PERIOD_S`` of wall time when it changed: the launcher stops the recorder only once it
reports the mission's final status (:mod:`debris_bringup.launcher`). The recorder does not
record its own status.

SIGINT and SIGTERM stop the node at a callback boundary, the messages the middleware already
received are drained and the bag is finalized (summary, ``metadata.yaml``); a second signal
skips the drain.
"""
from __future__ import annotations

from collections import deque
import datetime
import functools
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from debris_core.config import ConfigError
from debris_core import topics
from debris_core.ros import contract, convert
from debris_core.ros.runner import run_node, SINGLE_THREADED
from debris_bag.definitions import message_class, normalize_type_name
from debris_bag.qos import (adapted_qos_key, BEST_EFFORT_QOS_KEY, DEFAULT_QOS_KEY,
                            describe_qos_key, LATCHED_QOS_KEY,
                            message_times, publisher_profiles, qos_record, RECORD_QOS)
from debris_bag.qos_profiles import QosProfileRecord
from debris_bag.repair import resume_bag, unfinished_bag
from debris_bag.writer import (BagWriter, BagWriterConfig, COMPRESSIONS,
                               DEFAULT_CHUNK_SIZE_BYTES as DEFAULT_CHUNK_BYTES, MAX_SEQUENCE)

NODE_NAME = 'recorder'
EXECUTORS = (SINGLE_THREADED,)  # the log times come from the message info, which rclpy's
# events executor does not pass (debris_core.ros.runner)
DEDUPE_WINDOW = 256          # latest messages per topic remembered to drop re-deliveries
DRAIN_TIMEOUT_S = 2.0        # s, wall: at most this long to take pending messages at stop
DRAIN_POLL_S = 0.05          # s, wall: no message for this long = nothing pending
REPORT_PERIOD_S = 0.1        # s, wall: /recorder/status at most this often (when it changed)
STRING_ARRAY = Parameter.Type.STRING_ARRAY  # declared without a default: none excluded

# The mission graph's topic contract (README): recorded from the start.
DEFAULT_TOPICS = [f'{topic}:{type_name}' for topic, type_name in topics.TOPIC_TYPES.items()]


def parse_topic_spec(spec: str) -> tuple[str, str]:
    """Split ``'name:pkg/msg/Type'`` into ``(name, 'pkg/msg/Type')``; ValueError if bad."""
    name, sep, type_name = str(spec).partition(':')
    if not sep or not name.startswith('/') or len(name) < 2:
        raise ValueError(f'topics entry {spec!r} must be "/topic/name:pkg/msg/Type"')
    return name, normalize_type_name(type_name.strip())


def _hidden(topic: str) -> bool:
    return any(part.startswith('_') for part in topic.split('/'))


def _message_key(publish_ns: int, sequence: int, data: bytes) -> tuple:
    """What identifies one message of a topic (a re-delivery has the same key)."""
    return (publish_ns, sequence & MAX_SEQUENCE, len(data), hash(bytes(data)))


class _Subscribed:
    """The recorder's state for one topic."""

    def __init__(self, type_name: str, latched: bool = False,
                 best_effort: bool = False) -> None:
        self.type_name = type_name
        self.latched = latched  # subscribed transient_local before any publisher is known
        self.best_effort = best_effort  # ... or best effort
        self.subscriptions: list = []    # the current subscription
        self.qos_keys: list[tuple[bool, bool]] = []
        self.retiring: list = []         # replaced ones, destroyed once the new one matched
        self.offered: list[QosProfileRecord] = []
        self.recent: deque = deque(maxlen=DEDUPE_WINDOW)  # keys of the latest messages
        self.recent_set: set = set()

    def is_duplicate(self, key: tuple) -> bool:
        """Remember ``key``; return True if it is among the latest DEDUPE_WINDOW keys."""
        if key in self.recent_set:
            return True
        if len(self.recent) == self.recent.maxlen:
            self.recent_set.discard(self.recent[0])
        self.recent.append(key)
        self.recent_set.add(key)
        return False


class RecorderNode(Node):
    """Records raw messages of the graph's topics into a :class:`~debris_bag.writer.BagWriter`."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.output_dir = self.declare_parameter('output_dir', '').value
        self.topic_specs = self.declare_parameter('topics', DEFAULT_TOPICS).value
        self.latched = self.declare_parameter('latched_topics',
                                              list(topics.LATCHED_TOPICS)).value
        self.best_effort = self.declare_parameter('best_effort_topics', STRING_ARRAY).value or []
        self.discover_all = self.declare_parameter('discover_all_topics', True).value
        self.discovery_period = self.declare_parameter('discovery_period_s', 0.5).value
        self.exclude = self.declare_parameter('exclude_topics', STRING_ARRAY).value or []
        self.compression = self.declare_parameter('compression', 'zstd').value
        self.chunk_size = self.declare_parameter('chunk_size_bytes', DEFAULT_CHUNK_BYTES).value
        self.fsync_chunks = self.declare_parameter('fsync_chunks', True).value
        self.resume = self.declare_parameter('resume', False).value
        if not self.output_dir:
            stamp = datetime.datetime.now().strftime('%Y_%m_%d-%H_%M_%S')
            self.output_dir = f'rosbag2_{stamp}'
        self._topics: dict[str, _Subscribed] = {}
        self._skipped: set[str] = set()
        self._last_publish_ns: dict[str, int] = {}  # topic -> newest publish time written
        self._recovered_keys: dict[str, deque] = {}  # topic -> keys copied when resuming
        recovered = None
        try:   # a bad parameter, or an output_dir that is not empty: one line, exit 2
            always = self._validate()
            config = BagWriterConfig(compression=self.compression,
                                     chunk_size_bytes=self.chunk_size,
                                     fsync_chunks=self.fsync_chunks)
            if self.resume and unfinished_bag(self.output_dir):
                self.bag, recovered = resume_bag(
                    self.output_dir, lambda defs: BagWriter(self.output_dir, config, defs),
                    self._on_recovered)
            else:
                self.bag = BagWriter(self.output_dir, config)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        except OSError as exc:
            raise ConfigError(f'parameter output_dir: cannot create {self.output_dir}: '
                              f'{exc.strerror}') from None
        if recovered is not None:
            self.get_logger().warning(
                f'resumed the unfinished bag {self.output_dir} (moved to '
                f'{recovered.damaged_path.parent}): {recovered.message_count} messages in '
                f'{recovered.chunks} complete chunks recovered, stopped at '
                f'{recovered.stop_reason}')
        latched, best_effort = set(self.latched), set(self.best_effort)
        for topic, type_name in always:
            self._start_topic(topic, type_name, topic in latched, topic in best_effort)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.discovery_timer = self.create_timer(self.discovery_period, self._discover,
                                                 clock=self._wall)
        self.status_pub = self.create_publisher(  # in the node's namespace, like the graph's
            DiagnosticArray, topics.relative(topics.RECORDER_STATUS_TOPIC), contract.LATCHED_QOS)
        self._reported = -1
        self.report_timer = self.create_timer(REPORT_PERIOD_S, self._report, clock=self._wall)
        self.get_logger().info(
            f'recording to {self.bag.path} ({self.compression}, chunks of '
            f'{self.chunk_size} B): {len(always)} topics at start'
            + (', plus every discovered topic' if self.discover_all else ''))

    def _validate(self) -> list[tuple[str, str]]:
        if not isinstance(self.discovery_period, (int, float)) or self.discovery_period <= 0:
            raise ValueError('parameter discovery_period_s must be > 0')
        if self.compression not in COMPRESSIONS:
            raise ValueError(f'parameter compression must be one of {", ".join(COMPRESSIONS)}')
        try:
            always = [parse_topic_spec(spec) for spec in self.topic_specs]
        except ValueError as exc:
            raise ValueError(f'parameter topics: {exc}') from None
        names = [name for name, _ in always]
        if len(set(names)) != len(names):
            raise ValueError('parameter topics: a topic is listed twice')
        for parameter, names in (('exclude_topics', self.exclude),
                                 ('latched_topics', self.latched),
                                 ('best_effort_topics', self.best_effort)):
            for name in names:
                if not str(name).startswith('/'):
                    raise ValueError(f'parameter {parameter}: {name!r} must be an absolute name')
        for name in self.best_effort:
            if name in self.latched:
                raise ValueError(f'parameter best_effort_topics: {name!r} is also in '
                                 f'latched_topics')
        if not isinstance(self.resume, bool):
            raise ValueError('parameter resume must be a bool')
        self.exclude = list(self.exclude) + [  # its own report
            self.resolve_topic_name(topics.relative(topics.RECORDER_STATUS_TOPIC))]
        return [(n, t) for n, t in always if n not in self.exclude]

    # --- stopping --------------------------------------------------------------------------

    def _report(self) -> None:
        """Publish what the bag holds (newest publish time per topic), if it changed."""
        if self.bag.closed or self.bag.message_count == self._reported:
            return
        self._reported = self.bag.message_count
        values = {topic: ns for topic, ns in sorted(self._last_publish_ns.items())}
        values['messages'] = self.bag.message_count
        self.status_pub.publish(convert.diagnostic_msg(
            topics.RECORDER_STATUS_NAME, DiagnosticStatus.OK, f'recording to {self.bag.path}',
            values, self.get_clock().now().to_msg()))

    def _on_recovered(self, topic: str, record) -> None:
        """A message copied from the unfinished bag: remembered as if received (its key
        seeds the topic's duplicate window when the topic is subscribed)."""
        keys = self._recovered_keys.setdefault(topic, deque(maxlen=DEDUPE_WINDOW))
        keys.append(_message_key(record.publish_time, record.sequence, record.data))
        self._note_publish(topic, record.publish_time)

    def _note_publish(self, topic: str, publish_ns: int) -> None:
        if publish_ns > self._last_publish_ns.get(topic, -1):
            self._last_publish_ns[topic] = publish_ns

    def drain(self) -> None:
        """Write the messages already received by the middleware (call after spinning)."""
        self.discovery_timer.cancel()
        self.report_timer.cancel()
        deadline = time.monotonic() + DRAIN_TIMEOUT_S
        while time.monotonic() < deadline:
            before = self.bag.message_count
            rclpy.spin_once(self, timeout_sec=DRAIN_POLL_S)
            if self.bag.message_count == before:
                break

    def close_bag(self) -> None:
        """Finalize the bag (summary, metadata.yaml) and log the message counts."""
        if self.bag.closed:
            return
        for topic, state in self._topics.items():  # topics without messages are listed too
            if not self.bag.has_topic(topic):
                self.bag.add_topic(topic, state.type_name, state.offered)
        counts = self.bag.close()
        summary = ', '.join(f'{t}: {n}' for t, n in sorted(counts.items())) or 'no topics'
        self.get_logger().info(
            f'closed {self.bag.path}: {self.bag.message_count} messages ({summary})')

    # --- subscriptions ---------------------------------------------------------------------

    def _skip(self, topic: str, reason: str) -> None:
        if topic not in self._skipped:
            self._skipped.add(topic)
            self.get_logger().warning(f'not recording {topic}: {reason}')

    def _start_topic(self, topic: str, type_name: str, latched: bool = False,
                     best_effort: bool = False) -> None:
        try:
            message_class(type_name)
            self.bag.definitions.full_text(type_name)
        except ValueError as exc:
            self._skip(topic, str(exc))
            return
        state = self._topics[topic] = _Subscribed(type_name, latched, best_effort)
        for key in self._recovered_keys.pop(topic, ()):  # copied from the unfinished bag
            state.is_duplicate(key)
        self._adapt(topic)

    def _publisher_profiles(self, topic: str, state: _Subscribed) -> list[QoSProfile]:
        profiles = publisher_profiles(self, topic, state.type_name)
        if profiles:
            state.offered = [qos_record(p) for p in profiles]
        return profiles

    def _adapt(self, topic: str) -> None:
        """Subscribe ``topic`` with the QoS its publishers need (module docstring).

        With no publisher known, a latched topic of the contract is subscribed reliable and
        transient_local, one of ``best_effort_topics`` best effort, any other reliable and
        volatile. A publisher whose QoS the current
        subscription cannot match (a best-effort flight computer's odometry) triggers the
        adaptation at once (the incompatible-QoS event), not at the next discovery round. A
        replaced subscription is destroyed only once its successor is matched to every
        publisher: no gap while the new one is matched (duplicates are dropped).
        """
        state = self._topics[topic]
        profiles = self._publisher_profiles(topic, state)
        if profiles:
            key = adapted_qos_key(profiles)
        else:
            key = (LATCHED_QOS_KEY if state.latched
                   else BEST_EFFORT_QOS_KEY if state.best_effort else DEFAULT_QOS_KEY)
        if state.subscriptions and (not profiles or [key] == state.qos_keys):
            self._retire(state, len(profiles))
            return
        state.retiring += state.subscriptions
        events = SubscriptionEventCallbacks(
            incompatible_qos=lambda _event, t=topic: self._adapt(t))
        state.subscriptions = [self.create_subscription(
            message_class(state.type_name), topic, functools.partial(self._on_message, topic),
            RECORD_QOS[key], raw=True, event_callbacks=events)]
        state.qos_keys = [key]
        self.get_logger().info(f'subscribed {topic} [{state.type_name}] {describe_qos_key(key)}')

    def _retire(self, state: _Subscribed, publishers: int) -> None:
        """Destroy the replaced subscriptions once the current one hears every publisher."""
        if state.retiring and all(sub.get_publisher_count() >= publishers
                                  for sub in state.subscriptions):
            for sub in state.retiring:
                self.destroy_subscription(sub)
            state.retiring = []

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._topics:
                self._adapt(topic)
            elif not self.discover_all or topic in self._skipped or topic in self.exclude:
                continue
            elif _hidden(topic):
                continue
            elif len(types) != 1:
                self._skip(topic, f'published with several types {types}')
            else:
                self._start_topic(topic, types[0])

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        """Store one serialized message (the only work done in a subscription callback)."""
        log_ns, publish_ns, sequence = message_times(info)
        state = self._topics[topic]
        # A re-created transient_local subscription gets the publishers' history again.
        if state.is_duplicate(_message_key(publish_ns, sequence, data)):
            return
        if not self.bag.has_topic(topic):
            if not state.offered:
                self._publisher_profiles(topic, state)
            self.bag.add_topic(topic, state.type_name, state.offered)
        self.bag.write(topic, data, log_ns, publish_ns, sequence)
        self._note_publish(topic, publish_ns)


def _finish(node: RecorderNode) -> None:
    """After spinning: write what the middleware still holds, then finalize the bag."""
    try:
        if rclpy.ok():
            node.drain()
    finally:
        node.close_bag()


def main(args: list[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM, then drain and finalize the bag."""
    return run_node(RecorderNode, NODE_NAME, args, on_exit=_finish, executors=EXECUTORS)


if __name__ == '__main__':
    sys.exit(main())
