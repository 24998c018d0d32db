"""The graph's state as Foxglove messages (no ROS): numpy arrays in, Foxglove SDK objects out.

What the live view serves, channel by channel (the names a Foxglove client sees):

* ``/scene/world`` (``foxglove.SceneUpdate``): entity ``obstacles`` (the keep-out spheres),
  entity ``targets`` (the dock and the targets in visiting order, each numbered; visited ones
  green, the current goal orange, the rest blue; drawn as the capture ball once its radius
  is known);
* ``/scene/path`` (``foxglove.SceneUpdate``): entity ``path``, the current leg's path;
* ``/scene/trail`` (``foxglove.SceneUpdate``): entity ``trail``, the flown trail;
* ``/scene/chaser`` (``foxglove.SceneUpdate``): entity ``chaser``, a marker at the chaser's
  position and an arrow of its velocity;
* ``/tf`` (``foxglove.FrameTransforms``): the odometry frame -> the chaser's body frame
  (``map -> chaser``), so the 3D panel draws the chaser's axes and can follow it;
* ``/mission/status``, ``/nmpc/status`` (JSON, schemas ``debris.MissionStatus`` and
  ``debris.NmpcStatus``): the typed key-values of the statuses (numbers as numbers, for the
  Plot panel) and the status message.

Positions are metres in the odometry's frame (``map``; 2D worlds at z = 0); stamps are
integer nanoseconds.
"""
from __future__ import annotations

import dataclasses
from typing import Type

from foxglove.messages import (ArrowPrimitive, Color, FrameTransform, FrameTransforms,
                               LinePrimitive, LinePrimitiveLineType, Point3, Pose, Quaternion,
                               SceneEntity, SceneEntityDeletion, SceneEntityDeletionType,
                               SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp, Vector3)
import numpy as np

from debris_core.config import field_docs
from debris_core.geometry import as_xyz, xyz
from debris_core.status import MissionStatus, NmpcStatus
from debris_core.topics import STATE_EXECUTING, STATE_PLANNING
from debris_core.units import NS_PER_S

WORLD_CHANNEL = '/scene/world'
PATH_CHANNEL = '/scene/path'
TRAIL_CHANNEL = '/scene/trail'
CHASER_CHANNEL = '/scene/chaser'
TF_CHANNEL = '/tf'
MISSION_STATUS_CHANNEL = '/mission/status'
NMPC_STATUS_CHANNEL = '/nmpc/status'
SCENE_CHANNELS = (WORLD_CHANNEL, PATH_CHANNEL, TRAIL_CHANNEL, CHASER_CHANNEL)
STATUS_SCHEMAS = {MISSION_STATUS_CHANNEL: MissionStatus, NMPC_STATUS_CHANNEL: NmpcStatus}

OBSTACLE_COLOR = Color(r=0.6, g=0.6, b=0.6, a=0.6)
DOCK_COLOR = Color(r=0.9, g=0.9, b=0.9, a=1.0)
PENDING_COLOR = Color(r=0.2, g=0.45, b=1.0, a=1.0)
GOAL_COLOR = Color(r=1.0, g=0.55, b=0.0, a=1.0)
VISITED_COLOR = Color(r=0.2, g=0.8, b=0.2, a=1.0)
PATH_COLOR = Color(r=1.0, g=0.85, b=0.0, a=1.0)
TRAIL_COLOR = Color(r=0.9, g=0.2, b=0.6, a=1.0)
CHASER_COLOR = Color(r=1.0, g=1.0, b=1.0, a=1.0)
LABEL_COLOR = Color(r=1.0, g=1.0, b=1.0, a=1.0)
LINE_THICKNESS_PX = 2.0   # scale-invariant line width (pixels)
LABEL_FONT_PX = 14.0      # scale-invariant label size (pixels)

_JSON_TYPES = {'int': 'integer', 'float': 'number', 'str': 'string', 'bool': 'boolean'}


