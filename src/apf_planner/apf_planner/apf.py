"""Artificial potential field (APF) planning of one leg around spherical debris.

The paper's planner (section III.B, eq. 1-6)
--------------------------------------------
* Attraction (eq. 1-2, ``p = 2``): ``U_att(x) = ||x - x_goal||^2``,
  ``grad U_att = 2 (x - x_goal)``.
* Repulsion of sphere ``i`` (eq. 3-4), with ``d_i(x) = ||x - c_i|| - r_i`` the distance to the
  sphere *surface* and ``d_0`` the distance of influence::

      U_rep,i = 1/2 (1/d_i - 1/d_0)^2          if 0 < d_i < d_0   (case A)
              = 0                              if d_i >= d_0      (case B)
              undefined (+inf here)            if d_i <= 0        (case C, inside)
      grad U_rep,i = -(1/d_i - 1/d_0) / d_i^2 * grad d_i,   grad d_i = (x - c_i) / ||x - c_i||

  Eq. 3 as typeset squares the wrong term (``1/d_0^2`` inside a bracket that is not squared);
  eq. 4 is the exact derivative of the standard ``1/2 (1/d_i - 1/d_0)^2`` written above, so
  that standard form is implemented (and eq. 4's ``1/d_0^2`` typo read as ``1/d_0``).
* Total (eq. 5-6): ``U = U_att + alpha sum_i U_rep,i``; descent
  ``x_{k+1} = x_k - eps grad U(x_k)`` with the paper's ``eps = 0.01``, 400 steps and
  ``d_0 = 1 m``.  :func:`plan_paper` runs exactly this (optionally clipping one step's length).

The project's complete planner (:func:`plan_leg`)
------------------------------------------------
1. Every sphere is inflated by ``safety_margin`` (the potentials see radius ``r_i + margin``),
   and every descent step is shortened to at most half the distance to the nearest inflated
   surface (and to ``max_step_length``): the open ball of that radius around ``x_k`` is free,
   so no step can jump into or through an inflated sphere, however large the gradient.
2. Goal-scaled repulsion (S. S. Ge and Y. J. Cui, "New potential functions for mobile robot
   path planning", IEEE T-RA 16(5), 2000): ``U_rep,i`` is multiplied by a factor that
   vanishes at the goal. Ge & Cui use ``rho^n`` (``rho = ||x - x_goal||``); far from the goal
   that multiplies the repulsion by up to ~100 in a 10 m field and creates new local minima
   between neighbouring spheres, so by default the factor is saturated,
   ``rho^n / (rho^n + L^n)`` (``n = goal_scaling_exponent = 2``, ``L = goal_scaling_length =
   1 m``): Ge & Cui's ``(rho/L)^n`` near the goal, the paper's field far from it
   (``goal_scaling_length=None`` selects the plain ``rho^n``). Either way the total potential
   is >= 0 and zero only at the goal, so a goal inside an obstacle's influence distance (where
   the paper's field has its minimum displaced away from the goal) is the global minimum.
3. The descent runs up to ``leg_max_steps`` steps (the paper's 400 cut long legs that are
   still converging geometrically, 2 % of the remaining distance per step) and stops early
   when it stalls (net motion below ``stall_distance`` over ``stall_window`` steps): a true
   local minimum, such as a sphere head-on on the straight line, where the field is
   symmetric and the descent converges to a saddle, or an oscillation.
4. Escape (``escape='graph'``): a visibility graph is built with networkx. Its nodes are the
   start, the goal and points just outside every inflated sphere (a circumscribing 32-gon in
   2D, a 64-point Fibonacci shell scaled so that chords to the nearest neighbours clear the
   sphere in 3D); nodes inside another inflated sphere are dropped; an edge joins two nodes
   whose straight segment clears every inflated sphere (exact segment-vs-sphere test) and
   weighs its length. ``networkx.astar_path`` (Euclidean heuristic) gives the subgoals. The APF
   then runs from subgoal to subgoal; a sub-leg hands over to the following subgoal as soon as
   the straight segment to it is clear (string pulling, so the path does not visit every
   ring point), and a sub-leg that fails is replaced by its straight segment, which is clear
   by construction. No route in the graph means the goal is unreachable (e.g. enclosed by
   overlapping spheres): the result says so and carries no path. The graph is
   resolution-complete: a passage narrower than the ring offset (< 1 % of the inflated radius
   in 2D, about 11 % in 3D) is not found.
5. The whole path is verified with :func:`path_is_clear` (every segment against every inflated
   sphere) before ``reached=True`` is returned, and thinned: points closer than
   ``thin_distance`` to the previously kept one are dropped (the geometric convergence near
   the goal produces many sub-millimetre steps); the path ends exactly at the goal.

Only the spheres that matter enter a leg's work (exact candidate filters, so the results are
those of the computation over every sphere, to the last bit):

* a descent step needs the spheres within the influence distance (and, for the step limit,
  within ``max_step_length / SAFE_STEP_FRACTION``) of ``x``: from ``INDEX_MIN_SPHERES`` spheres
  on, a ``scipy.spatial.cKDTree`` over the centres gives the spheres within that reach plus a
  skin of ``VERLET_SKIN_M`` of a reference point, reused until ``x`` has moved half the skin
  from it (a Verlet list); the hand-over test of a sub-leg likewise keeps the spheres near the
  segment from the reference point to the next subgoal;
* the escape graph is built lazily: the shortest route of length ``L`` only visits nodes
  ``p`` with ``|p - start| + |p - goal| <= L`` (an ellipse with the leg's ends as foci), so
  the graph holds only the nodes inside the ellipse of a length budget (first
  ``ESCAPE_FIRST_DETOUR`` times the straight distance) and its edges are checked against the
  spheres reaching into the ellipse only. A route no longer than the budget is the shortest
  route of the complete graph (and A* returns the very same node sequence: the nodes left out
  are never expanded); a longer route sets the budget to its length and the graph is rebuilt
  once; no route doubles the budget, up to the ellipse that holds every node (the complete
  graph, so an unreachable goal is still reported as before);
* the path checks (clearance, verification) compute the exact minimum over the spheres that
  can be nearer than an upper bound of it (the nearest centre of every path point).

All positions are metres in one fixed frame (``map``), in 2D or 3D.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from debris_core.checks import check_obstacles, is_finite_real, is_positive_real
from debris_core.config import setting
from debris_core.dynamics import SUPPORTED_DIMS
from debris_core.geometry import path_clearance as _clearance
from debris_core.geometry import segment_gaps as _segment_gaps

ESCAPE_MODES = ('none', 'graph')
SAFE_STEP_FRACTION = 0.5  # a plan_leg step is at most this fraction of the free-ball radius
RING_POINTS_2D = 32  # graph nodes per circle in 2D (circumscribing polygon)
SHELL_POINTS_3D = 64  # graph nodes per sphere in 3D (Fibonacci shell)
RING_GAP_M = 1e-3  # m, graph nodes lie this far outside the circumscribing ring/shell
PAIR_CHUNK = 4096  # node pairs per vectorized visibility check (bounds the memory)
OSCILLATION_RATIO = 5.0  # stall window path length / stall_distance above this: oscillation
BALANCE_RATIO = 0.1  # |grad U| below this fraction of |grad U_att|: stationary point
INDEX_MIN_SPHERES = 24  # from this many spheres on, candidates come from a cKDTree (else all)
VERLET_SKIN_M = 1.0  # m, a descent's candidates hold until x moves half this from their centre
ESCAPE_FIRST_DETOUR = 1.2  # first escape graph: routes up to this times the straight distance
ELLIPSE_SLACK = 1e-9  # relative and absolute (m) slack of the escape graph's node selection
ROUTE_SLACK = 1e-12  # relative and absolute (m): a route this close to the budget is accepted
FILTER_SLACK_M = 1e-9  # m, candidate filters keep spheres this much beyond their exact reach
CLEARANCE_CHUNK = 32  # path segments per bounding box of the clearance's candidate query
SEGMENT_SAMPLES = 64  # query points along a long segment at most (the candidate tube)
SEQUENTIAL_TERMS = 3  # sums of up to this many products: in order in Python (NumPy's result)


@dataclass(frozen=True)
class ApfConfig:
    """Tuning of the APF planners (paper defaults where the paper gives them)."""

    step_size: float = setting(0.01, range=(0.0, 1.0e3))
    """eps of the descent ``x_{k+1} = x_k - eps grad U`` (paper: 0.01); steps are eps |grad U|."""
    max_steps: int = setting(400, range=(1, 10_000_000))
    """Steps of plan_paper's descent before giving up (paper: 400)."""
    leg_max_steps: int = setting(2000, range=(1, 10_000_000))
    """Steps per plan_leg (sub-)leg; the stall test ends true local minima much earlier."""
    influence_distance: float = setting(1.0, range=(0.0, 1.0e6))
    """m, distance of influence d_0 from a sphere surface (paper: 1)."""
    repulsion_gain: float = setting(1.0, range=(0.0, 1.0e15))
    """alpha of eq. 5-6, repulsion against attraction (paper: unstated; 1 keeps ~0.5 m off)."""
    goal_tolerance: float = setting(0.02, range=(0.0, 1.0e6))
    """m, the goal counts as reached when ``||x - goal||`` is below this."""
    max_step_length: float = setting(0.1, range=(0.0, 1.0e6))
    """m, clip of one descent step (plan_leg always; plan_paper only if paper_clip_step)."""
    safety_margin: float = setting(0.1, range=(0.0, 1.0e6))
    """m, plan_leg keeps at least this clearance from every sphere surface."""
    goal_scaled_repulsion: bool = True
    """plan_leg: scale the repulsion down near the goal (Ge & Cui) so the goal is the minimum."""
    goal_scaling_exponent: float = setting(2.0, range=(1.0, 16.0))
    """n of the goal scaling; > 1 keeps the potential differentiable at the goal (<= 16: rho^n
    of a world-sized rho stays far from overflow)."""
    goal_scaling_length: float | None = 1.0
    """m, L of the saturated scaling rho^n / (rho^n + L^n); None: Ge & Cui's plain rho^n."""
    escape: str = setting('graph', choices=ESCAPE_MODES)
    """plan_leg fallback for true local minima: 'none' (paper) or 'graph' (visibility graph)."""
    stall_window: int = setting(50, range=(1, 1_000_000))
    """Steps over which plan_leg measures the net motion to detect a stall."""
    stall_distance: float = setting(0.005, range=(0.0, 1.0e6))
    """m, net motion over stall_window below this is a stall (local minimum or oscillation)."""
    thin_distance: float = setting(1e-3, range=(0.0, 1.0e6))
    """m, plan_leg drops path points closer than this to the previously kept point."""
    paper_clip_step: bool = False
    """plan_paper clips each step to max_step_length (the paper does not)."""

    def __post_init__(self) -> None:
        """Check every field; raise ValueError naming the field and the rule."""
        for name in ('step_size', 'influence_distance', 'goal_tolerance', 'max_step_length',
                     'stall_distance'):
            value = getattr(self, name)
            if not is_positive_real(value):
                raise ValueError(f'ApfConfig.{name} must be a finite number > 0, got {value!r}')
        for name in ('repulsion_gain', 'safety_margin', 'thin_distance'):
            value = getattr(self, name)
            if not is_finite_real(value) or value < 0.0:
                raise ValueError(f'ApfConfig.{name} must be a finite number >= 0, got {value!r}')
        for name in ('max_steps', 'leg_max_steps', 'stall_window'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f'ApfConfig.{name} must be an integer >= 1, got {value!r}')
        for name in ('goal_scaled_repulsion', 'paper_clip_step'):
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f'ApfConfig.{name} must be a bool, got {value!r}')
        value = self.goal_scaling_exponent
        if not is_finite_real(value) or value <= 1.0:
            raise ValueError(f'ApfConfig.goal_scaling_exponent must be a finite number > 1, '
                             f'got {value!r}')
        value = self.goal_scaling_length
        if value is not None and (not is_finite_real(value)
                                  or value <= 0.0):
            raise ValueError(f'ApfConfig.goal_scaling_length must be None or a finite number '
                             f'> 0 m, got {value!r}')
        if self.escape not in ESCAPE_MODES:
            raise ValueError(f'ApfConfig.escape must be one of {ESCAPE_MODES}, '
                             f'got {self.escape!r}')
        if self.thin_distance >= self.goal_tolerance:
            raise ValueError(f'ApfConfig.thin_distance must be < goal_tolerance '
                             f'({self.goal_tolerance!r}), got {self.thin_distance!r}')


