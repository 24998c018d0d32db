"""Mission rules shared by the planner node and the headless mission loop (no ROS)."""
from __future__ import annotations

import numpy as np

# /mission/status states (the planner's state machine; the headless loop adds its own TIMEOUT).
STATE_WAITING = 'WAITING'
STATE_PLANNING = 'PLANNING'
STATE_EXECUTING = 'EXECUTING'
STATE_COMPLETE = 'COMPLETE'
STATE_FAILED = 'FAILED'


def captured(pos: np.ndarray, vel: np.ndarray, goal: np.ndarray, capture_radius_m: float,
             capture_speed_mps: float) -> bool:
    """True when the chaser is within the capture radius of ``goal`` and slow enough (m, m/s)."""
    return bool(np.linalg.norm(np.asarray(pos) - np.asarray(goal)) <= capture_radius_m
                and np.linalg.norm(vel) <= capture_speed_mps)


def goal_label(leg: int, n_legs: int) -> str:
    """Name of the goal of ``leg`` (0-based) of a tour of ``n_legs`` legs: the last is the dock."""
    return 'dock' if leg + 1 == n_legs else f'target {leg + 1}'
