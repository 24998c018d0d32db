"""The Basilisk plant (issue 16): its relative motion against closed-form CW, J2's drift of a
cross-track offset, the LVLH force and odometry, drag, and the orbit's parameter checks."""
from __future__ import annotations

import dataclasses
import math

from Basilisk.utilities import orbitalMotion
import numpy as np
import pytest

from chaser_sim.basilisk_plant import (BasiliskPlant, chaser_inertial, lvlh_frame, lvlh_rate,
                                       relative_state)
from chaser_sim.orbit import (check_orbit, J2_EARTH, mean_motion, orbital_period_s,
                              OrbitParams)
from chaser_sim.params import SimParams
from chaser_sim.plant import make_plant
from chaser_sim.simulator import ChaserSimulator
from debris_core.config import ConfigError
from debris_core.dynamics import (clohessy_wiltshire, cw_state_transition, DiscreteModel,
                                  R_EARTH_M)

ALTITUDE_M = 450.0e3
A_M = R_EARTH_M + ALTITUDE_M           # m, semi-major axis of the reference orbit
N_RADPS = mean_motion(A_M)             # rad/s
PERIOD_S = orbital_period_s(A_M)       # s, 5616 s
KEPLER = OrbitParams(altitude_m=ALTITUDE_M, j2=0.0, integration_step_s=10.0)


def free_flight(orbit: OrbitParams, x0: np.ndarray, dt: float, steps: int):
    """Fly ``steps`` periods without thrust; return the plant and the states (steps + 1, 6)."""
    plant = BasiliskPlant(orbit, dt, 0.02, x0)
    states = [plant.x.copy()]
    for _ in range(steps):
        plant.step(np.zeros(3))
        states.append(plant.x.copy())
    return plant, np.array(states)


def cw_offset(rho_m: float) -> np.ndarray:
    """A relative state of size ``rho_m``: offset on all axes, no along-track drift."""
    p = rho_m * np.array([1.0, 2.0, 0.5]) / math.sqrt(5.25)
    return np.concatenate([p, [0.5 * N_RADPS * p[0], -2.0 * N_RADPS * p[0],
                               0.3 * N_RADPS * p[2]]])


def cw_error_bound_gain() -> float:
    """``G = 3 n^2 int_0^T |Phi_pv(s)| ds`` of one orbit (spectral norm), dimensionless.

    The gravity's second-order term is ``f2 = (3 n^2 / 2 a) [-(2x^2 - y^2 - z^2), 2xy, 2xz]``,
    ``|f2| <= 3 n^2 rho^2 / a``; CW carries a forcing to the position through ``Phi_pv``, so
    after one orbit ``|p - p_CW| <= G rho_max^2 / a`` (to first order in rho / a).
    """
    s = np.linspace(0.0, PERIOD_S, 4001)
    norms = [np.linalg.norm(cw_state_transition(N_RADPS, t)[:3, 3:], 2) for t in s]
    return 3.0 * N_RADPS ** 2 * float(np.trapezoid(norms, s))


# ---------------------------------------------------------------- validation against CW

def test_free_relative_motion_is_cw_to_the_linearisation_error_quadratic_in_the_offset():
    """Circular orbit, no J2 or drag: Basilisk's relative motion over one orbit against the
    closed-form CW solution. The difference is CW's linearisation error: bounded by
    ``G rho_max^2 / a`` (G = 197 for one orbit at 450 km; measured 5.0 rho_max^2 / a: 0.15
    mm at 14 m range, 14.7 mm at 141 m) and quadratic in the offset (10x the offset, 100x
    the error; a wrong frame or rate would give an error linear in the offset)."""
    gain = cw_error_bound_gain()
    steps = int(round(PERIOD_S / 10.0))
    errors = []
    for rho in (10.0, 100.0):
        x0 = cw_offset(rho)
        plant, states = free_flight(KEPLER, x0, 10.0, steps)
        cw = np.array([cw_state_transition(N_RADPS, 10.0 * k) @ x0 for k in range(steps + 1)])
        rho_max = float(np.max(np.linalg.norm(cw[:, :3], axis=1)))
        error = float(np.linalg.norm(states[-1, :3] - cw[-1, :3]))
        speed_error = float(np.linalg.norm(states[-1, 3:] - cw[-1, 3:]))
        assert error <= gain * rho_max ** 2 / A_M, (rho, error)
        assert error > 1e-3 * gain * rho_max ** 2 / A_M  # not a model that is CW itself
        assert speed_error <= 2.0 * N_RADPS * gain * rho_max ** 2 / A_M
        errors.append(error)
    assert errors[1] / errors[0] == pytest.approx(100.0, rel=0.02)


