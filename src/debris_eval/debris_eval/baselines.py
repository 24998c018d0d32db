"""Baselines of the paper's Table I, flown in the headless mission loop, and a delta-v bound.

Every method flies the same world, the same target order (``params.ordering``, the paper's
polygon by default), the same simulator, capture logic and metrics code
(:mod:`debris_eval.headless`):

``apf`` -- the paper's potential planner alone (``apf_planner.apf.plan_paper``: eq. 1-6,
    eps 0.01, 400 steps, d_0 = 1 m, no safety margin, no escape). Two measurements:

    * *as the paper measures it* (:func:`paper_apf_measure`): the legs are chained from
      waypoint to waypoint (``plan_legs(..., paper=True)``) and the path's points are read as
      a trajectory sampled every ``dt`` = 0.1 s (the paper's ``calcTrajMetrics(xPath, dt)``):
      velocities by backward differences (at rest at the first point), accelerations by
      forward differences of those velocities; the eight metrics are then computed by
      ``metrics.metrics_from_recording`` like any flight. A leg that fails ends the path
      there (the paper stops at the step limit);
    * *flown* (:func:`fly_paper_apf`): the same planned legs tracked one after the other by a
      saturated PD controller on the same ``PathReference`` (``headless.PdTracker``), so its
      fuel compares with the other flights; the flight fails at the first leg the APF did not
      reach (as the paper's chain stops there).

``astar`` -- A* on a grid (:class:`GridAstar`): ``cells`` x ``cells`` cells (the paper's
    20 x 20) over the square bounding the dock, the targets and the spheres; a cell is removed
    when its square comes within ``margin_m`` (the planner's safety margin, 0.1 m) of a sphere
    surface (so, unlike the paper's grid, no cell crosses an obstacle); free cells are joined
    to their 8 (26 in 3D) neighbours, weight the centre distance (a segment between adjacent
    free cells lies inside the two cells, so it is clear); the start and the goal are joined to
    the free cells within ``connect_cells`` cell sizes to which their straight segment is
    clear. The search is ``networkx.astar_path`` with the Euclidean heuristic. With
    ``smooth=True`` (default) the cell path is shortened by line-of-sight string pulling
    (greedily jump to the farthest waypoint whose segment keeps ``margin_m``); without it the
    NMPC tracks the stair-cased cell path. Flown by the same NMPC (:func:`fly_astar`).

``apf_mpc`` -- the mission graph itself: ``plan_leg`` + NMPC (:func:`fly_apf_mpc`).

Lower bound (:func:`delta_v_lower_bound`): a rest-to-rest transfer over distance ``d`` in time
``T`` needs at least ``2 d / T`` of delta-v (two impulses); with ``|a| <= a_max`` at least
``a_max T - sqrt(a_max^2 T^2 - 4 a_max d)`` (bang-coast-bang). :func:`mission_lower_bound`
sums it over the flown legs (flown path length and time between captures). The per-axis
thruster box ``|a_i| <= a_max`` allows ``|a|`` up to ``a_max sqrt(dim)``, so that is the
``a_max`` of the bound (a bound computed with a smaller norm would not be a lower bound).
The legs start and end at the capture speed (<= 0.05 m/s), not exactly at rest: the bound is
the issue's rest-to-rest one; ``boundary_speed_mps`` reports the speeds that make it so.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import itertools
import math
import time
from typing import Any

import networkx as nx
import numpy as np

from apf_planner.apf import path_is_clear, plan_paper
from debris_core.checks import is_finite_real
from debris_core.generator import GeneratorConfig, generate_world
from debris_core.geometry import path_length, segment_gaps
from debris_core.world import World
from debris_eval.headless import (as_xyz, Flight, flight_metrics, fly_mission, LegPlan,
                                  mission_order, MissionParams, NmpcTracker, PdTracker,
                                  STATE_COMPLETE, STATE_FAILED)
from debris_analysis.metrics import metrics_from_recording
from debris_analysis.recording import Recording, StatusSample
from debris_queue.ordering import (mission_sequence, obstacle_cost_matrix, tour_cost,
                                   tour_length)
from nmpc_controller.nmpc import NmpcSolver

METHODS = ('apf', 'astar', 'apf_mpc')
GRID_CELLS = 20  # the paper's 20 x 20 grid
NS_PER_S = 1_000_000_000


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


# ---------------------------------------------------------------- flights

def fly_apf_mpc(world: World, params: MissionParams, order: list[int] | None = None,
                solver: NmpcSolver | None = None) -> Flight:
    """The mission graph (plan_leg + NMPC) headless.

    ``solver``: an NmpcSolver of ``params.nmpc`` to reuse (it is ``reset()`` first); None
    builds a fresh one, as a graph run starts a fresh node (bit-identical to the graph). A
    reused solver keeps qpOASES' hot-start memory across ``reset()``: results then differ
    from a fresh solver's by round-off (1e-15 m measured).
    """
    order = mission_order(world, params) if order is None else order
    return fly_mission(world, params, order=order,
                       tracker=NmpcTracker(params, world.dim, _reset(solver)))


def fly_astar(world: World, params: MissionParams, order: list[int] | None = None,
              grid: GridConfig | GridAstar | None = None,
              solver: NmpcSolver | None = None) -> Flight:
    """Grid A* legs (planned from the measured position) tracked by the mission's NMPC.

    ``grid``: the grid's configuration, or a :class:`GridAstar` already built over this world
    (reused). ``solver`` as in :func:`fly_apf_mpc`.
    """
    order = mission_order(world, params) if order is None else order
    planner = grid if isinstance(grid, GridAstar) else GridAstar(world, grid)
    return fly_mission(world, params, order=order, planner=planner,
                       tracker=NmpcTracker(params, world.dim, _reset(solver)))


def _reset(solver: NmpcSolver | None) -> NmpcSolver | None:
    if solver is not None:
        solver.reset()
    return solver


@dataclass
class PaperPlan:
    """The paper's APF over a tour: every leg planned from waypoint to waypoint (plan_paper)."""

    tour: np.ndarray
    """(n_legs + 1, dim), m: dock, targets in order, dock."""
    paths: list[np.ndarray]
    """Per leg: the descent's path (K, dim), m (up to where it stopped if it failed)."""
    reached: list[bool]
    """Per leg: the descent reached the goal without touching an obstacle."""
    reasons: list[str]
    """Per leg: '' or the failure reason."""
    plan_time_s: list[float]
    """Per leg: wall time of plan_paper, s."""

    @property
    def legs_reached(self) -> int:
        """Legs reached from the first one up to the first failure."""
        return next((k for k, ok in enumerate(self.reached) if not ok), len(self.reached))


