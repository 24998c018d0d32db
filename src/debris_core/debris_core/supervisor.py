"""The mission state machine: legs, captures, planning, status (no ROS).

:class:`MissionSupervisor` is what the planner node runs for every odometry sample and what
the headless loop composes: the tour (dock, targets in visiting order, dock), the current leg,
the capture rule, the call of a :class:`LegPlanner` for each new leg, and the
``/mission/status`` values. The node only converts messages, publishes the path and status
and logs what the returned :class:`Observation` says.

A target counts as visited when the chaser is within ``capture_radius_m`` of it with a speed
below ``capture_speed_mps``; the next leg is then planned from the chaser's measured state.
A leg that cannot be planned fails the mission with its reason. Odometry time going backwards
(a simulator reset) makes the supervisor re-plan the current leg from the new state. A
supervisor restarted mid-mission (the planner process was restarted) is given the leg to
start at (``start_leg``): it plans that leg from the measured state. That leg may be
one too few (the predecessor died within one status of a capture: that status reached some
subscribers and not others), so before the first leg it plans, a supervisor counts the goals
the chaser already is at (the capture rule) as reached: it resumes past them, never flies back.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from debris_core.status import MissionStatus, NO_PATH
from debris_core.topics import (STATE_COMPLETE, STATE_EXECUTING, STATE_FAILED, STATE_PLANNING,
                                STATE_WAITING, TERMINAL_STATES)


def captured(pos: np.ndarray, vel: np.ndarray, goal: np.ndarray, capture_radius_m: float,
             capture_speed_mps: float) -> bool:
    """True when the chaser is within the capture radius of ``goal`` and slow enough (m, m/s)."""
    return bool(np.linalg.norm(np.asarray(pos) - np.asarray(goal)) <= capture_radius_m
                and np.linalg.norm(vel) <= capture_speed_mps)


def goal_label(leg: int, n_legs: int) -> str:
    """Name of the goal of ``leg`` (0-based) of a tour of ``n_legs`` legs: the last is the dock."""
    return 'dock' if leg + 1 == n_legs else f'target {leg + 1}'


@dataclass(frozen=True)
class LegPlan:
    """A planned leg: the path to track, or why there is none."""

    path: np.ndarray | None
    """Waypoints (K, dim), m, map frame, ending at the goal; None if planning failed."""
    reason: str = ''
    """'' on success, else a one-line reason."""
    used_escape: bool = False
    """True if the planner needed its local-minimum escape (APF planners)."""


class LegPlanner(Protocol):
    """Plans one leg from the measured position to the goal (m, map frame)."""

    def __call__(self, start: np.ndarray, goal: np.ndarray, centers: np.ndarray,
                 radii: np.ndarray) -> LegPlan:
        """Return the leg's path (or the reason there is none)."""


@dataclass(frozen=True)
class Capture:
    """A goal reached."""

    leg: int
    """The leg whose goal was reached."""
    goal: str
    """Its label ('target 1', ..., 'dock')."""
    miss_m: float
    """m, distance to the goal at capture."""
    speed_mps: float
    """m/s, speed at capture."""


@dataclass(frozen=True)
class Observation:
    """What one odometry sample changed (all None / False: nothing)."""

    time_reset: bool = False
    """Odometry time went backwards: the current leg is planned again from this sample."""
    capture: Capture | None = None
    """The goal reached at this sample."""
    plan: LegPlan | None = None
    """The planning attempt made at this sample (its path, or the failure's reason)."""
    leg: int = 0
    """The leg planned (with ``plan``)."""
    resumed_at: int | None = None
    """The leg the supervisor resumed at, past goals already reached before its first leg."""


