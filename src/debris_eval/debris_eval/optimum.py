"""The physical limit of a mission: its minimum-fuel trajectory (offline, CasADi + IPOPT).

For a world, a visiting order, the thruster bound, a keep-out margin and a total mission time
``T``, :func:`minimum_fuel` solves the multi-phase problem (one phase per leg, the time split
between the legs free)::

    min  sum_legs sum_k h_l |u_lk|                          (delta-v, m/s)
    s.t. p+ = p + h_l v + h_l^2 / 2 u,  v+ = v + h_l u       (the double integrator, exact ZOH)
         |u_lk,i| <= a_max                                   (per axis)
         |p_lk - c_j| >= r_j + margin                        (every node, every sphere)
         sum_l N_l h_l = T,  h_l >= h_min
         legs end at rest on their target (``rest``) or anywhere in the capture ball
         (``capture``: |p - target| <= capture_radius, |v| <= capture_speed; the next leg
         starts there), the first starts at rest on the dock, the last ends at rest on it.

The problem is non-convex (keep-out); IPOPT returns a local optimum. It is started from
every given initial guess (the flown trajectories of the methods: each fixes a homotopy class
around the spheres) and the best converged solution is kept; the result says how many
starts converged and that it is a local optimum. ``|u|`` is the epigraph ``s >= |u|``
(``s^2 >= u.u + eps``, ``s >= 0``). The double integrator only: the orbital scenario's CW
plant is not covered (the README says so).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import time

import casadi as ca
import numpy as np

from debris_core.checks import is_positive_real
from debris_core.config import setting

EPS_U2 = 1.0e-10  # (m/s^2)^2, smooths the epigraph |u| at u = 0
VARIANTS = ('rest', 'capture')


@dataclass(frozen=True)
class OptimumConfig:
    """Tuning of the minimum-fuel reference solve."""

    dt: float = 0.1
    """s, nominal node spacing (the legs' N_l are set from it; h_l is then free)."""
    margin_m: float = 0.1
    """m, keep-out clearance from every sphere surface."""
    variant: str = setting('rest', choices=VARIANTS)
    """rest: every leg ends at rest on its target; capture: anywhere in the capture ball."""
    capture_radius_m: float = 0.1
    """m, capture ball radius (capture variant)."""
    capture_speed_mps: float = 0.05
    """m/s, capture speed bound (capture variant)."""
    min_step_fraction: float = 0.25
    """h_l >= this fraction of dt (keeps the discretisation fine)."""
    max_iter: int = 1000
    """IPOPT iterations per start."""
    tol: float = 1.0e-8
    """IPOPT tolerance."""

    def __post_init__(self) -> None:
        """Positive numbers, a known variant."""
        for name in ('dt', 'capture_radius_m', 'capture_speed_mps', 'min_step_fraction',
                     'tol'):
            if not is_positive_real(getattr(self, name)):
                raise ValueError(f'OptimumConfig.{name} must be a finite number > 0')
        if self.variant not in VARIANTS:
            raise ValueError(f'OptimumConfig.variant must be one of {VARIANTS}')


@dataclass
class Optimum:
    """A minimum-fuel solution (local optimum of the non-convex problem)."""

    delta_v_mps: float
    """m/s, sum h |u|: the fuel of the solution."""
    total_time_s: float
    """s, the mission time (fixed)."""
    leg_times_s: list[float]
    """s, the time of each leg (chosen by the optimizer)."""
    positions: list[np.ndarray]
    """Per leg, the positions (N_l + 1, dim), m."""
    commands: list[np.ndarray]
    """Per leg, the commands (N_l, dim), m/s^2."""
    min_clearance_m: float
    """m, smallest distance of a node to a sphere surface."""
    starts: int
    """Initial guesses tried."""
    converged: int
    """Starts IPOPT solved to its tolerance."""
    best_start: int
    """Index of the start that gave the solution."""
    solve_s: float
    """s, wall time of all starts."""
    local: bool = True
    """Always True: IPOPT proves local optimality only (non-convex keep-out)."""


def leg_initial_guess(positions: np.ndarray, n: int) -> np.ndarray:
    """``n + 1`` positions resampled uniformly in time from a leg's flown positions."""
    positions = np.asarray(positions, dtype=float)
    src = np.linspace(0.0, 1.0, len(positions))
    dst = np.linspace(0.0, 1.0, n + 1)
    return np.column_stack([np.interp(dst, src, positions[:, i])
                            for i in range(positions.shape[1])])


def minimum_fuel(tour: np.ndarray, centers: np.ndarray, radii: np.ndarray, a_max: float,
                 total_time_s: float, guesses: list[list[np.ndarray]],
                 cfg: OptimumConfig | None = None) -> Optimum:
    """The minimum-fuel trajectory through ``tour`` in ``total_time_s`` (module docstring).

    ``tour`` (n_legs + 1, dim): dock, targets in order, dock. ``guesses``: initial guesses,
    each a list with one position array per leg (any number of samples: resampled). Raises
    ``ValueError`` if no start converges.
    """
    cfg = cfg if cfg is not None else OptimumConfig()
    tour = np.asarray(tour, dtype=float)
    n_legs, dim = len(tour) - 1, tour.shape[1]
    if not guesses:
        raise ValueError('minimum_fuel needs at least one initial guess')
    # nodes per leg from the first guess's time split (the legs' lengths)
    lengths = np.array([max(_length(g), 1e-3) for g in guesses[0]])
    split = lengths / lengths.sum() * total_time_s
    steps = [max(2, int(round(t / cfg.dt))) for t in split]
    nlp, unpack, lbx, ubx, lbg, ubg, make_x0 = _problem(tour, centers, radii, a_max,
                                                        total_time_s, steps, cfg)
    solver = ca.nlpsol('minimum_fuel', 'ipopt', nlp, {
        'print_time': False, 'ipopt.print_level': 0, 'ipopt.sb': 'yes',
        'ipopt.max_iter': cfg.max_iter, 'ipopt.tol': cfg.tol,
        'ipopt.mu_strategy': 'adaptive'})
    best, best_k, converged = None, -1, 0
    wall0 = time.perf_counter()
    for k, guess in enumerate(guesses):
        x0 = make_x0(guess)
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        ok = solver.stats()['success']
        self_debug = solver.stats()['return_status']; print('DEBUG', k, self_debug, solver.stats()['iter_count'], float(sol['f']))
        if not ok:
            continue
        converged += 1
        fuel = float(sol['f'])
        if best is None or fuel < best[0]:
            best, best_k = (fuel, np.asarray(sol['x']).ravel()), k
    if best is None:
        raise ValueError(f'minimum_fuel: IPOPT converged from none of {len(guesses)} starts')
    positions, commands, h = unpack(best[1])
    clearance = min((float(np.min(np.linalg.norm(p[:, None] - centers[None], axis=2)
                                  - radii[None])) for p in positions if len(radii)),
                    default=math.inf)
    return Optimum(delta_v_mps=best[0], total_time_s=float(total_time_s),
                   leg_times_s=[float(hl * nl) for hl, nl in zip(h, steps)],
                   positions=positions, commands=commands, min_clearance_m=clearance,
                   starts=len(guesses), converged=converged, best_start=best_k,
                   solve_s=time.perf_counter() - wall0)


def _length(points: np.ndarray) -> float:
    points = np.asarray(points, dtype=float)
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1))) if len(points) > 1 \
        else 0.0


