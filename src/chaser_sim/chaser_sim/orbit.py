"""The reference orbit of the Basilisk plant: its parameter group and its checks (no ROS).

The ``orbit.*`` parameters of the simulator (``model: basilisk``) give the target's orbit
around the Earth (the target is the origin of the LVLH frame the world is written in) as
classical elements, and the environment: J2 and an optional exponential atmosphere. The size
of the orbit is either its semi-major axis or the altitude of that semi-major axis above the
equatorial radius (``a = R_E + altitude``): exactly one of the two is given.

:func:`check_orbit` validates the group (finite numbers, ``0 <= e < 1``, perigee above the
Earth's surface, apogee inside the Earth's Hill sphere, positive drag data) and returns the
semi-major axis; a violation is a ``ValueError`` naming the parameter and the rule. This
module does not import Basilisk, so the parameters are checked without it.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math

from debris_core.checks import is_finite_real, is_positive_real
from debris_core.config import setting
from debris_core.dynamics import (check_mean_motion, HILL_RADIUS_EARTH_M, MU_EARTH_M3PS2,
                                  R_EARTH_M)

J2_EARTH = 1.08262668e-3  # Earth's J2 (EGM96/EGM2008 C20 = -4.84165e-4 normalised), no unit
# Exponential atmosphere at 450 km, mean solar activity (Vallado, Fundamentals of
# Astrodynamics and Applications, table 8-4: 450-500 km band, h0 = 450 km).
DENSITY_450KM_KGPM3 = 1.585e-12  # kg/m^3
SCALE_HEIGHT_450KM_M = 60828.0   # m
# The atmosphere is written from sea level (rho_0 = rho_ref exp(h_ref / H)): keep the exponent
# far from a double's overflow (exp(709)).
MAX_DENSITY_EXPONENT = 700.0


@dataclass(frozen=True)
class OrbitParams:
    """The ``orbit.*`` parameters: the target's orbit and the environment (model basilisk)."""

    altitude_m: float = setting(0.0, range=(0.0, 1.5e9))
    """m, altitude of the semi-major axis above R_E (a = R_E + altitude); 0 = not given."""
    semi_major_axis_m: float = setting(0.0, range=(0.0, 1.5e9))
    """m, semi-major axis of the target's orbit; 0 = not given (exactly one of the two)."""
    eccentricity: float = setting(0.0, range=(0.0, 1.0))
    """Eccentricity of the target's orbit, 0 <= e < 1."""
    inclination_deg: float = setting(51.6, range=(0.0, 180.0))
    """deg, inclination to the Earth's equator (J2 acts about the Earth's axis)."""
    raan_deg: float = setting(0.0, range=(-360.0, 360.0))
    """deg, right ascension of the ascending node."""
    arg_perigee_deg: float = setting(0.0, range=(-360.0, 360.0))
    """deg, argument of perigee."""
    true_anomaly_deg: float = setting(0.0, range=(-360.0, 360.0))
    """deg, true anomaly of the target at t = 0."""
    j2: float = setting(J2_EARTH, range=(0.0, 1.0))
    """Earth's J2 zonal coefficient (unnormalised); 0 = point-mass gravity only."""
    drag: bool = False
    """Exponential-atmosphere drag on both spacecraft (co-rotating with the Earth)."""
    density_kgpm3: float = setting(DENSITY_450KM_KGPM3, range=(0.0, 10.0))
    """kg/m^3, atmospheric density at density_altitude_m (drag)."""
    density_altitude_m: float = setting(450.0e3, range=(0.0, 1.0e7))
    """m, altitude of density_kgpm3 above R_E (drag)."""
    scale_height_m: float = setting(SCALE_HEIGHT_450KM_M, range=(0.0, 1.0e7))
    """m, density scale height of the exponential atmosphere (drag)."""
    target_ballistic_coefficient_kgpm2: float = setting(100.0, range=(0.0, 1.0e6))
    """kg/m^2, the target's m / (C_D A) (drag)."""
    chaser_ballistic_coefficient_kgpm2: float = setting(50.0, range=(0.0, 1.0e6))
    """kg/m^2, the chaser's m / (C_D A) (drag)."""
    integration_step_s: float = setting(1.0, range=(0.0, 3600.0))
    """s, longest Basilisk integration step (RK4); each control period is split evenly."""


