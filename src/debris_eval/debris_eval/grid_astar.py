"""Grid A* baseline of the paper's Table I (``astar``): a :class:`headless.LegPlanner`.

A* on a grid (:class:`GridAstar`): ``cells`` x ``cells`` cells (the paper's 20 x 20) over
the square bounding the dock, the targets and the spheres; a cell is removed when its square
comes within ``margin_m`` (the planner's safety margin, 0.1 m) of a sphere surface (so,
unlike the paper's grid, no cell crosses an obstacle); free cells are joined to their 8 (26
in 3D) neighbours, weight the centre distance (a segment between adjacent free cells lies
inside the two cells, so it is clear); the start and the goal are joined to the free cells
within ``connect_cells`` cell sizes to which their straight segment is clear. The search is
``networkx.astar_path`` with the Euclidean heuristic. With ``smooth=True`` (default) the cell
path is shortened by line-of-sight string pulling (greedily jump to the farthest waypoint
whose segment keeps ``margin_m``); without it the NMPC tracks the stair-cased cell path.
Flown by the mission's NMPC (``debris_eval.methods.fly_astar``).
"""
from __future__ import annotations

from dataclasses import dataclass
import itertools
from typing import Any

import networkx as nx
import numpy as np

from apf_planner.apf import path_is_clear
from debris_core.checks import is_finite_real
from debris_core.geometry import segment_gaps
from debris_core.world import World
from debris_core.supervisor import LegPlan

GRID_CELLS = 20  # the paper's 20 x 20 grid


@dataclass(frozen=True)
class GridConfig:
    """Tuning of the grid A* baseline."""

    cells: int = GRID_CELLS
    """Cells per side of the square grid (paper: 20)."""
    margin_m: float = 0.1
    """m, a cell within this distance of a sphere surface is removed (= plan_leg's margin)."""
    pad_m: float = 0.25
    """m, the grid square extends this far beyond the dock, targets and spheres."""
    smooth: bool = True
    """Shorten the cell path by line-of-sight string pulling (False: fly the cell path)."""
    connect_cells: float = 2.0
    """Start and goal join the free cells whose centre is within this many cell sizes."""

    def __post_init__(self) -> None:
        """Check every field; raise ValueError naming the field and the rule."""
        if isinstance(self.cells, bool) or not isinstance(self.cells, int) or self.cells < 2:
            raise ValueError(f'GridConfig.cells must be an integer >= 2, got {self.cells!r}')
        for name in ('margin_m', 'pad_m'):
            value = getattr(self, name)
            if not is_finite_real(value) or value < 0.0:
                raise ValueError(f'GridConfig.{name} must be a finite number >= 0, '
                                 f'got {value!r}')
        if not is_finite_real(self.connect_cells) \
                or self.connect_cells < 1.0:
            raise ValueError(f'GridConfig.connect_cells must be a finite number >= 1, '
                             f'got {self.connect_cells!r}')
        if not isinstance(self.smooth, bool):
            raise ValueError(f'GridConfig.smooth must be a bool, got {self.smooth!r}')


