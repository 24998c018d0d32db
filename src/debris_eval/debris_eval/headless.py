"""The mission loop without DDS: the graph's cores composed exactly as the nodes compose them.

One call of :func:`fly_mission` replays, sample by sample, what the lockstep graph does:

1. the simulator (``chaser_sim.simulator.ChaserSimulator``, the plant of ``sim_node``) holds
   the state ``x_k`` at ``t_k`` (the odometry sample);
2. the planner step (``apf_planner.planner_node``): if a leg is active and the chaser is
   within ``capture_radius_m`` of its goal at a speed below ``capture_speed_mps``, the target
   counts as visited and the next leg starts; the last leg's capture completes the mission.
   A leg without a path is planned from the measured position (``plan_leg``; a leg that fails,
   raises or whose path touches an obstacle fails the mission, as in the node);
3. the controller step (``nmpc_controller.nmpc_node``): a new leg gets a new
   ``PathReference(path, v_cruise, a_ref)``; the horizon reference is taken at the measured
   position with ``velocity=`` the measured velocity; ``NmpcSolver.solve`` (one solver per
   mission, warm-started across legs, ``u_prev`` = the previous command) gives the command;
4. the simulator steps once under that command (saturated to the plant's ``a_max``).

The loop stops at the sample whose planner step ends the mission (``COMPLETE`` or
``FAILED``) or at the simulator's ``max_sim_time_s`` (``TIMEOUT``). The graph additionally
holds at the dock for a few control periods after ``COMPLETE`` until the launcher stops it;
the metrics end the flight at ``COMPLETE`` for both, so they agree (test_headless.py checks
odometry and commands to 1e-12 and the metrics to round-off on a small world).

Planner and controller are pluggable (:class:`LegPlanner`, :class:`Tracker`) so the
baselines (``debris_eval.baselines``) fly in this same loop, with the same simulator,
capture logic and metrics. :func:`flight_metrics` fills a ``metrics.Recording`` from the
arrays and calls ``metrics.metrics_from_recording``: the very function ``compute_metrics``
applies to a graph's bag, so both are measured by one implementation.

No rclpy here: numpy in, numpy out. Frame ``map``, SI units.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import time
from typing import Any, Callable, Protocol

import numpy as np
import yaml

from apf_planner.apf import ApfConfig, path_is_clear, plan_leg
from chaser_sim.simulator import ChaserSimulator, NS_PER_S
from debris_core.checks import is_positive_real, is_real
from debris_core.dynamics import make_model, SUPPORTED_DIMS
from debris_core.mission import (captured, goal_label, STATE_COMPLETE, STATE_EXECUTING,
                                 STATE_FAILED, STATE_WAITING)
from debris_bringup.config_files import config_file, MISSION_PARAMS
from debris_core.world import World
from debris_analysis.metrics import median_p99, metrics_from_recording
from debris_analysis.recording import Recording, StatusSample
from debris_queue.ordering import mission_sequence
from nmpc_controller.nmpc import NmpcConfig, NmpcSolver
from nmpc_controller.reference import PathReference

# planner states of the topic contract (debris_core.ros.contract, which imports rclpy)
STATE_TIMEOUT = 'TIMEOUT'  # headless only: the simulator reached max_sim_time_s
TERMINAL_STATES = (STATE_COMPLETE, STATE_FAILED, STATE_TIMEOUT)
PD_KP = 1.0  # 1/s^2, PD tracker position gain (natural frequency 1 rad/s)
PD_KD = 2.0  # 1/s, PD tracker velocity gain (critical damping)


@dataclass(frozen=True)
class MissionParams:
    """Parameters of a mission, as the nodes read them from ``config/mission.yaml``."""

    capture_radius_m: float = 0.1
    """m, apf_planner: a target is visited inside this radius ..."""
    capture_speed_mps: float = 0.05
    """m/s, apf_planner: ... at a speed below this."""
    v_cruise_mps: float = 0.4
    """m/s, nmpc_controller: reference cruise speed along a leg."""
    a_ref_mps2: float = 0.08
    """m/s^2, nmpc_controller: reference acceleration and braking."""
    dt: float = 0.1
    """s, chaser_sim: integration step; must equal the NMPC's control period nmpc.dt."""
    a_max: float = 0.2
    """m/s^2 per axis, chaser_sim: thruster saturation of the plant."""
    model: str = 'double_integrator'
    """chaser_sim: plant model name (debris_core.dynamics.MODEL_FACTORIES)."""
    mean_motion_radps: float = 0.0
    """rad/s, chaser_sim: the plant's mean motion (orbital models); 0 = not used."""
    max_sim_time_s: float = 900.0
    """s, chaser_sim: the simulation stops here (the mission times out); 0 = no limit."""
    ordering: str = 'polygon'
    """debris_queue: target ordering method (debris_queue.ordering.ORDERING_METHODS)."""
    apf: ApfConfig = field(default_factory=ApfConfig)
    """apf_planner: planner tuning (apf.* parameters)."""
    nmpc: NmpcConfig = field(default_factory=NmpcConfig)
    """nmpc_controller: controller tuning (nmpc.* parameters)."""

    def __post_init__(self) -> None:
        """Check every field; raise ValueError naming the field and the rule."""
        for name in ('capture_radius_m', 'capture_speed_mps', 'v_cruise_mps', 'a_ref_mps2',
                     'dt', 'a_max'):
            value = getattr(self, name)
            if not is_positive_real(value):
                raise ValueError(f'MissionParams.{name} must be a finite number > 0, '
                                 f'got {value!r}')
        if not is_real(self.max_sim_time_s) or not self.max_sim_time_s >= 0.0:
            raise ValueError(f'MissionParams.max_sim_time_s must be >= 0 (0 = no limit), '
                             f'got {self.max_sim_time_s!r}')
        if not is_real(self.mean_motion_radps) or not self.mean_motion_radps >= 0.0:
            raise ValueError(f'MissionParams.mean_motion_radps must be >= 0 (0 = not used), '
                             f'got {self.mean_motion_radps!r}')
        if not isinstance(self.model, str):
            raise ValueError(f'MissionParams.model must be a model name, got {self.model!r}')
        try:  # the model name and the mean-motion rule of the plant
            make_model(self.model, SUPPORTED_DIMS[0], self.mean_motion_radps)
        except ValueError as exc:
            raise ValueError(f'MissionParams.model, mean_motion_radps: {exc}') from None
        if not isinstance(self.apf, ApfConfig):
            raise ValueError('MissionParams.apf must be an ApfConfig')
        if not isinstance(self.nmpc, NmpcConfig):
            raise ValueError('MissionParams.nmpc must be an NmpcConfig')
        if abs(self.nmpc.dt - self.dt) > 1e-12:
            raise ValueError(f'MissionParams.dt ({self.dt} s) must equal nmpc.dt '
                             f'({self.nmpc.dt} s): one command per simulator step')