def paper_apf_plan(world: World, params: MissionParams,
                   order: list[int] | None = None) -> PaperPlan:
    """Plan every leg of the tour with the paper's APF, as the paper chains them.

    Each leg starts at its waypoint (the goal of the previous one), all legs are planned
    (a failed leg does not stop the others, so per-leg failure rates can be counted).
    """
    order = mission_order(world, params) if order is None else order
    tour = np.vstack([world.dock, world.targets[order], world.dock])
    plan = PaperPlan(tour, [], [], [], [])
    for a, b in zip(tour[:-1], tour[1:]):
        wall0 = time.perf_counter()
        try:
            result = plan_paper(a, b, world.obstacle_centers, world.obstacle_radii,
                                params.apf)
            ok, reason, path = bool(result.reached), result.reason, result.path
        except ValueError as exc:
            ok, reason, path = False, str(exc), a[None]
        plan.plan_time_s.append(time.perf_counter() - wall0)
        plan.paths.append(path)
        plan.reached.append(ok)
        plan.reasons.append(reason)
    return plan


def fly_paper_apf(world: World, params: MissionParams, order: list[int] | None = None,
                  plan: PaperPlan | None = None) -> Flight:
    """The paper's APF path (:func:`paper_apf_plan`) tracked leg by leg by the PD tracker.

    Leg ``k`` of the flight tracks the ``k``-th planned path (the paper plans the chain
    first, then tracks it); the flight fails at the first leg the APF did not reach.
    """
    order = mission_order(world, params) if order is None else order
    plan = paper_apf_plan(world, params, order) if plan is None else plan
    calls = iter(range(len(plan.paths)))

    def planned(start: np.ndarray, goal: np.ndarray, centers: np.ndarray,
                radii: np.ndarray) -> LegPlan:
        k = next(calls)
        if not plan.reached[k]:
            return LegPlan(None, f'paper APF: {plan.reasons[k]}')
        return LegPlan(plan.paths[k])

    flight = fly_mission(world, params, order=order, planner=planned,
                         tracker=PdTracker(params, world.dim))
    # the planning happened in paper_apf_plan: account its time to the legs flown
    flight.leg_plan_s = [float(t) for t in plan.plan_time_s[:len(flight.leg_plan_s)]]
    return flight


