"""Parameters of the live view node (one dataclass; the defaults are defined here once)."""
from __future__ import annotations

from dataclasses import dataclass

from debris_core.config import ConfigError, setting
from debris_core.odometry import ODOM_RELIABILITIES

DEFAULT_PORT = 8765  # the Foxglove app's default WebSocket connection (ws://localhost:8765)


@dataclass(frozen=True)
class LiveViewParams:
    """The ``live_view`` node's parameters (SI units; wall-clock rates)."""

    host: str = '127.0.0.1'
    """Address the WebSocket server binds to (127.0.0.1: this machine only; 0.0.0.0: all)."""
    port: int = setting(DEFAULT_PORT, range=(0, 65535))
    """TCP port of the WebSocket server (0: a free port chosen by the system, logged)."""
    scene_rate_hz: float = setting(10.0, range=(0.1, 30.0))
    """Hz wall, at most this often the scene, the chaser frame and the statuses are sent."""
    trail_spacing_m: float = setting(0.05, range=(0.0, 1.0e6))
    """m, the flown trail keeps an odometry position this far from the last kept one."""
    trail_max_points: int = setting(4000, range=(2, 1000000))
    """Points of the flown trail; beyond, every other one is dropped (coarser, still whole)."""
    marker_size_m: float = setting(0.15, range=(1.0e-6, 1.0e6))
    """m, diameter of the chaser's marker (and the targets' until the capture radius is known)."""
    velocity_arrow_s: float = setting(2.0, range=(0.0, 1.0e6))
    """s, the chaser's velocity arrow is the displacement in this time (0: no arrow)."""
    odom_reliability: str = setting('best_effort', choices=ODOM_RELIABILITIES)
    """Odometry subscription: 'best_effort' (matches every publisher) or 'reliable'."""

    def __post_init__(self) -> None:
        """A host is required."""
        if not self.host.strip():
            raise ConfigError("host: required (e.g. '127.0.0.1')")
