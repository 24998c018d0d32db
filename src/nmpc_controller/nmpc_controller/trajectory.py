"""Minimum-fuel trajectory of one leg in the homotopy class of a planned path (no ROS).

Given the chaser's state, the leg's goal (reached at rest), a collision-free seed path (the
APF leg: it picks the side of every sphere), the keep-out spheres, the prediction model and
a duration ``T``, :func:`fuel_optimal_trajectory` solves

    min  sum_k |u_k|_2 dt                    (delta-v, m/s)
    s.t. x_{k+1} = A x_k + B u_k             (the exact zero-order-hold model, DI or CW)
         x_0 = state,  x_N = [goal, 0]       (rest at the goal after N = T / dt steps)
         |u_k,i| <= a_max                    (thrusters, per axis)
         n_jk . (p_k - c_j) >= r_j + margin  (keep-out of sphere j at step k)

a second-order cone program (Clarabel). The keep-out is the non-convex ``|p_k - c_j| >= r_j +
margin``; fixing the side of every sphere turns it into the half-plane through the point of
the sphere nearest to a guess ``g_k`` of ``p_k`` (``n_jk = (g_k - c_j) / |g_k - c_j|``), which
lies entirely outside the sphere: every solution is collision-free at the samples. The first
guess is the seed path, time-parametrised by arc length; each further iteration re-linearises
at the previous solution (sequential convex programming), which is feasible for the new
half-planes, so the fuel never increases. The result is a local optimum in the seed's
homotopy class.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import clarabel
import numpy as np
from scipy import sparse

from debris_core.checks import is_positive_real
from debris_core.config import ConfigError, setting
from debris_core.dynamics import LinearModel
from debris_core.units import NS_PER_S

REGULARIZATION = 1.0e-4  # weight of sum |u|^2 dt against the fuel: makes the optimum unique
MAX_STEPS = 20_000       # a leg longer than this many control periods is refused
CONVERGED_RELATIVE = 1.0e-4  # SCP stops when the fuel improves by less than this fraction
SAMPLE_TOLERANCE = 1.0e-6  # of a period: a time this close below a sample is that sample


class TrajectoryError(ValueError):
    """No fuel-optimal trajectory (solver failure, infeasible leg): the caller falls back."""


@dataclass(frozen=True)
class TrajectoryConfig:
    """Tuning of the fuel-optimal reference (``trajectory.*``; live: used at the next solve)."""

    accel_fraction: float = setting(0.8, range=(0.0, 1.0), dynamic=True)
    """Share of the thruster bound a_max the reference may use (the rest is for feedback)."""
    keepout_margin_m: float = setting(0.1, range=(0.0, 1.0e6), dynamic=True)
    """m, clearance of the trajectory from every sphere surface (capped by the seed's own)."""
    obstacle_range_m: float = setting(2.0, range=(0.0, 1.0e9), dynamic=True)
    """m, a sphere enters the keep-out of step k when the guess is this close to its surface."""
    scp_iterations: int = setting(3, range=(1, 50), dynamic=True)
    """Convex solves at most (each re-linearises the keep-out at the previous solution)."""
    replan_error_m: float = setting(0.3, range=(0.0, 1.0e6), dynamic=True)
    """m, the trajectory is solved again from the current state beyond this tracking error."""

    def __post_init__(self) -> None:
        """Fraction in (0, 1], lengths > 0."""
        if not (is_positive_real(self.accel_fraction) and self.accel_fraction <= 1.0):
            raise ConfigError(f'accel_fraction: must be in (0, 1], got {self.accel_fraction!r}')
        for name in ('obstacle_range_m', 'replan_error_m'):
            if not is_positive_real(getattr(self, name)):
                raise ConfigError(f'{name}: must be a finite number > 0, '
                                  f'got {getattr(self, name)!r}')


@dataclass(frozen=True)
class Trajectory:
    """A time-parametrised leg: states and commands every ``dt`` from the start."""

    dt: float
    """s, sample period."""
    x: np.ndarray
    """(N + 1, 2 dim): states [p (m), v (m/s)] at k dt, k = 0..N; x[N] at rest on the goal."""
    u: np.ndarray
    """(N, dim), m/s^2: commands held over [k dt, (k + 1) dt)."""
    fuel_mps: float
    """m/s, sum |u_k| dt: the delta-v of the trajectory."""
    iterations: int
    """Convex solves made."""
    clearance_m: float
    """m, smallest distance of a sample to a sphere surface."""

    @property
    def duration_s(self) -> float:
        """s, time to the goal."""
        return self.dt * len(self.u)

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and command at times ``t_s`` (s from the start; at rest after).

        States are interpolated linearly between samples (exact at the samples, the
        lockstep case); the command is the one held over the period containing the time.
        """
        n = len(self.u)
        dim = self.u.shape[1]
        pos = np.clip(np.asarray(t_s, dtype=float) / self.dt, 0.0, float(n))
        k = np.minimum(np.floor(pos + SAMPLE_TOLERANCE).astype(int), n)
        frac = np.clip(pos - k, 0.0, 1.0)[:, None]
        k1 = np.minimum(k + 1, n)
        x = self.x[k] + frac * (self.x[k1] - self.x[k])
        u = np.vstack([self.u, np.zeros((1, dim))])[k]
        return x[:, :dim], x[:, dim:], u


def leg_duration(length_m: float, v_cruise_mps: float, a_ref_mps2: float,
                 v0_mps: float = 0.0) -> float:
    """s, the time the trapezoid speed profile (ramp a_ref, cruise, brake) takes over a leg."""
    v_peak = min(v_cruise_mps, math.sqrt(a_ref_mps2 * length_m + 0.5 * v0_mps ** 2))
    if v_peak <= 0.0:
        return 0.0
    d_ramp = (v_peak ** 2 - v0_mps ** 2) / (2.0 * a_ref_mps2) + v_peak ** 2 / (2.0 * a_ref_mps2)
    return ((v_peak - v0_mps) / a_ref_mps2 + v_peak / a_ref_mps2
            + max(length_m - d_ramp, 0.0) / v_peak)


def fuel_optimal_trajectory(x0: np.ndarray, goal: np.ndarray, seed: np.ndarray,
                            centers: np.ndarray, radii: np.ndarray, model: LinearModel,
                            dt: float, duration_s: float, a_max: float,
                            cfg: TrajectoryConfig) -> Trajectory:
    """The minimum-fuel trajectory from ``x0`` to rest at ``goal`` (see the module docstring).

    ``seed`` (M, dim) is a collision-free path from near ``x0`` to ``goal``; ``a_max`` the
    thruster bound per axis (the reference uses ``cfg.accel_fraction`` of it). Raises
    :class:`TrajectoryError` if no trajectory is found.
    """
    phase = Phase(steps=phase_steps(duration_s, dt), dt=float(dt),
                  goal=np.asarray(goal, dtype=float))
    (traj,) = solve_phases(x0, [phase], [seed], centers, radii, model,
                           cfg.accel_fraction * a_max, cfg.keepout_margin_m,
                           cfg.obstacle_range_m, cfg.scp_iterations)
    return traj


@dataclass(frozen=True)
class Phase:
    """One leg of a multi-phase minimum-fuel problem."""

    steps: int
    """N, control periods of the leg."""
    dt: float
    """s, their length."""
    goal: np.ndarray
    """m, the leg's target (dim,)."""
    capture_radius_m: float | None = None
    """None: the leg ends at rest on the goal; else anywhere within this radius ..."""
    capture_speed_mps: float | None = None
    """... at a speed at most this (the next leg starts there)."""


def phase_steps(duration_s: float, dt: float) -> int:
    """Control periods of ``dt`` covering ``duration_s`` (``TrajectoryError`` if too many)."""
    n = max(1, int(math.ceil(duration_s / dt - 1e-9)))
    if n > MAX_STEPS:
        raise TrajectoryError(f'leg of {duration_s:.1f} s needs {n} steps of {dt} s '
                              f'(more than {MAX_STEPS})')
    return n


def solve_phases(x0: np.ndarray, phases: list[Phase], seeds: list[np.ndarray],
                 centers: np.ndarray, radii: np.ndarray, model: LinearModel, bound: float,
                 margin_m: float, obstacle_range_m: float,
                 iterations: int) -> list[Trajectory]:
    """Minimum fuel through consecutive legs from ``x0``, one seed path per leg (SCP).

    ``bound`` is the per-axis command bound used (m/s^2); ``margin_m`` the keep-out margin
    (capped by the seeds' own clearance, so the first convex problem is feasible). Returns
    one :class:`Trajectory` per leg: the best iterate (the fuel never increases).
    """
    dim = model.dim
    x0 = np.asarray(x0, dtype=float)
    guesses, start = [], x0[:dim]
    for phase, seed in zip(phases, seeds):
        guesses.append(_seed_positions(start, np.asarray(seed, dtype=float), phase.goal,
                                       phase.steps))
        start = phase.goal
    margin = min(margin_m, max(min(_clearance(g, centers, radii) for g in guesses), 0.0))
    models = [model.discretize(ph.dt) for ph in phases]
    best: list[Trajectory] | None = None
    best_fuel = math.inf
    for it in range(1, iterations + 1):
        xs, us = _solve(x0, phases, models, guesses, centers, radii, bound, margin,
                        obstacle_range_m)
        trajs = [Trajectory(dt=ph.dt, x=x, u=u,
                            fuel_mps=float(np.sum(np.linalg.norm(u, axis=1)) * ph.dt),
                            iterations=it, clearance_m=_clearance(x[:, :dim], centers, radii))
                 for ph, x, u in zip(phases, xs, us)]
        fuel = sum(tr.fuel_mps for tr in trajs)
        improved = fuel < best_fuel * (1.0 - CONVERGED_RELATIVE)
        if fuel < best_fuel:
            best, best_fuel = trajs, fuel
        if not improved:
            break
        guesses = [x[:, :dim] for x in xs]
    return best


def _seed_positions(start: np.ndarray, seed: np.ndarray, goal: np.ndarray,
                    n: int) -> np.ndarray:
    """(n + 1, dim) guesses of the positions: the seed path from start to goal, by arc length."""
    pts = np.vstack([start, seed, goal])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-12])
    pts = pts[keep]
    if len(pts) == 1:
        return np.repeat(pts, n + 1, axis=0)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    # a smooth-step schedule (slow at both ends, as a rest-to-rest flight)
    tau = np.linspace(0.0, 1.0, n + 1)
    s = arc[-1] * (3.0 * tau ** 2 - 2.0 * tau ** 3)
    return np.column_stack([np.interp(s, arc, pts[:, i]) for i in range(pts.shape[1])])


