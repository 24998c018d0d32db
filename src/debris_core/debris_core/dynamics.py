"""Chaser translational dynamics, defined once for the controller and the simulator.

The paper (eq. 7) models the chaser as a free double integrator: state ``x = [p, v]``
(position in m, velocity in m/s, map frame), input ``u = a`` (commanded acceleration in
m/s^2). Every model here is linear time-invariant, ``x_dot = A_c x + B_c u``, and is
discretized *exactly* under a zero-order hold on the input (matrix exponential of the
augmented system), so the NMPC prediction model and the simulator plant agree to machine
precision when they use the same model.

Thruster saturation is a per-axis box ``|u_i| <= a_max`` (one thruster pair per body axis,
attitude held fixed): the simulator clips to it, the NMPC constrains to it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

SUPPORTED_DIMS = (2, 3)


@dataclass(frozen=True)
class LinearModel:
    """A continuous-time LTI translational model ``x_dot = A_c x + B_c u``."""

    name: str
    """Short identifier used in parameters and logs (e.g. ``double_integrator``)."""
    dim: int
    """Number of spatial axes (2 or 3); the state has ``2 * dim`` entries."""
    a_c: np.ndarray
    """Continuous state matrix, shape ``(2 dim, 2 dim)``."""
    b_c: np.ndarray
    """Continuous input matrix, shape ``(2 dim, dim)``."""

    @property
    def nx(self) -> int:
        """Number of states."""
        return 2 * self.dim

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.dim

    def discretize(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the exact zero-order-hold discretization ``(A_d, B_d)`` for step ``dt`` s."""
        if not np.isfinite(dt) or dt <= 0.0:
            raise ValueError(f'dt must be a finite positive number of seconds, got {dt!r}')
        nx, nu = self.nx, self.nu
        aug = np.zeros((nx + nu, nx + nu))
        aug[:nx, :nx] = self.a_c
        aug[:nx, nx:] = self.b_c
        phi = expm(aug * dt)
        return phi[:nx, :nx].copy(), phi[:nx, nx:].copy()


def double_integrator(dim: int) -> LinearModel:
    """Return the paper's double integrator (eq. 7) in ``dim`` spatial axes."""
    _check_dim(dim)
    a_c = np.zeros((2 * dim, 2 * dim))
    a_c[:dim, dim:] = np.eye(dim)
    b_c = np.zeros((2 * dim, dim))
    b_c[dim:, :] = np.eye(dim)
    return LinearModel('double_integrator', dim, a_c, b_c)


def double_integrator_step(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """Propagate eq. 7 of the paper in closed form (reference for tests)."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    dim = u.shape[0]
    p, v = x[:dim], x[dim:]
    return np.concatenate([p + v * dt + 0.5 * u * dt * dt, v + u * dt])


MODEL_FACTORIES = {'double_integrator': double_integrator}


def make_model(name: str, dim: int) -> LinearModel:
    """Build a model by name; ``ValueError`` names the known models on a typo."""
    try:
        factory = MODEL_FACTORIES[name]
    except KeyError:
        raise ValueError(
            f'unknown dynamics model {name!r}; known: {sorted(MODEL_FACTORIES)}') from None
    return factory(dim)


def saturate(u: np.ndarray, a_max: float) -> np.ndarray:
    """Clip a commanded acceleration to the per-axis thruster box ``|u_i| <= a_max``."""
    if not a_max > 0.0:
        raise ValueError(f'a_max must be positive, got {a_max!r}')
    return np.clip(np.asarray(u, dtype=float), -a_max, a_max)


class DiscreteModel:
    """A model discretized at a fixed step, with a numpy propagator."""

    def __init__(self, model: LinearModel, dt: float) -> None:
        self.model = model
        self.dt = float(dt)
        self.a_d, self.b_d = model.discretize(dt)

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Return the state one step ``dt`` after ``x`` under the held input ``u``."""
        return self.a_d @ np.asarray(x, dtype=float) + self.b_d @ np.asarray(u, dtype=float)


def _check_dim(dim: int) -> None:
    if dim not in SUPPORTED_DIMS:
        raise ValueError(f'dim must be one of {SUPPORTED_DIMS}, got {dim!r}')