@dataclass
class PaperMeasure:
    """The paper's APF measured as the paper measures it."""

    path: np.ndarray
    """The chained path (K, dim), m, up to the end of the first failed leg."""
    legs_reached: int
    """Legs whose descent reached the goal, from the first."""
    metrics: dict
    """metrics_from_recording of the path read as a trajectory sampled every dt."""


def paper_apf_measure(world: World, params: MissionParams, order: list[int] | None = None,
                      dt: float | None = None, plan: PaperPlan | None = None) -> PaperMeasure:
    """Chain the paper's APF legs and measure the path as the paper does (module docstring)."""
    order = mission_order(world, params) if order is None else order
    plan = paper_apf_plan(world, params, order) if plan is None else plan
    dt = params.nmpc.dt if dt is None else float(dt)
    reached = plan.legs_reached
    used = min(reached + 1, len(plan.paths))  # the failed leg's path is part of it
    path = np.vstack([plan.tour[:1]] + [p[1:] for p in plan.paths[:used]])
    n_legs = len(plan.tour) - 1
    rec = _sampled_recording(world, plan.tour, path, dt, reached, n_legs,
                             params.capture_radius_m)
    metrics = metrics_from_recording(rec, '<paper APF path>')
    times = [float(t) for t in plan.plan_time_s[:used]]
    metrics['headless'] = {'state': STATE_COMPLETE if reached == n_legs else STATE_FAILED,
                           'reason': next((r for r in plan.reasons if r), ''),
                           'plan_time_per_leg_s': times,
                           'compute_time_per_leg_s': times,
                           'compute_time_mission_s': float(sum(times))}
    return PaperMeasure(path, reached, metrics)


def _sampled_recording(world: World, tour: np.ndarray, path: np.ndarray, dt: float,
                       reached: int, n_legs: int, capture: float) -> Recording:
    """A path read as odometry every dt (backward-difference velocity, rest at the start)."""
    k = len(path)
    t = dt * np.arange(k)
    vel = np.zeros_like(path)
    vel[1:] = np.diff(path, axis=0) / dt
    acc = np.diff(vel, axis=0) / dt  # command k acts over [t_k, t_k+1]
    state = STATE_COMPLETE if reached == n_legs else STATE_FAILED
    values = {'state': state, 'leg': reached, 'legs_total': n_legs,
              'targets_visited': min(reached, n_legs - 1), 'targets_total': n_legs - 1,
              'capture_radius_m': float(capture), 'odom_stamp': int(round(t[-1] * NS_PER_S))}
    zeros = np.zeros(k, dtype=np.int64)
    return Recording(
        dock=as_xyz(world.dock[None])[0], targets=as_xyz(tour[1:-1]),
        obstacle_centers=as_xyz(world.obstacle_centers),
        obstacle_radii=np.asarray(world.obstacle_radii, dtype=float).copy(),
        legs=[as_xyz(path)], odom_t=t, odom_p=as_xyz(path), odom_v=as_xyz(vel),
        odom_log_ns=zeros, cmd_t=t[:-1], cmd_a=as_xyz(acc), cmd_log_ns=zeros[:-1],
        mission=[StatusSample(float(t[-1]), 0, values)])


# ---------------------------------------------------------------- lower bound

