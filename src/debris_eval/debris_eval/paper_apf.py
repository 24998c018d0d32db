"""The paper's potential planner alone (Table I's ``apf``): planned, measured and flown.

``apf_planner.apf.plan_paper``: eq. 1-6, eps 0.01, 400 steps, d_0 = 1 m, no safety margin,
no escape; every leg of the tour planned from waypoint to waypoint (:func:`paper_apf_plan`).
Two measurements:

* *as the paper measures it* (:func:`paper_apf_measure`): the legs are chained from waypoint
  to waypoint (``plan_legs(..., paper=True)``) and the path's points are read as a
  trajectory sampled every ``dt`` = 0.1 s (the paper's ``calcTrajMetrics(xPath, dt)``):
  velocities by backward differences (at rest at the first point), accelerations by forward
  differences of those velocities; the eight metrics are then computed by
  ``metrics.metrics_from_recording`` like any flight. A leg that fails ends the path there
  (the paper stops at the step limit);
* *flown* (:func:`fly_paper_apf`): the same planned legs tracked one after the other by a
  saturated PD controller on the same ``PathReference`` (``headless.PdTracker``), so its fuel
  compares with the other flights; the flight fails at the first leg the APF did not reach
  (as the paper's chain stops there).
"""
from __future__ import annotations

from dataclasses import dataclass
import time

import numpy as np

from apf_planner.apf import plan_paper
from debris_core.geometry import as_xyz
from debris_core.supervisor import LegPlan
from debris_core.topics import STATE_COMPLETE, STATE_FAILED
from debris_core.units import NS_PER_S
from debris_core.world import World
from debris_eval.headless import Flight, fly_mission, mission_order, MissionParams, PdTracker
from debris_analysis.metrics import metrics_from_recording
from debris_analysis.recording import Recording, StatusSample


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
                                params.planner.apf)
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
    dt = params.controller.nmpc.dt if dt is None else float(dt)
    reached = plan.legs_reached
    used = min(reached + 1, len(plan.paths))  # the failed leg's path is part of it
    path = np.vstack([plan.tour[:1]] + [p[1:] for p in plan.paths[:used]])
    n_legs = len(plan.tour) - 1
    rec = _sampled_recording(world, plan.tour, path, dt, reached, n_legs,
                             params.planner.capture_radius_m)
    metrics = metrics_from_recording(rec, '<paper APF path>', check_recording=False)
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


__all__ = ['PaperPlan', 'paper_apf_plan', 'fly_paper_apf', 'PaperMeasure', 'paper_apf_measure']