def argument_of_latitude(r_n: np.ndarray, v_n: np.ndarray) -> float:
    """rad, the angle from the ascending node to ``r`` in the orbit of ``(r, v)``."""
    h = np.cross(r_n, v_n)
    node = np.cross([0.0, 0.0, 1.0], h)
    node /= np.linalg.norm(node)
    return math.atan2(r_n @ np.cross(h / np.linalg.norm(h), node), r_n @ node)


def cross_track_drift(j2: float, true_anomaly_deg: float, z0_m: float = 100.0,
                      inclination_deg: float = 51.6) -> float:
    """m/s, the secular rate of the cos(u) part of the cross-track motion over two orbits.

    The chaser starts ``z0`` along the orbit normal at rest in LVLH, the target at argument
    of latitude u0 = true anomaly (argument of perigee 0). To first order ``z = r (di sin u -
    sin i dRAAN cos u)``; the fit ``z = alpha sin u + (beta0 + beta1 t) cos u (+ t sin u)``
    with u the target's argument of latitude gives ``beta1 = -r sin i dRAAN/dt``.
    """
    orbit = OrbitParams(altitude_m=ALTITUDE_M, j2=j2, inclination_deg=inclination_deg,
                        true_anomaly_deg=true_anomaly_deg, integration_step_s=10.0)
    plant = BasiliskPlant(orbit, 10.0, 0.02, np.array([0.0, 0.0, z0_m, 0.0, 0.0, 0.0]))
    t, z, u = [], [], []
    for _ in range(int(round(2.0 * PERIOD_S / 10.0))):
        t.append(plant.t)
        z.append(plant.x[2])
        u.append(argument_of_latitude(*plant.target_state()))
        plant.step(np.zeros(3))
    t, z, u = np.array(t), np.array(z), np.array(u)
    basis = np.column_stack([np.sin(u), np.cos(u), t * np.sin(u), t * np.cos(u)])
    coef, *_ = np.linalg.lstsq(basis, z, rcond=None)
    return float(coef[3])


def test_j2_drifts_a_cross_track_offset_by_the_differential_nodal_regression():
    """A cross-track offset at the top of the orbit (u0 = 90 deg) is an inclination offset
    ``di = z0 / a``: J2's nodal regression ``dRAAN/dt = -3/2 n J2 (R/a)^2 cos i`` then differs
    by ``3/2 n J2 (R/a)^2 sin i di``, and the cross-track motion's cos(u) part drifts at
    ``-3/2 n J2 (R/a)^2 sin^2 i z0`` (-9.7e-5 m/s for 100 m at 51.6 deg: -0.55 m per orbit;
    measured -1.01e-4, the first-order theory's osculating-versus-mean difference). The same
    offset at the node (u0 = 0: a RAAN offset, same inclination) does not drift, nor does
    any offset without J2."""
    z0, inc = 100.0, 51.6
    expected = -1.5 * N_RADPS * J2_EARTH * (R_EARTH_M / A_M) ** 2 * \
        math.sin(math.radians(inc)) ** 2 * z0
    drift = cross_track_drift(J2_EARTH, 90.0, z0, inc)
    assert drift < 0.0                                   # the sign: the chaser's node lags
    assert drift == pytest.approx(expected, rel=0.2)     # the order of magnitude (and more)
    assert abs(cross_track_drift(J2_EARTH, 0.0, z0, inc)) < 0.02 * abs(expected)
    assert abs(cross_track_drift(0.0, 90.0, z0, inc)) < 1e-4 * abs(expected)


# ---------------------------------------------------------------- frames, force, odometry