class GridAstar:
    """Grid A* over one world (a :class:`headless.LegPlanner`); see the module docstring."""

    def __init__(self, world: World, cfg: GridConfig | None = None) -> None:
        cfg = cfg if cfg is not None else GridConfig()
        if not isinstance(cfg, GridConfig):
            raise ValueError(f'cfg must be a GridConfig, got {type(cfg).__name__}')
        self.cfg = cfg
        self.centers = world.obstacle_centers
        self.radii = world.obstacle_radii
        dim = world.dim
        lo = np.min(np.vstack([world.dock[None], world.targets,
                               (self.centers - self.radii[:, None]).reshape(-1, dim)]), axis=0)
        hi = np.max(np.vstack([world.dock[None], world.targets,
                               (self.centers + self.radii[:, None]).reshape(-1, dim)]), axis=0)
        side = float(np.max(hi - lo)) + 2.0 * cfg.pad_m
        self.cell = side / cfg.cells  # m
        self.origin = 0.5 * (lo + hi) - 0.5 * side  # m, corner of cell (0, ..., 0)
        shape = (cfg.cells,) * dim
        idx = np.indices(shape).reshape(dim, -1).T  # (M, dim)
        box_lo = self.origin + idx * self.cell
        self.cell_centers = box_lo + 0.5 * self.cell
        if len(self.radii):
            gap = np.maximum(np.maximum(box_lo[:, None, :] - self.centers, 0.0),
                             self.centers - (box_lo[:, None, :] + self.cell))
            dist = np.linalg.norm(gap, axis=-1)  # m, sphere centre to the cell square
            self.free = np.all(dist > self.radii + cfg.margin_m, axis=1)
        else:
            self.free = np.ones(len(idx), dtype=bool)
        graph = nx.Graph()
        graph.add_nodes_from(int(i) for i in np.flatnonzero(self.free))
        for off in itertools.product((-1, 0, 1), repeat=dim):
            off = np.array(off)
            if not np.any(off) or tuple(off) < (0,) * dim:
                continue  # each undirected neighbour pair once
            nb = idx + off
            ok = np.all((nb >= 0) & (nb < cfg.cells), axis=1)
            a = np.flatnonzero(ok)
            b = np.ravel_multi_index(nb[ok].T, shape)
            both = self.free[a] & self.free[b]
            weight = self.cell * float(np.linalg.norm(off))
            graph.add_weighted_edges_from(
                (int(u), int(v), weight) for u, v in zip(a[both], b[both]))
        self.graph = graph

    @property
    def free_cells(self) -> int:
        """Number of cells left in the graph."""
        return int(np.count_nonzero(self.free))

    def __call__(self, start: np.ndarray, goal: np.ndarray, centers: np.ndarray,
                 radii: np.ndarray) -> LegPlan:
        """Plan one leg (the spheres are the world's; the arguments are checked to match)."""
        if len(radii) != len(self.radii) or not np.array_equal(np.asarray(centers),
                                                               self.centers):
            raise ValueError('GridAstar plans in the world it was built for; got other spheres')
        start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
        graph = self.graph
        joins = {}
        for label, point in (('start', start), ('goal', goal)):
            near = self._joinable(point)
            if not near:
                return LegPlan(None, f'A*: the {label} {_fmt(point)} reaches no free grid cell '
                                     f'within {self.cfg.connect_cells:g} cells')
            joins[label] = near
        graph.add_node('start')
        graph.add_node('goal')
        try:
            for label in ('start', 'goal'):
                point = start if label == 'start' else goal
                graph.add_weighted_edges_from(
                    (label, c, float(np.linalg.norm(self.cell_centers[c] - point)))
                    for c in joins[label])
            if path_is_clear(np.array([start, goal]), self.centers, self.radii,
                             self.cfg.margin_m):
                graph.add_edge('start', 'goal', weight=float(np.linalg.norm(goal - start)))

            def heuristic(u: Any, v: Any) -> float:
                return float(np.linalg.norm(self._pos(u, start, goal)
                                            - self._pos(v, start, goal)))

            try:
                nodes = nx.astar_path(graph, 'start', 'goal', heuristic=heuristic,
                                      weight='weight')
            except nx.NetworkXNoPath:
                return LegPlan(None, f'A*: no path on the {self.cfg.cells}-cell grid from '
                                     f'{_fmt(start)} to {_fmt(goal)} ({self.free_cells} free '
                                     f'cells)')
        finally:
            graph.remove_nodes_from(['start', 'goal'])
        path = np.array([self._pos(n, start, goal) for n in nodes])
        if self.cfg.smooth:
            path = self._string_pull(path)
        if not path_is_clear(path, self.centers, self.radii, 0.0):
            return LegPlan(None, 'A*: path enters an obstacle (rejected)')
        return LegPlan(path)

    def _pos(self, node: Any, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        if node == 'start':
            return start
        if node == 'goal':
            return goal
        return self.cell_centers[node]

    def _joinable(self, point: np.ndarray) -> list[int]:
        """Free cells near ``point`` whose straight segment from it keeps the margin."""
        reach = self.cfg.connect_cells * self.cell
        cand = np.flatnonzero(self.free & (np.linalg.norm(self.cell_centers - point, axis=1)
                                           <= reach))
        if len(cand) == 0:
            return []
        clear = _segments_clear(point, self.cell_centers[cand], self.centers, self.radii,
                                self.cfg.margin_m)
        return [int(c) for c in cand[clear]]

    def _string_pull(self, path: np.ndarray) -> np.ndarray:
        """Greedy line-of-sight shortening: from each kept point, the farthest visible one."""
        kept = [0]
        i = 0
        while i < len(path) - 1:
            clear = _segments_clear(path[i], path[i + 1:], self.centers, self.radii,
                                    self.cfg.margin_m)
            clear[0] = True  # consecutive points of the grid path are clear by construction
            i = i + 1 + int(np.flatnonzero(clear)[-1])
            kept.append(i)
        return path[kept]


def _segments_clear(a: np.ndarray, b: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    margin: float) -> np.ndarray:
    """Whether each segment ``a``-``b[p]`` keeps ``margin`` from every sphere, shape (P,)."""
    b = np.atleast_2d(b)
    gaps = segment_gaps(np.broadcast_to(a, b.shape), b, centers, radii)  # (P, S), m
    return np.all(gaps >= margin, axis=-1)


def _fmt(p: np.ndarray) -> str:
    return '[' + ', '.join(f'{v:.3f}' for v in p) + ']'


__all__ = ['GRID_CELLS', 'GridConfig', 'GridAstar']
