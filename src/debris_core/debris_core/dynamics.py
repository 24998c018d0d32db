"""Chaser translational dynamics, defined once for the controller and the simulator.

State ``x = [p, v]`` (position in m, velocity in m/s), input ``u = a`` (commanded
acceleration in m/s^2). Two models, each in 2D and 3D, chosen by name with :func:`make_model`:

* ``double_integrator``: the paper's free double integrator (eq. 7), ``p_ddot = u`` (map frame).
* ``clohessy_wiltshire``: Clohessy-Wiltshire (Hill) relative motion about a target on a
  circular orbit of mean motion ``n`` (rad/s), in the target's LVLH frame (x radial, outward;
  y along-track, in the direction of the orbital velocity; z cross-track, along the orbit
  normal)::

      x_ddot = 3 n^2 x + 2 n y_dot + u_x
      y_ddot =          -2 n x_dot + u_y
      z_ddot =   -n^2 z            + u_z

  The 2D variant is the in-plane x-y part (the cross-track motion decouples). ``n`` is given
  directly or from the altitude of the circular orbit, :func:`mean_motion_from_altitude`
  (``n = sqrt(mu / a^3)``, ``a = R_E + h``), and validated by :func:`check_mean_motion`.

Every model here is linear time-invariant, ``x_dot = A_c x + B_c u``, and is discretized
*exactly* under a zero-order hold on the input (matrix exponential of the augmented system),
so the NMPC prediction model and the simulator plant agree to machine precision when they use
the same model. :func:`cw_state_transition` is the closed-form CW state transition matrix
(reference for tests: the matrix exponential reproduces it).

Thruster saturation is a per-axis box ``|u_i| <= a_max`` (one thruster pair per body axis,
attitude held fixed): the simulator clips to it, the NMPC constrains to it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

SUPPORTED_DIMS = (2, 3)
MU_EARTH_M3PS2 = 3.986004418e14  # m^3/s^2, Earth's gravitational parameter (WGS 84)
R_EARTH_M = 6378137.0  # m, Earth's equatorial radius (WGS 84)
HILL_RADIUS_EARTH_M = 1.5e9  # m, Earth's Hill sphere (Sun): no bound Earth orbit beyond it
# rad/s: the sane range of a circular Earth orbit's mean motion, from an orbit at the Hill
# sphere (~3.4e-7 rad/s, a period of ~214 days) to a grazing orbit at R_E (~1.24e-3 rad/s,
# ~84 min); LEO at 400-500 km is ~1.1e-3 rad/s, GEO ~7.29e-5 rad/s.
MEAN_MOTION_MIN_RADPS = (MU_EARTH_M3PS2 / HILL_RADIUS_EARTH_M ** 3) ** 0.5
MEAN_MOTION_MAX_RADPS = (MU_EARTH_M3PS2 / R_EARTH_M ** 3) ** 0.5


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
    mean_motion: float = 0.0
    """Mean motion n of the reference orbit in rad/s (0 for models without one)."""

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

    def propagate(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """The state ``dt`` s after ``x`` with the input ``u`` held (exact zero-order hold)."""
        a_d, b_d = self.discretize(dt)
        return a_d @ x + b_d @ u


def double_integrator(dim: int) -> LinearModel:
    """Return the paper's double integrator (eq. 7) in ``dim`` spatial axes."""
    _check_dim(dim)
    a_c = np.zeros((2 * dim, 2 * dim))
    a_c[:dim, dim:] = np.eye(dim)
    b_c = np.zeros((2 * dim, dim))
    b_c[dim:, :] = np.eye(dim)
    return LinearModel('double_integrator', dim, a_c, b_c)


def check_mean_motion(mean_motion: float) -> float:
    """Return ``mean_motion`` (rad/s) as a float; ``ValueError`` unless finite and in range.

    The range ``[MEAN_MOTION_MIN_RADPS, MEAN_MOTION_MAX_RADPS]`` holds every circular Earth
    orbit between the surface and the Hill sphere; a value outside it is a unit error (deg/s,
    rev/day, a period given instead of a rate) or no Earth orbit.
    """
    if isinstance(mean_motion, bool) or not isinstance(mean_motion, (int, float, np.floating)):
        raise ValueError(f'mean_motion must be a number in rad/s, got {mean_motion!r}')
    n = float(mean_motion)
    if not np.isfinite(n) or n <= 0.0:
        raise ValueError(f'mean_motion must be a finite number > 0 rad/s, got {mean_motion!r}')
    if not MEAN_MOTION_MIN_RADPS <= n <= MEAN_MOTION_MAX_RADPS:
        raise ValueError(
            f'mean_motion {n:.6g} rad/s is outside the range of circular Earth orbits '
            f'[{MEAN_MOTION_MIN_RADPS:.3g}, {MEAN_MOTION_MAX_RADPS:.6g}] rad/s '
            f'(surface to Hill sphere; LEO ~1.1e-3): check the units')
    return n


