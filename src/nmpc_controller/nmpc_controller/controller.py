"""The leg controller: what the NMPC node does once per control period (no ROS).

:class:`LegController` holds the current leg (checked against the keep-out spheres), the
reference along it, the solver and its previous command, the control-period rule and the
dead-reckoning brake used while the odometry is stale. The NMPC node only converts messages,
synchronises with the planner, times and publishes; the headless loop composes the same
object.

Two references (``reference``):

* ``fuel_optimal`` (default): on the first step of a leg the minimum-fuel trajectory from the
  measured state to rest at the goal is solved in the homotopy class of the planned path
  (:mod:`nmpc_controller.trajectory`); the NMPC tracks it in time with its commands as
  feed-forward. The leg's duration is the one the speed profile would take over the path
  (``v_cruise_mps``, ``a_ref_mps2``). The trajectory is solved again from the current state
  when the tracking error exceeds ``trajectory.replan_error_m``; if it cannot be solved the
  leg falls back to path following (counted).
* ``path``: the paper's path following (:class:`~nmpc_controller.reference.PathReference`).

Measurement delay (free-running graphs, a flight computer): the command of a step acts from
the step's time on, not from the odometry's stamp. With ``delay_compensation_max_s`` > 0 and
the step's time ``now_ns`` given, the (filtered) state is predicted from the stamp to
``now_ns`` with the prediction model and the last command held (what acted over that
interval), and the reference is taken at ``now_ns``. Older samples (a clock offset between
the flight computer and this node, or a stall) and samples stamped ahead of ``now_ns`` are
used as sampled and counted (``delay_not_compensated``); in lockstep ``now_ns`` equals the
stamp and nothing changes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from debris_core.checks import is_finite_real
from debris_core.geometry import path_clearance, path_length, path_remainder
from debris_core.status import NmpcStatus
from debris_core.units import NS_PER_S
from nmpc_controller.estimator import EstimatorConfig, OdometryFilter
from nmpc_controller.ocp import NmpcConfig
from nmpc_controller.reference import PathReference
from nmpc_controller.solver import NmpcResult, NmpcSolver
from nmpc_controller.trajectory import (fuel_optimal_trajectory, leg_duration,
                                        TrajectoryConfig, TrajectoryError,
                                        TrajectoryReference)

DUE_FRACTION = 0.999        # a sample this fraction of a period after the last command is due
STOPPED_SPEED_MPS = 1e-3    # m/s, dead-reckoned speed below which braking ends
REFERENCE_FUEL_OPTIMAL = 'fuel_optimal'
REFERENCE_PATH = 'path'
REFERENCES = (REFERENCE_FUEL_OPTIMAL, REFERENCE_PATH)


class PathRejected(ValueError):
    """A leg that enters an obstacle: the previous leg is kept."""


@dataclass(frozen=True)
class ControlStep:
    """One control period's command and the solve behind it."""

    u: np.ndarray
    """Command (dim,), m/s^2, finite and inside the box."""
    result: NmpcResult | None
    """The solver's result (None for controllers without one)."""

    def status(self, latency_ms: float, sync_wait_ms: float,
               seq: int = 0) -> NmpcStatus | None:
        """The ``/nmpc/status`` values of this step (None without a solver result).

        ``seq`` is the publisher's count of commands sent, this step's one included.
        """
        r = self.result
        if r is None:
            return None
        return NmpcStatus(solve_ms=r.solve_time_s * 1e3, latency_ms=float(latency_ms),
                          sync_wait_ms=float(sync_wait_ms), iterations=int(r.iterations),
                          solver_status=str(r.status), fallback=r.fallback,
                          max_slack_m=float(r.max_slack_m), seq=int(seq))