class MissionSupervisor:
    """Runs the tour leg by leg (see the module docstring)."""

    def __init__(self, planner: LegPlanner, capture_radius_m: float,
                 capture_speed_mps: float, dim: int, start_leg: int = 0) -> None:
        self.planner = planner
        self.start_leg = int(start_leg)                # leg of the first tour (a resumed run)
        self.capture_radius_m = float(capture_radius_m)
        self.capture_speed_mps = float(capture_speed_mps)
        self.dim = int(dim)
        self.tour: np.ndarray | None = None          # (n_legs + 1, dim), m
        self.centers = np.zeros((0, self.dim))        # m
        self.radii = np.zeros(0)                      # m
        self.obstacles_known = False                  # no leg is planned before the spheres
        self.leg = 0
        self.path: np.ndarray | None = None           # the current leg's path, m
        self.path_stamp_ns = NO_PATH                  # stamp of the sample it was planned at
        self.state = STATE_WAITING
        self.reason = ''
        self.last_stamp_ns: int | None = None
        self.planned = False                          # a leg was planned (module doc)

    @property
    def n_legs(self) -> int:
        """Legs of the tour (0 before a tour is known)."""
        return 0 if self.tour is None else len(self.tour) - 1

    @property
    def terminal(self) -> bool:
        """True once the mission is COMPLETE or FAILED."""
        return self.state in TERMINAL_STATES

    @property
    def goal(self) -> str:
        """Label of the current leg's goal ('' when there is none)."""
        return goal_label(self.leg, self.n_legs) if self.leg < self.n_legs else ''

    def set_tour(self, tour: np.ndarray) -> bool:
        """Take a tour (>= 2 points); True if it replaced a different one (restart at leg 0).

        The first tour starts at ``start_leg`` (ValueError if the tour has no such leg).
        """
        tour = np.asarray(tour, dtype=float)
        if tour.ndim != 2 or tour.shape[1] != self.dim or len(tour) < 2:
            raise ValueError(f'tour: needs the dock and at least one target as {self.dim}D '
                             f'points, got shape {tour.shape}')
        if self.tour is not None and np.array_equal(tour, self.tour):
            return False
        restart = self.tour is not None
        if not restart and not 0 <= self.start_leg < len(tour) - 1:
            raise ValueError(f'start_leg {self.start_leg}: the tour has legs 0 to '
                             f'{len(tour) - 2}')
        self.tour = tour
        self.leg = 0 if restart else self.start_leg
        self.path = None
        self.path_stamp_ns = NO_PATH
        self.state = STATE_WAITING
        self.reason = ''
        return restart

    def set_obstacles(self, centers: np.ndarray, radii: np.ndarray) -> None:
        """Take the keep-out spheres (centres (m, dim), radii (m,), m)."""
        self.centers = np.asarray(centers, dtype=float).reshape(-1, self.dim)
        self.radii = np.asarray(radii, dtype=float).reshape(-1)
        self.obstacles_known = True

    def observe(self, stamp_ns: int, x: np.ndarray) -> Observation:
        """Advance the mission with the odometry sample ``x = [p, v]`` at ``stamp_ns``."""
        time_reset = (self.last_stamp_ns is not None and stamp_ns < self.last_stamp_ns
                      and self.path_stamp_ns != NO_PATH)
        self.last_stamp_ns = stamp_ns
        if time_reset:
            self.path = None
            self.path_stamp_ns = NO_PATH
        if self.tour is None or not self.obstacles_known or self.terminal:
            return Observation(time_reset=time_reset)
        pos, vel = x[:self.dim], x[self.dim:2 * self.dim]
        # A goal counts when reached on its leg's path, or, before this supervisor's first
        # leg, when the chaser already is at it (module doc): then any number in a row.
        capture = resumed_at = None
        while (self.path_stamp_ns != NO_PATH or not self.planned) and captured(
                pos, vel, self.tour[self.leg + 1], self.capture_radius_m,
                self.capture_speed_mps):
            goal = self.tour[self.leg + 1]
            capture = Capture(self.leg, self.goal, float(np.linalg.norm(pos - goal)),
                              float(np.linalg.norm(vel)))
            self.leg += 1
            self.path = None
            self.path_stamp_ns = NO_PATH
            resumed_at = None if self.planned else self.leg
            if self.leg == self.n_legs:
                self.state = STATE_COMPLETE
                return Observation(time_reset=time_reset, capture=capture,
                                   resumed_at=resumed_at)
        plan = None
        if self.path_stamp_ns == NO_PATH:
            plan = self._plan(stamp_ns, pos)
        return Observation(time_reset=time_reset, capture=capture, plan=plan, leg=self.leg,
                           resumed_at=resumed_at)

    def _plan(self, stamp_ns: int, pos: np.ndarray) -> LegPlan:
        self.state = STATE_PLANNING
        plan = self.planner(pos, self.tour[self.leg + 1], self.centers, self.radii)
        if plan.path is None:
            self.state = STATE_FAILED
            self.reason = f'leg {self.leg} to {self.goal}: {plan.reason}'
            return plan
        self.path = np.asarray(plan.path, dtype=float)
        self.path_stamp_ns = int(stamp_ns)
        self.planned = True
        self.state = STATE_EXECUTING
        return plan

    def status(self, stamp_ns: int, seq: int = 0) -> MissionStatus:
        """The ``/mission/status`` values answering the sample at ``stamp_ns``.

        ``seq`` is the publisher's count of statuses sent, this one included.
        """
        n_legs = self.n_legs
        return MissionStatus(
            state=self.state, leg=self.leg, legs_total=n_legs,
            targets_visited=min(self.leg, max(n_legs - 1, 0)),
            targets_total=max(n_legs - 1, 0), goal=self.goal,
            capture_radius_m=self.capture_radius_m, odom_stamp=int(stamp_ns),
            path_stamp=self.path_stamp_ns, seq=int(seq))