def timestamp(stamp_ns: int) -> Timestamp:
    """A Foxglove timestamp of integer nanoseconds (exact)."""
    return Timestamp(int(stamp_ns) // NS_PER_S, int(stamp_ns) % NS_PER_S)


def _vector(p: np.ndarray) -> Vector3:
    x, y, z = xyz(p)
    return Vector3(x=x, y=y, z=z)


def _pose(p: np.ndarray, q_xyzw: np.ndarray | None = None) -> Pose:
    x, y, z, w = (0.0, 0.0, 0.0, 1.0) if q_xyzw is None else (float(v) for v in q_xyzw)
    return Pose(position=_vector(p), orientation=Quaternion(x=x, y=y, z=z, w=w))


def rotation_towards(direction: np.ndarray) -> np.ndarray:
    """The unit quaternion ``(x, y, z, w)`` turning +x onto ``direction`` (2 or 3 entries)."""
    d = np.array(xyz(direction))
    norm = float(np.linalg.norm(d))
    if norm == 0.0:
        return np.array([0.0, 0.0, 0.0, 1.0])
    d /= norm
    q = np.array([0.0, -d[2], d[1], 1.0 + d[0]])  # [x cross d, 1 + x . d], x = (1, 0, 0)
    q_norm = float(np.linalg.norm(q))
    if q_norm < 1e-12:  # opposite to +x: half a turn about z
        return np.array([0.0, 0.0, 1.0, 0.0])
    return q / q_norm


def obstacles_entity(centers_m: np.ndarray, radii_m: np.ndarray, frame_id: str,
                     stamp_ns: int) -> SceneEntity:
    """Entity ``obstacles``: one sphere per keep-out sphere (centres (n, 2|3) m, radii m)."""
    centers = as_xyz(centers_m)
    radii = np.asarray(radii_m, dtype=float).reshape(-1)
    if len(centers) != len(radii):
        raise ValueError(f'obstacles: {len(centers)} centres but {len(radii)} radii')
    spheres = [SpherePrimitive(pose=_pose(c), size=Vector3(x=2 * r, y=2 * r, z=2 * r),
                               color=OBSTACLE_COLOR) for c, r in zip(centers, radii)]
    return SceneEntity(timestamp=timestamp(stamp_ns), frame_id=frame_id, id='obstacles',
                       spheres=spheres)


def tour_progress(status: MissionStatus | None) -> tuple[int, int | None]:
    """``(visited, goal)`` of a mission status: targets visited, tour index of the leg's goal.

    The tour is the queue's visiting order with the dock first and last, so leg ``k`` goes to
    tour index ``k + 1``; there is a goal only while a leg is planned or flown.
    """
    if status is None:
        return 0, None
    goal = status.leg + 1 if status.state in (STATE_PLANNING, STATE_EXECUTING) else None
    return status.targets_visited, goal


def targets_entity(tour_m: np.ndarray, size_m: float, frame_id: str, stamp_ns: int,
                   visited: int = 0, goal: int | None = None) -> SceneEntity:
    """Entity ``targets``: the tour (dock first and last, (n, 2|3) m), numbered in order.

    The dock is labelled ``dock``, target ``i`` of the visiting order ``i``; the first
    ``visited`` targets are green, tour index ``goal`` orange, the others blue. Markers are
    spheres of diameter ``size_m`` (the capture ball: twice the capture radius).
    """
    tour = as_xyz(tour_m)
    if len(tour) < 2:
        raise ValueError(f'targets: the tour needs the dock first and last, got {len(tour)} '
                         f'poses')
    spheres, texts = [], []
    size = float(size_m)
    for i, p in enumerate(tour):
        dock = i in (0, len(tour) - 1)
        if i == goal:
            color = GOAL_COLOR
        elif dock:
            color = DOCK_COLOR
        else:
            color = VISITED_COLOR if i <= visited else PENDING_COLOR
        spheres.append(SpherePrimitive(pose=_pose(p), size=Vector3(x=size, y=size, z=size),
                                       color=color))
        if i == len(tour) - 1:
            continue  # the dock is labelled once
        label = p + np.array([0.7, 0.7, 0.7]) * size  # beside the marker, also seen from above
        texts.append(TextPrimitive(pose=_pose(label), billboard=True, font_size=LABEL_FONT_PX,
                                   scale_invariant=True, color=LABEL_COLOR,
                                   text='dock' if dock else str(i)))
    return SceneEntity(timestamp=timestamp(stamp_ns), frame_id=frame_id, id='targets',
                       spheres=spheres, texts=texts)


def world_update(obstacles: tuple[np.ndarray, np.ndarray] | None, tour_m: np.ndarray | None,
                 size_m: float, frame_id: str, stamp_ns: int,
                 status: MissionStatus | None = None) -> SceneUpdate | None:
    """The ``/scene/world`` update from what is known (None while nothing is).

    ``obstacles`` are ``(centres, radii)``, ``tour_m`` the dock and the targets in visiting
    order, ``status`` the latest mission status: the targets' progress and, when it gives
    one, the capture radius as the targets' size (else ``size_m``).
    """
    entities = []
    if obstacles is not None:
        entities.append(obstacles_entity(*obstacles, frame_id, stamp_ns))
    if tour_m is not None:
        visited, goal = tour_progress(status)
        if status is not None and status.capture_radius_m > 0.0:
            size_m = 2.0 * status.capture_radius_m
        entities.append(targets_entity(tour_m, size_m, frame_id, stamp_ns, visited, goal))
    return SceneUpdate(entities=entities) if entities else None


def polyline_entity(entity_id: str, points_m: np.ndarray, color: Color, frame_id: str,
                    stamp_ns: int) -> SceneEntity:
    """Entity ``entity_id``: a line strip through ``points_m`` ((n, 2|3) m)."""
    points = [Point3(x=x, y=y, z=z) for x, y, z in as_xyz(points_m).tolist()]
    line = LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=_pose(np.zeros(3)),
                         thickness=LINE_THICKNESS_PX, scale_invariant=True, points=points,
                         color=color)
    return SceneEntity(timestamp=timestamp(stamp_ns), frame_id=frame_id, id=entity_id,
                       lines=[line])


