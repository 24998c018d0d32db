"""Target queue ordering: the paper's polygon algorithm (Algorithm 1) and shortest tours.

Methods (:data:`ORDERING_METHODS`, the ``ordering`` parameter of the queue node):

* ``polygon`` (default): the paper's Algorithm 1, described below; 2D only.
* ``tsp``: the shortest closed tour through the dock and the targets under straight-line
  distances (the paper's future work: "the shortest polygonal total edge length"), from the
  ``fast-tsp`` library (MIT licence): exact (Held-Karp) for up to
  :data:`TSP_EXACT_MAX_POINTS` points, its local search (Or-opt / Lin-Kernighan style, stopped
  on convergence or after :data:`TSP_TIME_BUDGET_S`) above. fast-tsp takes integer costs
  below 2^16: costs are scaled so the largest is :data:`TSP_COST_LEVELS` and rounded, so the
  tour is optimal up to half a level per edge (about 0.1 mm per edge in a 10 m field).
* ``tsp_obstacle``: the same solver on obstacle-aware costs: the length of the leg the
  project's planner (``apf_planner.apf.plan_leg``) plans between every pair of points
  (:func:`obstacle_cost_matrix`; one plan per unordered pair, used in both directions, since
  fast-tsp needs a symmetric matrix). 2D and 3D.

Both TSP methods work in 2D and 3D.

The polygon method splits the points by the line through the minimum-x and the maximum-x point,
visits the points strictly above that line by ascending x, then the points below or on it by
descending x, and closes the loop. Every point strictly above lies in the open upper half-plane
and every other point in the closed lower one, and each chain is x-monotone, so the closed
polygon has no two crossing edges.

Ties and degenerate cases (not specified by the paper, fixed here so results are repeatable):

* minimum-x point: the lowest y among the points of minimum x; maximum-x point: the highest y
  among the points of maximum x;
* "above" is decided with the exact sign of a cross product (no slope division, so a vertical
  line is no special case): a point on the line counts as below, as in the paper's ``else``;
* equal x inside a chain: the upper chain goes by ascending y, the lower chain by descending y;
* all points on one vertical line: they all count as below and are visited top to bottom (the
  only closed tour of collinear points retraces itself).

The dock takes part in the polygon like any other point; the cycle is then rotated so that it
starts and ends at the dock, which keeps the polygon (and its non-crossing property) unchanged.
"""
from __future__ import annotations

from typing import Iterable

import fast_tsp
import numpy as np

from apf_planner.apf import ApfConfig, plan_leg
from debris_core.geometry import path_length

ORDERING_METHODS = ('polygon', 'tsp', 'tsp_obstacle')
TSP_EXACT_MAX_POINTS = 20  # fast-tsp solves up to this many points exactly (Held-Karp)
TSP_COST_LEVELS = 65535  # fast-tsp's costs are uint16: the largest cost maps to this
TSP_TIME_BUDGET_S = 2.0  # s wall, local-search budget above TSP_EXACT_MAX_POINTS points
UNREACHABLE_FACTOR = 2.0  # an unplannable pair costs this times the sum of all planned legs


