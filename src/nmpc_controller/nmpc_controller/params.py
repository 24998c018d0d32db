"""Parameters of the NMPC node (one dataclass; the defaults are defined here once)."""
from __future__ import annotations

from dataclasses import dataclass

from debris_core.checks import is_finite_real, is_positive_real
from debris_core.config import ConfigError, setting
from debris_core.dynamics import SUPPORTED_DIMS
from debris_core.odometry import OdometryInput
from nmpc_controller.controller import REFERENCES
from nmpc_controller.estimator import EstimatorConfig, ESTIMATORS
from nmpc_controller.ocp import NmpcConfig
from nmpc_controller.trajectory import TrajectoryConfig


@dataclass(frozen=True)
class ControllerParams:
    """The ``nmpc_controller`` node's parameters."""

    dim: int = setting(2, choices=SUPPORTED_DIMS)
    """Spatial axes of the world: 2 or 3."""
    frame_id: str = 'map'
    """Frame of the commands (the odometry's world frame)."""
    reference: str = setting('fuel_optimal', choices=REFERENCES)
    """fuel_optimal: minimum-fuel trajectory in the leg's homotopy class, tracked in time with
    feed-forward; path: the paper's path following with a trapezoid speed profile."""
    v_cruise_mps: float = setting(0.4, range=(0.0, 1.0e3), dynamic=True)
    """m/s, cruise speed of the speed profile (path); sets each leg's duration (both)."""
    a_ref_mps2: float = setting(0.08, range=(0.0, 1.0e3), dynamic=True)
    """m/s^2, reference acceleration and braking of the speed profile (below nmpc.a_max)."""
    sync_with_planner: bool = True
    """Lockstep: wait for the planner's status answering each odometry sample."""
    sync_timeout_s: float = setting(1.0, range=(0.0, 3600.0), dynamic=True)
    """s wall, after this without the planner's answer the last leg is tracked."""
    odom_timeout_s: float = setting(0.5, range=(0.0, 3600.0), dynamic=True)
    """s node time, older odometry: brake on dead reckoning, then hold zero thrust."""
    delay_compensation_max_s: float = setting(0.5, range=(0.0, 3600.0), dynamic=True)
    """s node time: odometry up to this old at the control step is predicted to the node's
    clock with the last command held (the command acts from then on; free-running graphs);
    older, or stamped ahead of the clock, is used as sampled (counted); 0: off."""
    await_consumers: bool = True
    """The first command waits until the command consumer (the simulator) subscribes, by name
    (false with a flight computer, whose node names are its own) ..."""
    await_nodes: tuple[str, ...] = ()
    """... and these nodes on the commands and /nmpc/status (e.g. the recorder)."""
    odometry: OdometryInput = setting(default_factory=OdometryInput, flatten=True)
    """Odometry subscription and plausibility limits (top-level parameters)."""
    estimator: str = setting('kalman', choices=ESTIMATORS)
    """Input stage: kalman (filter the odometry on the prediction model) or none (raw)."""
    kalman: EstimatorConfig = setting(default_factory=EstimatorConfig)
    """Noise levels of the odometry filter (kalman.*)."""
    trajectory: TrajectoryConfig = setting(default_factory=TrajectoryConfig)
    """Tuning of the fuel-optimal reference (trajectory.*)."""
    nmpc: NmpcConfig = setting(default_factory=NmpcConfig)
    """Controller tuning (nmpc.*)."""

    def __post_init__(self) -> None:
        """Speeds and time-outs are finite and > 0; the odometry time-out exceeds a period."""
        for name in ('v_cruise_mps', 'a_ref_mps2', 'sync_timeout_s', 'odom_timeout_s'):
            value = getattr(self, name)
            if not is_positive_real(value):
                raise ConfigError(f'{name}: must be a finite number > 0, got {value!r}')
        value = self.delay_compensation_max_s
        if not is_finite_real(value) or value < 0.0:
            raise ConfigError(f'delay_compensation_max_s: must be a finite number >= 0 s, '
                              f'got {value!r}')
        if self.odom_timeout_s <= self.nmpc.dt:
            raise ConfigError(f'odom_timeout_s: must exceed the control period nmpc.dt = '
                              f'{self.nmpc.dt} s (odometry arrives once per period), got '
                              f'{self.odom_timeout_s}')
