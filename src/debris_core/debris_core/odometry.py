"""The odometry input stage shared by the planner and the NMPC (no ROS).

Both nodes subscribe to the same odometry with the same QoS choice and reject the same
absurd samples (a navigation-filter glitch): one parameter group, one check.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from debris_core.config import ConfigError, setting
from debris_core.checks import is_positive_real

ODOM_RELIABILITIES = ('reliable', 'best_effort')


@dataclass(frozen=True)
class OdometryInput:
    """How a node takes odometry: subscription reliability and the plausibility limits."""

    odom_reliability: str = setting('reliable', choices=ODOM_RELIABILITIES)
    """Odometry subscription: 'reliable' (reliable publishers only) or 'best_effort' (both)."""
    max_position_m: float = setting(1.0e5, range=(0.0, 1.0e9), dynamic=True)
    """m, odometry with |position| above this is absurd and rejected (last good one kept)."""
    max_speed_mps: float = setting(100.0, range=(0.0, 1.0e5), dynamic=True)
    """m/s, odometry with |velocity| above this is absurd and rejected."""

    def __post_init__(self) -> None:
        """Both limits are finite and > 0."""
        for name in ('max_position_m', 'max_speed_mps'):
            if not is_positive_real(getattr(self, name)):
                raise ConfigError(f'{name}: must be a finite number > 0, '
                                  f'got {getattr(self, name)!r}')

    def check(self, x: np.ndarray, dim: int) -> np.ndarray:
        """Return state ``x = [p, v]`` or raise ``ValueError`` naming the limit it breaks."""
        with np.errstate(over='ignore'):  # a norm beyond float range is inf: rejected below
            p_norm = float(np.linalg.norm(x[:dim]))
            v_norm = float(np.linalg.norm(x[dim:2 * dim]))
        if p_norm > self.max_position_m:
            raise ValueError(f'odometry |position| {p_norm:.3g} m exceeds max_position_m '
                             f'{self.max_position_m:g}')
        if v_norm > self.max_speed_mps:
            raise ValueError(f'odometry speed {v_norm:.3g} m/s exceeds max_speed_mps '
                             f'{self.max_speed_mps:g}')
        return x