def polygon_order(points: np.ndarray) -> np.ndarray:
    """Return the paper's polygon visiting order of ``points`` (shape ``(n, 2)``), as indices.

    The order is a cycle without the closing repetition: the tour is ``order + order[:1]``.
    """
    pts = _as_points(points)
    if pts.shape[1] != 2:
        raise ValueError(f'polygon ordering is defined for 2D points, got dim {pts.shape[1]}: '
                         f"use ordering 'tsp' or 'tsp_obstacle' in 3D")
    n = len(pts)
    x, y = pts[:, 0], pts[:, 1]
    # lexsort sorts by the last key first.
    i_min = int(np.lexsort((y, x))[0])          # min x, then lowest y
    i_max = int(np.lexsort((-y, -x))[0])        # max x, then highest y
    a, b = pts[i_min], pts[i_max]
    cross = (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
    above = np.flatnonzero(cross > 0.0)
    below = np.flatnonzero(~(cross > 0.0))
    above = above[np.lexsort((y[above], x[above]))]       # ascending x, then ascending y
    below = below[np.lexsort((-y[below], -x[below]))]     # descending x, then descending y
    order = np.concatenate([above, below]).astype(int)
    assert len(order) == n
    return order


def tsp_order(points: np.ndarray, cost: np.ndarray | None = None,
              time_budget_s: float = TSP_TIME_BUDGET_S) -> np.ndarray:
    """Return the shortest closed tour through ``points`` (n, dim) as indices, from index 0.

    ``cost`` (n, n), symmetric, non-negative, finite, zero diagonal, replaces the
    straight-line distances (see :func:`obstacle_cost_matrix`); ``time_budget_s`` bounds the
    local search above :data:`TSP_EXACT_MAX_POINTS` points. The order is a cycle without
    the closing repetition and starts at point 0. Its direction is fixed so that equal tours
    compare equal: in 2D clockwise like the polygon tour (negative signed area), in 3D the
    direction whose second point has the smaller index.
    """
    pts = _as_points(points)
    n = len(pts)
    if cost is None:
        cost = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    cost = np.asarray(cost, dtype=float)
    if cost.shape != (n, n):
        raise ValueError(f'cost must have shape ({n}, {n}) to match the points, '
                         f'got {cost.shape}')
    if not np.all(np.isfinite(cost)) or np.any(cost < 0.0):
        raise ValueError('cost must be finite and >= 0')
    if not np.allclose(cost, cost.T, rtol=0.0, atol=1e-12) or np.any(np.diag(cost) != 0.0):
        raise ValueError('cost must be symmetric with a zero diagonal')
    if n <= 3:  # every cycle through <= 3 points has the same length
        return np.arange(n)
    top = float(np.max(cost))
    scale = TSP_COST_LEVELS / top if top > 0.0 else 0.0
    levels = np.rint(cost * scale).astype(np.int64)
    if n <= TSP_EXACT_MAX_POINTS:
        tour = fast_tsp.solve_tsp_exact(levels.tolist())
    else:
        if not (isinstance(time_budget_s, (int, float)) and time_budget_s > 0.0):
            raise ValueError(f'time_budget_s must be a number > 0, got {time_budget_s!r}')
        tour = fast_tsp.find_tour(levels.tolist(), duration_seconds=float(time_budget_s),
                                  stop_when_converged=True)
    order = np.asarray(tour, dtype=int)
    k = int(np.flatnonzero(order == 0)[0])
    order = np.roll(order, -k)
    if sorted(order.tolist()) != list(range(n)):  # guard against a malformed answer
        raise ValueError(f'fast-tsp returned an invalid tour {order.tolist()}')
    return _orient(order, pts)


def _orient(order: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """The cycle ``order`` (starting at 0) or its reverse, by the direction rule above."""
    reverse = np.concatenate([order[:1], order[1:][::-1]])
    if pts.shape[1] == 2:
        p = pts[order]
        area2 = float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
        return reverse if area2 > 0.0 else order
    return reverse if reverse[1] < order[1] else order


def obstacle_cost_matrix(points: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                         cfg: ApfConfig | None = None,
                         directed: Iterable[tuple[int, int]] = (),
                         results: dict | None = None) -> np.ndarray:
    """Planned leg lengths (m) between every pair of ``points`` around the spheres.

    ``plan_leg`` is run once per unordered pair, from the lower index to the higher one unless
    ``(i, j)`` is listed in ``directed`` (then from ``i`` to ``j``), and its path length is
    used both ways. A pair the planner cannot connect costs :data:`UNREACHABLE_FACTOR` times
    the sum of all planned lengths (a tour avoids it when it can), so the matrix stays finite
    for the solver. If ``results`` is a dict, it receives ``{(i, j): ApfResult}`` of every
    plan, keyed in the direction planned.
    """
    pts = _as_points(points)
    n = len(pts)
    chosen = {(min(i, j), max(i, j)): (int(i), int(j)) for i, j in directed}
    cost = np.zeros((n, n))
    unreachable = []
    for lo in range(n):
        for hi in range(lo + 1, n):
            i, j = chosen.get((lo, hi), (lo, hi))
            result = plan_leg(pts[i], pts[j], centers, radii, cfg)
            if results is not None:
                results[(i, j)] = result
            if result.reached:
                length = path_length(result.path)
                cost[i, j] = cost[j, i] = length
            else:
                unreachable.append((i, j))
    if unreachable:
        penalty = UNREACHABLE_FACTOR * max(float(np.sum(cost)) / 2.0, 1.0)
        for i, j in unreachable:
            cost[i, j] = cost[j, i] = penalty
    return cost


def mission_sequence(dock: np.ndarray, targets: np.ndarray, method: str = 'polygon', *,
                     centers: np.ndarray | None = None, radii: np.ndarray | None = None,
                     apf_config: ApfConfig | None = None,
                     cost: np.ndarray | None = None) -> list[int]:
    """Return the target indices in visiting order for a tour that starts and ends at the dock.

    ``method`` is one of :data:`ORDERING_METHODS`. ``tsp_obstacle`` needs the spheres
    (``centers`` (m, dim), ``radii`` (m,)) and plans with ``apf_config`` (default
    ``ApfConfig()``), unless ``cost`` gives the (n + 1, n + 1) matrix of
    :func:`obstacle_cost_matrix` over ``[dock, *targets]`` already.
    """
    if method not in ORDERING_METHODS:
        raise ValueError(f'unknown ordering method {method!r}; known: {list(ORDERING_METHODS)}')
    dock = np.asarray(dock, dtype=float).reshape(1, -1)
    tg = _as_points(targets)
    if dock.shape[1] != tg.shape[1]:
        raise ValueError(f'dock has {dock.shape[1]} coordinates, targets have {tg.shape[1]}')
    points = np.vstack([dock, tg])
    if method == 'polygon':
        order = polygon_order(points)
    elif method == 'tsp':
        order = tsp_order(points)
    else:
        if cost is None:
            if centers is None or radii is None:
                raise ValueError("ordering 'tsp_obstacle' needs the obstacles: pass centers "
                                 "and radii (or a precomputed cost matrix)")
            cost = obstacle_cost_matrix(points, centers, radii, apf_config)
        order = tsp_order(points, cost)
    k = int(np.flatnonzero(order == 0)[0])
    rotated = np.roll(order, -k)
    return [int(i) - 1 for i in rotated[1:]]


def tour_cost(order: list[int] | np.ndarray, cost: np.ndarray) -> float:
    """Cost of the closed tour ``order`` (indices into ``cost``, cycle without repetition)."""
    idx = np.asarray(order, dtype=int)
    cost = np.asarray(cost, dtype=float)
    return float(np.sum(cost[idx, np.roll(idx, -1)]))


def tour_length(points: np.ndarray) -> float:
    """Length of the closed tour through ``points`` in the given order (m)."""
    pts = _as_points(points)
    return float(np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1).sum())


def _as_points(points: np.ndarray) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or len(pts) == 0:
        raise ValueError(f'points must be a non-empty (n, dim) array, got shape {pts.shape}')
    if not np.all(np.isfinite(pts)):
        raise ValueError('points must be finite (NaN or Inf found)')
    return pts