def load_mission_params(path: str | Path | None = None) -> MissionParams:
    """Read the ``node: ros__parameters:`` file the graph uses into :class:`MissionParams`.

    ``path`` defaults to the installed ``mission.yaml`` of the bring-up package.
    """
    path = Path(path) if path is not None else config_file(MISSION_PARAMS)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
    except OSError as exc:
        raise ValueError(f'{path}: cannot read parameter file: {exc.strerror}') from None

    def section(name: str) -> dict:
        body = data.get(name, {}) or {}
        return dict(body.get('ros__parameters', {}) or {})

    sim, queue = section('chaser_sim'), section('debris_queue')
    planner, ctrl = section('apf_planner'), section('nmpc_controller')
    defaults = MissionParams()
    try:
        apf = ApfConfig(**planner.get('apf', {}))
        nmpc = NmpcConfig(**ctrl.get('nmpc', {}))
    except TypeError as exc:  # an unknown key in apf.* or nmpc.*
        raise ValueError(f'{path}: {exc}') from None
    return MissionParams(
        capture_radius_m=float(planner.get('capture_radius_m', defaults.capture_radius_m)),
        capture_speed_mps=float(planner.get('capture_speed_mps', defaults.capture_speed_mps)),
        v_cruise_mps=float(ctrl.get('v_cruise_mps', defaults.v_cruise_mps)),
        a_ref_mps2=float(ctrl.get('a_ref_mps2', defaults.a_ref_mps2)),
        dt=float(sim.get('dt', defaults.dt)),
        a_max=float(sim.get('a_max', defaults.a_max)),
        model=str(sim.get('model', defaults.model)),
        mean_motion_radps=float(sim.get('mean_motion_radps', defaults.mean_motion_radps)),
        max_sim_time_s=float(sim.get('max_sim_time_s', defaults.max_sim_time_s)),
        ordering=str(queue.get('ordering', defaults.ordering)),
        apf=apf, nmpc=nmpc)