def path_update(points_m: np.ndarray, frame_id: str, stamp_ns: int) -> SceneUpdate:
    """The ``/scene/path`` update: the current leg, or its deletion when there is none."""
    if len(points_m) == 0:
        return SceneUpdate(deletions=[SceneEntityDeletion(
            timestamp=timestamp(stamp_ns), type=SceneEntityDeletionType.MatchingId, id='path')])
    return SceneUpdate(entities=[polyline_entity('path', points_m, PATH_COLOR, frame_id,
                                                 stamp_ns)])


def trail_update(points_m: np.ndarray, frame_id: str, stamp_ns: int) -> SceneUpdate:
    """The ``/scene/trail`` update: the flown trail (see :class:`Trail`)."""
    return SceneUpdate(entities=[polyline_entity('trail', points_m, TRAIL_COLOR, frame_id,
                                                 stamp_ns)])


def chaser_entity(position_m: np.ndarray, velocity_mps: np.ndarray, size_m: float,
                  arrow_s: float, frame_id: str, stamp_ns: int) -> SceneEntity:
    """Entity ``chaser``: a sphere at the position and an arrow of the velocity.

    The arrow is the displacement in ``arrow_s`` seconds at the current velocity (none at
    rest or with ``arrow_s`` 0), its diameters fractions of the marker's ``size_m``.
    """
    size = float(size_m)
    p = np.array(xyz(position_m))
    v = np.array(xyz(velocity_mps))
    sphere = SpherePrimitive(pose=_pose(p), size=Vector3(x=size, y=size, z=size),
                             color=CHASER_COLOR)
    arrows = []
    length = float(np.linalg.norm(v)) * float(arrow_s)
    if length > 0.0:
        head = min(0.3 * length, size)
        arrows.append(ArrowPrimitive(pose=_pose(p, rotation_towards(v)),
                                     shaft_length=length - head, shaft_diameter=0.25 * size,
                                     head_length=head, head_diameter=0.5 * size,
                                     color=CHASER_COLOR))
    return SceneEntity(timestamp=timestamp(stamp_ns), frame_id=frame_id, id='chaser',
                       spheres=[sphere], arrows=arrows)


