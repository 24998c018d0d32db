"""The planner of the mission's legs: ``plan_leg`` plus the final clearance check (no ROS).

The planner node and the headless loop hand an :class:`ApfLegPlanner` to the
:class:`~debris_core.supervisor.MissionSupervisor`: one leg planner for both.
"""
from __future__ import annotations

import numpy as np

from apf_planner.apf import ApfConfig, path_is_clear, plan_leg
from debris_core.supervisor import LegPlan


class ApfLegPlanner:
    """Plans a leg with the complete APF planner and refuses a path that touches a sphere."""

    def __init__(self, config: ApfConfig) -> None:
        self.config = config

    def __call__(self, start: np.ndarray, goal: np.ndarray, centers: np.ndarray,
                 radii: np.ndarray) -> LegPlan:
        """Plan from ``start`` to ``goal`` (m) around the spheres; the reason if it fails."""
        try:
            result = plan_leg(start, goal, centers, radii, self.config)
        except ValueError as exc:
            return LegPlan(None, str(exc))
        if not result.reached:
            return LegPlan(None, result.reason)
        if not path_is_clear(result.path, centers, radii, 0.0):
            return LegPlan(None, 'planned path enters an obstacle (rejected)')
        return LegPlan(result.path, '', bool(result.used_escape))
