"""Seeded random debris worlds like the paper's sphereWorld (section III.B).

The paper draws the targets with ``10 * rand`` in a 10 m x 10 m field and sets the spherical
obstacles by hand *between* the targets. :func:`generate_world` does the same reproducibly:

1. targets uniform in ``[0, field_size_m]^dim``, at least ``min_target_separation_m`` from
   each other and from the dock (rejection sampling);
2. each sphere is placed *between* two points of the mission: an edge is drawn at random
   among the edges that join every point (dock and targets) to its ``neighbours`` nearest
   points (the edges a short tour uses), the centre at a uniform fraction
   ``between_fraction`` along it plus a uniform lateral offset up to ``lateral_offset_m``
   (any direction in 3D), the radius uniform in ``radius_range_m``;
3. a sphere is kept only if it keeps ``obstacle_gap_m`` from every other sphere surface (no
   overlap: a passage of at least that width stays between any two spheres) and
   ``point_clearance_m`` between its surface and the dock and every target; otherwise it is
   redrawn, up to ``max_attempts`` draws per sphere; a world whose targets or spheres cannot
   all be placed is drawn again from step 1 (from the same random stream, so still
   reproducible), up to ``max_redraws`` times (then ``ValueError``).

With ``field_size_m=None`` the field is as large as the counts need: it starts at
:func:`auto_field_size` (from the default world's 10 m field for 6 targets and 9 spheres: its
density of objects and of spheres along the edges) and grows by
``field_growth`` after every ``growth_redraws`` draws that could not place everything (up to
``max_redraws`` field sizes, from the same random stream). A world drawn with a given
``field_size_m`` (the default class) is the same as before this option existed.

World ``index`` of campaign seed ``seed`` uses ``numpy.random.default_rng([seed, index])``,
so a world does not depend on how many others are drawn or in which process. The result is
built through :func:`debris_core.world.parse_world`, so a generated world obeys every rule
of a world file.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from debris_core.checks import is_finite_real, is_positive_real
from debris_core.dynamics import SUPPORTED_DIMS
from debris_core.world import parse_world, World

BASE_FIELD_M = 10.0  # m, the default world's field ...
BASE_TARGETS = 6     # ... for its 6 targets ...
BASE_OBSTACLES = 9   # ... and 9 spheres (the density an automatic field keeps at least)
# Spheres sit on the edges between neighbouring points (total length ~ field * points^((dim -
# 1) / dim)): an automatic field also starts where the default world's spheres per edge
# length would fit, times this fill (calibrated on seed 1 so that the start rarely overshoots
# the size where the spheres first fit; the growth finds the rest).
EDGE_FILL = {2: 0.75, 3: 0.55}


@dataclass(frozen=True)
class GeneratorConfig:
    """How random worlds are drawn (defaults: the paper's field and the default world's size)."""

    n_targets: int = 6
    """Target debris per world (the default world has 6)."""
    n_obstacles: int = 9
    """Spheres per world (the default world has 9)."""
    dim: int = 2
    """Spatial axes, 2 (the paper) or 3."""
    field_size_m: float | None = 10.0
    """m, targets are uniform in [0, field_size_m]^dim (paper: 10); None: as large as needed."""
    dock: tuple[float, ...] | None = None
    """m, dock position; None: the origin (a corner of the field, as in the default world)."""
    min_target_separation_m: float = 1.0
    """m, minimum distance between two targets and between a target and the dock."""
    radius_range_m: tuple[float, float] = (0.3, 0.8)
    """m, sphere radii are uniform in this range (the default world: 0.35 .. 0.8)."""
    obstacle_gap_m: float = 0.3
    """m, minimum distance between two sphere surfaces (no overlap)."""
    point_clearance_m: float = 0.3
    """m, minimum distance from the dock and every target to every sphere surface."""
    between_fraction: tuple[float, float] = (0.25, 0.75)
    """Range of the fraction along the chosen edge at which a sphere centre is placed."""
    lateral_offset_m: float = 0.5
    """m, maximum offset of a sphere centre from its edge (0: head-on on the edge)."""
    neighbours: int = 2
    """Each point's edges go to this many nearest points (the candidate edges for spheres)."""
    max_attempts: int = 200
    """Draws per target or sphere before the whole world is redrawn."""
    max_redraws: int = 50
    """Whole-world redraws (same random stream) before giving up with ValueError (with
    ``field_size_m`` None: field sizes tried, ``growth_redraws`` draws each)."""
    growth_redraws: int = 3
    """field_size_m None: draws per field size before the field grows."""
    field_growth: float = 1.1
    """field_size_m None: factor (> 1) on the field side after growth_redraws failed draws."""

    def __post_init__(self) -> None:
        """Check every field; raise ValueError naming the field and the rule."""
        for name in ('n_targets', 'n_obstacles', 'neighbours', 'max_attempts', 'max_redraws',
                     'growth_redraws'):
            value = getattr(self, name)
            low = 0 if name == 'n_obstacles' else 1
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                    or value < low:
                raise ValueError(f'GeneratorConfig.{name} must be an integer >= {low}, '
                                 f'got {value!r}')
        if self.dim not in SUPPORTED_DIMS:
            raise ValueError(f'GeneratorConfig.dim must be one of {SUPPORTED_DIMS}, '
                             f'got {self.dim!r}')
        if self.field_size_m is not None and not is_positive_real(self.field_size_m):
            raise ValueError(f'GeneratorConfig.field_size_m must be None or a finite number '
                             f'> 0, got {self.field_size_m!r}')
        if not is_positive_real(self.field_growth) or self.field_growth <= 1.0:
            raise ValueError(f'GeneratorConfig.field_growth must be a finite number > 1, '
                             f'got {self.field_growth!r}')
        for name in ('min_target_separation_m', 'obstacle_gap_m', 'point_clearance_m',
                     'lateral_offset_m'):
            value = getattr(self, name)
            if not is_finite_real(value) or value < 0.0:
                raise ValueError(f'GeneratorConfig.{name} must be a finite number >= 0, '
                                 f'got {value!r}')
        lo, hi = _pair(self.radius_range_m, 'radius_range_m')
        if not (0.0 < lo <= hi):
            raise ValueError(f'GeneratorConfig.radius_range_m must satisfy 0 < low <= high, '
                             f'got {self.radius_range_m!r}')
        lo, hi = _pair(self.between_fraction, 'between_fraction')
        if not (0.0 <= lo <= hi <= 1.0):
            raise ValueError(f'GeneratorConfig.between_fraction must satisfy '
                             f'0 <= low <= high <= 1, got {self.between_fraction!r}')
        if self.dock is not None:
            dock = self.dock
            if not isinstance(dock, (tuple, list)) or len(dock) != self.dim or not all(
                    is_finite_real(v) for v in dock):
                raise ValueError(f'GeneratorConfig.dock must be None or {self.dim} finite '
                                 f'numbers, got {dock!r}')


