"""Debris world files: the dock, the target debris and the spherical obstacles.

A world file is YAML::

    frame_id: map            # optional, default 'map'
    dock: [0.0, 0.0]         # m, 2 or 3 coordinates
    targets:                 # at least one
      - {name: T1, position: [2.0, 7.5]}
    obstacles:               # optional, spheres (circles in 2D)
      - {name: O1, position: [3.0, 5.0], radius: 0.6}

Every rule is checked in :func:`parse_world`; a violation raises :class:`WorldError` whose
message names the file, the field and the rule on one line. Coordinates and radii have a
physical range (:mod:`debris_core.limits`: ``|x_i| <= 1e5 m``, radius 1 mm to 1e5 m), so no
node meets a finite but absurd number. Any byte stream as a file gives one line
(:func:`debris_core.yaml_input.load_yaml_file`: size, UTF-8, YAML, aliases, nesting).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import numpy as np

from debris_core.checks import is_frame_id
from debris_core.config import ConfigError, key_name
from debris_core.dynamics import SUPPORTED_DIMS
from debris_core.limits import MAX_COORDINATE_M, MAX_RADIUS_M, MIN_RADIUS_M, MIN_SEPARATION_M
from debris_core.yaml_input import load_yaml_file

TOP_LEVEL_KEYS = {'frame_id', 'dock', 'targets', 'obstacles'}
REQUIRED_KEYS = {'dock', 'targets'}
TARGET_KEYS = {'name', 'position'}
OBSTACLE_KEYS = {'name', 'position', 'radius'}


class WorldError(ConfigError):
    """A world file breaks a rule; the message is one line: ``file: field: rule``."""


@dataclass(frozen=True)
class World:
    """A validated debris world (all arrays float64, metres, frame ``frame_id``)."""

    frame_id: str
    """Frame the coordinates are given in (REP 103 ``map``-like, fixed)."""
    dock: np.ndarray
    """Dock position, shape ``(dim,)``: the mission starts and ends here."""
    target_names: tuple[str, ...]
    """Names of the target debris, in file order."""
    targets: np.ndarray
    """Target positions, shape ``(n_targets, dim)``, in file order."""
    obstacle_names: tuple[str, ...]
    """Names of the obstacles, in file order."""
    obstacle_centers: np.ndarray
    """Sphere centres, shape ``(n_obstacles, dim)``."""
    obstacle_radii: np.ndarray
    """Sphere radii in m, shape ``(n_obstacles,)``, all positive."""

    @property
    def dim(self) -> int:
        """Number of spatial axes (2 or 3)."""
        return int(self.dock.shape[0])


def load_world(path: str | Path) -> World:
    """Read and validate a world file; raise :class:`WorldError` on any problem."""
    path = Path(path)
    try:
        data = load_yaml_file(path, 'world file')
    except ConfigError as exc:
        raise WorldError(str(exc)) from None
    return parse_world(data, str(path))


def parse_world(data: Any, source: str = '<world>') -> World:
    """Validate a world given as parsed YAML; ``source`` names it in error messages."""
    def fail(field: str, rule: str) -> WorldError:
        return WorldError(f'{source}: {field}: {rule}')

    if not isinstance(data, dict):
        raise fail('<top level>', 'must be a mapping with keys dock, targets, obstacles')
    unknown = sorted(set(map(str, data)) - TOP_LEVEL_KEYS)
    if unknown:
        raise fail(key_name(unknown[0]),
                   f'unknown key (allowed: {", ".join(sorted(TOP_LEVEL_KEYS))})')
    for key in sorted(REQUIRED_KEYS):
        if key not in data:
            raise fail(key, 'missing required key')

    frame_id = data.get('frame_id', 'map')
    if not is_frame_id(frame_id):
        raise fail('frame_id', f'must be a frame name (non-empty, no leading /, no spaces), '
                               f'got {frame_id!r}')

    dock = _point(data['dock'], 'dock', fail)
    dim = dock.shape[0]

    targets_raw = data['targets']
    if not isinstance(targets_raw, list) or not targets_raw:
        raise fail('targets', 'must be a non-empty list of {name, position}')
    names, points = [], []
    for i, item in enumerate(targets_raw):
        field = f'targets[{i}]'
        _check_keys(item, field, TARGET_KEYS, {'position'}, fail)
        names.append(_name(item.get('name', f'T{i + 1}'), f'{field}.name', fail))
        points.append(_point(item['position'], f'{field}.position', fail, dim))
    targets = np.array(points, dtype=float)

    obstacles_raw = data.get('obstacles', [])
    if obstacles_raw is None:
        obstacles_raw = []
    if not isinstance(obstacles_raw, list):
        raise fail('obstacles', 'must be a list of {name, position, radius}')
    obs_names, centers, radii = [], [], []
    for i, item in enumerate(obstacles_raw):
        field = f'obstacles[{i}]'
        _check_keys(item, field, OBSTACLE_KEYS, {'position', 'radius'}, fail)
        obs_names.append(_name(item.get('name', f'O{i + 1}'), f'{field}.name', fail))
        centers.append(_point(item['position'], f'{field}.position', fail, dim))
        radius = _number(item['radius'], f'{field}.radius', fail)
        if not MIN_RADIUS_M <= radius <= MAX_RADIUS_M:
            raise fail(f'{field}.radius', f'must be > 0 m, in [{MIN_RADIUS_M:g}, '
                                          f'{MAX_RADIUS_M:g}] m (debris_core.limits), got '
                                          f'{radius:g}')
        radii.append(radius)
    centers_arr = np.array(centers, dtype=float).reshape(-1, dim)
    radii_arr = np.array(radii, dtype=float)

    for label, seq in (('targets', names), ('obstacles', obs_names)):
        seen = set()
        for i, name in enumerate(seq):
            if name in seen:
                raise fail(f'{label}[{i}].name', f'duplicate name {name!r}')
            seen.add(name)

    # Points must lie strictly outside every sphere: a target inside debris cannot be reached.
    for field, point in [('dock', dock)] + [
            (f'targets[{i}].position', p) for i, p in enumerate(targets)]:
        if len(radii_arr):
            gaps = np.linalg.norm(centers_arr - point, axis=1) - radii_arr
            j = int(np.argmin(gaps))
            if gaps[j] <= 0.0:
                raise fail(field, f'lies inside or on obstacle {obs_names[j]!r} '
                                  f'(surface distance {gaps[j]:.3f} m, must be > 0)')
    for i, p in enumerate(targets):
        if np.linalg.norm(p - dock) < MIN_SEPARATION_M:
            raise fail(f'targets[{i}].position', f'coincides with the dock '
                                                 f'(closer than {MIN_SEPARATION_M} m)')
        for j in range(i):
            if np.linalg.norm(p - targets[j]) < MIN_SEPARATION_M:
                raise fail(f'targets[{i}].position', f'overlaps targets[{j}] '
                                                     f'(closer than {MIN_SEPARATION_M} m)')

    return World(frame_id, dock, tuple(names), targets, tuple(obs_names), centers_arr,
                 radii_arr)


def _check_keys(item: Any, field: str, allowed: set, required: set, fail) -> None:
    if not isinstance(item, dict):
        raise fail(field, f'must be a mapping with keys {", ".join(sorted(allowed))}')
    unknown = sorted(set(map(str, item)) - allowed)
    if unknown:
        raise fail(f'{field}.{key_name(unknown[0])}',
                   f'unknown key (allowed: {", ".join(sorted(allowed))})')
    for key in sorted(required):
        if key not in item:
            raise fail(f'{field}.{key}', 'missing required key')


def _name(value: Any, field: str, fail) -> str:
    if not isinstance(value, str) or not value:
        raise fail(field, 'must be a non-empty string')
    return value


def _number(value: Any, field: str, fail) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(field, f'must be a number, got {value!r}')
    if not math.isfinite(value):
        raise fail(field, f'must be finite, got {value!r}')
    return float(value)


def _point(value: Any, field: str, fail, dim: int | None = None) -> np.ndarray:
    if not isinstance(value, list) or len(value) not in SUPPORTED_DIMS:
        raise fail(field, 'must be a list of 2 or 3 numbers (m)')
    if dim is not None and len(value) != dim:
        raise fail(field, f'has {len(value)} coordinates but the dock has {dim}')
    point = np.array([_number(v, f'{field}[{k}]', fail) for k, v in enumerate(value)])
    for k, v in enumerate(point):
        if abs(v) > MAX_COORDINATE_M:
            raise fail(f'{field}[{k}]', f'|{v:g}| m is beyond the {MAX_COORDINATE_M:g} m a '
                                        f'world may span (debris_core.limits)')
    return point
