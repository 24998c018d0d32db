"""The mission loop without DDS: the graph's cores composed exactly as the nodes compose them.

One call of :func:`fly_mission` replays, sample by sample, what the lockstep graph does, with
the very objects the nodes run:

1. the simulator (the plant of ``sim_node``, ``chaser_sim.plant.make_plant`` of the
   ``chaser_sim`` parameters: ``ChaserSimulator`` of a linear model, or the Basilisk plant)
   holds the state ``x_k`` at ``t_k`` (the odometry sample);
2. the planner step: ``MissionSupervisor.observe`` (``debris_core.supervisor``, what
   ``planner_node`` runs) checks the capture of the current goal, advances the leg, completes
   the mission, or plans the next leg with the leg planner (``ApfLegPlanner`` by default);
3. the controller step: ``LegController.step`` (``nmpc_controller.controller``, what
   ``nmpc_node`` runs) gives the command answering the sample;
4. the simulator steps once under that command (saturated to the plant's ``a_max``).

The loop stops at the sample whose planner step ends the mission (``COMPLETE`` or
``FAILED``) or at the simulator's ``max_sim_time_s`` (``TIMEOUT``). The graph additionally
holds at the dock for a few control periods after ``COMPLETE`` until the launcher stops it;
the metrics end the flight at ``COMPLETE`` for both, so they agree (system/test_graph.py
checks odometry and commands bit for bit on the default world).

Planner and controller are pluggable (:class:`~debris_core.supervisor.LegPlanner`,
:class:`Tracker`) so the baselines fly in this same loop, with the same simulator, capture
logic and metrics. :func:`flight_metrics` fills a ``Recording`` from the arrays and calls
``metrics_from_recording``: the very function ``compute_metrics`` applies to a graph's bag,
so both are measured by one implementation.

No rclpy here: numpy in, numpy out. Frame ``map``, SI units.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
import time
from typing import Protocol

import numpy as np

from apf_planner.leg_planner import ApfLegPlanner
from apf_planner.params import PlannerParams
from chaser_sim.params import SimParams
from chaser_sim.plant import make_plant
from debris_analysis.metrics import median_p99, metrics_from_recording
from debris_analysis.recording import Recording, StatusSample
from debris_bringup.config_files import config_file, MISSION_PARAMS
from debris_bringup.params import check_mode_params, load_params, WILDCARD
from debris_core.checks import is_positive_real
from debris_core.config import ConfigError, from_mapping
from debris_core.geometry import as_xyz
from debris_core.status import MissionStatus
from debris_core.supervisor import LegPlan, LegPlanner, MissionSupervisor
from debris_core.topics import STATE_COMPLETE, STATE_FAILED, STATE_TIMEOUT
from debris_core.units import NS_PER_S
from debris_core.world import World
from debris_queue.ordering import mission_sequence
from debris_queue.params import QueueParams
from nmpc_controller.controller import ControlStep, LegController
from nmpc_controller.params import ControllerParams
from nmpc_controller.reference import PathReference
from nmpc_controller.solver import NmpcSolver

TERMINAL_STATES = (STATE_COMPLETE, STATE_FAILED, STATE_TIMEOUT)
PD_KP = 1.0  # 1/s^2, PD tracker position gain (natural frequency 1 rad/s)
PD_KD = 2.0  # 1/s, PD tracker velocity gain (critical damping)
# The graph nodes' sections of a parameter file (the recorder's and the view's are not read).
NODE_SECTIONS = ('chaser_sim', 'debris_queue', 'apf_planner', 'nmpc_controller')


@dataclass(frozen=True)
class MissionParams:
    """Parameters of a mission: the node dataclasses, as the nodes read them from a file."""

    sim: SimParams = dataclasses.field(default_factory=SimParams)
    """chaser_sim: the plant (model, dt, a_max, max_sim_time_s, ...)."""
    queue: QueueParams = dataclasses.field(
        default_factory=lambda: QueueParams(world_file='<headless>'))
    """debris_queue: the target ordering (its apf.* are the planner's, as in the launcher)."""
    planner: PlannerParams = dataclasses.field(default_factory=PlannerParams)
    """apf_planner: capture rule and APF tuning."""
    controller: ControllerParams = dataclasses.field(default_factory=ControllerParams)
    """nmpc_controller: reference and NMPC tuning."""

    def __post_init__(self) -> None:
        """One command per simulator step: the control period equals the step."""
        if abs(self.controller.nmpc.dt - self.sim.dt) > 1e-12:
            raise ConfigError(f'chaser_sim dt ({self.sim.dt} s) must equal nmpc_controller '
                              f'nmpc.dt ({self.controller.nmpc.dt} s): one command per '
                              f'simulator step')
        if self.queue.apf != self.planner.apf:
            raise ConfigError('debris_queue apf.* must be the planner\'s apf.* (the '
                              'tsp_obstacle costs are the legs the planner flies)')


def load_mission_params(path: str | Path | None = None) -> MissionParams:
    """Read the ``node: ros__parameters:`` file the graph uses into :class:`MissionParams`.

    ``path`` defaults to the installed ``mission.yaml`` of the bring-up package. The rules of
    the nodes apply: unknown sections and parameters are refused (one-line ``ConfigError``
    naming the file, node and parameter), values are checked by the node dataclasses.
    """
    path = Path(path) if path is not None else config_file(MISSION_PARAMS)
    user = load_params(path)  # the launcher's reader and rules: one copy of them
    check_mode_params(path, user, simulator=True)
    common = user.get(WILDCARD, {}).get('ros__parameters', {})  # below each node's own
    sections = {name: {**common, **user.get(name, {}).get('ros__parameters', {})}
                for name in NODE_SECTIONS}
    planner = from_mapping(PlannerParams, sections['apf_planner'],
                           f'{path}: apf_planner: ')
    queue_section = dict(sections['debris_queue'], world_file='<headless>')
    queue = dataclasses.replace(
        from_mapping(QueueParams, queue_section, f'{path}: debris_queue: '), apf=planner.apf)
    return MissionParams(
        sim=from_mapping(SimParams, sections['chaser_sim'], f'{path}: chaser_sim: '),
        queue=queue, planner=planner,
        controller=from_mapping(ControllerParams, sections['nmpc_controller'],
                                f'{path}: nmpc_controller: '))


def mission_order(world: World, params: MissionParams) -> list[int]:
    """The queue node's target order: ``params.queue.ordering`` over the world.

    ``tsp_obstacle`` plans its edge costs with the planner's tuning, as the queue node does
    with the ``apf.*`` parameters the launcher copies from the planner.
    """
    return mission_sequence(world.dock, world.targets, params.queue.ordering,
                            centers=world.obstacle_centers, radii=world.obstacle_radii,
                            apf_config=params.planner.apf)


# ---------------------------------------------------------------- pluggable tracker

class Tracker(Protocol):
    """Tracks the current leg: one command per control period (``LegController``'s API)."""

    def set_obstacles(self, centers: np.ndarray, radii: np.ndarray) -> None:
        """Take the keep-out spheres."""

    def adopt_path(self, stamp_ns: int, points: np.ndarray) -> float:
        """Start tracking a new leg."""

    def step(self, stamp_ns: int, x: np.ndarray) -> ControlStep:
        """The command (dim,) m/s^2 answering state ``x``."""


def mission_controller(params: MissionParams, dim: int,
                       solver: NmpcSolver | None = None) -> LegController:
    """The NMPC node's controller for ``params`` (a given ``solver`` is reused as is)."""
    c = params.controller
    return LegController(c.nmpc, dim, c.v_cruise_mps, c.a_ref_mps2, solver,
                         reference=c.reference, trajectory=c.trajectory,
                         estimator=c.kalman if c.estimator == 'kalman' else None)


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

    def set_obstacles(self, centers: np.ndarray, radii: np.ndarray) -> None:
        """No obstacle knowledge."""

    def adopt_path(self, stamp_ns: int, points: np.ndarray) -> float:
        """A new path: a new reference."""
        c = self.params.controller
        self.reference = PathReference(points, c.v_cruise_mps, c.a_ref_mps2)
        return float('nan')

    def step(self, stamp_ns: int, x: np.ndarray) -> ControlStep:
        """One PD step."""
        d, dt = self.dim, self.params.sim.dt
        ref_pos, ref_vel = self.reference.horizon(x[:d], 2, dt, velocity=x[d:])
        a_ff = (ref_vel[1] - ref_vel[0]) / dt
        u = a_ff + self.kp * (ref_pos[0] - x[:d]) + self.kd * (ref_vel[0] - x[d:])
        return ControlStep(np.clip(u, -self.params.sim.a_max, self.params.sim.a_max), None)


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
    ctrl_steps: list[ControlStep]
    """Per control step: the command and the solver's result (None for the PD tracker)."""
    statuses: list[tuple[int, MissionStatus]]
    """The supervisor's status at the first sample and wherever it changed: (sample, status)."""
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


class _TimedPlanner:
    """A leg planner that records the wall time of every call."""

    def __init__(self, planner: LegPlanner) -> None:
        self.planner = planner
        self.seconds: list[float] = []

    def __call__(self, start: np.ndarray, goal: np.ndarray, centers: np.ndarray,
                 radii: np.ndarray) -> LegPlan:
        wall0 = time.perf_counter()
        plan = self.planner(start, goal, centers, radii)
        self.seconds.append(time.perf_counter() - wall0)
        return plan


@dataclass(frozen=True)
class NavigationNoise:
    """Gaussian errors of the navigation solution (odometry = truth + noise, per axis)."""

    position_sigma_m: float = 0.0
    """m, standard deviation of each position axis."""
    velocity_sigma_mps: float = 0.0
    """m/s, standard deviation of each velocity axis."""
    seed: int = 0
    """Seed of the noise (numpy default_rng): flights are repeatable."""

    def __post_init__(self) -> None:
        """Both deviations finite and >= 0."""
        for name in ('position_sigma_m', 'velocity_sigma_mps'):
            value = getattr(self, name)
            if not (is_positive_real(value) or value == 0.0):
                raise ValueError(f'NavigationNoise.{name} must be a finite number >= 0, '
                                 f'got {value!r}')


def fly_mission(world: World, params: MissionParams | None = None, *,
                order: list[int] | None = None, planner: LegPlanner | None = None,
                tracker: Tracker | None = None,
                noise: NavigationNoise | None = None) -> Flight:
    """Fly ``world`` headless; defaults are the mission graph (ApfLegPlanner + NMPC).

    ``order`` (target indices) defaults to :func:`mission_order` (the queue node's ordering);
    ``planner`` to the planner node's :class:`ApfLegPlanner`; ``tracker`` to a fresh
    :func:`mission_controller` (one solver per mission, as one node per mission). With
    ``noise`` the planner and the controller see the true state plus navigation noise; the
    flight records the true state.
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
    timed = _TimedPlanner(planner if planner is not None else ApfLegPlanner(params.planner.apf))
    tracker = tracker if tracker is not None else mission_controller(params, dim)
    centers, radii = world.obstacle_centers, world.obstacle_radii
    tour = np.vstack([world.dock, world.targets[order], world.dock])
    supervisor = MissionSupervisor(timed, params.planner.capture_radius_m,
                                   params.planner.capture_speed_mps, dim)
    supervisor.set_tour(tour)
    supervisor.set_obstacles(centers, radii)
    tracker.set_obstacles(centers, radii)
    sim_params = params.sim
    sim = make_plant(sim_params, dim, np.concatenate([world.dock, np.zeros(dim)]))
    max_ns = int(round(sim_params.max_sim_time_s * NS_PER_S))
    rng = np.random.default_rng(noise.seed) if noise is not None else None
    sigma = (np.concatenate([np.full(dim, noise.position_sigma_m),
                             np.full(dim, noise.velocity_sigma_mps)])
             if noise is not None else None)

    ts, xs, odom_wall = [], [], []
    cmd_t, cmd_u, cmd_wall, ctrl_s, ctrl_steps = [], [], [], [], []
    legs, plan_idx, leg_escape, capture_idx, statuses = [], [], [], [], []
    state, reason = supervisor.state, ''
    while True:
        k = len(ts)
        x = sim.x.copy()
        stamp_ns = sim.t_ns
        ts.append(stamp_ns / NS_PER_S)
        xs.append(x)
        odom_wall.append(time.perf_counter_ns())
        if rng is not None:
            x = x + sigma * rng.standard_normal(2 * dim)  # what the navigation reports
        # -- planner step (what planner_node runs for this sample)
        obs = supervisor.observe(stamp_ns, x)
        if obs.capture is not None:
            capture_idx.append(k)
        if obs.plan is not None:
            plan_idx.append(k)
            if obs.plan.path is not None:
                legs.append(supervisor.path)
                leg_escape.append(obs.plan.used_escape)
                tracker.adopt_path(stamp_ns, supervisor.path)
        status = supervisor.status(stamp_ns)
        if not statuses or _changed(statuses[-1][1], status):
            statuses.append((k, status))
        state, reason = supervisor.state, supervisor.reason
        if state in TERMINAL_STATES:
            break
        if max_ns > 0 and sim.t_ns >= max_ns:
            state = STATE_TIMEOUT
            reason = (f'max_sim_time_s {sim_params.max_sim_time_s:g} reached on leg '
                      f'{supervisor.leg} to {supervisor.goal}')
            break
        # -- controller step (what nmpc_node runs for this sample)
        wall0 = time.perf_counter()
        step = tracker.step(stamp_ns, x)
        ctrl_s.append(time.perf_counter() - wall0)
        cmd_wall.append(time.perf_counter_ns())
        cmd_t.append(ts[-1])
        cmd_u.append(np.array(step.u, dtype=float))
        ctrl_steps.append(step)
        # -- simulator step (what sim_node runs)
        sim.step(step.u)
    return Flight(
        world=world, order=order, tour=tour, t=np.array(ts), x=np.array(xs),
        cmd_t=np.array(cmd_t), cmd_u=np.array(cmd_u).reshape(-1, dim), legs=legs,
        leg_plan_s=timed.seconds, plan_idx=plan_idx, leg_used_escape=leg_escape,
        capture_idx=capture_idx, ctrl_s=np.array(ctrl_s), ctrl_steps=ctrl_steps,
        statuses=statuses, state=state, reason=reason,
        targets_visited=supervisor.status(0).targets_visited,
        odom_wall_ns=np.array(odom_wall, dtype=np.int64),
        cmd_wall_ns=np.array(cmd_wall, dtype=np.int64), terminal_wall_ns=time.perf_counter_ns())


def _changed(a: MissionStatus, b: MissionStatus) -> bool:
    """True if two statuses differ in more than the odometry stamp they answer."""
    return dataclasses.replace(a, odom_stamp=b.odom_stamp) != b


# ---------------------------------------------------------------- metrics

def flight_recording(flight: Flight, capture_radius_m: float) -> Recording:
    """The ``Recording`` a graph run of this flight would have recorded.

    One ``/mission/status`` per odometry sample, as the planner node publishes: the
    supervisor's status at that sample (a TIMEOUT is recorded as FAILED, the state the graph
    would publish).
    """
    d = flight.dim
    rec = Recording(
        dock=as_xyz(flight.world.dock[None])[0],
        targets=as_xyz(flight.tour[1:-1]),
        obstacle_centers=as_xyz(flight.world.obstacle_centers),
        obstacle_radii=np.asarray(flight.world.obstacle_radii, dtype=float).copy(),
        obstacles_recorded=True,
        legs=[as_xyz(p) for p in flight.legs],
        odom_t=flight.t.copy(), odom_p=as_xyz(flight.x[:, :d]),
        odom_v=as_xyz(flight.x[:, d:]),
        odom_log_ns=flight.odom_wall_ns.copy(),
        cmd_t=flight.cmd_t.copy(), cmd_a=as_xyz(flight.cmd_u),
        cmd_log_ns=flight.cmd_wall_ns.copy())
    last = len(flight.t) - 1
    changes = dict(flight.statuses)  # sample index -> the status from there on
    status = None
    for k in range(len(flight.t)):  # one status per sample, as the planner node publishes
        status = changes.get(k, status)
        if k == last and flight.state == STATE_TIMEOUT:
            status = dataclasses.replace(status, state=STATE_FAILED)
        values = dataclasses.replace(status, capture_radius_m=float(capture_radius_m),
                                     odom_stamp=int(round(flight.t[k] * NS_PER_S)), seq=k + 1)
        log_ns = flight.terminal_wall_ns if k == last else int(flight.odom_wall_ns[k])
        rec.mission.append(StatusSample(float(flight.t[k]), log_ns, values.to_values()))
    for i, step in enumerate(flight.ctrl_steps):
        status = step.status(latency_ms=flight.ctrl_s[i] * 1e3, sync_wait_ms=0.0, seq=i + 1)
        if status is not None:
            rec.nmpc.append(StatusSample(float(flight.cmd_t[i]), int(flight.cmd_wall_ns[i]),
                                         status.to_values()))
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


__all__ = [
    'MissionParams', 'load_mission_params', 'LegPlan', 'LegPlanner', 'Tracker',
    'mission_order', 'mission_controller', 'PdTracker', 'Flight', 'fly_mission', 'NavigationNoise',
    'flight_recording', 'flight_metrics', 'STATE_COMPLETE', 'STATE_FAILED', 'STATE_TIMEOUT',
]