def delta_v_lower_bound(distance_m: float, duration_s: float,
                        a_max: float | None = None) -> float:
    """Minimum delta-v (m/s) of a rest-to-rest transfer over ``distance_m`` in ``duration_s``.

    ``a_max=None``: unbounded acceleration, ``2 d / T``. Else ``|a| <= a_max`` (m/s^2):
    ``a_max T - sqrt(a_max^2 T^2 - 4 a_max d)``; ValueError if ``a_max T^2 < 4 d`` (the
    transfer is impossible in that time).
    """
    d, big_t = float(distance_m), float(duration_s)
    if not math.isfinite(d) or d < 0.0:
        raise ValueError(f'distance_m must be a finite number >= 0, got {distance_m!r}')
    if not math.isfinite(big_t) or big_t <= 0.0:
        raise ValueError(f'duration_s must be a finite number > 0, got {duration_s!r}')
    if a_max is None:
        return 2.0 * d / big_t
    a = float(a_max)
    if not math.isfinite(a) or a <= 0.0:
        raise ValueError(f'a_max must be None or a finite number > 0, got {a_max!r}')
    disc = (a * big_t) ** 2 - 4.0 * a * d
    if disc < 0.0:
        raise ValueError(f'a rest-to-rest transfer of {d:g} m in {big_t:g} s needs '
                         f'|a| >= {4.0 * d / big_t ** 2:g} m/s^2 > a_max = {a:g}')
    return a * big_t - math.sqrt(disc)


def mission_lower_bound(flight: Flight, a_max_box: float) -> dict:
    """Sum of the per-leg lower bounds over the legs the flight completed.

    Leg ``k`` runs from the capture of the previous goal (the start for leg 0) to its own
    capture; ``d`` is the flown (odometry) path length, ``T`` the time between the two.
    ``a_max_box`` is the per-axis bound; the norm bound ``a_max_box sqrt(dim)`` is used.
    """
    a_norm = float(a_max_box) * math.sqrt(flight.dim)
    bounds = [0] + list(flight.capture_idx)
    pos = flight.x[:, :flight.dim]
    speed = np.linalg.norm(flight.x[:, flight.dim:], axis=1)
    unbounded, bounded, infeasible = [], [], 0
    for i0, i1 in zip(bounds[:-1], bounds[1:]):
        d = path_length(pos[i0:i1 + 1])
        big_t = float(flight.t[i1] - flight.t[i0])
        unbounded.append(delta_v_lower_bound(d, big_t))
        try:
            bounded.append(delta_v_lower_bound(d, big_t, a_norm))
        except ValueError:  # only possible thanks to non-zero boundary speeds
            bounded.append(unbounded[-1])
            infeasible += 1
    return {
        'delta_v_lower_bound_mps': float(sum(bounded)),
        'delta_v_lower_bound_unbounded_mps': float(sum(unbounded)),
        'per_leg_mps': [float(v) for v in bounded],
        'a_max_norm_mps2': a_norm,
        'legs': len(bounded),
        'legs_infeasible_at_rest': infeasible,
        'boundary_speed_mps': float(np.sum(speed[list(flight.capture_idx)])) if
        flight.capture_idx else 0.0,
    }


# ---------------------------------------------------------------- one method, one world

def method_metrics(method: str, world: World, params: MissionParams,
                   order: list[int] | None = None, grid: GridConfig | GridAstar | None = None,
                   paper_plan: PaperPlan | None = None,
                   solver: NmpcSolver | None = None,
                   paper_measure: PaperMeasure | None = None) -> tuple[dict, Flight]:
    """Fly ``method`` (one of :data:`METHODS`) and return (metrics dict, flight).

    The metrics are ``flight_metrics`` (the keys of ``metrics.json``) plus
    ``delta_v_lower_bound`` (:func:`mission_lower_bound`), the compute times of ``headless``
    at the top level (``compute_time_per_leg_s``, ``compute_time_mission_s``) and, for
    ``apf``, ``paper_measure`` (:func:`paper_apf_measure`'s metrics, the same keys);
    ``paper_plan`` reuses a :func:`paper_apf_plan`, ``paper_measure`` a
    :func:`paper_apf_measure`, ``solver`` an NmpcSolver (see :func:`fly_apf_mpc`).
    """
    if method not in METHODS:
        raise ValueError(f'unknown method {method!r}; known: {list(METHODS)}')
    order = mission_order(world, params) if order is None else order
    if method == 'apf_mpc':
        flight = fly_apf_mpc(world, params, order, solver)
    elif method == 'astar':
        flight = fly_astar(world, params, order, grid, solver)
    else:
        plan = paper_plan if paper_plan is not None else paper_apf_plan(world, params, order)
        flight = fly_paper_apf(world, params, order, plan)
    metrics = _with_compute_times(flight_metrics(flight, params.capture_radius_m))
    metrics['delta_v_lower_bound'] = mission_lower_bound(flight, params.a_max)
    if method == 'apf':
        measure = (paper_measure if paper_measure is not None
                   else paper_apf_measure(world, params, order, plan=plan))
        metrics['paper_measure'] = _with_compute_times(dict(measure.metrics))
    return metrics, flight