class LegController:
    """Tracks the current leg with the NMPC, one command per control period."""

    def __init__(self, config: NmpcConfig, dim: int, v_cruise_mps: float, a_ref_mps2: float,
                 solver: NmpcSolver | None = None, reference: str = REFERENCE_PATH,
                 trajectory: TrajectoryConfig | None = None,
                 estimator: EstimatorConfig | None = None,
                 delay_compensation_max_s: float = 0.0) -> None:
        if reference not in REFERENCES:
            raise ValueError(f'reference must be one of {REFERENCES}, got {reference!r}')
        self.config = config
        self.dim = int(dim)
        self.v_cruise_mps = float(v_cruise_mps)
        self.a_ref_mps2 = float(a_ref_mps2)
        self.solver = solver if solver is not None else NmpcSolver(config, dim)
        self.reference_mode = reference
        self.trajectory_config = trajectory if trajectory is not None else TrajectoryConfig()
        self.trajectory: TrajectoryReference | None = None  # the leg's, fuel_optimal mode
        self.counters = {'trajectories': 0, 'trajectory_replans': 0,
                         'trajectory_failures': 0, 'delay_compensated': 0,
                         'delay_not_compensated': 0}
        self.set_delay_compensation(delay_compensation_max_s)
        self.last_trajectory_error = ''
        self._stale_reference = False  # rebuild the reference of the current leg from here
        # the input stage: the odometry filtered on the prediction model (None: raw odometry)
        self.estimator = (OdometryFilter(self.solver.model, estimator)
                          if estimator is not None else None)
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

    def set_delay_compensation(self, max_s: float) -> None:
        """Predict samples up to ``max_s`` old (s) to the step's time; 0: never (as sampled)."""
        if not is_finite_real(max_s) or max_s < 0.0:
            raise ValueError(f'delay_compensation_max_s must be a finite number >= 0 s, '
                             f'got {max_s!r}')
        self.delay_compensation_max_s = float(max_s)

    def step(self, stamp_ns: int, x: np.ndarray, now_ns: int | None = None) -> ControlStep:
        """The command answering the odometry ``x = [p, v]`` (m, m/s) sampled at ``stamp_ns``.

        ``now_ns``: the time the command starts to act (the node's clock at the step; None:
        the stamp). See the module docstring for the delay compensation.
        """
        if self.path is None:
            raise RuntimeError('step() needs a leg (adopt_path first)')
        if self.estimator is not None:
            x = self.estimator.update(stamp_ns, x, self.u_prev)
        t_ns, delay_s = self._compensate(stamp_ns, now_ns)
        if delay_s > 0.0:
            x = self.solver.model.propagate(x, self.u_prev, delay_s)
        d, cfg = self.dim, self.config
        new_leg = self.path[0] != self._reference_stamp
        rebuild = new_leg or self._stale_reference
        if rebuild:  # a new leg, or the same one after a reset or a new time law: from here
            points = self.path[1] if new_leg else path_remainder(self.path[1], x[:d])
            self.reference = PathReference(points, self.v_cruise_mps, self.a_ref_mps2)
            self._reference_stamp = self.path[0]
            self._stale_reference = False
            self.trajectory = None
        u_ref = None
        if self.reference_mode == REFERENCE_FUEL_OPTIMAL:
            self._update_trajectory(t_ns, x, rebuild, new_leg)
        if self.trajectory is not None:
            ref_pos, ref_vel, u_ref = self.trajectory.horizon(t_ns, cfg.horizon, cfg.dt)
        else:
            ref_pos, ref_vel = self.reference.horizon(x[:d], cfg.horizon, cfg.dt,
                                                      velocity=x[d:])
        result = self.solver.solve(x, self.u_prev, ref_pos, ref_vel, self.centers, self.radii,
                                   u_ref=u_ref)
        self.u_prev = result.u
        self.last_cmd_stamp_ns = int(stamp_ns)
        return ControlStep(result.u, result)

    def _compensate(self, stamp_ns: int, now_ns: int | None) -> tuple[int, float]:
        """The step's time (ns) and the delay (s) the state is predicted over (0: none)."""
        if now_ns is None or now_ns == stamp_ns or self.delay_compensation_max_s == 0.0:
            return int(stamp_ns), 0.0
        delay_s = (now_ns - stamp_ns) / NS_PER_S
        if 0.0 < delay_s <= self.delay_compensation_max_s:
            self.counters['delay_compensated'] += 1
            return int(now_ns), delay_s
        self.counters['delay_not_compensated'] += 1
        return int(stamp_ns), 0.0

    def _update_trajectory(self, stamp_ns: int, x: np.ndarray, rebuild: bool,
                           new_leg: bool) -> None:
        """Solve the leg's fuel-optimal trajectory when it (re)starts or the error grows."""
        d = self.dim
        if not rebuild and self.trajectory is None:
            return  # this leg could not be solved: it is flown by path following
        if not rebuild and (self.trajectory.error_m(stamp_ns, x[:d])
                            <= self.trajectory_config.replan_error_m):
            return
        seed = path_remainder(self.path[1], x[:d])
        speed = min(float(np.linalg.norm(x[d:])), self.v_cruise_mps)
        duration = leg_duration(path_length(seed), self.v_cruise_mps, self.a_ref_mps2, speed)
        try:
            traj = fuel_optimal_trajectory(x, self.path[1][-1], seed, self.centers, self.radii,
                                           self.solver.model, self.config.dt, duration,
                                           self.config.a_max, self.trajectory_config)
        except TrajectoryError as exc:
            self.counters['trajectory_failures'] += 1
            self.last_trajectory_error = str(exc)
            self.trajectory = None
            return
        self.counters['trajectories' if new_leg else 'trajectory_replans'] += 1
        self.trajectory = TrajectoryReference(traj, stamp_ns)

    def reset(self) -> None:
        """Odometry time went backwards: drop the warm start, the period and the reference."""
        self.solver.reset()
        self.last_cmd_stamp_ns = None
        self.u_prev = np.zeros(self.dim)
        self._stale_reference = True
        if self.estimator is not None:
            self.estimator.reset()

    def set_time_law(self, v_cruise_mps: float, a_ref_mps2: float,
                     trajectory: TrajectoryConfig | None = None) -> None:
        """New cruise speed and acceleration (and trajectory tuning): from the next step on.

        The current leg's reference (and its fuel-optimal trajectory) is built again from the
        chaser's state at the next step with the new time law.
        """
        changed = (v_cruise_mps, a_ref_mps2) != (self.v_cruise_mps, self.a_ref_mps2)
        self.v_cruise_mps, self.a_ref_mps2 = float(v_cruise_mps), float(a_ref_mps2)
        if trajectory is not None:
            self.trajectory_config = trajectory
        if changed and self.path is not None:
            self._stale_reference = True

    # -- stale odometry --------------------------------------------------------------------
    def begin_dead_reckoning(self, x: np.ndarray, since_ns: int) -> None:
        """Odometry stopped at state ``x`` received at ``since_ns`` (node time)."""
        self.stale_state = np.asarray(x, dtype=float).copy()
        self._stale_since_ns = int(since_ns)

    def end_dead_reckoning(self) -> None:
        """Fresh odometry: the NMPC takes over again (the filter restarts from it)."""
        self.stale_state = None
        if self.estimator is not None:
            self.estimator.reset()

    def dead_reckoning_command(self, now_ns: int) -> np.ndarray:
        """Brake on the state dead reckoned to ``now_ns``; zero thrust once stopped.

        The state is propagated with the prediction model (Clohessy-Wiltshire in orbit) over
        the node time since the last propagation, the last command held.
        """
        elapsed_s = (now_ns - self._stale_since_ns) / NS_PER_S
        if elapsed_s > 0.0:
            self.stale_state = self.solver.model.propagate(self.stale_state, self.u_prev,
                                                           elapsed_s)
            self._stale_since_ns = int(now_ns)
        v = self.stale_state[self.dim:]
        if np.linalg.norm(v) > STOPPED_SPEED_MPS:
            u = self.solver.brake_command(v)
        else:
            u = np.zeros(self.dim)
        self.u_prev = u
        return u