def generate_world(seed: int, index: int = 0,
                   config: GeneratorConfig | None = None) -> World:
    """Draw world ``index`` of campaign ``seed`` (both integers >= 0); see the module doc."""
    cfg = config if config is not None else GeneratorConfig()
    if not isinstance(cfg, GeneratorConfig):
        raise ValueError(f'config must be a GeneratorConfig, got {type(cfg).__name__}')
    for name, value in (('seed', seed), ('index', index)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f'{name} must be an integer >= 0, got {value!r}')
    rng = np.random.default_rng([int(seed), int(index)])
    problem = ''
    auto = cfg.field_size_m is None
    field = auto_field_size(cfg.n_targets, cfg.n_obstacles, cfg.dim) if auto \
        else cfg.field_size_m
    for redraw in range(cfg.max_redraws * (cfg.growth_redraws if auto else 1)):
        if auto and redraw > 0 and redraw % cfg.growth_redraws == 0:
            field *= cfg.field_growth
        drawn = _draw(rng, cfg, field)
        if isinstance(drawn, str):
            problem = drawn
            continue
        dock, targets, centers, radii = drawn
        data = {
            'frame_id': 'map',
            'dock': dock.tolist(),
            'targets': [{'name': f'T{i + 1}', 'position': p.tolist()}
                        for i, p in enumerate(targets)],
            'obstacles': [{'name': f'O{j + 1}', 'position': c.tolist(), 'radius': r}
                          for j, (c, r) in enumerate(zip(centers, radii))],
        }
        return parse_world(data, f'generated(seed={seed}, index={index})')
    tries = f'{cfg.max_redraws} field sizes up to {field:.3g} m' if auto \
        else f'{cfg.max_redraws} times'
    raise ValueError(f'generate_world(seed={seed}, index={index}): {problem} in '
                     f'{cfg.max_attempts} draws, {tries} (too many or too large objects for '
                     f'the field?)')


