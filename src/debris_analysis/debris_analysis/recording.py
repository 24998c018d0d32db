"""A mission recording (a bag folder) decoded into numpy arrays: :func:`load_recording`.

The bag is read with the ``mcap`` reader and ``mcap_ros2``'s decoder, so any recording of the
graph (this project's recorder or ``ros2 bag record -s mcap``) can be analysed. Times ``t``
are sim time (``header.stamp``), wall times are MCAP log times (receive time). Positions,
velocities and accelerations are 3-vectors in the map frame (z = 0 in 2D worlds).

Odometry samples are the ``/chaser/odom`` messages with distinct ``header.stamp`` (a re-sent
sample counts once); commands are the ``/chaser/accel_cmd`` messages with distinct stamps
(the last one received for a stamp wins), command ``k`` being ``a_k`` at ``t_k``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import os
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np

from debris_bag.metadata import find_mcap_file
from debris_core.units import NS_PER_S

MISSION_STATUS_NAME = 'mission'
NMPC_STATUS_NAME = 'nmpc'
MARKER_SPHERE = 2        # visualization_msgs/Marker.SPHERE
MARKER_ADD = 0           # visualization_msgs/Marker.ADD


@dataclass(frozen=True)
class TopicNames:
    """Topic names of a recording (defaults: the graph's topic contract)."""

    targets: str = '/debris/targets'
    """geometry_msgs/PoseArray, visiting order, dock first and last."""
    obstacles: str = '/debris/obstacles'
    """visualization_msgs/MarkerArray of SPHERE markers (scale = diameter)."""
    path: str = '/planner/path'
    """nav_msgs/Path, one message per planned leg."""
    odom: str = '/chaser/odom'
    """nav_msgs/Odometry of the chaser."""
    accel_cmd: str = '/chaser/accel_cmd'
    """geometry_msgs/AccelStamped commands, m/s^2."""
    mission_status: str = '/mission/status'
    """diagnostic_msgs/DiagnosticArray with the 'mission' status."""
    nmpc_status: str = '/nmpc/status'
    """diagnostic_msgs/DiagnosticArray with one 'nmpc' status per control step."""

    def __post_init__(self) -> None:
        """Every name must be absolute."""
        for name in ('targets', 'obstacles', 'path', 'odom', 'accel_cmd', 'mission_status',
                     'nmpc_status'):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.startswith('/'):
                raise ValueError(f'{name} must be an absolute topic name, got {value!r}')


@dataclass
class StatusSample:
    """One diagnostic status of the recording."""

    t_s: float
    """header.stamp of the message, s (sim time)."""
    log_ns: int
    """Receive (log) time, ns."""
    values: dict[str, str]
    """The status' key-values."""


@dataclass
class Recording:
    """What a mission recording holds, as numpy arrays (m, s, map frame, 3 axes)."""

    dock: np.ndarray | None = None
    """Dock position (3,), the first pose of the last targets message; None if absent."""
    targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """Targets (n, 3) in visiting order, without the dock."""
    obstacle_centers: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """Sphere centres (m, 3)."""
    obstacle_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Sphere radii (m,)."""
    obstacles_recorded: bool = False
    """True if an obstacles message was recorded (an empty field is a valid world)."""
    legs: list[np.ndarray] = field(default_factory=list)
    """Every planned leg (k, 3), in the order received."""
    odom_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Odometry stamps (N,), s, sorted, distinct."""
    odom_p: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """Positions (N, 3), m."""
    odom_v: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """Velocities (N, 3), m/s."""
    odom_log_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """Log times of the odometry samples (N,), ns."""
    cmd_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Command stamps (K,), s, sorted, distinct."""
    cmd_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """Commanded accelerations (K, 3), m/s^2."""
    cmd_log_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """Log times of the commands (K,), ns."""
    mission: list[StatusSample] = field(default_factory=list)
    """'mission' statuses in log-time order."""
    nmpc: list[StatusSample] = field(default_factory=list)
    """'nmpc' statuses in log-time order."""

    @property
    def dim(self) -> int:
        """3 if anything has a non-zero z, else 2."""
        arrays = [self.targets, self.obstacle_centers, self.odom_p] + self.legs
        if self.dock is not None:
            arrays.append(self.dock.reshape(1, 3))
        return 3 if any(a.size and np.any(np.abs(a[:, 2]) > 0.0) for a in arrays) else 2


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * NS_PER_S + int(header.stamp.nanosec)


def _xyz(v: Any) -> list[float]:
    return [float(v.x), float(v.y), float(v.z)]


def _status(msg: Any, name: str, log_ns: int) -> StatusSample | None:
    for status in msg.status:
        if status.name == name:
            values = {kv.key: kv.value for kv in status.values}
            return StatusSample(_stamp_ns(msg.header) / NS_PER_S, log_ns, values)
    return None


def _distinct_by_stamp(rows: list[tuple]) -> list[tuple]:
    """Keep the last row (in log order) per stamp (row[0]), sorted by stamp."""
    by_stamp = {}
    for row in rows:
        by_stamp[row[0]] = row
    return [by_stamp[k] for k in sorted(by_stamp)]


def load_recording(bag_dir: str | os.PathLike, topics: TopicNames | None = None) -> Recording:
    """Decode the mission topics of a bag folder (or ``.mcap`` file) into a :class:`Recording`."""
    topics = topics if topics is not None else TopicNames()
    path = find_mcap_file(bag_dir)
    wanted = [topics.targets, topics.obstacles, topics.path, topics.odom, topics.accel_cmd,
              topics.mission_status, topics.nmpc_status]
    rec = Recording()
    odom_rows, cmd_rows = [], []
    try:
        with open(path, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, message, msg in reader.iter_decoded_messages(
                    topics=wanted, log_time_order=True):
                topic, log_ns = channel.topic, int(message.log_time)
                if topic == topics.odom:
                    odom_rows.append((_stamp_ns(msg.header), _xyz(msg.pose.pose.position),
                                      _xyz(msg.twist.twist.linear), log_ns))
                elif topic == topics.accel_cmd:
                    cmd_rows.append((_stamp_ns(msg.header), _xyz(msg.accel.linear), log_ns))
                elif topic == topics.targets:
                    poses = np.array([_xyz(p.position) for p in msg.poses]).reshape(-1, 3)
                    rec.dock = poses[0].copy() if len(poses) else None
                    rec.targets = poses[1:-1].copy() if len(poses) > 2 else np.zeros((0, 3))
                elif topic == topics.obstacles:
                    spheres = [m for m in msg.markers
                               if m.type == MARKER_SPHERE and m.action == MARKER_ADD]
                    rec.obstacle_centers = np.array(
                        [_xyz(m.pose.position) for m in spheres]).reshape(-1, 3)
                    rec.obstacle_radii = np.array([0.5 * float(m.scale.x) for m in spheres])
                    rec.obstacles_recorded = True
                elif topic == topics.path:
                    rec.legs.append(np.array(
                        [_xyz(p.pose.position) for p in msg.poses]).reshape(-1, 3))
                elif topic == topics.mission_status:
                    sample = _status(msg, MISSION_STATUS_NAME, log_ns)
                    if sample is not None:
                        rec.mission.append(sample)
                elif topic == topics.nmpc_status:
                    sample = _status(msg, NMPC_STATUS_NAME, log_ns)
                    if sample is not None:
                        rec.nmpc.append(sample)
    except OSError as exc:
        raise ValueError(f'{path}: cannot read: {exc.strerror}') from None
    except McapError as exc:  # damaged file, unknown schema, undecodable message
        raise ValueError(f'{path}: cannot decode the recording: {exc}') from None
    odom_rows = _distinct_by_stamp(odom_rows)
    if odom_rows:
        rec.odom_t = np.array([r[0] for r in odom_rows], dtype=float) / NS_PER_S
        rec.odom_p = np.array([r[1] for r in odom_rows], dtype=float)
        rec.odom_v = np.array([r[2] for r in odom_rows], dtype=float)
        rec.odom_log_ns = np.array([r[3] for r in odom_rows], dtype=np.int64)
    cmd_rows = _distinct_by_stamp(cmd_rows)
    if cmd_rows:
        rec.cmd_t = np.array([r[0] for r in cmd_rows], dtype=float) / NS_PER_S
        rec.cmd_a = np.array([r[1] for r in cmd_rows], dtype=float)
        rec.cmd_log_ns = np.array([r[2] for r in cmd_rows], dtype=np.int64)
    return rec