def chaser_update(position_m: np.ndarray, velocity_mps: np.ndarray, size_m: float,
                  arrow_s: float, frame_id: str, stamp_ns: int) -> SceneUpdate:
    """The ``/scene/chaser`` update (see :func:`chaser_entity`)."""
    return SceneUpdate(entities=[chaser_entity(position_m, velocity_mps, size_m, arrow_s,
                                               frame_id, stamp_ns)])


def chaser_transform(position_m: np.ndarray, orientation_xyzw: np.ndarray, parent_frame: str,
                     child_frame: str, stamp_ns: int) -> FrameTransforms:
    """``parent_frame -> child_frame`` at the odometry pose (a zero quaternion: identity)."""
    q = np.asarray(orientation_xyzw, dtype=float).reshape(4)
    norm = float(np.linalg.norm(q))
    q = q / norm if norm > 0.0 else np.array([0.0, 0.0, 0.0, 1.0])
    x, y, z, w = (float(v) for v in q)
    return FrameTransforms(transforms=[FrameTransform(
        timestamp=timestamp(stamp_ns), parent_frame_id=parent_frame, child_frame_id=child_frame,
        translation=_vector(position_m), rotation=Quaternion(x=x, y=y, z=z, w=w))])


def status_schema(cls: Type) -> dict:
    """The JSON schema of a status record (:func:`status_record`) of dataclass ``cls``."""
    docs = field_docs(cls)
    properties = {f.name: {'type': _JSON_TYPES[getattr(f.type, '__name__', f.type)],
                           'description': docs.get(f.name, '')}
                  for f in dataclasses.fields(cls)}
    properties['message'] = {'type': 'string', 'description': 'The status message.'}
    return {'title': f'debris.{cls.__name__}', 'type': 'object', 'properties': properties,
            'required': list(properties)}


def status_record(status: MissionStatus | NmpcStatus, message: str = '') -> dict:
    """The JSON record of a parsed status (``debris_core.status``) and its message."""
    record = dataclasses.asdict(status)
    record['message'] = message
    return record


class Trail:
    """The flown trail: positions at least ``spacing_m`` apart, at most ``max_points`` kept.

    Beyond ``max_points`` every other kept point is dropped, so the trail stays whole at a
    coarser spacing. The latest position always ends the trail.
    """

    def __init__(self, spacing_m: float, max_points: int) -> None:
        if max_points < 2:
            raise ValueError(f'max_points must be >= 2, got {max_points}')
        self.spacing_m = float(spacing_m)
        self.max_points = int(max_points)
        self._kept: list[np.ndarray] = []
        self._last: np.ndarray | None = None

    def add(self, position_m: np.ndarray) -> None:
        """Add one position (2 or 3 entries, m)."""
        p = np.array(xyz(position_m))
        self._last = p
        if not self._kept or np.linalg.norm(p - self._kept[-1]) >= self.spacing_m:
            self._kept.append(p)
            if len(self._kept) > self.max_points:
                self._kept = self._kept[::2]

    def clear(self) -> None:
        """Forget the trail (a new flight)."""
        self._kept, self._last = [], None

    def points(self) -> np.ndarray:
        """The trail, shape (n, 3), ending at the latest position."""
        pts = list(self._kept)
        if self._last is not None and pts and not np.array_equal(pts[-1], self._last):
            pts.append(self._last)
        return np.array(pts).reshape(-1, 3)
