"""Conversions between the topic contract's messages and numpy arrays (SI units, map frame).

2D missions use the x-y plane with z = 0. Every ``*_from_msg`` function raises ``ValueError``
on non-finite or inconsistent content, so a node can reject a bad message in one place; the
positions of targets, obstacles and paths must also lie within the world's physical range
(:mod:`debris_core.limits`: ``|x_i| <= 1e5 m``, radii up to 1e5 m), so a finite but absurd
message (a target at 1e300 m) is rejected here rather than overflowing a planner.
"""
from __future__ import annotations

from typing import Mapping

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from diagnostic_msgs.srv import SelfTest
from geometry_msgs.msg import AccelStamped, Pose, PoseArray, PoseStamped, TransformStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from visualization_msgs.msg import Marker, MarkerArray

from debris_core.geometry import xyz
from debris_core.limits import MAX_COORDINATE_M, MAX_RADIUS_M
from debris_core.topics import OBSTACLE_NAMESPACE
from debris_core.units import NS_PER_S


def time_msg(t_s: float) -> Time:
    """Return a ``builtin_interfaces/Time`` for ``t_s`` seconds (non-negative)."""
    return time_msg_ns(int(round(t_s * NS_PER_S)))


def time_msg_ns(t_ns: int) -> Time:
    """Return a ``builtin_interfaces/Time`` for integer nanoseconds (exact, no float)."""
    return Time(sec=int(t_ns) // NS_PER_S, nanosec=int(t_ns) % NS_PER_S)


def time_ns(stamp: Time) -> int:
    """Return a ``builtin_interfaces/Time`` in integer nanoseconds (exact)."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def _finite(values: np.ndarray, what: str) -> np.ndarray:
    if not np.all(np.isfinite(values)):
        raise ValueError(f'{what} contains NaN or Inf')
    return values


def _positions(values: np.ndarray, what: str) -> np.ndarray:
    """Finite positions within ``MAX_COORDINATE_M`` per axis (m), else ``ValueError``."""
    values = _finite(values, what)
    if values.size and np.max(np.abs(values)) > MAX_COORDINATE_M:
        raise ValueError(f'{what}: a coordinate of {np.max(np.abs(values)):.3g} m is beyond '
                         f'the {MAX_COORDINATE_M:g} m a world may span (debris_core.limits)')
    return values


def odom_msg(x: np.ndarray, dim: int, stamp: Time, frame_id: str,
             child_frame_id: str) -> Odometry:
    """Build an Odometry from a state ``[p, v]`` (m, m/s; twist expressed in ``frame_id``)."""
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    px, py, pz = xyz(x[:dim])
    vx, vy, vz = xyz(x[dim:2 * dim])
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = px, py, pz
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = vx, vy, vz
    return msg


def transform_msg(position: np.ndarray, stamp: Time, frame_id: str,
                  child_frame_id: str) -> TransformStamped:
    """Build the transform ``frame_id -> child_frame_id`` of a position (m; no rotation).

    The translation is the position of the child frame's origin in ``frame_id``, the values
    the odometry carries (tf2_msgs/TFMessage holds a list of these).
    """
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    t = msg.transform.translation
    t.x, t.y, t.z = xyz(position)
    msg.transform.rotation.w = 1.0
    return msg


def state_from_odom(msg: Odometry, dim: int) -> np.ndarray:
    """Return the state ``[p, v]`` of an Odometry; ``ValueError`` on NaN/Inf."""
    p = msg.pose.pose.position
    v = msg.twist.twist.linear
    x = np.array([p.x, p.y, p.z][:dim] + [v.x, v.y, v.z][:dim], dtype=float)
    return _finite(x, 'odometry')


def accel_msg(u: np.ndarray, stamp: Time, frame_id: str) -> AccelStamped:
    """Build an AccelStamped command (m/s^2, ``frame_id``) from a finite vector."""
    u = _finite(np.asarray(u, dtype=float), 'acceleration command')
    msg = AccelStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.accel.linear.x, msg.accel.linear.y, msg.accel.linear.z = xyz(u)
    return msg


def accel_from_msg(msg: AccelStamped, dim: int) -> np.ndarray:
    """Return the linear acceleration of a command (m/s^2); ``ValueError`` on NaN/Inf."""
    a = msg.accel.linear
    return _finite(np.array([a.x, a.y, a.z][:dim], dtype=float), 'acceleration command')


def pose_array_msg(points: np.ndarray, stamp: Time, frame_id: str) -> PoseArray:
    """Build a PoseArray of positions (identity orientations)."""
    msg = PoseArray()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    for p in np.asarray(points, dtype=float):
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = xyz(p)
        pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def points_from_pose_array(msg: PoseArray, dim: int) -> np.ndarray:
    """Return the positions of a PoseArray, shape ``(n, dim)``."""
    pts = np.array([[p.position.x, p.position.y, p.position.z][:dim] for p in msg.poses],
                   dtype=float).reshape(-1, dim)
    return _positions(pts, 'pose array')


def obstacle_markers_msg(centers: np.ndarray, radii: np.ndarray, names: tuple[str, ...],
                         stamp: Time, frame_id: str, dim: int) -> MarkerArray:
    """Build SPHERE markers (scale = diameter; a 2D disc is drawn as a flat cylinder)."""
    out = MarkerArray()
    for i, (c, r) in enumerate(zip(np.asarray(centers), np.asarray(radii))):
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = frame_id
        m.ns = OBSTACLE_NAMESPACE
        m.id = i
        m.type = Marker.SPHERE
        m.action = Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = xyz(c)
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = float(2.0 * r)
        m.color.r, m.color.g, m.color.b, m.color.a = 0.6, 0.6, 0.6, 0.8
        m.text = names[i] if i < len(names) else ''
        out.markers.append(m)
    return out


def obstacles_from_markers(msg: MarkerArray, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(centers (m, dim), radii (m,))`` of the SPHERE markers of a MarkerArray."""
    centers, radii = [], []
    for m in msg.markers:
        if m.type != Marker.SPHERE or m.action != Marker.ADD:
            continue
        p = m.pose.position
        centers.append([p.x, p.y, p.z][:dim])
        radii.append(0.5 * m.scale.x)
    c = _positions(np.array(centers, dtype=float).reshape(-1, dim), 'obstacle markers')
    r = _finite(np.array(radii, dtype=float), 'obstacle markers')
    if np.any(r <= 0.0) or np.any(r > MAX_RADIUS_M):
        raise ValueError(f'obstacle markers: every SPHERE needs a scale.x (diameter) > 0 and '
                         f'<= {2.0 * MAX_RADIUS_M:g} m')
    return c, r


def path_msg(points: np.ndarray, stamp: Time, frame_id: str) -> Path:
    """Build a nav_msgs/Path through ``points`` (identity orientations)."""
    msg = Path()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    for p in np.asarray(points, dtype=float):
        ps = PoseStamped()
        ps.header = msg.header
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = xyz(p)
        ps.pose.orientation.w = 1.0
        msg.poses.append(ps)
    return msg


def points_from_path(msg: Path, dim: int) -> np.ndarray:
    """Return the positions of a Path, shape ``(n, dim)``."""
    pts = np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z][:dim]
                    for q in msg.poses], dtype=float).reshape(-1, dim)
    return _positions(pts, 'path')


def diagnostic_msg(name: str, level: bytes, message: str, values: Mapping[str, object],
                   stamp: Time, hardware_id: str = 'chaser') -> DiagnosticArray:
    """Build a one-status DiagnosticArray; values are formatted with ``str`` (floats: repr)."""
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    for key, value in values.items():
        text = repr(value) if isinstance(value, float) else str(value)
        status.values.append(KeyValue(key=key, value=text))
    out = DiagnosticArray()
    out.header.stamp = stamp
    out.status.append(status)
    return out


def diagnostic_values(msg: DiagnosticArray | SelfTest.Response,
                      name: str) -> dict[str, str] | None:
    """Return the key-values of the status called ``name`` in ``msg.status`` (a
    DiagnosticArray, or a SelfTest answer such as the planner's get_mission_status), or None
    if absent."""
    for status in msg.status:
        if status.name == name:
            return {kv.key: kv.value for kv in status.values}
    return None
