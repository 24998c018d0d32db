"""The physical limit of a mission: its minimum-fuel trajectory for a given mission time.

For a world, a visiting order, the thruster bound, a keep-out margin and a total mission time
``T``, :func:`minimum_fuel` computes (offline) the trajectory of least delta-v::

    min  sum_legs sum_k dt_l |u_lk|                      (delta-v, m/s)
    s.t. x+ = A(dt_l) x + B(dt_l) u                       (the double integrator, exact ZOH)
         |u_lk,i| <= a_max                                (per axis, the whole bound)
         |p_lk - c_j| >= r_j + margin                     (every node, every sphere)
         sum_l N_l dt_l = T                               (the time split between legs free)
         ``rest``: every leg ends at rest on its target; ``capture``: anywhere in the capture
         ball (|p - target| <= capture radius, |v| <= capture speed: the project's capture
         rule), the next leg starting there; the last leg ends at rest on the dock.

For a fixed time split the problem is a second-order cone program once the side of every
sphere is fixed: :func:`nmpc_controller.trajectory.solve_phases` solves it by sequential
convex programming (the keep-out linearised as the tangent half-plane at the current
iterate, re-linearised until the fuel stops improving), a local optimum within the homotopy
class of the initial guess. The split is optimised around it: each leg's fuel is a
decreasing function of its time, and time is moved to the legs whose fuel falls fastest
(equal marginal fuel per second at the optimum) while it improves the total. Every given
initial guess (the flown trajectories of the methods, and detours around the other side of
each sphere that blocks a straight leg) is tried; the best is kept and reported as a local
optimum. The double integrator only: the orbital scenario's CW plant is not covered.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import time

import numpy as np

from debris_core.checks import is_positive_real
from debris_core.config import setting
from debris_core.dynamics import double_integrator
from debris_core.geometry import path_clearance
from nmpc_controller.trajectory import Phase, solve_phases, TrajectoryError

VARIANTS = ('rest', 'capture')
DETOUR_GAP_M = 0.05    # m, the detour waypoint lies this far outside the inflated sphere
CLEARANCE_TOL_M = 0.005  # m, a solution keeps margin_m minus this from every sphere (the
#                          constraints hold at the samples; between them the chord cuts in)


@dataclass(frozen=True)
class OptimumConfig:
    """Tuning of the minimum-fuel reference solve."""

    dt: float = 0.1
    """s, nominal step (each leg gets N_l = round(T_l / dt) steps of T_l / N_l)."""
    margin_m: float = 0.1
    """m, keep-out clearance from every sphere surface."""
    variant: str = setting('rest', choices=VARIANTS)
    """rest: every leg ends at rest on its target; capture: anywhere in the capture ball."""
    capture_radius_m: float = 0.1
    """m, capture ball radius (capture variant)."""
    capture_speed_mps: float = 0.05
    """m/s, capture speed bound (capture variant)."""
    scp_iterations: int = 12
    """Convex solves per time split at most."""
    split_iterations: int = 6
    """Rounds of moving time between the legs at most."""
    obstacle_range_m: float = 3.0
    """m, spheres this close to a node enter its keep-out (all of them in a 10 m field)."""

    def __post_init__(self) -> None:
        """Positive numbers, a known variant."""
        for name in ('dt', 'capture_radius_m', 'capture_speed_mps', 'obstacle_range_m'):
            if not is_positive_real(getattr(self, name)):
                raise ValueError(f'OptimumConfig.{name} must be a finite number > 0')
        if self.variant not in VARIANTS:
            raise ValueError(f'OptimumConfig.variant must be one of {VARIANTS}')


@dataclass
class Optimum:
    """A minimum-fuel solution (a local optimum of the non-convex problem)."""

    delta_v_mps: float
    """m/s, sum dt |u|: the fuel of the solution."""
    total_time_s: float
    """s, the mission time (fixed)."""
    leg_times_s: list[float]
    """s, the time of each leg (optimised)."""
    leg_delta_v_mps: list[float]
    """m/s, the fuel of each leg."""
    positions: list[np.ndarray]
    """Per leg, the positions (N_l + 1, dim), m."""
    min_clearance_m: float
    """m, smallest distance of a node to a sphere surface."""
    starts: int
    """Initial guesses tried."""
    solved: int
    """Starts that gave a solution."""
    best_start: int
    """Index of the start that gave the solution."""
    solve_s: float
    """s, wall time of all starts."""
    local: bool = True
    """Always True: the keep-out is non-convex; the solution is a local optimum."""


def detour_guesses(tour: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                   margin_m: float,
                   base: list[np.ndarray] | None = None) -> list[list[np.ndarray]]:
    """Initial guesses that pass each sphere blocking a straight leg on either side.

    For every leg whose straight segment comes within ``margin_m`` of a sphere, one guess per
    side of the nearest blocking sphere (where that side is not blocked by another): the leg
    bent through a waypoint just outside the inflated sphere, on that side, the other legs
    those of ``base`` (e.g. a flight's legs; default straight, which a sphere may block: such
    a guess is then reported as not solved).
    """
    tour = np.asarray(tour, dtype=float)
    straight = (list(base) if base is not None
                else [np.vstack([a, b]) for a, b in zip(tour[:-1], tour[1:])])
    out = []
    for leg, (a, b) in enumerate(zip(tour[:-1], tour[1:])):
        d = b - a
        length = float(np.linalg.norm(d))
        if length == 0.0 or len(radii) == 0:
            continue
        t = np.clip((centers - a) @ d / length ** 2, 0.0, 1.0)
        closest = a + t[:, None] * d
        gap = np.linalg.norm(closest - centers, axis=1) - radii
        j = int(np.argmin(gap))
        if gap[j] >= margin_m:
            continue
        normal = np.zeros_like(d)
        normal[0], normal[1] = -d[1] / length, d[0] / length  # in the x-y plane
        for side in (1.0, -1.0):
            waypoint = centers[j] + side * normal * (radii[j] + margin_m + DETOUR_GAP_M)
            bent = np.vstack([a, waypoint, b])
            if path_clearance(bent, centers, radii) < 0.0:
                continue  # this side is blocked by another sphere: not a homotopy class
            guess = list(straight)
            guess[leg] = bent
            out.append(guess)
    return out


def minimum_fuel(tour: np.ndarray, centers: np.ndarray, radii: np.ndarray, a_max: float,
                 total_time_s: float, guesses: list[list[np.ndarray]],
                 leg_times_s: list[float], cfg: OptimumConfig | None = None) -> Optimum:
    """The minimum-fuel trajectory through ``tour`` in ``total_time_s`` (module docstring).

    ``tour`` (n_legs + 1, dim): dock, targets in order, dock. ``guesses``: initial guesses,
    each one path per leg (its homotopy class). ``leg_times_s``: the initial time split
    (e.g. a flight's), scaled to ``total_time_s``. Raises ``ValueError`` if no guess solves.
    """
    cfg = cfg if cfg is not None else OptimumConfig()
    tour = np.asarray(tour, dtype=float)
    dim = tour.shape[1]
    model = double_integrator(dim)
    x0 = np.concatenate([tour[0], np.zeros(dim)])
    times0 = np.asarray(leg_times_s, dtype=float)
    times0 = times0 * total_time_s / times0.sum()
    wall0 = time.perf_counter()
    best, best_k, solved = None, -1, 0
    for k, guess in enumerate(guesses):
        try:
            result = _optimise_split(x0, tour, guess, centers, radii, model, a_max, times0, cfg)
        except TrajectoryError:
            continue
        if min(tr.clearance_m for tr in result[2]) < cfg.margin_m - CLEARANCE_TOL_M:
            continue  # it left the spheres it was solved against (obstacle_range_m) and came
            #           closer than the margin to another: not a solution of the problem
        solved += 1
        if best is None or result[0] < best[0]:
            best, best_k = result, k
    if best is None:
        raise ValueError(f'minimum_fuel: no solution from any of {len(guesses)} guesses')
    fuel, times, trajs = best
    positions = [tr.x[:, :dim] for tr in trajs]
    return Optimum(delta_v_mps=fuel, total_time_s=float(total_time_s),
                   leg_times_s=[float(t) for t in times],
                   leg_delta_v_mps=[tr.fuel_mps for tr in trajs], positions=positions,
                   min_clearance_m=min(tr.clearance_m for tr in trajs),
                   starts=len(guesses), solved=solved, best_start=best_k,
                   solve_s=time.perf_counter() - wall0)


def _phases(tour: np.ndarray, times: np.ndarray, cfg: OptimumConfig) -> list[Phase]:
    phases = []
    for leg, t_leg in enumerate(times):
        n = max(2, int(round(t_leg / cfg.dt)))
        last = leg == len(times) - 1
        ball = cfg.variant == 'capture' and not last
        phases.append(Phase(steps=n, dt=float(t_leg) / n, goal=tour[leg + 1],
                            capture_radius_m=cfg.capture_radius_m if ball else None,
                            capture_speed_mps=cfg.capture_speed_mps if ball else None))
    return phases


def _solve_split(x0, tour, seeds, centers, radii, model, a_max, times, cfg):
    trajs = solve_phases(x0, _phases(tour, times, cfg), seeds, centers, radii, model, a_max,
                         cfg.margin_m, cfg.obstacle_range_m, cfg.scp_iterations)
    return sum(tr.fuel_mps for tr in trajs), trajs


def _optimise_split(x0, tour, guess, centers, radii, model, a_max, times, cfg):
    """Best (fuel, times, trajectories) over time splits near ``times`` (total fixed)."""
    fuel, trajs = _solve_split(x0, tour, guess, centers, radii, model, a_max, times, cfg)
    step = 0.1  # fraction of a leg's time moved per round, halved when a round fails
    for _ in range(cfg.split_iterations):
        seeds = [tr.x[:, :model.dim] for tr in trajs]  # the solution's homotopy class
        slopes = np.array([_leg_slope(leg, tr, tour, seeds, centers, radii, model, a_max, t,
                                      cfg) for leg, (tr, t) in enumerate(zip(trajs, times))])
        # move time from legs that lose little fuel per second to those that save most
        shift = step * times * (slopes - np.average(slopes, weights=times)) / (
            np.max(np.abs(slopes)) or 1.0)
        trial = np.maximum(times + shift, 2.0 * cfg.dt)
        trial *= times.sum() / trial.sum()
        try:
            f_trial, t_trajs = _solve_split(x0, tour, seeds, centers, radii, model, a_max,
                                            trial, cfg)
        except TrajectoryError:
            f_trial = math.inf
        if f_trial < fuel:
            fuel, trajs, times = f_trial, t_trajs, trial
        else:
            step *= 0.5
    return fuel, times, trajs


def _leg_slope(leg, traj, tour, seeds, centers, radii, model, a_max, t_leg, cfg) -> float:
    """Fuel saved per second of extra time on one leg (rest-to-rest leg alone), m/s^2."""
    start = np.concatenate([tour[leg], np.zeros(model.dim)]) if leg == 0 or \
        cfg.variant == 'rest' else traj.x[0]
    dt_extra = max(0.05 * t_leg, cfg.dt)
    fuels = []
    for t in (t_leg, t_leg + dt_extra):
        n = max(2, int(round(t / cfg.dt)))
        phase = Phase(steps=n, dt=t / n, goal=tour[leg + 1])
        try:
            (tr,) = solve_phases(start, [phase], [seeds[leg]], centers, radii, model, a_max,
                                 cfg.margin_m, cfg.obstacle_range_m, 3)
        except TrajectoryError:
            return 0.0
        fuels.append(tr.fuel_mps)
    return (fuels[0] - fuels[1]) / dt_extra


def flight_legs(flight) -> tuple[list[np.ndarray], list[float]]:
    """A headless flight's legs: positions between captures, and each leg's time (s)."""
    bounds = [0] + list(flight.capture_idx)
    d = flight.dim
    legs = [flight.x[i0:i1 + 1, :d] for i0, i1 in zip(bounds[:-1], bounds[1:])]
    times = [float(flight.t[i1] - flight.t[i0]) for i0, i1 in zip(bounds[:-1], bounds[1:])]
    return legs, times


def flights_optimum(world, flights: list, total_time_s: float, a_max: float,
                    cfg: OptimumConfig | None = None, detours: bool = True) -> Optimum:
    """The optimum of ``world`` in ``total_time_s``, started from completed ``flights``.

    Every flight must have visited the same tour (its legs are the initial guesses; the
    first gives the initial time split); ``detours`` adds :func:`detour_guesses`.
    """
    cfg = cfg if cfg is not None else OptimumConfig()
    done = [f for f in flights if len(f.capture_idx) == f.n_legs]
    if not done:
        raise ValueError('flights_optimum needs at least one completed flight')
    tour = done[0].tour
    guesses = [flight_legs(f)[0] for f in done]
    if detours:
        guesses += detour_guesses(tour, world.obstacle_centers, world.obstacle_radii,
                                  cfg.margin_m, base=guesses[0])
    return minimum_fuel(tour, world.obstacle_centers, world.obstacle_radii, a_max,
                        total_time_s, guesses, flight_legs(done[0])[1], cfg)


def optimum_summary(opt: Optimum) -> dict:
    """The JSON-ready numbers of an :class:`Optimum` (no trajectories)."""
    return {'delta_v_mps': opt.delta_v_mps, 'total_time_s': opt.total_time_s,
            'leg_times_s': opt.leg_times_s, 'leg_delta_v_mps': opt.leg_delta_v_mps,
            'min_clearance_m': opt.min_clearance_m, 'starts': opt.starts,
            'solved': opt.solved, 'best_start': opt.best_start, 'solve_s': opt.solve_s,
            'local_optimum': opt.local}