def test_the_relative_state_is_basilisk_hill_frame_and_round_trips():
    r_t, v_t = np.array([6.0e6, 2.5e6, 1.0e6]), np.array([-2.8e3, 6.5e3, 2.0e3])
    x = np.array([30.0, -120.0, 45.0, 0.02, -0.1, 0.05])
    omega = lvlh_rate(r_t, v_t, 0.0)
    r_c, v_c = chaser_inertial(lvlh_frame(r_t, v_t), omega, r_t, v_t, x)
    np.testing.assert_allclose(relative_state(lvlh_frame(r_t, v_t), omega, r_t, v_t, r_c, v_c),
                               x, atol=1e-8)
    rho, rho_dot = orbitalMotion.rv2hill(r_t, v_t, r_c, v_c)   # Keplerian: no plane rotation
    np.testing.assert_allclose(np.concatenate([rho, rho_dot]), x, atol=1e-8)
    # a normal acceleration turns the orbit plane about the radial axis
    np.testing.assert_allclose(lvlh_rate(r_t, v_t, 1e-2)[0],
                               np.linalg.norm(r_t) * 1e-2 / np.linalg.norm(np.cross(r_t, v_t)))


def test_the_odometry_velocity_is_the_rate_of_the_odometry_position_with_j2():
    """With J2 the LVLH frame also turns about the radial axis (``r a_n / h``, ~1e-6 rad/s):
    the reported velocity is the derivative of the reported position; the Keplerian Hill
    frame's velocity (rv2hill, no such turn) differs from it by ~1e-4 m/s at these offsets."""
    dt = 0.5
    orbit = OrbitParams(altitude_m=ALTITUDE_M, inclination_deg=51.6, true_anomaly_deg=40.0,
                        integration_step_s=dt)
    plant = BasiliskPlant(orbit, dt, 0.02, np.array([100.0, 200.0, 300.0, 0.0,
                                                     -2.0 * N_RADPS * 100.0, 0.0]))
    states, keplerian = [], []
    for _ in range(41):
        states.append(plant.x.copy())
        keplerian.append(orbitalMotion.rv2hill(*plant.target_state(), *plant.chaser_state())[1])
        plant.step(np.zeros(3))
    states, keplerian = np.array(states), np.array(keplerian)
    rate = (states[2:, :3] - states[:-2, :3]) / (2.0 * dt)   # central differences, m/s
    assert np.max(np.abs(rate - states[1:-1, 3:])) < 2e-6
    assert np.max(np.abs(rate - keplerian[1:-1])) > 2e-5


def test_the_command_is_a_constant_lvlh_force_held_over_each_period():
    """From rest at the target, a few periods of commands: Basilisk against CW's exact ZOH
    discretisation (the offsets stay below 1 m, so the linearisation error is ~1e-10 m). The
    mid-period attitude makes the force rotate with LVLH to (n dt)^2 / 24; a force frozen at
    the period's start would be off by n dt / 2 * a dt ~ 5e-5 m/s per period."""
    dt = 2.0
    orbit = OrbitParams(altitude_m=ALTITUDE_M, j2=0.0)
    plant = BasiliskPlant(orbit, dt, 0.02, np.zeros(6))
    cw = DiscreteModel(clohessy_wiltshire(3, N_RADPS), dt)
    x = np.zeros(6)
    commands = [[0.02, -0.01, 0.015], [-0.005, 0.02, 0.0], [0.0, 0.0, -0.02], [0.01] * 3]
    for u in commands * 3:
        applied = plant.step(np.array(u))
        np.testing.assert_array_equal(applied, u)
        x = cw.step(x, np.array(u))
        np.testing.assert_allclose(plant.x[:3], x[:3], atol=1e-8)
        np.testing.assert_allclose(plant.x[3:], x[3:], atol=1e-9)
    assert plant.t_ns == len(commands) * 3 * 2_000_000_000 and plant.steps == 12
    assert list(plant.step(np.array([1.0, -1.0, 0.001]))) == [0.02, -0.02, 0.001]  # saturated


def test_differential_drag_sends_the_more_dragged_chaser_down_and_ahead():
    """Drag on, the chaser's ballistic coefficient half the target's: the extra along-track
    deceleration ``f = rho v^2 / 2 (1/B_c - 1/B_t)`` of the chaser, in CW, puts it below and
    ahead after one orbit (``y = -f / n^2 (4 (1 - cos nT) - 3/2 (nT)^2) = 6 pi^2 f / n^2``,
    20 m here); equal coefficients leave it at the target."""
    orbit = dataclasses.replace(KEPLER, drag=True, inclination_deg=51.6)
    steps = int(round(PERIOD_S / 10.0))
    plant, states = free_flight(orbit, np.zeros(6), 10.0, steps)
    r_t, v_t = plant.target_state()
    v_air = np.linalg.norm(v_t - np.cross([0.0, 0.0, 7.2921150e-5], r_t))   # m/s, ~7.3 km/s
    f = 0.5 * orbit.density_kgpm3 * v_air ** 2 * (
        1.0 / orbit.chaser_ballistic_coefficient_kgpm2 -
        1.0 / orbit.target_ballistic_coefficient_kgpm2)
    expected_y = 6.0 * math.pi ** 2 * f / N_RADPS ** 2
    x_end, y_end = states[-1, 0], states[-1, 1]
    assert x_end < 0.0 and y_end > 0.0
    assert y_end == pytest.approx(expected_y, rel=0.25)
    same = dataclasses.replace(orbit, chaser_ballistic_coefficient_kgpm2=100.0)
    _, states_same = free_flight(same, np.zeros(6), 10.0, steps)
    assert np.max(np.abs(states_same[-1, :3])) < 1e-6 * expected_y


