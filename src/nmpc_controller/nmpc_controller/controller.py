"""The leg controller: what the NMPC node does once per control period (no ROS).

:class:`LegController` holds the current leg (checked against the keep-out spheres), the
reference along it (:class:`~nmpc_controller.reference.PathReference`), the solver and its
previous command, the control-period rule and the dead-reckoning brake used while the
odometry is stale. The NMPC node only converts messages, synchronises with the planner, times
and publishes; the headless loop composes the same object.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from debris_core.geometry import path_clearance, path_length
from debris_core.status import NmpcStatus
from debris_core.units import NS_PER_S
from nmpc_controller.ocp import NmpcConfig
from nmpc_controller.reference import PathReference
from nmpc_controller.solver import NmpcResult, NmpcSolver

DUE_FRACTION = 0.999        # a sample this fraction of a period after the last command is due
STOPPED_SPEED_MPS = 1e-3    # m/s, dead-reckoned speed below which braking ends


class PathRejected(ValueError):
    """A leg that enters an obstacle: the previous leg is kept."""


@dataclass(frozen=True)
class ControlStep:
    """One control period's command and the solve behind it."""

    u: np.ndarray
    """Command (dim,), m/s^2, finite and inside the box."""
    result: NmpcResult | None
    """The solver's result (None for controllers without one)."""

    def status(self, latency_ms: float, sync_wait_ms: float) -> NmpcStatus | None:
        """The ``/nmpc/status`` values of this step (None without a solver result)."""
        r = self.result
        if r is None:
            return None
        return NmpcStatus(solve_ms=r.solve_time_s * 1e3, latency_ms=float(latency_ms),
                          sync_wait_ms=float(sync_wait_ms), iterations=int(r.iterations),
                          solver_status=str(r.status), fallback=r.fallback,
                          max_slack_m=float(r.max_slack_m))


class LegController:
    """Tracks the current leg with the NMPC, one command per control period."""

    def __init__(self, config: NmpcConfig, dim: int, v_cruise_mps: float, a_ref_mps2: float,
                 solver: NmpcSolver | None = None) -> None:
        self.config = config
        self.dim = int(dim)
        self.v_cruise_mps = float(v_cruise_mps)
        self.a_ref_mps2 = float(a_ref_mps2)
        self.solver = solver if solver is not None else NmpcSolver(config, dim)
        self.centers = np.zeros((0, self.dim))   # m
        self.radii = np.zeros(0)                  # m
        self.path: tuple[int, np.ndarray] | None = None   # (stamp ns, points (k, dim) m)
        self.reference: PathReference | None = None
        self._reference_stamp: int | None = None
        self.u_prev = np.zeros(self.dim)          # m/s^2, the last command sent
        self.last_cmd_stamp_ns: int | None = None
        self._due_ns = int(DUE_FRACTION * config.dt * NS_PER_S)
        self.stale_state: np.ndarray | None = None  # dead-reckoned [p, v] while stale
        self._stale_since_ns = 0

    # -- inputs ----------------------------------------------------------------------------
    def set_obstacles(self, centers: np.ndarray, radii: np.ndarray) -> None:
        """Take the keep-out spheres (centres (m, dim), radii (m,), m)."""
        self.centers = np.asarray(centers, dtype=float).reshape(-1, self.dim)
        self.radii = np.asarray(radii, dtype=float).reshape(-1)

    def adopt_path(self, stamp_ns: int, points: np.ndarray) -> float:
        """Track this leg from now on; return its clearance (m) to the nearest sphere surface.

        ``PathRejected`` (the previous leg stays) if the path enters an obstacle.
        """
        points = np.asarray(points, dtype=float)
        if len(points) == 0:
            raise PathRejected('the path has no poses')
        clearance = path_clearance(points, self.centers, self.radii)
        if clearance < 0.0:
            raise PathRejected(f'it enters an obstacle (clearance {clearance:.3f} m)')
        self.path = (int(stamp_ns), points)
        return clearance

    @property
    def path_stamp_ns(self) -> int | None:
        """Stamp of the leg being tracked (None before the first)."""
        return None if self.path is None else self.path[0]

    @property
    def path_length_m(self) -> float:
        """Length of the leg being tracked, m."""
        return 0.0 if self.path is None else path_length(self.path[1])

    # -- control ---------------------------------------------------------------------------
    def due(self, stamp_ns: int) -> bool:
        """True if a sample at ``stamp_ns`` starts a new control period (else already answered)."""
        return self.last_cmd_stamp_ns is None or stamp_ns >= self.last_cmd_stamp_ns + self._due_ns

    def step(self, stamp_ns: int, x: np.ndarray) -> ControlStep:
        """The command answering state ``x = [p, v]`` (m, m/s) sampled at ``stamp_ns``."""
        if self.path is None:
            raise RuntimeError('step() needs a leg (adopt_path first)')
        if self.path[0] != self._reference_stamp:
            self.reference = PathReference(self.path[1], self.v_cruise_mps, self.a_ref_mps2)
            self._reference_stamp = self.path[0]
        d, cfg = self.dim, self.config
        ref_pos, ref_vel = self.reference.horizon(x[:d], cfg.horizon, cfg.dt, velocity=x[d:])
        result = self.solver.solve(x, self.u_prev, ref_pos, ref_vel, self.centers, self.radii)
        self.u_prev = result.u
        self.last_cmd_stamp_ns = int(stamp_ns)
        return ControlStep(result.u, result)

    def reset(self) -> None:
        """Odometry time went backwards: drop the warm start, the period and the reference."""
        self.solver.reset()
        self.last_cmd_stamp_ns = None
        self.u_prev = np.zeros(self.dim)
        self._reference_stamp = None

    # -- stale odometry --------------------------------------------------------------------
    def begin_dead_reckoning(self, x: np.ndarray, since_ns: int) -> None:
        """Odometry stopped at state ``x`` received at ``since_ns`` (node time)."""
        self.stale_state = np.asarray(x, dtype=float).copy()
        self._stale_since_ns = int(since_ns)

    def end_dead_reckoning(self) -> None:
        """Fresh odometry: the NMPC takes over again."""
        self.stale_state = None

    def dead_reckoning_command(self, now_ns: int) -> np.ndarray:
        """Brake on the state dead reckoned to ``now_ns``; zero thrust once stopped.

        The state is propagated with the prediction model (Clohessy-Wiltshire in orbit) over
        the node time since the last propagation, the last command held.
        """
        elapsed_s = (now_ns - self._stale_since_ns) / NS_PER_S
        if elapsed_s > 0.0:
            a_d, b_d = self.solver.model.discretize(elapsed_s)
            self.stale_state = a_d @ self.stale_state + b_d @ self.u_prev
            self._stale_since_ns = int(now_ns)
        v = self.stale_state[self.dim:]
        if np.linalg.norm(v) > STOPPED_SPEED_MPS:
            u = self.solver.brake_command(v)
        else:
            u = np.zeros(self.dim)
        self.u_prev = u
        return u