def mean_motion_from_altitude(altitude_m: float) -> float:
    """Mean motion ``n = sqrt(mu / a^3)`` (rad/s) of a circular orbit ``altitude_m`` m high.

    ``a = R_E + altitude_m``; the altitude must be finite, > 0 and leave the orbit inside
    Earth's Hill sphere.
    """
    if isinstance(altitude_m, bool) or not isinstance(altitude_m, (int, float, np.floating)):
        raise ValueError(f'altitude_m must be a number in m, got {altitude_m!r}')
    h = float(altitude_m)
    if not np.isfinite(h) or h <= 0.0:
        raise ValueError(f'altitude_m must be a finite number > 0 m, got {altitude_m!r}')
    if R_EARTH_M + h > HILL_RADIUS_EARTH_M:
        raise ValueError(f'altitude_m {h:.6g} m puts the orbit beyond Earth\'s Hill sphere '
                         f'({HILL_RADIUS_EARTH_M:.3g} m from the centre)')
    return check_mean_motion(float(np.sqrt(MU_EARTH_M3PS2 / (R_EARTH_M + h) ** 3)))


def clohessy_wiltshire(dim: int, mean_motion: float) -> LinearModel:
    """Return the Clohessy-Wiltshire model in the target's LVLH frame (see the module doc).

    ``dim`` 3: axes x radial, y along-track, z cross-track; ``dim`` 2: the in-plane x-y
    motion. ``mean_motion`` is n in rad/s (validated by :func:`check_mean_motion`).
    """
    _check_dim(dim)
    n = check_mean_motion(mean_motion)
    a_c = np.zeros((2 * dim, 2 * dim))
    a_c[:dim, dim:] = np.eye(dim)
    a_c[dim, 0] = 3.0 * n * n           # radial: tidal term 3 n^2 x
    a_c[dim, dim + 1] = 2.0 * n         # radial: Coriolis 2 n y_dot
    a_c[dim + 1, dim] = -2.0 * n        # along-track: Coriolis -2 n x_dot
    if dim == 3:
        a_c[dim + 2, 2] = -n * n        # cross-track: harmonic oscillator at n
    b_c = np.zeros((2 * dim, dim))
    b_c[dim:, :] = np.eye(dim)
    return LinearModel('clohessy_wiltshire', dim, a_c, b_c, n)


def cw_state_transition(mean_motion: float, t: float, dim: int = 3) -> np.ndarray:
    """Closed-form CW state transition matrix ``Phi(t)`` (free motion, ``x(t) = Phi x(0)``).

    The classical solution of the Clohessy-Wiltshire equations (reference for tests), states
    ``[x, y, (z,) x_dot, y_dot, (z_dot)]`` as in :func:`clohessy_wiltshire`; ``t`` in s.
    """
    _check_dim(dim)
    n = check_mean_motion(mean_motion)
    if not np.isfinite(t):
        raise ValueError(f't must be a finite number of seconds, got {t!r}')
    s, c, nt = np.sin(n * t), np.cos(n * t), n * t
    # in-plane block, states [x, y, x_dot, y_dot]
    plane = np.array([
        [4.0 - 3.0 * c, 0.0, s / n, 2.0 * (1.0 - c) / n],
        [6.0 * (s - nt), 1.0, -2.0 * (1.0 - c) / n, (4.0 * s - 3.0 * nt) / n],
        [3.0 * n * s, 0.0, c, 2.0 * s],
        [-6.0 * n * (1.0 - c), 0.0, -2.0 * s, 4.0 * c - 3.0],
    ])
    if dim == 2:
        return plane
    phi = np.zeros((6, 6))
    idx = [0, 1, 3, 4]
    phi[np.ix_(idx, idx)] = plane
    phi[np.ix_([2, 5], [2, 5])] = [[c, s / n], [-n * s, c]]  # cross-track oscillator
    return phi


MODEL_FACTORIES = {'double_integrator': double_integrator,
                   'clohessy_wiltshire': clohessy_wiltshire}
ORBITAL_MODELS = ('clohessy_wiltshire',)  # factories that take the mean motion (rad/s)


def make_model(name: str, dim: int, mean_motion: float | None = None) -> LinearModel:
    """Build a model by name; ``ValueError`` names the known models on a typo.

    ``mean_motion`` (rad/s) is required (> 0) by the orbital models (``ORBITAL_MODELS``);
    the others take ``None`` or ``0`` (not used) and reject any other value, so a mean
    motion is never silently ignored.
    """
    try:
        factory = MODEL_FACTORIES[name]
    except KeyError:
        raise ValueError(
            f'unknown dynamics model {name!r}; known: {sorted(MODEL_FACTORIES)}') from None
    if name in ORBITAL_MODELS:
        if mean_motion is None or (not isinstance(mean_motion, bool) and mean_motion == 0):
            raise ValueError(f'mean_motion: model {name!r} requires a mean motion > 0 rad/s '
                             f'(LEO ~1.1e-3), got {mean_motion!r}')
        return factory(dim, mean_motion)
    if mean_motion is not None and (isinstance(mean_motion, bool) or mean_motion != 0):
        raise ValueError(f'mean_motion: model {name!r} does not use a mean motion '
                         f'(give 0 or None), got {mean_motion!r}')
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
