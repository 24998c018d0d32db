"""Live view node: the running graph in Foxglove, served by the Foxglove SDK's WebSocket server.

Subscribes to the contract's topics (relative to the node's namespace, so ``-r __ns:=/c1``
views the graph in ``/c1``): the latched world (``/debris/targets``, ``/debris/obstacles``),
path and mission status, the odometry (best effort by default: it matches every publisher)
and the NMPC status. It only converts (:mod:`debris_viz.scene`) and sends: at most
``scene_rate_hz`` times a second (wall), each channel whose content changed. A client that
subscribes is sent everything known on the next tick, so a Foxglove connected late sees the
world at once. The WebSocket server binds ``host:port`` (port 0: a free one; the address
is logged). In Foxglove: Open connection -> Foxglove WebSocket -> ``ws://localhost:8765``.

Every Foxglove message is stamped (log time and entity timestamps) with the graph's time:
the stamp of the latest odometry (0 before the first).
"""
from __future__ import annotations

import foxglove
from foxglove import Channel, Schema
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from foxglove.websocket import ChannelView, Client
import json
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry, Path
from visualization_msgs.msg import MarkerArray

from debris_core import topics
from debris_core.config import ConfigError
from debris_core.ros import contract, convert
from debris_core.ros.params import declare_config, reject_unknown_parameters
from debris_core.ros.runner import run_node
from debris_core.status import MissionStatus, NmpcStatus
from debris_core.topics import relative
from debris_viz import scene
from debris_viz.params import LiveViewParams

NODE_NAME = 'live_view'
DIM = 3  # messages are read in 3D (2D worlds: z = 0)
WARN_PERIOD_S = 5.0  # s, wall: throttle of the warnings about rejected messages


class _Subscriptions(foxglove.ServerListener):
    """Notes that a client subscribed: the node then sends everything on its next tick."""

    def __init__(self) -> None:
        self.pending = False

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        """Called by the server's thread: only set a flag."""
        self.pending = True