def _with_compute_times(metrics: dict) -> dict:
    """``metrics`` with the compute times of its ``headless`` entry at the top level."""
    for key in ('compute_time_per_leg_s', 'compute_time_mission_s'):
        metrics[key] = metrics['headless'][key]
    return metrics


# ---------------------------------------------------------------- one campaign world

ORDERINGS = ('polygon', 'tsp', 'tsp_obstacle')
REASON_CHARS = 160  # failure reasons are cut to this length in campaign records


@dataclass(frozen=True)
class CampaignTask:
    """One world of a Monte Carlo campaign (picklable: sent to worker processes)."""

    seed: int
    """Campaign seed."""
    index: int
    """World index: the world is ``generate_world(seed, index, generator)``."""
    generator: GeneratorConfig
    """How the world is drawn."""
    params: MissionParams
    """Mission parameters (config/mission.yaml)."""
    grid: GridConfig = field(default_factory=GridConfig)
    """A* grid tuning."""
    fly_orderings: bool = True
    """Also fly the apf_mpc mission in the tsp and tsp_obstacle orders (when they differ)."""


def campaign_world(task: CampaignTask) -> dict:
    """Evaluate every method and ordering on one generated world; a JSON-ready record.

    Planner rates use the legs of the polygon tour from waypoint to waypoint: the paper's
    ``plan_paper``, ``plan_leg``'s goal-scaled descent alone (``reached`` without the escape)
    and ``plan_leg`` complete, and grid A* (``astar_feasible``: every leg found). Flights:
    ``apf_mpc``, ``astar`` (NMPC) and ``apf`` (paper APF + PD) in the polygon order, and
    ``apf_mpc`` in the ``tsp`` and ``tsp_obstacle`` orders (an order equal to an already
    flown one reuses that flight: the loop is deterministic). The NMPC solver is built once
    per world: the first flight (``apf_mpc`` in the polygon order) uses it fresh, so it is
    bit-identical to a graph run; the later flights reuse it after ``reset()`` (round-off
    differences only, see :func:`fly_apf_mpc`). A world's record depends on nothing but the
    task, whichever process or machine evaluates it.
    """
    cpu0 = time.process_time()
    params = task.params
    if task.generator.dim != 2:
        raise ValueError('campaign worlds must be 2D: the paper\'s polygon ordering, the '
                         'baseline every method flies, is defined in 2D only')
    world = generate_world(task.seed, task.index, task.generator)
    centers, radii = world.obstacle_centers, world.obstacle_radii
    points = np.vstack([world.dock[None], world.targets])
    orders = {'polygon': mission_sequence(world.dock, world.targets, 'polygon')}
    poly = orders['polygon']
    cycle = [0] + [i + 1 for i in poly]
    tour_pairs = list(zip(cycle, cycle[1:] + [0]))

    plans: dict = {}
    wall0 = time.perf_counter()
    cost = obstacle_cost_matrix(points, centers, radii, params.apf, directed=tour_pairs,
                                results=plans)
    matrix_s = time.perf_counter() - wall0
    leg_results = [plans[pair] for pair in tour_pairs]
    paper = paper_apf_plan(world, params, poly)
    grid = GridAstar(world, task.grid)
    astar_ok = [grid(points[i], points[j], centers, radii).path is not None
                for i, j in tour_pairs]
    planners = {
        'paper_apf': _rate(paper.reached),
        'plan_leg_descent_only': _rate([r.reached and not r.used_escape
                                        for r in leg_results]),
        'plan_leg': _rate([r.reached for r in leg_results]),
        'astar_grid': _rate(astar_ok),
    }
    orders['tsp'] = mission_sequence(world.dock, world.targets, 'tsp')
    orders['tsp_obstacle'] = mission_sequence(world.dock, world.targets, 'tsp_obstacle',
                                              cost=cost)

    solver = NmpcSolver(params.nmpc, world.dim)
    methods = {}
    flights: dict[tuple[int, ...], dict] = {}
    base = orders[params.ordering] if params.ordering in orders else poly
    for method in ('apf_mpc', 'astar', 'apf'):  # apf_mpc first: the fresh solver
        metrics, _ = method_metrics(method, world, params, base, grid,
                                    paper if base == poly else None, solver)
        methods[method] = _summary(metrics)
        if method == 'apf_mpc':
            flights[tuple(base)] = methods[method]
    ordering = {}
    for name in ORDERINGS:
        order = orders[name]
        cyc = [0] + [i + 1 for i in order]
        entry = {'order': [int(i) for i in order],
                 'tour_length_m': tour_length(points[cyc]),
                 'planned_tour_length_m': tour_cost(cyc, cost)}
        key = tuple(order)
        if key not in flights and task.fly_orderings:
            metrics, _ = method_metrics('apf_mpc', world, params, order,
                                        solver=solver)
            flights[key] = _summary(metrics)
        if key in flights:
            entry['flight'] = flights[key]
        ordering[name] = entry
    return {
        'seed': task.seed, 'index': task.index,
        'n_targets': len(world.targets), 'n_obstacles': len(radii),
        'astar_feasible': all(astar_ok),
        'planners': planners,
        'methods': methods,
        'orderings': ordering,
        'obstacle_matrix_s': matrix_s,
        'cpu_s': time.process_time() - cpu0,
    }