def check_orbit(orbit: OrbitParams) -> float:
    """Return the semi-major axis (m) of ``orbit``; ``ValueError`` naming the broken rule.

    Rules: every number finite; exactly one of ``altitude_m`` and ``semi_major_axis_m``
    > 0; ``0 <= eccentricity < 1``; the perigee ``a (1 - e)`` above the Earth's equatorial
    radius; the apogee ``a (1 + e)`` inside the Earth's Hill sphere; the integration step and,
    with drag, the atmosphere's numbers and the ballistic coefficients > 0.
    """
    for field in dataclasses.fields(OrbitParams):
        value = getattr(orbit, field.name)
        if field.name == 'drag':
            if not isinstance(value, bool):
                raise ValueError(f'orbit.drag: must be true or false, got {value!r}')
        elif not is_finite_real(value):
            raise ValueError(f'orbit.{field.name}: must be a finite number, got {value!r}')
    given = [name for name in ('altitude_m', 'semi_major_axis_m') if getattr(orbit, name) != 0]
    if len(given) != 1:
        raise ValueError(f'orbit.altitude_m, orbit.semi_major_axis_m: give exactly one of the '
                         f'two (> 0), got {"both" if given else "neither"}')
    size = getattr(orbit, given[0])
    if not size > 0.0:
        raise ValueError(f'orbit.{given[0]}: must be > 0 m, got {size!r}')
    a = R_EARTH_M + orbit.altitude_m if given[0] == 'altitude_m' else float(size)
    e = orbit.eccentricity
    if not 0.0 <= e < 1.0:
        raise ValueError(f'orbit.eccentricity: must be in [0, 1) (a closed orbit), got {e!r}')
    perigee = a * (1.0 - e)
    if perigee <= R_EARTH_M:
        raise ValueError(f'orbit: the perigee a (1 - e) = {perigee / 1e3:.3f} km from the '
                         f'centre is below the Earth\'s surface (R_E = {R_EARTH_M / 1e3:.3f} '
                         f'km): raise orbit.{given[0]} or lower orbit.eccentricity')
    apogee = a * (1.0 + e)
    if apogee >= HILL_RADIUS_EARTH_M:
        raise ValueError(f'orbit: the apogee a (1 + e) = {apogee:.4g} m is beyond the Earth\'s '
                         f'Hill sphere ({HILL_RADIUS_EARTH_M:.3g} m): no Earth orbit')
    if not 0.0 <= orbit.inclination_deg <= 180.0:
        raise ValueError(f'orbit.inclination_deg: must be in [0, 180] deg, got '
                         f'{orbit.inclination_deg!r}')
    if not is_positive_real(orbit.integration_step_s):
        raise ValueError(f'orbit.integration_step_s: must be > 0 s, got '
                         f'{orbit.integration_step_s!r}')
    if orbit.j2 < 0.0:
        raise ValueError(f'orbit.j2: must be >= 0, got {orbit.j2!r}')
    if orbit.drag:
        for name in ('density_kgpm3', 'scale_height_m', 'target_ballistic_coefficient_kgpm2',
                     'chaser_ballistic_coefficient_kgpm2'):
            if not getattr(orbit, name) > 0.0:
                raise ValueError(f'orbit.{name}: must be > 0 with orbit.drag, got '
                                 f'{getattr(orbit, name)!r}')
        if orbit.density_altitude_m / orbit.scale_height_m > MAX_DENSITY_EXPONENT:
            raise ValueError(f'orbit.density_altitude_m / orbit.scale_height_m: must be <= '
                             f'{MAX_DENSITY_EXPONENT:g} (the atmosphere\'s sea-level density '
                             f'rho exp(h / H) must stay a finite number), got '
                             f'{orbit.density_altitude_m / orbit.scale_height_m:.4g}')
    check_mean_motion(mean_motion(a))
    return a


def mean_motion(semi_major_axis_m: float) -> float:
    """rad/s, Keplerian mean motion ``sqrt(mu / a^3)`` of an orbit of semi-major axis ``a``."""
    return math.sqrt(MU_EARTH_M3PS2 / semi_major_axis_m ** 3)


def orbital_period_s(semi_major_axis_m: float) -> float:
    """s, Keplerian period ``2 pi / n`` of an orbit of semi-major axis ``a`` (m)."""
    return 2.0 * math.pi / mean_motion(semi_major_axis_m)
