"""The controller's input stage: a Kalman filter of the odometry on the prediction model.

The navigation solution (position and velocity) is noisy; fed to the NMPC directly, the noise
becomes thrust (delta-v). :class:`OdometryFilter` blends each sample with the prediction of
the previous estimate under the command that was applied, using the same linear model the
NMPC predicts with (double integrator, or Clohessy-Wiltshire in orbit):

    predict:  x- = A(dt) x + B(dt) u
    update:   x = x- + K(dt) (z - x-)

with the steady-state Kalman gain ``K = P (P + R)^-1`` of the interval, ``P`` the solution of
the discrete algebraic Riccati equation ``P = A (P - P (P + R)^-1 P) A' + Q`` (the whole
state is measured). The gain is computed once per interval length (the control period
repeats; a flight computer's jitter adds a few more), so an update is two products.

``R`` is the navigation noise (``position_sigma_m``, ``velocity_sigma_mps`` per axis), ``Q`` a
random acceleration of ``accel_sigma_mps2`` per axis held over each interval (model errors,
thruster errors). No ROS; numpy in, numpy out.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from debris_core.config import ConfigError, setting
from debris_core.dynamics import LinearModel
from debris_core.units import NS_PER_S

ESTIMATORS = ('kalman', 'none')
MAX_CACHED_INTERVALS = 64  # gains kept for this many distinct sample intervals


@dataclass(frozen=True)
class EstimatorConfig:
    """Tuning of the odometry filter (the ``kalman.*`` parameters)."""

    position_sigma_m: float = setting(0.005, range=(0.0, 1.0e6))
    """m, standard deviation of the navigation's position error, per axis."""
    velocity_sigma_mps: float = setting(0.001, range=(0.0, 1.0e3))
    """m/s, standard deviation of the navigation's velocity error, per axis."""
    accel_sigma_mps2: float = setting(0.002, range=(0.0, 1.0e3))
    """m/s^2, white acceleration disturbance of the model (unmodelled forces), per axis."""

    def __post_init__(self) -> None:
        """The noise levels are > 0 (a zero one would make the filter singular)."""
        for name in ('position_sigma_m', 'velocity_sigma_mps', 'accel_sigma_mps2'):
            if not getattr(self, name) > 0.0:
                raise ConfigError(f'{name}: must be > 0, got {getattr(self, name)!r}')


class OdometryFilter:
    """Kalman filter of the state ``[p, v]`` on a linear model (see the module docstring)."""

    def __init__(self, model: LinearModel, cfg: EstimatorConfig) -> None:
        self.model = model
        self.cfg = cfg
        dim = model.dim
        self._r = np.diag([cfg.position_sigma_m ** 2] * dim
                          + [cfg.velocity_sigma_mps ** 2] * dim)
        self._discrete: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.reset()

    def reset(self) -> None:
        """Forget the estimate (the next sample is taken as it is)."""
        self.x: np.ndarray | None = None
        self.stamp_ns: int | None = None

    def update(self, stamp_ns: int, z: np.ndarray, u_applied: np.ndarray) -> np.ndarray:
        """Filter the sample ``z`` at ``stamp_ns``; ``u_applied`` was held since the last one."""
        z = np.asarray(z, dtype=float)
        if self.x is None or stamp_ns <= self.stamp_ns:
            self.x, self.stamp_ns = z.copy(), int(stamp_ns)
            return self.x.copy()
        a_d, b_d, gain = self._matrices(int(stamp_ns) - self.stamp_ns)
        x_pred = a_d @ self.x + b_d @ np.asarray(u_applied, dtype=float)
        self.x = x_pred + gain @ (z - x_pred)
        self.stamp_ns = int(stamp_ns)
        return self.x.copy()

    def _matrices(self, dt_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A, B and the steady-state gain K of an interval (cached: the period repeats)."""
        cached = self._discrete.get(dt_ns)
        if cached is None:
            dt = dt_ns / NS_PER_S
            a_d, b_d = self.model.discretize(dt)
            # a random acceleration held over the interval (zero-order hold): Q = sigma^2 B B'
            q = self.cfg.accel_sigma_mps2 ** 2 * (b_d @ b_d.T)
            p = solve_discrete_are(a_d.T, np.eye(len(a_d)), q, self._r)  # prior covariance
            gain = p @ np.linalg.inv(p + self._r)
            cached = (a_d, b_d, gain)
            if len(self._discrete) < MAX_CACHED_INTERVALS:
                self._discrete[dt_ns] = cached
        return cached