def _rate(flags: list[bool]) -> dict:
    return {'legs': len(flags), 'legs_ok': int(sum(flags)), 'all_ok': bool(all(flags))}


def _summary(metrics: dict) -> dict:
    """The per-world numbers a campaign aggregates (a small subset of the metrics dict)."""
    head = metrics.get('headless', {})
    bound = metrics.get('delta_v_lower_bound', {})
    return {
        'success': bool(metrics['success']),
        'state': head.get('state'),
        'reason': str(head.get('reason', ''))[:REASON_CHARS],
        'targets_visited': metrics['targets_visited'],
        'targets_total': metrics['targets_total'],
        'collisions': metrics['collisions'],
        'min_clearance_m': metrics['min_clearance_m'],
        'delta_v_mps': metrics['delta_v_mps'],
        'path_length_m': metrics['path_length_m'],
        'mission_time_s': metrics['mission_time_s'],
        'compute_time_s': head.get('compute_time_mission_s'),
        'compute_time_per_leg_max_s': max(head.get('compute_time_per_leg_s') or [0.0]),
        'legs_used_escape': head.get('legs_used_escape', 0),
        'delta_v_lower_bound_mps': bound.get('delta_v_lower_bound_mps'),
    }


def _segments_clear(a: np.ndarray, b: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    margin: float) -> np.ndarray:
    """Whether each segment ``a``-``b[p]`` keeps ``margin`` from every sphere, shape (P,)."""
    b = np.atleast_2d(b)
    gaps = segment_gaps(np.broadcast_to(a, b.shape), b, centers, radii)  # (P, S), m
    return np.all(gaps >= margin, axis=-1)


def _fmt(p: np.ndarray) -> str:
    return '[' + ', '.join(f'{v:.3f}' for v in p) + ']'


__all__ = [
    'METHODS', 'GridConfig', 'GridAstar', 'mission_order', 'PaperPlan', 'paper_apf_plan',
    'fly_apf_mpc', 'fly_astar', 'fly_paper_apf', 'PaperMeasure', 'paper_apf_measure',
    'delta_v_lower_bound', 'mission_lower_bound', 'method_metrics', 'ORDERINGS',
    'CampaignTask', 'campaign_world',
]
