"""Typed ``/mission/status`` and ``/nmpc/status`` values (no ROS).

Both topics carry a ``diagnostic_msgs/DiagnosticArray`` whose status holds string
key-values. The keys, their types and their text form are defined here once:
:meth:`to_values` gives the key-values a node publishes (integers as decimal text, floats
with ``repr``, so they parse back exactly) and :meth:`from_values` parses them back, raising
``ValueError`` naming the key when one is missing or malformed.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math
from typing import Any, Mapping, Type, TypeVar

from debris_core.topics import (MISSION_STATUS_NAME, NMPC_STATUS_NAME, STATE_FAILED,
                                STATE_TIMEOUT)

S = TypeVar('S', bound='_Values')
NO_PATH = -1  # path_stamp of a status sent while no leg is planned


class _Values:
    """Conversion of a flat dataclass of str / int / float / bool fields to key-values."""

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The key-value keys, in publishing order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    def to_values(self) -> dict[str, str]:
        """The key-values to publish (text form of every field)."""
        return {f.name: _text(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_values(cls: Type[S], values: Mapping[str, str]) -> S:
        """Parse published key-values; ``ValueError`` naming a missing or malformed key."""
        kwargs: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if f.name not in values:
                raise ValueError(f'{cls.__name__}: key {f.name!r} missing')
            kwargs[f.name] = _parse(f.name, str(values[f.name]), f.type, cls.__name__)
        return cls(**kwargs)


def _text(value: object) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parse(key: str, text: str, kind: object, owner: str) -> object:
    try:
        if kind in (int, 'int'):
            return int(text)
        if kind in (float, 'float'):
            value = float(text)
            if not math.isfinite(value):
                raise ValueError
            return value
    except ValueError:
        raise ValueError(f'{owner}: key {key!r} is not a finite {kind}: {text!r}') from None
    return text


@dataclass(frozen=True)
class MissionStatus(_Values):
    """The planner's ``mission`` status, one per odometry sample (SI units, ns stamps)."""

    state: str
    """WAITING, PLANNING, EXECUTING, COMPLETE or FAILED (debris_core.topics)."""
    leg: int
    """Index of the current leg (0-based; = legs_total when complete)."""
    legs_total: int
    """Legs of the tour: targets + the return to the dock."""
    targets_visited: int
    """Targets visited so far (the dock return is not a target)."""
    targets_total: int
    """Targets of the tour."""
    goal: str
    """Label of the current leg's goal ('target 2', 'dock'; '' when none)."""
    capture_radius_m: float
    """m, a goal counts as reached inside this radius."""
    odom_stamp: int
    """ns, stamp of the odometry sample this status answers."""
    path_stamp: int
    """ns, stamp of the current leg's path message; -1 while no leg is planned."""
    seq: int = 0
    """Statuses the publishing planner has sent, this one included (1 for its first; a
    restarted planner starts again at 1; 0: not a published status). A jump in a recording
    means statuses were lost on the way."""

    name = MISSION_STATUS_NAME

    @property
    def failed(self) -> bool:
        """True for FAILED (and the headless TIMEOUT)."""
        return self.state in (STATE_FAILED, STATE_TIMEOUT)


@dataclass(frozen=True)
class NmpcStatus(_Values):
    """The NMPC's ``nmpc`` status, one per control step."""

    solve_ms: float
    """ms, wall time of the solve."""
    latency_ms: float
    """ms, wall time from the odometry's arrival to the command's publication."""
    sync_wait_ms: float
    """ms, of the latency: waiting for the planner's answer (lockstep)."""
    iterations: int
    """Solver iterations (1 per RTI step)."""
    solver_status: str
    """The solver's return status text."""
    fallback: str
    """'' when the solver's plan was used, else the fallback taken ('shifted_plan', ...)."""
    max_slack_m: float
    """m, largest keep-out slack of the plan (constraint violation)."""
    seq: int = 0
    """Commands the publishing controller has sent, this status's one included (each status
    follows its command with the same stamp; a restarted controller starts again at 1)."""

    name = NMPC_STATUS_NAME