def auto_field_size(n_targets: int, n_obstacles: int, dim: int) -> float:
    """m, first field side of ``field_size_m=None`` (``BASE_FIELD_M`` at least).

    The larger of two sides: the default world's density of objects (``BASE_FIELD_M`` times
    the larger count ratio ``n_targets / BASE_TARGETS``, ``n_obstacles / BASE_OBSTACLES`` to
    the power ``1 / dim``) and its spheres per edge length (``EDGE_FILL`` times
    ``BASE_FIELD_M`` times the sphere ratio over the point ratio to the power ``(dim - 1) /
    dim``; points are the targets and the dock).
    """
    ratio = max(1.0, n_targets / BASE_TARGETS, n_obstacles / BASE_OBSTACLES)
    points = (n_targets + 1) / (BASE_TARGETS + 1)
    edges = EDGE_FILL[dim] * (n_obstacles / BASE_OBSTACLES) / points ** ((dim - 1) / dim)
    return BASE_FIELD_M * max(ratio ** (1.0 / dim), edges)


def _draw(rng: np.random.Generator, cfg: GeneratorConfig, field_size_m: float):
    """One try at a world: (dock, targets, centers, radii), or why it failed (a str)."""
    dim = cfg.dim
    dock = np.zeros(dim) if cfg.dock is None else np.array(cfg.dock, dtype=float)
    targets: list[np.ndarray] = []
    for i in range(cfg.n_targets):
        for _ in range(cfg.max_attempts):
            p = rng.uniform(0.0, field_size_m, dim)
            if all(np.linalg.norm(p - q) >= cfg.min_target_separation_m
                   for q in [dock] + targets):
                targets.append(p)
                break
        else:
            return (f'cannot place target {i + 1} {cfg.min_target_separation_m:g} m from the '
                    f'others')
    points = np.vstack([dock] + targets)
    edges = _neighbour_edges(points, cfg.neighbours)
    centers: list[np.ndarray] = []
    radii: list[float] = []
    for j in range(cfg.n_obstacles):
        for _ in range(cfg.max_attempts):
            a, b = edges[int(rng.integers(len(edges)))]
            frac = rng.uniform(*cfg.between_fraction)
            center = points[a] + frac * (points[b] - points[a])
            center = center + _lateral(points[b] - points[a], rng) * rng.uniform(
                0.0, cfg.lateral_offset_m)
            radius = float(rng.uniform(*cfg.radius_range_m))
            if np.min(np.linalg.norm(points - center, axis=1)) - radius \
                    < cfg.point_clearance_m:
                continue
            if centers and np.min(np.linalg.norm(np.array(centers) - center, axis=1)
                                  - np.array(radii)) - radius < cfg.obstacle_gap_m:
                continue
            centers.append(center)
            radii.append(radius)
            break
        else:
            return f'cannot place sphere {j + 1} without overlap'
    return dock, targets, centers, radii


def world_to_dict(world: World) -> dict:
    """The world as the YAML mapping of a world file (for saving a generated world)."""
    return {
        'frame_id': world.frame_id,
        'dock': world.dock.tolist(),
        'targets': [{'name': n, 'position': p.tolist()}
                    for n, p in zip(world.target_names, world.targets)],
        'obstacles': [{'name': n, 'position': c.tolist(), 'radius': float(r)}
                      for n, c, r in zip(world.obstacle_names, world.obstacle_centers,
                                         world.obstacle_radii)],
    }


def _neighbour_edges(points: np.ndarray, k: int) -> list[tuple[int, int]]:
    """Edges from every point to its ``k`` nearest other points (undirected, sorted)."""
    n = len(points)
    dist = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    np.fill_diagonal(dist, np.inf)
    edges = set()
    for i in range(n):
        for j in np.argsort(dist[i])[:min(k, n - 1)]:
            edges.add((min(i, int(j)), max(i, int(j))))
    return sorted(edges)


def _lateral(direction: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random unit vector perpendicular to ``direction`` (either side in 2D)."""
    d = direction / np.linalg.norm(direction)
    if d.shape[0] == 2:
        return np.array([-d[1], d[0]]) * (1.0 if rng.random() < 0.5 else -1.0)
    while True:  # a normal draw is parallel to d with probability 0
        v = rng.normal(size=3)
        v -= (v @ d) * d
        norm = float(np.linalg.norm(v))
        if norm > 1e-9:
            return v / norm


def _pair(value: object, name: str) -> tuple[float, float]:
    if not isinstance(value, (tuple, list)) or len(value) != 2 or not all(
            is_finite_real(v) for v in value):
        raise ValueError(f'GeneratorConfig.{name} must be two finite numbers, got {value!r}')
    return float(value[0]), float(value[1])


__all__ = ['GeneratorConfig', 'auto_field_size', 'generate_world', 'world_to_dict']