# ---------------------------------------------------------------- parameters and the factory

@pytest.mark.parametrize('changes, message', [
    ({'altitude_m': 0.0}, 'give exactly one of the two'),
    ({'semi_major_axis_m': 7.0e6}, 'give exactly one of the two'),
    ({'eccentricity': 1.0}, r'orbit.eccentricity: must be in \[0, 1\)'),
    ({'eccentricity': 0.2}, 'perigee .* below the Earth\'s surface'),
    ({'altitude_m': 1.6e9}, 'Hill sphere'),
    ({'inclination_deg': float('nan')}, 'orbit.inclination_deg: must be a finite number'),
    ({'integration_step_s': 0.0}, 'orbit.integration_step_s: must be > 0'),
    ({'drag': True, 'chaser_ballistic_coefficient_kgpm2': 0.0},
     'orbit.chaser_ballistic_coefficient_kgpm2: must be > 0 with orbit.drag'),
    ({'drag': True, 'scale_height_m': 100.0}, 'density_altitude_m / orbit.scale_height_m'),
])
def test_bad_orbits_are_refused_naming_the_parameter_and_rule(changes, message):
    orbit = dataclasses.replace(OrbitParams(altitude_m=ALTITUDE_M), **changes)
    with pytest.raises(ValueError, match=message):
        check_orbit(orbit)
    with pytest.raises(ConfigError, match=message):
        SimParams(dim=3, model='basilisk', orbit=orbit, initial_position=(0.0,) * 3,
                  initial_velocity=(0.0,) * 3)


def test_orbit_size_from_altitude_or_semi_major_axis():
    assert check_orbit(OrbitParams(altitude_m=ALTITUDE_M)) == A_M
    by_axis = OrbitParams(semi_major_axis_m=8.0e6, eccentricity=0.2)
    assert check_orbit(by_axis) == 8.0e6   # perigee 6400 km: just above the surface
    assert check_orbit(dataclasses.replace(by_axis, drag=True)) == 8.0e6


def test_the_orbit_belongs_to_the_basilisk_plant_only():
    with pytest.raises(ConfigError, match='orbit.altitude_m: only the basilisk plant'):
        SimParams(orbit=OrbitParams(altitude_m=ALTITUDE_M))
    with pytest.raises(ConfigError, match='mean_motion_radps: model basilisk takes its orbit'):
        SimParams(dim=3, model='basilisk', mean_motion_radps=N_RADPS,
                  orbit=OrbitParams(altitude_m=ALTITUDE_M), initial_position=(0.0,) * 3,
                  initial_velocity=(0.0,) * 3)


def test_make_plant_picks_the_plant_of_the_model():
    basilisk = SimParams(dim=3, model='basilisk', orbit=OrbitParams(altitude_m=ALTITUDE_M),
                         dt=2.0, a_max=0.02, initial_position=(0.0,) * 3,
                         initial_velocity=(0.0,) * 3)
    plant = make_plant(basilisk, 3, np.zeros(6))
    assert isinstance(plant, BasiliskPlant) and plant.dt_ns == 2_000_000_000
    assert plant.substeps == 2 and plant.t_ns == 0 and plant.steps == 0
    np.testing.assert_array_equal(plant.x, np.zeros(6))
    with pytest.raises(ConfigError, match='use a 3D world, got dim 2'):
        make_plant(basilisk, 2, np.zeros(4))
    linear = make_plant(SimParams(), 2, np.zeros(4))
    assert isinstance(linear, ChaserSimulator)
    assert linear.discrete.model.name == 'double_integrator'