@dataclass(frozen=True)
class ApfResult:
    """Outcome of planning one leg."""

    path: np.ndarray
    """Waypoints, shape (K, dim), m: starts at the start, ends exactly at the goal if reached."""
    reached: bool
    """True if the path reaches the goal (plan_leg: and is verified collision-free)."""
    reason: str
    """'' on success, else a one-line reason (local minimum at ..., start inside ..., ...)."""
    iterations: int
    """Descent steps taken in total (all attempts and sub-legs)."""
    used_escape: bool
    """True if plan_leg's path comes from the graph escape rather than the plain descent."""
    min_clearance_m: float = math.inf
    """m, smallest distance of the path to a (non-inflated) sphere surface; < 0: collision."""
    direct_failure: str = ''
    """plan_leg: why the plain descent failed before the escape took over ('' if it did not)."""


# ---------------------------------------------------------------- potentials (eq. 1-6)

def attractive_potential(x: np.ndarray, goal: np.ndarray) -> np.ndarray | float:
    """Eq. 1: ``||x - goal||^2``; ``x`` is one point ``(dim,)`` or a batch ``(N, dim)``."""
    x, goal = _check_x_goal(x, goal)
    return _scalar_or_array(np.sum((x - goal) ** 2, axis=-1))


def attractive_gradient(x: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Eq. 2 with ``p = 2``: ``2 (x - goal)``, same shape as ``x``."""
    x, goal = _check_x_goal(x, goal)
    return 2.0 * (x - goal)


def repulsive_potential(x: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                        influence: float, goal: np.ndarray | None = None,
                        goal_exponent: float = 2.0,
                        goal_length: float | None = None) -> np.ndarray | float:
    """Eq. 3 summed over the spheres: ``sum_i 1/2 (1/d_i - 1/d_0)^2`` inside the influence.

    ``d_i`` is the distance to the surface of sphere ``i``. With ``goal`` given, the sum is
    scaled by ``rho^n`` (Ge & Cui; ``rho = ||x - goal||``, ``n = goal_exponent``) or, with
    ``goal_length = L`` given, by the saturated ``rho^n / (rho^n + L^n)``. Points inside or on
    a sphere (eq. 3 case C, undefined) give ``+inf``. ``x``: ``(dim,)`` or ``(N, dim)``.
    """
    x, centers, radii, goal = _check_field_args(x, centers, radii, influence, goal,
                                                goal_exponent, goal_length)
    u, _ = _repulsion(x, centers, radii, influence, goal, goal_exponent, goal_length,
                      need_grad=False)
    return _scalar_or_array(u)


def repulsive_gradient(x: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                       influence: float, goal: np.ndarray | None = None,
                       goal_exponent: float = 2.0,
                       goal_length: float | None = None) -> np.ndarray:
    """Eq. 4 summed over the spheres (gradient of :func:`repulsive_potential`).

    Raises ValueError for a point inside or on a sphere, where eq. 4 is undefined (case C).
    """
    x, centers, radii, goal = _check_field_args(x, centers, radii, influence, goal,
                                                goal_exponent, goal_length)
    _raise_if_inside(x, centers, radii)
    _, grad = _repulsion(x, centers, radii, influence, goal, goal_exponent, goal_length,
                         need_grad=True)
    return grad


def total_potential(x: np.ndarray, goal: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    cfg: ApfConfig | None = None) -> np.ndarray | float:
    """Eq. 5: ``U_att + alpha sum_i U_rep,i`` (goal-scaled if ``cfg.goal_scaled_repulsion``).

    The radii are used as given: plan_leg passes them inflated by ``cfg.safety_margin``.
    """
    cfg = _check_cfg(cfg)
    x, centers, radii, goal = _check_field_args(x, centers, radii, cfg.influence_distance,
                                                goal, cfg.goal_scaling_exponent)
    u_rep, _ = _repulsion(x, centers, radii, cfg.influence_distance,
                          goal if cfg.goal_scaled_repulsion else None,
                          cfg.goal_scaling_exponent, cfg.goal_scaling_length,
                          need_grad=False)
    return _scalar_or_array(np.sum((x - goal) ** 2, axis=-1) + cfg.repulsion_gain * u_rep)


def total_gradient(x: np.ndarray, goal: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                   cfg: ApfConfig | None = None) -> np.ndarray:
    """Eq. 6: gradient of :func:`total_potential`; ValueError inside or on a sphere."""
    cfg = _check_cfg(cfg)
    x, centers, radii, goal = _check_field_args(x, centers, radii, cfg.influence_distance,
                                                goal, cfg.goal_scaling_exponent)
    _raise_if_inside(x, centers, radii)
    return _total_grad(x, goal, centers, radii, cfg, cfg.goal_scaled_repulsion)


# ---------------------------------------------------------------- planners

def plan_paper(start: np.ndarray, goal: np.ndarray, centers: np.ndarray, radii: np.ndarray,
               cfg: ApfConfig | None = None) -> ApfResult:
    """Run the paper's planner exactly: eq. 1-6 descent, no goal scaling, no escape.

    Each step is ``-eps grad U`` (clipped to ``max_step_length`` only if
    ``cfg.paper_clip_step``) on the non-inflated spheres, for at most ``max_steps`` steps.
    The descent stops at the goal or at the first step whose segment enters a sphere (where
    the potential is undefined). On failure ``path`` holds the descent up to where it stopped
    (for plots and benchmarks; it must not be flown). The path is not thinned (one point per
    step, as the paper counts waypoints). Raises ValueError on bad input or a goal inside a
    sphere; a start inside a sphere is a reported failure.
    """
    cfg = _check_cfg(cfg)
    start, goal, centers, radii = _check_problem(start, goal, centers, radii)
    _raise_if_goal_inside(goal, centers, radii, 0.0)
    blocked = _start_blocked(start, centers, radii, 0.0)
    if blocked:
        return ApfResult(start[None, :].copy(), False, blocked, 0, False,
                         _clearance(start[None, :], centers, radii))
    clip = cfg.max_step_length if cfg.paper_clip_step else math.inf
    points, status, iters = _descend(start, goal, _Spheres(centers, radii), cfg, scaled=False,
                                     safe=False, clip=clip, max_steps=cfg.max_steps,
                                     stall_exit=False)
    reached = status == 'reached'
    if reached and np.linalg.norm(points[-1] - goal) > 0.0:
        points.append(goal.copy())
    path = np.array(points)
    reason = '' if reached else _describe_failure(path, goal, status, cfg, centers, radii,
                                                  scaled=False, max_steps=cfg.max_steps)
    return ApfResult(path, reached, reason, iters, False, _clearance(path, centers, radii))


def plan_leg(start: np.ndarray, goal: np.ndarray, centers: np.ndarray, radii: np.ndarray,
             cfg: ApfConfig | None = None) -> ApfResult:
    """Plan one collision-free leg (the project's complete planner, see the module docstring).

    Returns ``reached=True`` only with a path that keeps ``cfg.safety_margin`` from every
    sphere surface (checked with :func:`path_is_clear`) and ends exactly at the goal. A start
    inside an inflated sphere, a local minimum with ``escape='none'`` or an unreachable goal
    give ``reached=False``, a one-line ``reason`` and a path holding only the start. Raises
    ValueError on bad input (shapes, NaN, non-positive radii) or a goal inside an inflated
    sphere.
    """
    cfg = _check_cfg(cfg)
    start, goal, centers, radii = _check_problem(start, goal, centers, radii)
    margin = cfg.safety_margin
    _raise_if_goal_inside(goal, centers, radii, margin)
    only_start = start[None, :].copy()
    blocked = _start_blocked(start, centers, radii, margin)
    if blocked:
        return ApfResult(only_start, False, blocked, 0, False,
                         _clearance(only_start, centers, radii))
    spheres = _Spheres(centers, radii)
    inflated = spheres.with_radii(radii + margin)

    points, status, iters = _descend(start, goal, inflated, cfg,
                                     scaled=cfg.goal_scaled_repulsion, safe=True,
                                     clip=cfg.max_step_length, max_steps=cfg.leg_max_steps,
                                     stall_exit=True)
    if status == 'reached':
        if np.linalg.norm(points[-1] - goal) > 0.0:
            points.append(goal.copy())
        path = _verified(np.array(points), spheres, cfg)
        if path is not None:
            return ApfResult(path, True, '', iters, False, spheres.clearance(path))
        direct_failure = 'descent path failed the clearance check'
    else:
        direct_failure = _describe_failure(np.array(points), goal, status, cfg, centers,
                                           inflated.radii, scaled=cfg.goal_scaled_repulsion,
                                           max_steps=cfg.leg_max_steps)
    if cfg.escape == 'none':
        return ApfResult(only_start, False, direct_failure, iters, False,
                         _clearance(only_start, centers, radii), direct_failure)

    route, n_nodes = _graph_route(start, goal, inflated)
    if route is None:
        reason = (f'goal unreachable: no collision-free route from {_fmt(start)} to '
                  f'{_fmt(goal)} around the obstacles inflated by {margin:g} m '
                  f'(visibility graph of {n_nodes} nodes; plain descent: {direct_failure})')
        return ApfResult(only_start, False, reason, iters, False,
                         _clearance(only_start, centers, radii), direct_failure)
    points, sub_iters = _follow_route(route, inflated, cfg)
    iters += sub_iters
    path = _verified(np.array(points), spheres, cfg)
    if path is None:  # APF sub-legs failed the final check: fly the graph route itself
        straight = [route[0]]
        for a, b in zip(route[:-1], route[1:]):
            straight.extend(_straight(a, b, cfg.max_step_length))
        path = _verified(np.array(straight), spheres, cfg)
    if path is None:
        reason = 'internal error: the escape route failed the clearance check'
        return ApfResult(only_start, False, reason, iters, True,
                         _clearance(only_start, centers, radii), direct_failure)
    return ApfResult(path, True, '', iters, True, spheres.clearance(path), direct_failure)


def plan_legs(points: np.ndarray, centers: np.ndarray, radii: np.ndarray,
              cfg: ApfConfig | None = None, paper: bool = False) -> list[ApfResult]:
    """Plan every leg between consecutive rows of ``points`` (shape (M >= 2, dim)).

    Each leg starts at its waypoint (as the paper chains them: the goal of one leg is the
    start of the next). ``paper=True`` uses :func:`plan_paper`, else :func:`plan_leg`.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise ValueError(f'points must have shape (M >= 2, dim), got {pts.shape}')
    planner = plan_paper if paper else plan_leg
    return [planner(a, b, centers, radii, cfg) for a, b in zip(pts[:-1], pts[1:])]


# ---------------------------------------------------------------- path checks

def path_clearance(path: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> float:
    """Smallest distance (m) from any path segment to any sphere surface; < 0: collision.

    Exact segment-vs-sphere distance over every segment (a one-point path is the point);
    ``+inf`` without obstacles.
    """
    path, centers, radii = _check_path_args(path, centers, radii)
    return _Spheres(centers, radii).clearance(path)


def path_is_clear(path: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                  margin: float = 0.0) -> bool:
    """True if every segment of ``path`` keeps at least ``margin`` m from every sphere surface."""
    if not is_finite_real(margin) or margin < 0.0:
        raise ValueError(f'margin must be a finite number >= 0 m, got {margin!r}')
    path, centers, radii = _check_path_args(path, centers, radii)
    return bool(_Spheres(centers, radii).clearance(path) >= margin)


def thin_path(path: np.ndarray, min_distance: float) -> np.ndarray:
    """Drop points closer than ``min_distance`` to the previously kept one; keep both ends."""
    path = _check_path(path)
    if not is_finite_real(min_distance) or min_distance < 0.0:
        raise ValueError(f'min_distance must be a finite number >= 0 m, got {min_distance!r}')
    return _thin(path, min_distance)


# ---------------------------------------------------------------- internals: field

def _repulsion(x: np.ndarray, centers: np.ndarray, radii: np.ndarray, influence: float,
               goal: np.ndarray | None, exponent: float, length: float | None,
               need_grad: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Summed repulsive potential (shape x.shape[:-1]) and, optionally, its gradient."""
    if centers.shape[0] == 0:
        return np.zeros(x.shape[:-1]), (np.zeros_like(x) if need_grad else None)
    delta = x[..., None, :] - centers  # (..., n, dim)
    dist_c = np.linalg.norm(delta, axis=-1)  # m, to the centres
    d = dist_c - radii  # m, to the surfaces
    inside = d <= 0.0
    active = (d < influence) & ~inside
    d_safe = np.where(active, d, 1.0)
    bracket = np.where(active, 1.0 / d_safe - 1.0 / influence, 0.0)
    u = 0.5 * np.sum(bracket ** 2, axis=-1)
    grad = None
    if need_grad:
        coef = -bracket / d_safe ** 2  # dU/dd_i
        unit = delta / np.where(dist_c > 0.0, dist_c, 1.0)[..., None]
        grad = np.sum(coef[..., None] * unit, axis=-2)
    if goal is not None:
        diff = x - goal
        rho = np.linalg.norm(diff, axis=-1)  # m, to the goal
        scale, dfactor = _goal_scaling(rho, exponent, length)
        if need_grad:
            # d rho^n / dx = n rho^(n-2) (x - goal); n > 1 so the limit at rho = 0 is 0
            rho_pow = np.where(rho > 0.0, rho, 1.0) ** (exponent - 2.0)
            dscale = np.where(rho > 0.0, exponent * rho_pow * dfactor, 0.0)[..., None] * diff
            grad = scale[..., None] * grad + u[..., None] * dscale
        u = scale * u
    u = np.where(np.any(inside, axis=-1), np.inf, u)
    return u, grad


def _goal_scaling(rho, exponent: float, length: float | None):
    """Ge & Cui's factor on the repulsion and d factor / d(rho^n), at distances ``rho`` (m).

    ``length`` None: ``rho^n`` (derivative factor 1); else the saturated
    ``rho^n / (rho^n + L^n)`` (derivative factor ``L^n / (rho^n + L^n)^2``). Floats or arrays.
    """
    rho_n = rho ** exponent
    if length is None:  # Ge & Cui: rho^n
        return rho_n, rho_n * 0.0 + 1.0
    length_n = length ** exponent
    return rho_n / (rho_n + length_n), length_n / (rho_n + length_n) ** 2


def _total_grad(x: np.ndarray, goal: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                cfg: ApfConfig, scaled: bool) -> np.ndarray:
    _, g_rep = _repulsion(x, centers, radii, cfg.influence_distance,
                          goal if scaled else None, cfg.goal_scaling_exponent,
                          cfg.goal_scaling_length, need_grad=True)
    return 2.0 * (x - goal) + cfg.repulsion_gain * g_rep


def _point_grad(x: list[float], goal: list[float], centers: list[list[float]],
                radii: list[float], cfg: ApfConfig, scaled: bool,
                every: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[list[float], float]:
    """Total gradient at one point ``x`` outside every sphere and the smallest surface gap (m).

    The descent's inner loop in Python floats (a point has 2 or 3 coordinates and only a few
    spheres are near it: NumPy's call overhead would dominate), written out per coordinate
    (2D or 3D). It computes the field of :func:`_total_grad` (equal to round-off) with the
    IEEE operations of the former NumPy form in their order, so the steps are the same to the
    last bit: sums of up to ``SEQUENTIAL_TERMS`` products are added in order (as NumPy's
    reductions and its BLAS do for so few terms), longer ones go to NumPy. ``x``, ``goal``:
    coordinates; ``centers``, ``radii``: candidate spheres in index order, every sphere within
    the influence distance of ``x`` among them; ``every``: centres and radii of all spheres
    (arrays) for a point on or inside a sphere (the general field). The gap is exact where it
    is below the candidates' reach (``inf`` without candidates).
    """
    three = len(x) == 3
    x0, x1 = x[0], x[1]
    g0, g1 = goal[0], goal[1]
    a0, a1 = 2.0 * (x0 - g0), 2.0 * (x1 - g1)  # attraction
    if three:
        x2, g2 = x[2], goal[2]
        a2 = 2.0 * (x2 - g2)
    if not radii:
        return ([a0, a1, a2] if three else [a0, a1]), math.inf
    influence = cfg.influence_distance
    gap = math.inf
    near = []  # (d, |x - c|, x - c) of the spheres within the influence distance
    if three:
        for c, r in zip(centers, radii):
            d0, d1, d2 = x0 - c[0], x1 - c[1], x2 - c[2]
            dist_c = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)  # m, to the centre
            d = dist_c - r  # m, to the surface
            if d < gap:
                gap = d
            if d < influence:
                near.append((d, dist_c, (d0, d1, d2)))
    else:
        for c, r in zip(centers, radii):
            d0, d1 = x0 - c[0], x1 - c[1]
            dist_c = math.sqrt(d0 * d0 + d1 * d1)  # m, to the centre
            d = dist_c - r  # m, to the surface
            if d < gap:
                gap = d
            if d < influence:
                near.append((d, dist_c, (d0, d1)))
    if gap <= 0.0:  # on or inside a sphere: the general field (+inf potential, guarded)
        c_all, r_all = every if every is not None else (np.array(centers), np.array(radii))
        grad = _total_grad(np.array(x), np.array(goal), c_all, r_all, cfg, scaled)
        return grad.tolist(), gap
    if not near:
        return ([a0, a1, a2] if three else [a0, a1]), gap
    inv_influence = 1.0 / influence
    if len(near) <= SEQUENTIAL_TERMS:
        u = 0.0
        r0 = r1 = r2 = 0.0
        for k, (d, dist_c, delta) in enumerate(near):
            b = 1.0 / d - inv_influence
            coef = -b / (d * d) / dist_c  # dU/dd / |x - c|
            if k == 0:
                u = b * b
                r0, r1 = coef * delta[0], coef * delta[1]
                if three:
                    r2 = coef * delta[2]
            else:
                u += b * b
                r0 += coef * delta[0]
                r1 += coef * delta[1]
                if three:
                    r2 += coef * delta[2]
        u = 0.5 * u
    else:
        bracket = [1.0 / d - inv_influence for d, _, _ in near]
        coef = [-b / (d * d) / dist_c for b, (d, dist_c, _) in zip(bracket, near)]
        g_rep = (np.array(coef) @ np.array([delta for _, _, delta in near])).tolist()
        r0, r1 = g_rep[0], g_rep[1]
        if three:
            r2 = g_rep[2]
        u = 0.5 * float(np.dot(bracket, bracket))
    if scaled:
        exponent, length = cfg.goal_scaling_exponent, cfg.goal_scaling_length
        f0, f1 = x0 - g0, x1 - g1
        if three:
            f2 = x2 - g2
            rho = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)  # m, to the goal
        else:
            rho = math.sqrt(f0 * f0 + f1 * f1)
        scale, dfactor = _goal_scaling(rho, exponent, length)
        dscale = exponent * rho ** (exponent - 2.0) * dfactor if rho > 0.0 else 0.0
        ud = u * dscale
        r0, r1 = scale * r0 + ud * f0, scale * r1 + ud * f1
        if three:
            r2 = scale * r2 + ud * f2
    gain = cfg.repulsion_gain
    if three:
        return [a0 + gain * r0, a1 + gain * r1, a2 + gain * r2], gap
    return [a0 + gain * r0, a1 + gain * r1], gap


def _dot(a: list[float], b: list[float]) -> float:
    """Sum of ``a[i] * b[i]`` in order (1 to SEQUENTIAL_TERMS terms: NumPy's result)."""
    n = len(a)
    if n == 2:
        return a[0] * b[0] + a[1] * b[1]
    if n == 3:
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return a[0] * b[0]


# ---------------------------------------------------------------- internals: descent

def _descend(start: np.ndarray, goal: np.ndarray, spheres: _Spheres, cfg: ApfConfig, *,
             scaled: bool, safe: bool, clip: float, max_steps: int, stall_exit: bool,
             switch_to: np.ndarray | None = None) -> tuple[list[np.ndarray], str, int]:
    """Gradient descent from ``start`` around ``spheres``; returns (points, status, steps).

    status: 'reached' (within goal_tolerance, goal not appended), 'switched' (the straight
    segment to ``switch_to`` is clear), 'stalled', 'limit' (max_steps), 'collided' (a step
    segment touched a sphere; only possible with ``safe=False``) or 'diverged' (non-finite).
    Each step sees the candidate spheres of a :class:`_Local` list and runs in Python floats
    with the operations of the NumPy form (see :func:`_point_grad`).
    """
    x = start.tolist()
    goal_l = goal.tolist()
    rows = [x]
    three = len(x) == 3  # else 2D; the third terms of the norms below are then +0.0 (exact)
    g0, g1, g2 = goal_l[0], goal_l[1], (goal_l[2] if three else 0.0)
    window = cfg.stall_window
    tolerance, eps, obstacles = cfg.goal_tolerance, cfg.step_size, spheres.n > 0
    stall_distance = cfg.stall_distance
    # the gradient needs the spheres within the influence distance; the step limit (safe
    # steps) the gap wherever SAFE_STEP_FRACTION * gap < clip
    reach = max(cfg.influence_distance, clip / SAFE_STEP_FRACTION if safe else 0.0)
    local = _Local(spheres, reach, switch_to)
    every = (spheres.centers, spheres.radii)
    status, steps = 'limit', max_steps
    for k in range(max_steps + 1):
        t0, t1, t2 = x[0] - g0, x[1] - g1, (x[2] - g2 if three else 0.0)
        if math.sqrt(t0 * t0 + t1 * t1 + t2 * t2) < tolerance:
            status, steps = 'reached', k
            break
        local.move_to(x)
        if switch_to is not None and _segment_clear(np.array(x), switch_to,
                                                    *local.switch_spheres):
            status, steps = 'switched', k
            break
        if k == max_steps:
            break
        grad, gap = _point_grad(x, goal_l, *local.field_lists, cfg, scaled, every)
        s0, s1, s2 = -eps * grad[0], -eps * grad[1], (-eps * grad[2] if three else 0.0)
        length = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        limit = clip
        if safe and obstacles:
            limit = min(limit, SAFE_STEP_FRACTION * gap)
        if length > limit:
            shrink = limit / length
            s0, s1, s2 = s0 * shrink, s1 * shrink, s2 * shrink
        x_new = ([x[0] + s0, x[1] + s1, x[2] + s2] if three else [x[0] + s0, x[1] + s1])
        if not (math.isfinite(x_new[0]) and math.isfinite(x_new[1])
                and math.isfinite(x_new[-1])):
            status, steps = 'diverged', k
            break
        rows.append(x_new)
        if not safe and obstacles and not _segment_clear(np.array(x), np.array(x_new),
                                                         *local.step_spheres(x_new)):
            status, steps = 'collided', k + 1
            break
        x = x_new
        if stall_exit and len(rows) > window:
            back = rows[-1 - window]
            m0, m1, m2 = x[0] - back[0], x[1] - back[1], (x[2] - back[2] if three else 0.0)
            if math.sqrt(m0 * m0 + m1 * m1 + m2 * m2) < stall_distance:
                status, steps = 'stalled', k + 1
                break
    return list(np.array(rows)), status, steps


def _describe_failure(path: np.ndarray, goal: np.ndarray, status: str, cfg: ApfConfig,
                      centers: np.ndarray, radii: np.ndarray, *, scaled: bool,
                      max_steps: int) -> str:
    """One-line reason for a descent that did not reach the goal."""
    end = path[-1]
    away = float(np.linalg.norm(end - goal))
    if status in ('collided', 'diverged'):
        prev = path[-2] if len(path) > 1 else end
        gaps = _segment_gaps(prev, end, centers, radii)
        j = int(np.argmin(gaps))
        jump = float(np.linalg.norm(end - prev))
        if status == 'diverged':
            return (f'descent diverged next to obstacle index {j} at {_fmt(end)} '
                    f'(non-finite gradient)')
        return (f'step {len(path) - 1} ({jump:.3g} m long) from {_fmt(prev)} enters obstacle '
                f'index {j}, where the potential is undefined')
    window = min(cfg.stall_window, len(path) - 1)
    net = float(np.linalg.norm(end - path[-1 - window]))
    travelled = float(np.sum(np.linalg.norm(np.diff(path[-1 - window:], axis=0), axis=1)))
    grad = float(np.linalg.norm(_total_grad(end, goal, centers, radii, cfg, scaled)))
    balanced = grad < BALANCE_RATIO * 2.0 * away  # |grad U| << |grad U_att|
    if net < cfg.stall_distance and travelled > OSCILLATION_RATIO * cfg.stall_distance:
        return f'oscillating around {_fmt(end)}, {away:.3f} m from the goal'
    if net < cfg.stall_distance or balanced:
        return (f'local minimum at {_fmt(end)}, {away:.3f} m from the goal '
                f'(|grad U| = {grad:.3g}, attraction balanced by repulsion)')
    return (f'step limit ({max_steps} steps) reached at {_fmt(end)}, {away:.3f} m from the '
            f'goal and still moving')


def _follow_route(route: list[np.ndarray], inflated: _Spheres,
                  cfg: ApfConfig) -> tuple[list[np.ndarray], int]:
    """APF from subgoal to subgoal with hand-over and straight-segment fallback.

    Invariant: the straight segment from the sub-leg start ``s`` to its subgoal is clear.
    """
    points = [route[0].copy()]
    s = route[0]
    iters = 0
    for i in range(1, len(route)):
        target = route[i]
        following = route[i + 1] if i + 1 < len(route) else None
        sub, status, k = _descend(s, target, inflated, cfg,
                                  scaled=cfg.goal_scaled_repulsion, safe=True,
                                  clip=cfg.max_step_length, max_steps=cfg.leg_max_steps,
                                  stall_exit=True, switch_to=following)
        iters += k
        if status == 'switched':
            points.extend(sub[1:])
            s = sub[-1]
            continue
        if status == 'reached':
            points.extend(sub[1:])
            points.append(target.copy())
        else:
            points.extend(_straight(s, target, cfg.max_step_length))
        s = target
    return points, iters


def _straight(a: np.ndarray, b: np.ndarray, spacing: float) -> list[np.ndarray]:
    """Points after ``a`` up to and including ``b``, at most ``spacing`` apart."""
    n = max(1, int(math.ceil(np.linalg.norm(b - a) / spacing)))
    return [a + (b - a) * (j / n) for j in range(1, n)] + [b.copy()]


def _verified(path: np.ndarray, spheres: _Spheres, cfg: ApfConfig) -> np.ndarray | None:
    """Thinned path if it clears the inflated spheres, else the raw one if it does, else None."""
    thinned = _thin(path, cfg.thin_distance)
    for candidate in (thinned, path):
        if spheres.clearance(candidate) >= cfg.safety_margin:
            return candidate
    return None


def _thin(path: np.ndarray, min_distance: float) -> np.ndarray:
    if len(path) <= 2:
        return path.copy()
    rows = path.tolist()  # Python floats, the operations of np.linalg.norm (see _dot)
    kept = [0]
    last = rows[0]
    for k in range(1, len(rows) - 1):
        p = rows[k]
        diff = [p[i] - last[i] for i in range(len(p))]
        if math.sqrt(_dot(diff, diff)) >= min_distance:
            kept.append(k)
            last = p
    end = rows[-1]
    diff = [end[i] - last[i] for i in range(len(end))]
    if len(kept) > 1 and math.sqrt(_dot(diff, diff)) < min_distance:
        kept.pop()
    kept.append(len(rows) - 1)
    return path[kept]


# ---------------------------------------------------------------- internals: escape graph

def _shell_directions(dim: int) -> tuple[np.ndarray, float]:
    """Unit directions of the graph nodes around one sphere and the radius scale.

    The scale makes every chord between neighbouring nodes clear the sphere: in 2D the
    polygon circumscribes the circle (scale 1/cos(pi/M)); in 3D the shell is scaled by
    1/cos(theta) with theta the largest nearest-neighbour angle, so chords up to twice that
    angle stay outside.
    """
    if dim == 2:
        ang = 2.0 * math.pi * np.arange(RING_POINTS_2D) / RING_POINTS_2D
        return np.column_stack([np.cos(ang), np.sin(ang)]), 1.0 / math.cos(
            math.pi / RING_POINTS_2D)
    n = SHELL_POINTS_3D
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    rxy = np.sqrt(1.0 - z ** 2)
    dirs = np.column_stack([rxy * np.cos(phi), rxy * np.sin(phi), z])
    cosines = np.clip(dirs @ dirs.T, -1.0, 1.0)
    np.fill_diagonal(cosines, -1.0)
    theta = float(np.max(np.arccos(np.max(cosines, axis=1))))
    return dirs, 1.0 / math.cos(theta)


def _graph_route(start: np.ndarray, goal: np.ndarray,
                 spheres: _Spheres) -> tuple[list[np.ndarray] | None, int]:
    """Shortest visibility-graph route start -> goal (list of points) and the node count.

    The graph over every inflated sphere (the complete graph) is built lazily, ellipse by
    ellipse (see the module docstring): the route is the complete graph's A* route.
    """
    if _segment_clear(start, goal, *spheres.subset(spheres.near_segment(start, goal, 0.0))):
        return [start.copy(), goal.copy()], 2
    centers, inflated = spheres.centers, spheres.radii
    dirs, scale = _shell_directions(start.shape[0])
    ring_radius = inflated * scale + RING_GAP_M  # m, the nodes' distance from their centre
    foci = (np.linalg.norm(centers - start, axis=1)
            + np.linalg.norm(centers - goal, axis=1))  # m, |c - start| + |c - goal|
    complete = float(np.max(foci + 2.0 * ring_radius))  # this ellipse holds every node
    budget = ESCAPE_FIRST_DETOUR * float(np.linalg.norm(goal - start))
    while True:
        if budget >= complete:
            budget = math.inf
        ids, nodes, length = _ellipse_route(start, goal, spheres, dirs, ring_radius, foci,
                                            budget)
        if ids is None and budget == math.inf:
            return None, len(nodes)
        if ids is not None and length <= budget * (1.0 + ROUTE_SLACK) + ROUTE_SLACK:
            route = [nodes[k].copy() for k in ids]
            route[0], route[-1] = start.copy(), goal.copy()
            return route, len(nodes)
        budget = length if ids is not None else 2.0 * budget


def _ellipse_route(start: np.ndarray, goal: np.ndarray, spheres: _Spheres, dirs: np.ndarray,
                   ring_radius: np.ndarray, foci: np.ndarray, budget: float):
    """A* over the complete graph's nodes ``p`` with ``|p - start| + |p - goal| <= budget``.

    Returns (node ids of the route or None, the nodes, the route's length in m). The nodes
    keep the complete graph's order; an edge is checked against the spheres that reach into
    the ellipse (every segment between two of its points lies inside it), a node against the
    same spheres (a node inside the ellipse can only be near those).
    """
    centers, inflated = spheres.centers, spheres.radii
    dim = start.shape[0]
    limit = budget * (1.0 + ELLIPSE_SLACK) + ELLIPSE_SLACK
    own = np.nonzero(foci - 2.0 * ring_radius <= limit)[0]  # spheres with nodes inside
    ring = (centers[own][:, None, :] + ring_radius[own][:, None, None] * dirs).reshape(-1, dim)
    inside = (np.linalg.norm(ring - start, axis=1) + np.linalg.norm(ring - goal, axis=1)
              <= limit)
    ring = ring[inside]
    near = np.nonzero(foci - 2.0 * (inflated + RING_GAP_M) <= limit)[0]
    near_c, near_r = centers[near], inflated[near]
    if len(near):
        gaps = np.min(np.linalg.norm(ring[:, None, :] - near_c, axis=-1) - near_r, axis=1)
        ring = ring[gaps > 0.5 * RING_GAP_M]
    nodes = np.vstack([start, goal, ring])
    n = len(nodes)
    ii, jj = np.triu_indices(n, k=1)
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    for lo in range(0, len(ii), PAIR_CHUNK):
        a_idx, b_idx = ii[lo:lo + PAIR_CHUNK], jj[lo:lo + PAIR_CHUNK]
        a, b = nodes[a_idx], nodes[b_idx]
        clear = _pairs_clear(a, b, near_c, near_r)
        lengths = np.linalg.norm(b[clear] - a[clear], axis=1)
        graph.add_weighted_edges_from(
            zip(a_idx[clear].tolist(), b_idx[clear].tolist(), lengths.tolist()))

    def heuristic(u: int, v: int) -> float:
        return float(np.linalg.norm(nodes[u] - nodes[v]))

    try:
        ids = nx.astar_path(graph, 0, 1, heuristic=heuristic, weight='weight')
    except nx.NetworkXNoPath:
        return None, nodes, math.inf
    return ids, nodes, nx.path_weight(graph, ids, 'weight')


# ---------------------------------------------------------------- internals: candidates

class _Spheres:
    """The spheres of one planning call and an exact candidate filter over them.

    Every query returns, in index order, a superset of the spheres that can matter, so a
    computation over the candidates equals the computation over every sphere. From
    ``INDEX_MIN_SPHERES`` spheres on a ``cKDTree`` over the centres narrows a query down
    before the exact test; below, the test runs over every sphere (NumPy).
    """

    def __init__(self, centers: np.ndarray, radii: np.ndarray,
                 tree: cKDTree | None = None) -> None:
        self.centers, self.radii = centers, radii
        self.n = int(radii.shape[0])
        self.r_max = float(np.max(radii)) if self.n else 0.0
        self.indexed = self.n >= INDEX_MIN_SPHERES
        if self.indexed and tree is None:
            tree = cKDTree(centers)
        self.tree = tree
        self.every = np.arange(self.n)

    def with_radii(self, radii: np.ndarray) -> _Spheres:
        """The same centres (and index) with other radii (m), e.g. inflated ones."""
        return _Spheres(self.centers, radii, self.tree)

    def subset(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centres and radii of the spheres ``idx``."""
        return self.centers[idx], self.radii[idx]

    def near_points(self, points: np.ndarray, reach: np.ndarray | float) -> np.ndarray:
        """Spheres whose surface may be within ``reach`` (m, per point) of one of ``points``."""
        reach = np.broadcast_to(np.asarray(reach, dtype=float), (len(points),))
        if self.indexed:
            idx = _union(self.tree.query_ball_point(
                points, np.maximum(reach, 0.0) + self.r_max + FILTER_SLACK_M))
        else:
            idx = self.every
        if len(idx) == 0:
            return idx
        gaps = (np.linalg.norm(points[:, None, :] - self.centers[idx], axis=-1)
                - self.radii[idx])
        return idx[np.any(gaps < reach[:, None] + FILTER_SLACK_M, axis=0)]

    def near_segment(self, a: np.ndarray, b: np.ndarray, reach: float) -> np.ndarray:
        """Spheres whose surface may be within ``reach`` (m) of the segment a-b."""
        if self.indexed:
            length = float(np.linalg.norm(b - a))
            spacing = max(reach + self.r_max, length / SEGMENT_SAMPLES, FILTER_SLACK_M)
            count = int(math.ceil(length / spacing)) + 1
            samples = a + np.linspace(0.0, 1.0, count)[:, None] * (b - a)
            # every point of the segment is within spacing / 2 of a sample
            idx = _union(self.tree.query_ball_point(
                samples, reach + self.r_max + 0.5 * spacing + FILTER_SLACK_M))
        else:
            idx = self.every
        if len(idx) == 0:
            return idx
        gaps = _segment_gaps(a, b, self.centers[idx], self.radii[idx])
        return idx[gaps < reach + FILTER_SLACK_M]

    def clearance(self, path: np.ndarray) -> float:
        """:func:`debris_core.geometry.path_clearance` of ``path`` (K, dim), exactly.

        With the index: ``bound``, the gap of every path point to its nearest centre's
        sphere, bounds the clearance from above, so the nearest sphere lies within ``bound``
        of a segment; the segments are grouped by CLEARANCE_CHUNK and the spheres within
        ``bound`` of a group's bounding box (its circumscribed ball) are the candidates.
        """
        if not self.indexed or len(path) < 2:
            return _clearance(path, self.centers, self.radii)
        dist, nearest = self.tree.query(path)
        bound = float(np.min(dist - self.radii[nearest]))
        # bounding boxes of the chunks (a chunk's segments end at the next chunk's first point)
        starts = np.arange(0, len(path) - 1, CLEARANCE_CHUNK)
        low = np.minimum.reduceat(path, starts, axis=0)
        high = np.maximum.reduceat(path, starts, axis=0)
        low[:-1] = np.minimum(low[:-1], path[starts[1:]])
        high[:-1] = np.maximum(high[:-1], path[starts[1:]])
        reach = 0.5 * np.linalg.norm(high - low, axis=1) + max(bound, 0.0)
        idx = self.near_points(0.5 * (low + high), reach)
        return _clearance(path, *self.subset(idx))


class _Local:
    """The candidate spheres around a descent's moving point ``x`` (a Verlet list).

    At a reference point ``x_ref`` the list keeps the spheres within ``reach +
    VERLET_SKIN_M`` of it; while ``|x - x_ref| < VERLET_SKIN_M / 2`` every sphere within
    ``reach`` of ``x`` (and every sphere that touches a segment inside the half-skin ball) is
    in it. With a hand-over target ``f`` it also keeps the spheres within the skin of the
    segment ``x_ref - f``, which hold every sphere touching ``x - f``.
    """

    def __init__(self, spheres: _Spheres, reach: float,
                 target: np.ndarray | None = None) -> None:
        self.spheres, self.reach, self.target = spheres, reach, target
        self.ref: list[float] | None = None
        self.half_skin2 = (0.5 * VERLET_SKIN_M) ** 2
        self.field_arrays = self.switch_spheres = (spheres.centers, spheres.radii)
        self.field_lists: tuple[list, list] = ([], [])

    def move_to(self, x: list[float]) -> None:
        """Refresh the lists if ``x`` left the half-skin ball around the reference point."""
        if self.ref is not None and self._inside(x):
            return
        self.ref = x
        sph = self.spheres
        point = np.array(x)
        self.field_arrays = sph.subset(sph.near_points(point[None, :],
                                                       self.reach + VERLET_SKIN_M))
        self.field_lists = (self.field_arrays[0].tolist(), self.field_arrays[1].tolist())
        if self.target is not None:
            self.switch_spheres = sph.subset(sph.near_segment(point, self.target,
                                                              VERLET_SKIN_M))

    def step_spheres(self, x_new: list[float]) -> tuple[np.ndarray, np.ndarray]:
        """Spheres that may touch the step from the current ``x`` (in the list) to ``x_new``."""
        if self._inside(x_new):  # the step lies in the half-skin ball
            return self.field_arrays
        return self.spheres.centers, self.spheres.radii

    def _inside(self, x: list[float]) -> bool:
        ref = self.ref
        d0, d1 = x[0] - ref[0], x[1] - ref[1]
        moved = d0 * d0 + d1 * d1
        if len(x) == 3:
            d2 = x[2] - ref[2]
            moved += d2 * d2
        return moved < self.half_skin2


def _union(found) -> np.ndarray:
    """Sorted unique indices of a cKDTree ball query (one list, or an array of lists)."""
    if isinstance(found, list):
        return np.array(sorted(found), dtype=int)
    lists = [np.asarray(f, dtype=int) for f in found]
    if not lists:
        return np.zeros(0, dtype=int)
    return np.unique(np.concatenate(lists))


# ---------------------------------------------------------------- internals: geometry

def _pairs_clear(a: np.ndarray, b: np.ndarray, centers: np.ndarray,
                 radii: np.ndarray) -> np.ndarray:
    """Whether each segment a[p]-b[p] (shape (P, dim)) clears every sphere, shape (P,).

    Same test as ``debris_core.geometry.segment_gaps`` in expanded form (squared distances,
    einsum), about twice as fast for the graph's many node pairs; rounding is ~1e-13 m, far
    below the RING_GAP_M of the nodes.
    """
    ab = b - a
    ab2 = np.einsum('pd,pd->p', ab, ab)
    inv = np.where(ab2 > 0.0, 1.0 / np.where(ab2 > 0.0, ab2, 1.0), 0.0)
    ac = centers[None, :, :] - a[:, None, :]  # (P, n, dim)
    ac_ab = np.einsum('pnd,pd->pn', ac, ab)
    t = np.clip(ac_ab * inv[:, None], 0.0, 1.0)
    d2 = np.einsum('pnd,pnd->pn', ac, ac) - 2.0 * t * ac_ab + t * t * ab2[:, None]
    return np.all(d2 > radii ** 2, axis=1)  # touching is not clear, as in _segment_clear


def _segment_clear(a: np.ndarray, b: np.ndarray, centers: np.ndarray,
                   radii: np.ndarray) -> bool:
    """Whether the segment a-b (points of shape (dim,)) stays outside every sphere."""
    if centers.shape[0] == 0:
        return True
    ab = b - a
    denom = float(ab @ ab)
    ac = centers - a  # (n, dim)
    if denom > 0.0:
        t = np.minimum(np.maximum((ac @ ab) / denom, 0.0), 1.0)
        miss = ac - t[:, None] * ab  # closest point to each centre, relative to the centre
    else:
        miss = ac
    return bool(((miss * miss).sum(axis=1) > radii * radii).all())


# ---------------------------------------------------------------- internals: validation


def _fmt(p: np.ndarray) -> str:
    return '[' + ', '.join(f'{v:.3f}' for v in p) + ']'


def _scalar_or_array(u: np.ndarray) -> np.ndarray | float:
    return float(u) if np.ndim(u) == 0 else u


def _check_cfg(cfg: ApfConfig | None) -> ApfConfig:
    if cfg is None:
        return ApfConfig()
    if not isinstance(cfg, ApfConfig):
        raise ValueError(f'cfg must be an ApfConfig, got {type(cfg).__name__}')
    return cfg


def _as_point(value: np.ndarray, name: str, dim: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or arr.shape[0] not in SUPPORTED_DIMS:
        raise ValueError(f'{name} must have shape (dim,) with dim in {SUPPORTED_DIMS}, '
                         f'got {arr.shape}')
    if dim is not None and arr.shape[0] != dim:
        raise ValueError(f'{name} has {arr.shape[0]} coordinates, expected {dim}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} contains NaN or inf: {arr.tolist()}')
    return arr


def _as_points(value: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[-1] not in SUPPORTED_DIMS:
        raise ValueError(f'{name} must have shape (dim,) or (N, dim) with dim in '
                         f'{SUPPORTED_DIMS}, got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} contains NaN or inf')
    return arr


def _check_x_goal(x: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = _as_points(x, 'x')
    return x, _as_point(goal, 'goal', x.shape[-1])


def _check_field_args(x, centers, radii, influence, goal, exponent, length=None):
    x = _as_points(x, 'x')
    dim = x.shape[-1]
    centers, radii = check_obstacles(centers, radii, dim)
    if not is_positive_real(influence):
        raise ValueError(f'influence must be a finite number > 0 m, got {influence!r}')
    if goal is not None:
        goal = _as_point(goal, 'goal', dim)
    if not is_finite_real(exponent) or exponent <= 1.0:
        raise ValueError(f'goal_exponent must be a finite number > 1, got {exponent!r}')
    if length is not None and (not is_finite_real(length)
                               or length <= 0.0):
        raise ValueError(f'goal_length must be None or a finite number > 0 m, got {length!r}')
    return x, centers, radii, goal


def _check_problem(start, goal, centers, radii):
    start = _as_point(start, 'start')
    goal = _as_point(goal, 'goal', start.shape[0])
    centers, radii = check_obstacles(centers, radii, start.shape[0])
    return start, goal, centers, radii


def _check_path(path) -> np.ndarray:
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[0] < 1 or path.shape[1] not in SUPPORTED_DIMS:
        raise ValueError(f'path must have shape (K >= 1, dim in {SUPPORTED_DIMS}), '
                         f'got {path.shape}')
    if not np.all(np.isfinite(path)):
        raise ValueError('path contains NaN or inf')
    return path


def _check_path_args(path, centers, radii):
    path = _check_path(path)
    centers, radii = check_obstacles(centers, radii, path.shape[1])
    return path, centers, radii


def _raise_if_inside(x: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> None:
    if centers.shape[0] == 0:
        return
    gaps = np.linalg.norm(x[..., None, :] - centers, axis=-1) - radii
    bad = np.argwhere(gaps <= 0.0)
    if len(bad):
        idx = tuple(bad[0])
        point = x[idx[:-1]] if x.ndim > 1 else x
        raise ValueError(f'x {_fmt(point)} lies inside or on obstacle index {idx[-1]} '
                         f'(surface distance {gaps[idx]:.3g} m): eq. 4 is undefined there')


def _raise_if_goal_inside(goal: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                          margin: float) -> None:
    if centers.shape[0] == 0:
        return
    message = _inside_message('goal', goal, centers, radii, margin)
    if message:
        raise ValueError(message)


def _start_blocked(start: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                   margin: float) -> str:
    return _inside_message('start', start, centers, radii, margin)


def _inside_message(label: str, point: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    margin: float) -> str:
    """'' if ``point`` keeps more than ``margin`` from every sphere, else a one-line reason."""
    if centers.shape[0] == 0:
        return ''
    gaps = np.linalg.norm(centers - point, axis=1) - radii
    j = int(np.argmin(gaps))
    if gaps[j] > margin:
        return ''
    if margin == 0.0 or gaps[j] <= 0.0:
        return (f'{label} {_fmt(point)} lies inside or on obstacle index {j} '
                f'(surface distance {gaps[j]:.3f} m)')
    return (f'{label} {_fmt(point)} lies inside the {margin:g} m safety margin of obstacle '
            f'index {j} (surface distance {gaps[j]:.3f} m)')


__all__ = [
    'ApfConfig', 'ApfResult', 'ESCAPE_MODES', 'attractive_potential', 'attractive_gradient',
    'repulsive_potential', 'repulsive_gradient', 'total_potential', 'total_gradient',
    'plan_paper', 'plan_leg', 'plan_legs', 'path_clearance', 'path_is_clear', 'thin_path',
]