def _clearance(points: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> float:
    if len(radii) == 0:
        return math.inf
    d = np.linalg.norm(points[:, None, :] - centers[None], axis=2) - radii[None]
    return float(np.min(d))


def _solve(x0: np.ndarray, phases: list[Phase], models: list[tuple[np.ndarray, np.ndarray]],
           guesses: list[np.ndarray], centers: np.ndarray, radii: np.ndarray, bound: float,
           margin: float, obstacle_range: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """One convex solve of all legs with the keep-out linearised at ``guesses``.

    Variables, leg after leg: ``x_1..x_N`` (the state after each step), ``u_0..u_{N-1}``
    and ``s_0..s_{N-1}`` (the epigraph of ``|u_k|``); a leg starts from the previous leg's
    ``x_N`` (the first from ``x0``). Clarabel's form ``A z + s = b``, ``s`` in the cones: zero
    (dynamics, the ends at rest), nonnegative (box, keep-out), second-order (``|u_k| <= s_k``,
    the capture balls).
    """
    nx, nu = models[0][0].shape[0], models[0][1].shape[1]
    dim = nu
    offsets, col = [], 0  # first column of each leg's x, u and s blocks
    for ph in phases:
        offsets.append((col, col + ph.steps * nx, col + ph.steps * (nx + nu)))
        col += ph.steps * (nx + nu + 1)
    n_var = col
    blocks = {'zero': [], 'nonneg': [], 'soc': []}  # (rows, cols, vals, rhs, n_rows)

    def add(kind: str, rows, cols, vals, rhs, n_rows: int) -> None:
        blocks[kind].append((np.asarray(rows, dtype=int), np.asarray(cols, dtype=int),
                             np.asarray(vals, dtype=float), np.asarray(rhs, dtype=float),
                             n_rows))

    q = np.zeros(n_var)
    p_diag = np.zeros(n_var)
    ri, ci = np.meshgrid(np.arange(nx), np.arange(nx), indexing='ij')
    rb, cb = np.meshgrid(np.arange(nx), np.arange(nu), indexing='ij')
    prev_end = None  # first column of the previous leg's x_N
    for ph, (a_d, b_d), guess, (ox, ou, os_) in zip(phases, models, guesses, offsets):
        n = ph.steps
        ks = np.arange(n)
        x_col = ox + (ks - 1) * nx        # column of x_k, k >= 1 (k = 0: the leg's start)
        u_col = ou + ks * nu
        # dynamics: x_{k+1} - A x_k - B u_k = 0
        rows = [(ks[:, None] * nx + np.arange(nx)).ravel(),
                (ks[:, None, None] * nx + rb).ravel()]
        cols = [(ox + ks[:, None] * nx + np.arange(nx)).ravel(),
                (u_col[:, None, None] + cb).ravel()]
        vals = [np.ones(n * nx), np.tile(-b_d.ravel(), n)]
        if n > 1:
            rows.append((ks[1:, None, None] * nx + ri).ravel())
            cols.append((x_col[1:, None, None] + ci).ravel())
            vals.append(np.tile(-a_d.ravel(), n - 1))
        rhs = np.zeros(n * nx)
        if prev_end is None:
            rhs[:nx] = a_d @ x0
        else:  # this leg's x_0 is the previous leg's x_N
            rows.append(ri.ravel())
            cols.append(prev_end + ci.ravel())
            vals.append(-a_d.ravel())
        add('zero', np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), rhs,
            n * nx)
        end_col = ox + (n - 1) * nx
        if ph.capture_radius_m is None:  # at rest on the goal
            add('zero', np.arange(nx), end_col + np.arange(nx), np.ones(nx),
                np.concatenate([ph.goal, np.zeros(dim)]), nx)
        else:  # |p_N - goal| <= r and |v_N| <= v: cones (r, goal - p_N), (v, -v_N)
            add('soc', np.concatenate([1 + np.arange(dim), dim + 2 + np.arange(dim)]),
                np.concatenate([end_col + np.arange(dim), end_col + dim + np.arange(dim)]),
                np.ones(2 * dim),
                np.concatenate([[ph.capture_radius_m], ph.goal, [ph.capture_speed_mps],
                                np.zeros(dim)]), 2 * (dim + 1))
        prev_end = end_col
        # box: bound - u >= 0, bound + u >= 0
        cu = (u_col[:, None] + np.arange(nu)).ravel()
        m = len(cu)
        add('nonneg', np.concatenate([2 * np.arange(m), 2 * np.arange(m) + 1]),
            np.concatenate([cu, cu]), np.concatenate([np.ones(m), -np.ones(m)]),
            np.full(2 * m, bound), 2 * m)
        # keep-out half-planes at the guess: n . p_k >= n . c + r + margin, k = 1..N
        offset = guess[1:, None, :] - centers[None]
        dist = np.linalg.norm(offset, axis=2)
        k_idx, j_idx = np.nonzero((dist - radii[None] <= obstacle_range) & (dist > 0.0))
        normals = offset[k_idx, j_idx] / dist[k_idx, j_idx, None]
        h = len(k_idx)
        add('nonneg', np.repeat(np.arange(h), nu),
            (ox + k_idx[:, None] * nx + np.arange(nu)).ravel(), -normals.ravel(),
            -(np.sum(normals * centers[j_idx], axis=1) + radii[j_idx] + margin), h)
        # |u_k| <= s_k: cones (s_k, u_k)
        cone = ks[:, None] * (nu + 1)
        add('soc', np.concatenate([cone.ravel(), (cone + 1 + np.arange(nu)).ravel()]),
            np.concatenate([os_ + ks, cu]), -np.ones(n + n * nu), np.zeros(n * (nu + 1)),
            n * (nu + 1))
        q[os_:os_ + n] = ph.dt
        p_diag[ou:ou + n * nu] = 2.0 * REGULARIZATION * ph.dt
    rows, cols, vals, rhs, cones = [], [], [], [], []
    row = 0
    for kind in ('zero', 'nonneg', 'soc'):
        first = row
        for r, c, v, b, n_rows in blocks[kind]:
            rows.append(r + row)
            cols.append(c)
            vals.append(v)
            rhs.append(b)
            row += n_rows
        if kind == 'zero':
            cones.append(clarabel.ZeroConeT(row - first))
        elif kind == 'nonneg':
            cones.append(clarabel.NonnegativeConeT(row - first))
        else:
            cones += [clarabel.SecondOrderConeT(nu + 1)] * ((row - first) // (nu + 1))
    a_mat = sparse.csc_matrix((np.concatenate(vals),
                               (np.concatenate(rows), np.concatenate(cols))),
                              shape=(row, n_var))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    sol = clarabel.DefaultSolver(sparse.diags(p_diag, format='csc'), q, a_mat,
                                 np.concatenate(rhs), cones, settings).solve()
    if str(sol.status) not in ('Solved', 'AlmostSolved'):
        raise TrajectoryError(f'fuel-optimal trajectory: Clarabel {sol.status}')
    z = np.asarray(sol.x)
    # the interior point's round-off: clip into the box, then propagate the model exactly,
    # so the reference states and commands are consistent to the last bit
    xs, us = [], []
    start = np.asarray(x0, dtype=float)
    for ph, (a_d, b_d), (ox, ou, os_) in zip(phases, models, offsets):
        u = np.clip(z[ou:ou + ph.steps * nu].reshape(ph.steps, nu), -bound, bound)
        x = np.empty((ph.steps + 1, nx))
        x[0] = start
        for k in range(ph.steps):
            x[k + 1] = a_d @ x[k] + b_d @ u[k]
        xs.append(x)
        us.append(u)
        start = x[-1]
    return xs, us


class TrajectoryReference:
    """The NMPC's horizon along a :class:`Trajectory` started at ``start_ns`` (time-indexed).

    Unlike the path-following reference, the reference here is where the trajectory is at
    each time, with its velocity and its command as feed-forward: the NMPC only corrects the
    deviation from it. After the trajectory's end the reference rests on the goal.
    """

    def __init__(self, trajectory: Trajectory, start_ns: int) -> None:
        self.trajectory = trajectory
        self.start_ns = int(start_ns)
        self._dt_ns = int(round(trajectory.dt * NS_PER_S))
        self._padded: tuple[np.ndarray, np.ndarray] | None = None  # for aligned stamps

    def elapsed_s(self, stamp_ns: int) -> float:
        """s of the trajectory at ``stamp_ns``."""
        return (int(stamp_ns) - self.start_ns) / NS_PER_S

    def error_m(self, stamp_ns: int, position: np.ndarray) -> float:
        """m, distance of ``position`` from the trajectory's position at ``stamp_ns``."""
        offset_ns = int(stamp_ns) - self.start_ns
        traj = self.trajectory
        if offset_ns >= 0 and offset_ns % self._dt_ns == 0:
            k = min(offset_ns // self._dt_ns, len(traj.u))
            ref = traj.x[k, :traj.u.shape[1]]
        else:
            ref = traj.sample(np.array([self.elapsed_s(stamp_ns)]))[0][0]
        return math.dist(position, ref)

    def horizon(self, stamp_ns: int, n: int,
                dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(ref_pos, ref_vel, u_ref)`` for the next ``n`` steps of ``dt`` from ``stamp_ns``.

        ``ref_pos[k]``, ``ref_vel[k]``: the trajectory at ``(k + 1) dt`` from now (the
        predicted states x_1..x_N); ``u_ref[k]``: its command over ``[k dt, (k + 1) dt)``.
        """
        offset_ns = int(stamp_ns) - self.start_ns
        if offset_ns >= 0 and offset_ns % self._dt_ns == 0 and \
                abs(dt * NS_PER_S - self._dt_ns) < 1.0:  # on the samples: slices (lockstep)
            x_pad, u_pad = self._aligned(n)
            k = min(offset_ns // self._dt_ns, len(self.trajectory.u))
            dim = u_pad.shape[1]
            return x_pad[k + 1:k + n + 1, :dim], x_pad[k + 1:k + n + 1, dim:], u_pad[k:k + n]
        t0 = self.elapsed_s(stamp_ns)
        pos, vel, u = self.trajectory.sample(t0 + dt * np.arange(n + 1))
        return pos[1:], vel[1:], u[:-1]

    def _aligned(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """States and commands padded with the rest at the goal for ``n`` more periods."""
        if self._padded is None or len(self._padded[0]) < len(self.trajectory.x) + n:
            traj = self.trajectory
            x_pad = np.vstack([traj.x, np.repeat(traj.x[-1:], n + 1, axis=0)])
            u_pad = np.vstack([traj.u, np.zeros((n + 1, traj.u.shape[1]))])
            self._padded = (x_pad, u_pad)
        return self._padded