def mission_order(world: World, params: MissionParams) -> list[int]:
    """The queue node's target order: ``params.ordering`` over the world.

    ``tsp_obstacle`` plans its edge costs with ``params.apf``, the planner's tuning, as the
    queue node does with the ``apf.*`` parameters the launcher copies from the planner.
    """
    return mission_sequence(world.dock, world.targets, params.ordering,
                            centers=world.obstacle_centers, radii=world.obstacle_radii,
                            apf_config=params.apf)


# ---------------------------------------------------------------- pluggable planner / tracker

@dataclass
class LegPlan:
    """A planned leg: the path to track, or why there is none."""

    path: np.ndarray | None
    """Waypoints (K, dim), m, map frame, ending at the goal; None if planning failed."""
    reason: str = ''
    """'' on success, else a one-line reason."""
    used_escape: bool = False
    """True if the planner needed its local-minimum escape (APF planners)."""


class LegPlanner(Protocol):
    """Plans one leg from the measured position to the goal."""

    def __call__(self, start: np.ndarray, goal: np.ndarray, centers: np.ndarray,
                 radii: np.ndarray) -> LegPlan:
        """Return the leg's path (or the reason there is none)."""


class Tracker(Protocol):
    """Tracks the current leg: one command per control period."""

    def new_leg(self, path: np.ndarray) -> None:
        """Start tracking a new leg."""

    def command(self, x: np.ndarray, u_prev: np.ndarray, centers: np.ndarray,
                radii: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """Return the command (dim,) m/s^2 for state ``x`` and a status dict."""


def apf_leg_planner(cfg: ApfConfig) -> Callable[..., LegPlan]:
    """The planner node's leg planning: ``plan_leg`` plus its final clearance check."""
    def plan(start: np.ndarray, goal: np.ndarray, centers: np.ndarray,
             radii: np.ndarray) -> LegPlan:
        try:
            result = plan_leg(start, goal, centers, radii, cfg)
        except ValueError as exc:
            return LegPlan(None, str(exc))
        if not result.reached:
            return LegPlan(None, result.reason)
        if not path_is_clear(result.path, centers, radii, 0.0):
            return LegPlan(None, 'planned path enters an obstacle (rejected)')
        return LegPlan(result.path, '', bool(result.used_escape))
    return plan


class NmpcTracker:
    """The NMPC node's control step: PathReference horizon + NmpcSolver.solve."""

    def __init__(self, params: MissionParams, dim: int,
                 solver: NmpcSolver | None = None) -> None:
        self.params = params
        self.solver = solver if solver is not None else NmpcSolver(params.nmpc, dim)
        self.dim = dim
        self.reference: PathReference | None = None

    def new_leg(self, path: np.ndarray) -> None:
        """A new path: a new reference (the solver keeps its warm start, as in the node)."""
        self.reference = PathReference(path, self.params.v_cruise_mps, self.params.a_ref_mps2)

    def command(self, x: np.ndarray, u_prev: np.ndarray, centers: np.ndarray,
                radii: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """One NMPC step; the status carries the node's ``/nmpc/status`` values."""
        cfg, d = self.params.nmpc, self.dim
        ref_pos, ref_vel = self.reference.horizon(x[:d], cfg.horizon, cfg.dt,
                                                  velocity=x[d:])
        result = self.solver.solve(x, u_prev, ref_pos, ref_vel, centers, radii)
        return result.u, {'solve_ms': result.solve_time_s * 1e3,
                          'iterations': result.iterations, 'solver_status': result.status,
                          'fallback': result.fallback, 'max_slack_m': float(result.max_slack_m)}


class PdTracker:
    """A simple tracking controller: saturated PD on the same PathReference (+ feed-forward).

    ``u = sat(a_ref + kp (r - p) + kd (v_r - v))`` with ``r, v_r`` the reference one period
    ahead and ``a_ref`` its finite-difference acceleration; no obstacle knowledge.
    """

    def __init__(self, params: MissionParams, dim: int, kp: float = PD_KP,
                 kd: float = PD_KD) -> None:
        for name, value in (('kp', kp), ('kd', kd)):
            if not is_positive_real(value):
                raise ValueError(f'PdTracker {name} must be a finite number > 0, got {value!r}')
        self.params = params
        self.dim = dim
        self.kp, self.kd = float(kp), float(kd)
        self.reference: PathReference | None = None

    def new_leg(self, path: np.ndarray) -> None:
        """A new path: a new reference."""
        self.reference = PathReference(path, self.params.v_cruise_mps, self.params.a_ref_mps2)

    def command(self, x: np.ndarray, u_prev: np.ndarray, centers: np.ndarray,
                radii: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """One PD step."""
        d, dt = self.dim, self.params.dt
        ref_pos, ref_vel = self.reference.horizon(x[:d], 2, dt, velocity=x[d:])
        a_ff = (ref_vel[1] - ref_vel[0]) / dt
        u = a_ff + self.kp * (ref_pos[0] - x[:d]) + self.kd * (ref_vel[0] - x[d:])
        return np.clip(u, -self.params.a_max, self.params.a_max), {}


# ---------------------------------------------------------------- the loop

@dataclass
class Flight:
    """A flown mission: every odometry sample, every command, per-leg planning and timing."""

    world: World
    """The world flown."""
    order: list[int]
    """Target indices in visiting order."""
    tour: np.ndarray
    """(n_targets + 2, dim), m: dock, targets in order, dock."""
    t: np.ndarray
    """(N,), s: odometry sample times (sim)."""
    x: np.ndarray
    """(N, 2 dim): states [p (m), v (m/s)] at the samples."""
    cmd_t: np.ndarray
    """(K,), s: command times (the odometry sample each answers)."""
    cmd_u: np.ndarray
    """(K, dim), m/s^2: commands (inside the box)."""
    legs: list[np.ndarray]
    """Every planned leg path (k, dim), in order."""
    leg_plan_s: list[float]
    """Wall time of each planning call (every planned leg, and a last failed one), s."""
    plan_idx: list[int]
    """Sample index of each planning call (parallel to leg_plan_s)."""
    leg_used_escape: list[bool]
    """Whether each leg needed the planner's escape."""
    capture_idx: list[int]
    """Sample index of each capture (target visited, or the dock at the end)."""
    ctrl_s: np.ndarray
    """(K,), s: wall time of each control step (reference + controller)."""
    ctrl_status: list[dict[str, Any]]
    """Per control step: the controller's status values (NMPC: solve_ms, fallback, ...)."""
    state: str
    """Final planner state: COMPLETE, FAILED or TIMEOUT."""
    reason: str
    """'' or the one-line reason of the failure."""
    targets_visited: int
    """Targets visited (the planner's count; the dock return is not a target)."""
    odom_wall_ns: np.ndarray
    """(N,), ns: wall (perf counter) time each sample was taken."""
    cmd_wall_ns: np.ndarray
    """(K,), ns: wall time each command was ready."""
    terminal_wall_ns: int
    """ns: wall time of the planner step that ended the mission."""

    @property
    def dim(self) -> int:
        """Number of spatial axes."""
        return self.world.dim

    @property
    def n_legs(self) -> int:
        """Legs of the tour (targets + the return to the dock)."""
        return len(self.tour) - 1

    @property
    def compute_s(self) -> float:
        """Wall time spent computing: planning of every leg plus every control step, s."""
        return float(sum(self.leg_plan_s) + np.sum(self.ctrl_s))

    def leg_compute_s(self) -> list[float]:
        """Per planning call: its planning plus the control steps flown on its leg, s."""
        cmd_idx = np.searchsorted(self.t, self.cmd_t - 1e-9)  # sample index of each command
        bounds = list(self.plan_idx) + [len(self.t) + 1]
        out = []
        for k, plan_s in enumerate(self.leg_plan_s):
            on_leg = (cmd_idx >= bounds[k]) & (cmd_idx < bounds[k + 1])
            out.append(float(plan_s + np.sum(self.ctrl_s[on_leg])))
        return out


def fly_mission(world: World, params: MissionParams | None = None, *,
                order: list[int] | None = None, planner: LegPlanner | None = None,
                tracker: Tracker | None = None) -> Flight:
    """Fly ``world`` headless; defaults are the mission graph (plan_leg + NMPC).

    ``order`` (target indices) defaults to :func:`mission_order` (``params.ordering``, as the
    queue node orders); ``planner`` to :func:`apf_leg_planner` of ``params.apf``; ``tracker``
    to a fresh :class:`NmpcTracker` (one solver per mission, as one node per mission).
    """
    params = params if params is not None else load_mission_params()
    if not isinstance(world, World):
        raise ValueError(f'world must be a debris_core.world.World, got {type(world).__name__}')
    dim = world.dim
    if order is None:
        order = mission_order(world, params)
    order = [int(i) for i in order]
    if sorted(order) != list(range(len(world.targets))):
        raise ValueError(f'order must visit every target index once, got {order}')
    planner = planner if planner is not None else apf_leg_planner(params.apf)
    tracker = tracker if tracker is not None else NmpcTracker(params, dim)
    centers, radii = world.obstacle_centers, world.obstacle_radii
    tour = np.vstack([world.dock, world.targets[order], world.dock])
    n_legs = len(tour) - 1
    plant = make_model(params.model, dim, params.mean_motion_radps)
    sim = ChaserSimulator(plant, params.dt, params.a_max,
                          np.concatenate([world.dock, np.zeros(dim)]))
    max_ns = int(round(params.max_sim_time_s * NS_PER_S))

    ts, xs, odom_wall = [], [], []
    cmd_t, cmd_u, cmd_wall, ctrl_s, ctrl_status = [], [], [], [], []
    legs, leg_plan_s, plan_idx, leg_escape, capture_idx = [], [], [], [], []
    leg, active, state, reason = 0, False, STATE_WAITING, ''
    u_prev = np.zeros(dim)
    while True:
        k = len(ts)
        x = sim.x.copy()
        ts.append(sim.t_ns / NS_PER_S)
        xs.append(x)
        odom_wall.append(time.perf_counter_ns())
        pos, vel = x[:dim], x[dim:]
        # -- planner step (planner_node._advance_mission)
        if active:
            goal = tour[leg + 1]
            if captured(pos, vel, goal, params.capture_radius_m, params.capture_speed_mps):
                capture_idx.append(k)
                leg += 1
                active = False
                if leg == n_legs:
                    state = STATE_COMPLETE
        if state != STATE_COMPLETE and not active:
            wall0 = time.perf_counter()
            plan = planner(pos, tour[leg + 1], centers, radii)
            leg_plan_s.append(time.perf_counter() - wall0)
            plan_idx.append(k)
            if plan.path is None:
                state = STATE_FAILED
                reason = f'leg {leg} to {goal_label(leg, n_legs)}: {plan.reason}'
            else:
                legs.append(np.asarray(plan.path, dtype=float))
                leg_escape.append(plan.used_escape)
                tracker.new_leg(legs[-1])
                active = True
                state = STATE_EXECUTING
        if state in TERMINAL_STATES:
            break
        if max_ns > 0 and sim.t_ns >= max_ns:
            state = STATE_TIMEOUT
            reason = (f'max_sim_time_s {params.max_sim_time_s:g} reached on leg {leg} to '
                      f'{goal_label(leg, n_legs)}')
            break
        # -- controller step (nmpc_node._control_step)
        wall0 = time.perf_counter()
        u, status = tracker.command(x, u_prev, centers, radii)
        ctrl_s.append(time.perf_counter() - wall0)
        cmd_wall.append(time.perf_counter_ns())
        u = np.asarray(u, dtype=float)
        u_prev = u
        cmd_t.append(ts[-1])
        cmd_u.append(u.copy())
        ctrl_status.append(status)
        # -- simulator step (sim_node._advance)
        sim.step(u)
    visited = min(leg, max(n_legs - 1, 0))
    return Flight(
        world=world, order=order, tour=tour, t=np.array(ts), x=np.array(xs),
        cmd_t=np.array(cmd_t), cmd_u=np.array(cmd_u).reshape(-1, dim), legs=legs,
        leg_plan_s=leg_plan_s, plan_idx=plan_idx, leg_used_escape=leg_escape,
        capture_idx=capture_idx, ctrl_s=np.array(ctrl_s), ctrl_status=ctrl_status,
        state=state, reason=reason, targets_visited=int(visited),
        odom_wall_ns=np.array(odom_wall, dtype=np.int64),
        cmd_wall_ns=np.array(cmd_wall, dtype=np.int64), terminal_wall_ns=time.perf_counter_ns())


# ---------------------------------------------------------------- metrics

def flight_recording(flight: Flight, capture_radius_m: float) -> Recording:
    """The :class:`metrics.Recording` a graph run of this flight would have recorded."""
    d = flight.dim
    n_legs = flight.n_legs
    targets_total = n_legs - 1
    rec = Recording(
        dock=as_xyz(flight.world.dock[None])[0],
        targets=as_xyz(flight.tour[1:-1]),
        obstacle_centers=as_xyz(flight.world.obstacle_centers),
        obstacle_radii=np.asarray(flight.world.obstacle_radii, dtype=float).copy(),
        legs=[as_xyz(p) for p in flight.legs],
        odom_t=flight.t.copy(), odom_p=as_xyz(flight.x[:, :d]),
        odom_v=as_xyz(flight.x[:, d:]),
        odom_log_ns=flight.odom_wall_ns.copy(),
        cmd_t=flight.cmd_t.copy(), cmd_a=as_xyz(flight.cmd_u),
        cmd_log_ns=flight.cmd_wall_ns.copy())
    # /mission/status at the first sample and when the state (or the count) changes
    events = [(0, STATE_EXECUTING if flight.legs else STATE_WAITING, 0, 0)]
    for n, k in enumerate(flight.capture_idx, start=1):
        events.append((k, STATE_EXECUTING, n, min(n, targets_total)))
    final_state = STATE_FAILED if flight.state == STATE_TIMEOUT else flight.state
    events.append((len(flight.t) - 1, final_state, len(flight.capture_idx),
                   flight.targets_visited))
    for k, st, leg, visited in events:
        values = {'state': st, 'leg': leg, 'legs_total': n_legs,
                  'targets_visited': visited, 'targets_total': targets_total,
                  'capture_radius_m': float(capture_radius_m),
                  'odom_stamp': int(round(flight.t[k] * NS_PER_S))}
        log_ns = (flight.terminal_wall_ns if k == len(flight.t) - 1
                  else int(flight.odom_wall_ns[k]))
        rec.mission.append(StatusSample(float(flight.t[k]), log_ns, values))
    for i, status in enumerate(flight.ctrl_status):
        if not status:
            continue
        values = dict(status)
        values['latency_ms'] = flight.ctrl_s[i] * 1e3
        rec.nmpc.append(StatusSample(float(flight.cmd_t[i]), int(flight.cmd_wall_ns[i]),
                                     values))
    return rec


def flight_metrics(flight: Flight, capture_radius_m: float) -> dict:
    """The metrics dict of ``metrics.json`` for a headless flight (same code as the graph's).

    Adds ``headless`` extras: the final state and reason, per-leg compute times and the
    mission compute time (planning + control, wall s).
    """
    metrics = metrics_from_recording(flight_recording(flight, capture_radius_m), '<headless>')
    per_leg = flight.leg_compute_s()
    metrics['headless'] = {
        'state': flight.state,
        'reason': flight.reason,
        'legs_used_escape': int(sum(flight.leg_used_escape)),
        'plan_time_per_leg_s': [float(v) for v in flight.leg_plan_s],
        'compute_time_per_leg_s': per_leg,
        'compute_time_mission_s': flight.compute_s,
        'control_step_ms': median_p99(np.asarray(flight.ctrl_s) * 1e3),
    }
    return metrics


def as_xyz(points: np.ndarray) -> np.ndarray:
    """Return points (n, 2 or 3) as (n, 3), z = 0 for 2D (the graph's messages are 3D)."""
    pts = np.asarray(points, dtype=float)
    pts = pts.reshape(len(pts), -1) if pts.size else np.zeros((0, 3))
    out = np.zeros((len(pts), 3))
    out[:, :pts.shape[1]] = pts
    return out


__all__ = [
    'MissionParams', 'load_mission_params', 'LegPlan', 'LegPlanner', 'Tracker',
    'mission_order', 'apf_leg_planner', 'NmpcTracker', 'PdTracker', 'Flight', 'fly_mission',
    'flight_recording', 'flight_metrics', 'as_xyz', 'STATE_COMPLETE', 'STATE_FAILED',
    'STATE_TIMEOUT',
]
