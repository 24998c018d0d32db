"""The fuel-optimal reference, the odometry filter and the minimum-fuel optimum (issue 11)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from debris_core.dynamics import DiscreteModel, double_integrator, make_model
from debris_core.generator import GeneratorConfig, generate_world
from debris_core.geometry import segment_gaps
from debris_eval.bounds import rest_to_rest_delta_v
from debris_eval.optimum import detour_guesses, minimum_fuel, OptimumConfig
from nmpc_controller.estimator import EstimatorConfig, OdometryFilter
from nmpc_controller.trajectory import (fuel_optimal_trajectory, leg_duration, Phase,
                                        solve_phases, TrajectoryConfig, TrajectoryError,
                                        TrajectoryReference)

DT = 0.1       # s
A_MAX = 0.2    # m/s^2 per axis
FULL = TrajectoryConfig(accel_fraction=1.0, keepout_margin_m=0.1, scp_iterations=10)
NONE = np.zeros((0, 2)), np.zeros(0)


@pytest.mark.parametrize('distance_m, duration_s', [(4.0, 25.0), (2.0, 9.0), (6.0, 40.0)])
def test_a_straight_free_leg_costs_the_bang_coast_bang_delta_v(distance_m, duration_s):
    """Along an axis the per-axis box is the bound: a T - sqrt(a^2 T^2 - 4 a d)."""
    goal = np.array([distance_m, 0.0])
    traj = fuel_optimal_trajectory(np.zeros(4), goal, np.vstack([np.zeros(2), goal]), *NONE,
                                   double_integrator(2), DT, duration_s, A_MAX, FULL)
    closed_form = rest_to_rest_delta_v(distance_m, duration_s, A_MAX)
    # the sampled problem pulses at most once per period: its optimum is at most one
    # period's worth of thrust away from the continuous one, never below it
    assert closed_form - 1e-6 <= traj.fuel_mps <= closed_form * (1.0 + 2.0 * DT / duration_s)
    assert traj.x[-1] == pytest.approx(np.concatenate([goal, np.zeros(2)]), abs=1e-6)
    assert np.all(np.abs(traj.u) <= A_MAX + 1e-12)


def test_the_optimum_of_one_free_leg_is_the_bang_coast_bang_delta_v():
    tour = np.array([[0.0, 0.0], [5.0, 0.0]])
    guess = [[np.vstack(tour)]]
    opt = minimum_fuel(tour, *NONE, A_MAX, 30.0, guess, [30.0])
    closed_form = rest_to_rest_delta_v(5.0, 30.0, A_MAX)
    assert closed_form - 1e-6 <= opt.delta_v_mps <= closed_form * (1.0 + 2.0 * DT / 30.0)
    assert opt.local and opt.solved == 1 and sum(opt.leg_times_s) == pytest.approx(30.0)


def test_capture_balls_let_the_legs_end_moving_and_save_fuel():
    tour = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 0.0]])
    guess = [[tour[i:i + 2] for i in range(3)]]
    rest = minimum_fuel(tour, *NONE, A_MAX, 45.0, guess, [15.0] * 3)
    ball = minimum_fuel(tour, *NONE, A_MAX, 45.0, guess, [15.0] * 3,
                        OptimumConfig(variant='capture'))
    assert ball.delta_v_mps < rest.delta_v_mps
    ends = [p[-1] for p in ball.positions]
    for end, target in zip(ends[:-1], tour[1:-1]):
        assert np.linalg.norm(end - target) <= 0.1 + 1e-6
    assert np.linalg.norm(ends[-1] - tour[-1]) <= 1e-6   # the dock: at rest on it


@pytest.mark.parametrize('index', range(6))
def test_trajectories_on_random_worlds_keep_the_margin(index):
    world = generate_world(11, index, GeneratorConfig(n_targets=3, n_obstacles=6))
    from apf_planner.apf import ApfConfig
    from apf_planner.leg_planner import ApfLegPlanner
    planner = ApfLegPlanner(ApfConfig())
    c, r = world.obstacle_centers, world.obstacle_radii
    points = np.vstack([world.dock, world.targets])
    for a, b in zip(points[:-1], points[1:]):
        plan = planner(a, b, c, r)
        assert plan.path is not None, plan.reason
        duration = leg_duration(float(np.sum(np.linalg.norm(np.diff(plan.path, axis=0),
                                                            axis=1))), 0.4, 0.08)
        traj = fuel_optimal_trajectory(np.concatenate([a, np.zeros(2)]), b, plan.path, c, r,
                                       double_integrator(2), DT, duration, A_MAX,
                                       TrajectoryConfig())
        pos = traj.x[:, :2]
        assert traj.clearance_m >= 0.1 - 1e-6                     # every sample
        gaps = segment_gaps(pos[:-1], pos[1:], c, r)               # and between them
        assert float(np.min(gaps)) >= 0.1 - 1e-3
        assert np.all(np.abs(traj.u) <= 0.8 * A_MAX + 1e-12)      # the reference's share


def test_a_path_through_a_sphere_is_no_seed():
    c, r = np.array([[1.0, 0.0]]), np.array([0.5])
    with pytest.raises(TrajectoryError):
        fuel_optimal_trajectory(np.zeros(4), np.array([2.0, 0.0]),
                                np.array([[0.0, 0.0], [2.0, 0.0]]), c, r,
                                double_integrator(2), DT, 20.0, A_MAX, FULL)


def test_feed_forward_alone_flies_the_trajectory_on_the_model():
    model = make_model('clohessy_wiltshire', 3, 1.1e-3)
    goal = np.array([30.0, 40.0, 5.0])
    traj = fuel_optimal_trajectory(np.zeros(6), goal, np.vstack([np.zeros(3), goal]),
                                   np.zeros((0, 3)), np.zeros(0), model, 2.0, 400.0, 0.02,
                                   TrajectoryConfig(accel_fraction=1.0))
    ref = TrajectoryReference(traj, start_ns=7_000_000_000)
    plant = DiscreteModel(model, 2.0)
    x = np.zeros(6)
    for k in range(len(traj.u)):
        stamp = 7_000_000_000 + k * 2_000_000_000
        pos, vel, u_ref = ref.horizon(stamp, 3, 2.0)
        np.testing.assert_allclose(pos[0], traj.x[k + 1, :3], atol=1e-9)
        x = plant.step(x, u_ref[0])
    np.testing.assert_allclose(x, np.concatenate([goal, np.zeros(3)]), atol=1e-6)


def test_detour_guesses_pass_a_blocking_sphere_on_both_sides():
    tour = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 0.0]])
    c, r = np.array([[2.0, 0.0]]), np.array([0.5])
    guesses = detour_guesses(tour, c, r, 0.1)
    sides = sorted(float(np.sign(g[0][1, 1])) for g in guesses if len(g[0]) == 3)
    assert -1.0 in sides and 1.0 in sides


def test_two_phases_meet_where_the_first_ends():
    phases = [Phase(steps=100, dt=DT, goal=np.array([2.0, 0.0]), capture_radius_m=0.1,
                    capture_speed_mps=0.05),
              Phase(steps=100, dt=DT, goal=np.array([2.0, 2.0]))]
    seeds = [np.array([[0.0, 0.0], [2.0, 0.0]]), np.array([[2.0, 0.0], [2.0, 2.0]])]
    first, second = solve_phases(np.zeros(4), phases, seeds, *NONE, double_integrator(2),
                                 A_MAX, 0.1, 2.0, 5)
    np.testing.assert_array_equal(first.x[-1], second.x[0])
    assert np.linalg.norm(first.x[-1, :2] - [2.0, 0.0]) <= 0.1 + 1e-6
    assert np.linalg.norm(first.x[-1, 2:]) <= 0.05 + 1e-6


def test_the_odometry_filter_is_exact_without_noise_and_halves_it_with():
    model = double_integrator(2)
    plant = DiscreteModel(model, DT)
    rng = np.random.default_rng(5)
    cfg = EstimatorConfig(position_sigma_m=0.005, velocity_sigma_mps=0.001)
    exact, noisy = OdometryFilter(model, cfg), OdometryFilter(model, cfg)
    x = np.zeros(4)
    u = np.array([0.01, -0.02])
    errors, raw = [], []
    for k in range(600):
        stamp = k * 100_000_000
        np.testing.assert_allclose(exact.update(stamp, x, u), x, atol=1e-12)
        z = x + np.concatenate([rng.normal(0.0, 0.005, 2), rng.normal(0.0, 0.001, 2)])
        est = noisy.update(stamp, z, u)
        if k > 100:
            errors.append(est - x)
            raw.append(z - x)
        x = plant.step(x, u)
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    rms_raw = np.sqrt(np.mean(np.square(raw), axis=0))
    assert np.all(rms < 0.5 * rms_raw)


def test_bad_trajectory_and_filter_settings_are_config_errors():
    from debris_core.config import ConfigError
    with pytest.raises(ConfigError, match='accel_fraction'):
        TrajectoryConfig(accel_fraction=1.5)
    with pytest.raises(ConfigError, match='position_sigma_m'):
        EstimatorConfig(position_sigma_m=0.0)
    assert math.isfinite(leg_duration(3.0, 0.4, 0.08))
