"""Parameters of the planner node (one dataclass; the defaults are defined here once)."""
from __future__ import annotations

from dataclasses import dataclass

from apf_planner.apf import ApfConfig
from debris_core.checks import is_positive_real
from debris_core.config import ConfigError, setting
from debris_core.dynamics import SUPPORTED_DIMS
from debris_core.odometry import OdometryInput


@dataclass(frozen=True)
class PlannerParams:
    """The ``apf_planner`` node's parameters."""

    dim: int = setting(2, choices=SUPPORTED_DIMS)
    """Spatial axes of the world: 2 or 3."""
    capture_radius_m: float = setting(0.1, range=(0.0, 1.0e6), dynamic=True)
    """m, a target is visited inside this radius ..."""
    capture_speed_mps: float = setting(0.05, range=(0.0, 1.0e3), dynamic=True)
    """m/s, ... at a speed below this."""
    await_consumers: bool = True
    """The mission starts once the status consumer (the NMPC) subscribes, by name ..."""
    await_nodes: tuple[str, ...] = ()
    """... and these nodes (e.g. the recorder)."""
    start_leg: int = setting(0, range=(0, 1_000_000))
    """Leg the mission starts at: 0, or the last reported leg when a supervisor restarts the
    planner mid-mission (the launcher's --respawn); that leg is planned from the odometry."""
    odometry: OdometryInput = setting(default_factory=OdometryInput, flatten=True)
    """Odometry subscription and plausibility limits (top-level parameters)."""
    apf: ApfConfig = setting(default_factory=ApfConfig)
    """Planner tuning (apf.*)."""

    def __post_init__(self) -> None:
        """Capture radius and speed are finite and > 0."""
        for name in ('capture_radius_m', 'capture_speed_mps'):
            value = getattr(self, name)
            if not is_positive_real(value):
                raise ConfigError(f'{name}: must be a finite number > 0, got {value!r}')
