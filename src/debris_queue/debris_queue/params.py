"""Parameters of the queue node (one dataclass; the defaults are defined here once)."""
from __future__ import annotations

from dataclasses import dataclass

from apf_planner.apf import ApfConfig
from debris_core.checks import is_frame_id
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
    dock_frame_id: str = 'dock'
    """Static TF frame of the dock (child of the world's frame_id on /tf_static)."""
    target_frame_prefix: str = ''
    """Static TF frame of each target: this prefix + the target's name in the world file."""

    def __post_init__(self) -> None:
        """A world file is required; the frame names must be tf2 frame names."""
        if not self.world_file:
            raise ConfigError('world_file: required (path of the world YAML)')
        if not is_frame_id(self.dock_frame_id):
            raise ConfigError(f'dock_frame_id: must be a frame name (non-empty, no leading /, '
                              f'no spaces), got {self.dock_frame_id!r}')
        if self.target_frame_prefix and not is_frame_id(self.target_frame_prefix):
            raise ConfigError(f'target_frame_prefix: must be empty or the start of a frame '
                              f'name (no leading /, no spaces), got {self.target_frame_prefix!r}')