def _problem(tour, centers, radii, a_max, total_time_s, steps, cfg):
    """The NLP: variables per leg [h, (p, v) nodes, u, s]; bounds; guess builder; unpacker."""
    dim = tour.shape[1]
    n_legs = len(steps)
    inflated2 = (np.asarray(radii, dtype=float) + cfg.margin_m) ** 2
    xs, lbx, ubx = [], [], []
    gs, lbg, ubg = [], [], []
    cost = 0
    legs = []
    h_min = cfg.min_step_fraction * cfg.dt
    prev_end = None
    for leg, n in enumerate(steps):
        h = ca.SX.sym(f'h{leg}')
        p = ca.SX.sym(f'p{leg}', dim, n + 1)
        v = ca.SX.sym(f'v{leg}', dim, n + 1)
        u = ca.SX.sym(f'u{leg}', dim, n)
        s = ca.SX.sym(f's{leg}', n)
        legs.append((h, p, v, u, s))
        xs += [h, ca.vec(p), ca.vec(v), ca.vec(u), s]
        lbx += [h_min] + [-np.inf] * (2 * dim * (n + 1)) + [-a_max] * (dim * n) + [0.0] * n
        ubx += [np.inf] + [np.inf] * (2 * dim * (n + 1)) + [a_max] * (dim * n) + [np.inf] * n
        for k in range(n):
            gs.append(p[:, k + 1] - (p[:, k] + h * v[:, k] + 0.5 * h * h * u[:, k]))
            gs.append(v[:, k + 1] - (v[:, k] + h * u[:, k]))
            lbg += [0.0] * (2 * dim)
            ubg += [0.0] * (2 * dim)
            gs.append(s[k] ** 2 - ca.dot(u[:, k], u[:, k]) - EPS_U2)
            lbg.append(0.0)
            ubg.append(np.inf)
            cost += h * s[k]
        for k in range(1, n + 1):
            for c, r2 in zip(centers, inflated2):
                d = p[:, k] - c
                gs.append(ca.dot(d, d))
                lbg.append(float(r2))
                ubg.append(np.inf)
        # start: the dock at rest, or where the previous leg ended
        if prev_end is None:
            gs += [p[:, 0] - tour[0], v[:, 0]]
            lbg += [0.0] * (2 * dim)
            ubg += [0.0] * (2 * dim)
        else:
            gs += [p[:, 0] - prev_end[0], v[:, 0] - prev_end[1]]
            lbg += [0.0] * (2 * dim)
            ubg += [0.0] * (2 * dim)
        goal = tour[leg + 1]
        last = leg == n_legs - 1
        if cfg.variant == 'rest' or last:
            gs += [p[:, n] - goal, v[:, n]]
            lbg += [0.0] * (2 * dim)
            ubg += [0.0] * (2 * dim)
        else:
            miss = p[:, n] - goal
            gs += [ca.dot(miss, miss), ca.dot(v[:, n], v[:, n])]
            lbg += [0.0, 0.0]
            ubg += [cfg.capture_radius_m ** 2, cfg.capture_speed_mps ** 2]
        prev_end = (p[:, n], v[:, n])
    gs.append(sum(h * n for (h, _, _, _, _), n in zip(legs, steps)) - total_time_s)
    lbg.append(0.0)
    ubg.append(0.0)
    nlp = {'x': ca.vertcat(*xs), 'f': cost, 'g': ca.vertcat(*gs)}

    def make_x0(guess: list[np.ndarray]) -> np.ndarray:
        parts = []
        lengths = np.array([max(_length(g), 1e-3) for g in guess])
        times = lengths / lengths.sum() * total_time_s
        for (n, t_leg, g) in zip(steps, times, guess):
            h = t_leg / n
            pos = leg_initial_guess(g, n)
            vel = np.gradient(pos, h, axis=0)
            acc = np.clip(np.diff(vel, axis=0) / h, -a_max, a_max)
            parts += [[h], pos.T.ravel(order='F'), vel.T.ravel(order='F'),
                      acc.T.ravel(order='F'), np.linalg.norm(acc, axis=1) + 1e-6]
        return np.concatenate([np.asarray(x, dtype=float).ravel() for x in parts])

    def unpack(x: np.ndarray):
        positions, commands, hs = [], [], []
        i = 0
        for n in steps:
            hs.append(float(x[i]))
            i += 1
            positions.append(x[i:i + dim * (n + 1)].reshape(n + 1, dim))
            i += 2 * dim * (n + 1)
            commands.append(x[i:i + dim * n].reshape(n, dim))
            i += dim * n + n
        return positions, commands, hs

    return nlp, unpack, lbx, ubx, lbg, ubg, make_x0
