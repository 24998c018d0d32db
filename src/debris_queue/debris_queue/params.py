"""Parameters of the queue node (one dataclass; the defaults are defined here once)."""
from __future__ import annotations

from dataclasses import dataclass

from apf_planner.apf import ApfConfig
from debris_core.config import ConfigError, setting
from debris_core.dynamics import SUPPORTED_DIMS
from debris_queue.ordering import ORDERING_METHODS


@dataclass(frozen=True)
class QueueParams:
    """The ``debris_queue`` node's parameters."""

    world_file: str = ''
    """Path of the world YAML (required; the launcher sets it)."""
    ordering: str = setting('polygon', choices=ORDERING_METHODS)
    """Target order: polygon (paper Algorithm 1, 2D), tsp, tsp_obstacle (planned-leg costs)."""
    dim: int = setting(2, choices=SUPPORTED_DIMS)
    """Spatial axes of the world: 2 or 3 (must match the world file)."""
    apf: ApfConfig = setting(default_factory=ApfConfig)
    """The planner's tuning (apf.*): tsp_obstacle plans its edge costs with it."""

    def __post_init__(self) -> None:
        """A world file is required."""
        if not self.world_file:
            raise ConfigError('world_file: required (path of the world YAML)')