class LiveViewNode(Node):
    """Converts the graph's topics to a Foxglove 3D scene and status records, rate-bounded."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.params = declare_config(self, '', LiveViewParams)
        reject_unknown_parameters(self)
        p = self.params
        self.trail = scene.Trail(p.trail_spacing_m, p.trail_max_points)
        self.frame_id = 'map'
        self.stamp_ns = 0           # ns, the graph's time: stamp of the latest odometry
        self.tour: np.ndarray | None = None            # m, dock, targets in order, dock
        self.obstacles: tuple[np.ndarray, np.ndarray] | None = None  # centres m, radii m
        self.path: np.ndarray | None = None            # m, the current leg
        self.mission: MissionStatus | None = None
        self.odom: tuple[np.ndarray, np.ndarray, str] | None = None  # x, q_xyzw, child frame
        self.records: dict[str, dict] = {}   # Foxglove status channel -> latest record
        self.dirty: set[str] = set()         # Foxglove channels with unsent content

        self.listener = _Subscriptions()
        try:
            self.server = foxglove.start_server(name=f'debris live view '
                                                f'{self.get_namespace()}',
                                                host=p.host, port=p.port,
                                                server_listener=self.listener)
        except RuntimeError as exc:  # address in use, host not an address of this machine
            raise ConfigError(f'host {p.host!r}, port {p.port}: cannot serve the live view: '
                              f'{exc}') from None
        self.channels = {name: SceneUpdateChannel(name) for name in scene.SCENE_CHANNELS}
        self.channels[scene.TF_CHANNEL] = FrameTransformsChannel(scene.TF_CHANNEL)
        for name, cls in scene.STATUS_SCHEMAS.items():
            schema = Schema(name=f'debris.{cls.__name__}', encoding='jsonschema',
                            data=json.dumps(scene.status_schema(cls)).encode())
            self.channels[name] = Channel(name, schema=schema, message_encoding='json')

        self.create_subscription(PoseArray, relative(topics.TARGETS_TOPIC), self._on_targets,
                                 contract.LATCHED_QOS)
        self.create_subscription(MarkerArray, relative(topics.OBSTACLES_TOPIC),
                                 self._on_obstacles, contract.LATCHED_QOS)
        self.create_subscription(Path, relative(topics.PATH_TOPIC), self._on_path,
                                 contract.LATCHED_QOS)
        self.create_subscription(DiagnosticArray, relative(topics.MISSION_STATUS_TOPIC),
                                 self._on_mission_status, contract.LATCHED_QOS)
        self.create_subscription(Odometry, relative(topics.ODOM_TOPIC), self._on_odom,
                                 contract.odom_qos(p.odom_reliability))
        self.create_subscription(DiagnosticArray, relative(topics.NMPC_STATUS_TOPIC),
                                 self._on_nmpc_status, contract.STREAM_QOS)
        self.timer = self.create_timer(1.0 / p.scene_rate_hz, self._tick,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'live view on ws://{p.host}:{self.server.port} (Foxglove: Open connection -> '
            f'Foxglove WebSocket), at most {p.scene_rate_hz:g} Hz')

    # -- subscriptions: convert and store ------------------------------------------------
    def _reject(self, what: str, exc: ValueError) -> None:
        self.get_logger().warn(f'rejected {what}: {exc}', throttle_duration_sec=WARN_PERIOD_S)

    def _on_targets(self, msg: PoseArray) -> None:
        try:
            self.tour = convert.points_from_pose_array(msg, DIM)
        except ValueError as exc:
            return self._reject('targets', exc)
        self.frame_id = msg.header.frame_id or self.frame_id
        self.dirty.add(scene.WORLD_CHANNEL)

    def _on_obstacles(self, msg: MarkerArray) -> None:
        try:
            self.obstacles = convert.obstacles_from_markers(msg, DIM)
        except ValueError as exc:
            return self._reject('obstacles', exc)
        self.dirty.add(scene.WORLD_CHANNEL)

    def _on_path(self, msg: Path) -> None:
        try:
            self.path = convert.points_from_path(msg, DIM)
        except ValueError as exc:
            return self._reject('path', exc)
        self.dirty.add(scene.PATH_CHANNEL)

    def _on_mission_status(self, msg: DiagnosticArray) -> None:
        mission = self._status(msg, topics.MISSION_STATUS_NAME, scene.MISSION_STATUS_CHANNEL)
        if mission is not None and mission != self.mission:
            self.mission = mission
            self.dirty.add(scene.WORLD_CHANNEL)  # the targets' colours and size

    def _on_nmpc_status(self, msg: DiagnosticArray) -> None:
        self._status(msg, topics.NMPC_STATUS_NAME, scene.NMPC_STATUS_CHANNEL)

    def _status(self, msg: DiagnosticArray, name: str,
                channel: str) -> MissionStatus | NmpcStatus | None:
        """Parse the status ``name`` of ``msg`` and keep its record for ``channel``."""
        for status in msg.status:
            if status.name != name:
                continue
            try:
                parsed = scene.STATUS_SCHEMAS[channel].from_values(
                    {kv.key: kv.value for kv in status.values})
            except ValueError as exc:
                self._reject(f'{name} status', exc)
                return None
            self.records[channel] = scene.status_record(parsed, status.message)
            self.dirty.add(channel)
            return parsed
        return None

    def _on_odom(self, msg: Odometry) -> None:
        try:
            x = convert.state_from_odom(msg, DIM)
        except ValueError as exc:
            return self._reject('odometry', exc)
        stamp_ns = convert.time_ns(msg.header.stamp)
        if stamp_ns < self.stamp_ns:
            self.trail.clear()  # the clock went back: a new flight
        self.stamp_ns = stamp_ns
        q = msg.pose.pose.orientation
        self.odom = (x, np.array([q.x, q.y, q.z, q.w]), msg.child_frame_id or 'chaser')
        self.frame_id = msg.header.frame_id or self.frame_id
        self.trail.add(x[:DIM])
        self.dirty.update((scene.TRAIL_CHANNEL, scene.CHASER_CHANNEL, scene.TF_CHANNEL))

    # -- work: at most scene_rate_hz --------------------------------------------------------
    def _tick(self) -> None:
        if self.listener.pending:
            self.listener.pending = False
            self.dirty.update(self.channels)
        for name in sorted(self.dirty):
            channel = self.channels[name]
            if not channel.has_sinks():
                continue  # kept dirty: sent when a client subscribes
            message = self._message(name)
            if message is not None:
                channel.log(message, log_time=self.stamp_ns)
            self.dirty.discard(name)

    def _message(self, name: str) -> object | None:
        """The message of a Foxglove channel from the latest data; None while there is none."""
        p, t, frame = self.params, self.stamp_ns, self.frame_id
        if name == scene.WORLD_CHANNEL:
            return scene.world_update(self.obstacles, self.tour, p.marker_size_m, frame, t,
                                      self.mission)
        if name == scene.PATH_CHANNEL:
            return None if self.path is None else scene.path_update(self.path, frame, t)
        if name in scene.STATUS_SCHEMAS:
            return self.records.get(name)
        if self.odom is None:
            return None
        x, q, child = self.odom
        if name == scene.TRAIL_CHANNEL:
            return scene.trail_update(self.trail.points(), frame, t)
        if name == scene.CHASER_CHANNEL:
            return scene.chaser_update(x[:DIM], x[DIM:], p.marker_size_m, p.velocity_arrow_s,
                                       frame, t)
        return scene.chaser_transform(x[:DIM], q, frame, child, t)  # TF_CHANNEL

    def stop_server(self) -> None:
        """Stop the WebSocket server (clients see the connection close)."""
        self.server.stop()


def main(args: list[str] | None = None) -> int:
    """Run the live view node."""
    return run_node(LiveViewNode, NODE_NAME, args, on_exit=LiveViewNode.stop_server)


if __name__ == '__main__':
    raise SystemExit(main())
