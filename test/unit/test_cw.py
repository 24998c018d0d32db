"""Clohessy-Wiltshire dynamics: exact discretization, the closed-form solution, the known
free motions, the mean motion's validation, and its use by the simulator and the NMPC."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from debris_core.dynamics import (check_mean_motion, clohessy_wiltshire, cw_state_transition,
                                  DiscreteModel, double_integrator, make_model,
                                  MEAN_MOTION_MAX_RADPS, MEAN_MOTION_MIN_RADPS,
                                  mean_motion_from_altitude, MU_EARTH_M3PS2, R_EARTH_M)
from nmpc_controller.ocp import NmpcConfig
from nmpc_controller.solver import NmpcSolver

N_LEO = mean_motion_from_altitude(450e3)  # rad/s
PERIOD_S = 2.0 * math.pi / N_LEO
REL_TOL = 1e-9  # relative agreement required over one orbit


def cw_rhs(n, dim, u):
    """The CW equations written out (not through debris_core), for solve_ivp."""
    def rhs(_t, x):
        p, v = x[:dim], x[dim:]
        a = np.array(u, dtype=float)
        a[0] += 3.0 * n * n * p[0] + 2.0 * n * v[1]
        a[1] += -2.0 * n * v[0]
        if dim == 3:
            a[2] += -n * n * p[2]
        return np.concatenate([v, a])
    return rhs


def integrate(n, dim, x0, u, t):
    sol = solve_ivp(cw_rhs(n, dim, u), (0.0, t), x0, method='DOP853', rtol=1e-13,
                    atol=1e-13 * max(1.0, float(np.abs(x0).max())))
    assert sol.success
    return sol.y[:, -1]


def rel_err(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_leo_mean_motion_and_constants():
    # 450 km: a = 6828.137 km, n = sqrt(mu / a^3), period 93.59 min
    assert N_LEO == pytest.approx(math.sqrt(MU_EARTH_M3PS2 / (R_EARTH_M + 450e3) ** 3),
                                  rel=1e-15)
    assert PERIOD_S / 60.0 == pytest.approx(93.586, abs=1e-3)
    # geostationary altitude 35786 km gives Earth's sidereal rotation rate, 7.2921e-5 rad/s
    assert mean_motion_from_altitude(35786e3) == pytest.approx(7.2921e-5, rel=1e-4)


@pytest.mark.parametrize('dim', [2, 3])
@pytest.mark.parametrize('t', [1.0, 60.0, 0.5 * PERIOD_S, PERIOD_S])
def test_matrix_exponential_equals_the_closed_form_stm(dim, t):
    a_d, b_d = clohessy_wiltshire(dim, N_LEO).discretize(t)
    phi = cw_state_transition(N_LEO, t, dim)
    assert np.abs(a_d - phi).max() <= REL_TOL * np.abs(phi).max()
    # the ZOH input matrix: column i is the state reached from rest under u = e_i
    b_num = np.column_stack([integrate(N_LEO, dim, np.zeros(2 * dim), np.eye(dim)[i], t)
                             for i in range(dim)])
    assert np.abs(b_d - b_num).max() <= REL_TOL * np.abs(b_num).max()


@pytest.mark.parametrize('dim', [2, 3])
def test_discrete_model_matches_numerical_integration_over_one_orbit(dim):
    # 100 steps of PERIOD / 100 under random held inputs: the discrete model (exact ZOH)
    # against a piecewise numerical integration of the CW equations, at every step
    rng = np.random.default_rng(7 + dim)
    steps = 100
    dt = PERIOD_S / steps
    model = DiscreteModel(make_model('clohessy_wiltshire', dim, N_LEO), dt)
    x0 = np.concatenate([rng.uniform(-200.0, 200.0, dim), rng.uniform(-0.2, 0.2, dim)])
    x_disc, x_int = x0.copy(), x0.copy()
    worst = 0.0
    for _ in range(steps):
        u = rng.uniform(-0.01, 0.01, dim)  # m/s^2
        x_disc = model.step(x_disc, u)
        x_int = integrate(N_LEO, dim, x_int, u, dt)
        worst = max(worst, rel_err(x_disc, x_int))
    assert worst <= REL_TOL
    # free motion over exactly one orbit: the closed form, the discrete model in one step
    free = DiscreteModel(make_model('clohessy_wiltshire', dim, N_LEO), PERIOD_S)
    x_ref = integrate(N_LEO, dim, x0, np.zeros(dim), PERIOD_S)
    assert rel_err(free.step(x0, np.zeros(dim)), x_ref) <= REL_TOL
    assert rel_err(cw_state_transition(N_LEO, PERIOD_S, dim) @ x0, x_ref) <= REL_TOL


def test_in_plane_model_is_the_x_y_block_of_the_3d_model():
    a3, b3 = clohessy_wiltshire(3, N_LEO).discretize(10.0)
    a2, b2 = clohessy_wiltshire(2, N_LEO).discretize(10.0)
    plane = [0, 1, 3, 4]
    np.testing.assert_allclose(a3[np.ix_(plane, plane)], a2, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(b3[np.ix_(plane, [0, 1])], b2, rtol=1e-14, atol=1e-15)
    # cross-track decouples from the plane
    assert np.all(a3[np.ix_(plane, [2, 5])] == 0.0) and np.all(a3[np.ix_([2, 5], plane)] == 0.0)


@pytest.mark.parametrize('x0', [50.0, -120.0])
def test_radial_offset_with_matched_along_track_speed_drifts_at_constant_radius(x0):
    # x(0) = x0, y_dot(0) = -1.5 n x0: x stays x0, y drifts at -1.5 n x0 m/s
    dt, steps = 10.0, int(PERIOD_S / 10.0) + 1
    model = DiscreteModel(make_model('clohessy_wiltshire', 3, N_LEO), dt)
    drift = -1.5 * N_LEO * x0  # m/s
    x = np.array([x0, 0.0, 0.0, 0.0, drift, 0.0])
    for k in range(1, steps + 1):
        x = model.step(x, np.zeros(3))
        t = k * dt
        assert x[0] == pytest.approx(x0, rel=1e-9)
        assert x[1] == pytest.approx(drift * t, rel=1e-9)
        assert abs(x[3]) <= 1e-12 and x[4] == pytest.approx(drift, rel=1e-9)


def test_free_motion_periodic_orbit_and_cross_track_oscillation():
    # y_dot(0) = -2 n x0 (no drift): a closed 2:1 ellipse, back at the start after an orbit
    x0 = np.array([30.0, 0.0, 20.0, 0.0, -2.0 * N_LEO * 30.0, 0.0])
    x1 = DiscreteModel(make_model('clohessy_wiltshire', 3, N_LEO), PERIOD_S).step(
        x0, np.zeros(3))
    np.testing.assert_allclose(x1, x0, rtol=0, atol=1e-9 * np.abs(x0).max())
    # x = x0 cos(nt), y = -2 x0 sin(nt): along-track semi-axis twice the radial one
    quarter = cw_state_transition(N_LEO, 0.25 * PERIOD_S) @ x0
    assert abs(quarter[0]) <= 1e-12 and quarter[1] == pytest.approx(-60.0, rel=1e-12)
    half = cw_state_transition(N_LEO, 0.5 * PERIOD_S) @ x0
    assert half[0] == pytest.approx(-30.0, rel=1e-12) and abs(half[1]) <= 1e-12
    assert half[2] == pytest.approx(-20.0, rel=1e-12)   # cross-track: harmonic at n


def test_double_integrator_error_grows_as_the_issue_states():
    # starting at 0.5 m/s along-track: off by ~0.2 m after 20 s, ~6 m after 100 s and over
    # 50 m after 300 s (400-500 km altitude)
    x0 = np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.0])
    for altitude in (400e3, 500e3):
        n = mean_motion_from_altitude(altitude)
        errors = {t: float(np.linalg.norm((cw_state_transition(n, t)
                                           - double_integrator(3).discretize(t)[0]) @ x0))
                  for t in (20.0, 100.0, 300.0)}
        assert 0.15 <= errors[20.0] <= 0.3
        assert 4.5 <= errors[100.0] <= 7.5
        assert errors[300.0] > 50.0


@pytest.mark.parametrize('value, match', [
    (0.0, '> 0'), (-1e-3, '> 0'), (float('nan'), '> 0'), (float('inf'), '> 0'),
    ('1e-3', 'number'), (True, 'number'), (None, 'number'),
    (0.064, 'outside the range'),   # deg/s instead of rad/s
    (15.5, 'outside the range'),    # revolutions per day
    (5400.0, 'outside the range'),  # a period in s
    (1e-8, 'outside the range'),
])
def test_bad_mean_motion_rejected(value, match):
    with pytest.raises(ValueError, match=match):
        check_mean_motion(value)
    with pytest.raises(ValueError, match='mean_motion'):
        clohessy_wiltshire(3, value)


def test_mean_motion_range_and_altitude_validation():
    assert check_mean_motion(MEAN_MOTION_MIN_RADPS) == MEAN_MOTION_MIN_RADPS
    assert check_mean_motion(MEAN_MOTION_MAX_RADPS) == MEAN_MOTION_MAX_RADPS
    assert MEAN_MOTION_MIN_RADPS < 7.3e-5 < N_LEO < MEAN_MOTION_MAX_RADPS  # GEO and LEO fit
    for altitude, match in ((0.0, '> 0'), (-5.0, '> 0'), (float('nan'), '> 0'),
                            ('450 km', 'number'), (1e12, 'Hill sphere')):
        with pytest.raises(ValueError, match=match):
            mean_motion_from_altitude(altitude)


def test_make_model_requires_the_mean_motion_exactly_where_it_is_used():
    for missing in (None, 0, 0.0):
        with pytest.raises(ValueError, match='requires a mean motion'):
            make_model('clohessy_wiltshire', 3, missing)
    with pytest.raises(ValueError, match='does not use a mean motion'):
        make_model('double_integrator', 2, N_LEO)
    assert make_model('double_integrator', 2, 0.0).mean_motion == 0.0
    model = make_model('clohessy_wiltshire', 2, N_LEO)
    assert model.name == 'clohessy_wiltshire' and model.mean_motion == N_LEO
    with pytest.raises(ValueError, match='dim'):
        make_model('clohessy_wiltshire', 4, N_LEO)


def test_nmpc_config_and_solver_use_the_cw_model():
    with pytest.raises(ValueError, match='mean_motion'):
        NmpcConfig(mean_motion=-1e-3)
    with pytest.raises(ValueError, match='mean_motion'):
        NmpcSolver(NmpcConfig(model='clohessy_wiltshire'), 3)
    with pytest.raises(ValueError, match='mean_motion'):
        NmpcSolver(NmpcConfig(mean_motion=N_LEO), 3)  # double integrator with an n
    solver = NmpcSolver(NmpcConfig(model='clohessy_wiltshire', mean_motion=N_LEO, dt=2.0), 3)
    a_d, b_d = clohessy_wiltshire(3, N_LEO).discretize(2.0)
    np.testing.assert_array_equal(solver.a_d, a_d)
    np.testing.assert_array_equal(solver.b_d, b_d)


def test_cw_prediction_model_holds_a_station_the_double_integrator_misses():
    # station 200 m above the reference orbit: the plant needs a steady -3 n^2 x radial thrust
    station = np.array([200.0, -50.0, 30.0])
    horizon, dt = 20, 2.0
    plant = DiscreteModel(make_model('clohessy_wiltshire', 3, N_LEO), dt)
    offsets = {}
    for model, n in (('clohessy_wiltshire', N_LEO), ('double_integrator', 0.0)):
        solver = NmpcSolver(NmpcConfig(model=model, mean_motion=n, dt=dt, a_max=0.02), 3)
        x, u = np.concatenate([station, np.zeros(3)]), np.zeros(3)
        for _ in range(300):
            result = solver.solve(x, u, np.tile(station, (horizon, 1)), np.zeros((horizon, 3)),
                                  np.zeros((0, 3)), np.zeros(0))
            assert result.success
            u = result.u
            x = plant.step(x, u)
        assert np.linalg.norm(x[3:]) < 1e-9  # settled
        assert u[0] == pytest.approx(-3.0 * N_LEO ** 2 * x[0], rel=1e-6)
        offsets[model] = float(np.linalg.norm(x[:3] - station))
    # measured: 1.2e-9 m with the CW model, 6.6 mm with the double integrator (default weights)
    assert offsets['clohessy_wiltshire'] < 1e-6  # m
    assert offsets['double_integrator'] > 1e-3   # m, the price of the model mismatch
