"""Tests of the APF planning core (apf_planner.apf): potentials, the paper's planner, plan_leg."""
from __future__ import annotations

import time

import numpy as np
import pytest

from apf_planner import apf
from apf_planner.apf import (
    ApfConfig, attractive_gradient, attractive_potential, path_clearance, path_is_clear,
    plan_leg, plan_legs, plan_paper, repulsive_gradient, repulsive_potential, thin_path,
    total_gradient, total_potential)
from debris_bringup.config_files import config_file
from debris_core.world import load_world

WORLD = config_file('default_world.yaml')
MISSION_ORDER = ('dock', 'T1', 'T6', 'T2', 'T3', 'T4', 'T5', 'dock')
FD_STEP = 1e-6  # m, central-difference step
FD_RTOL = 1e-5  # relative tolerance of the finite-difference gradient checks
MARGIN = ApfConfig().safety_margin


def _central_difference(fun, x: np.ndarray) -> np.ndarray:
    grad = np.zeros_like(x)
    for k in range(x.shape[0]):
        e = np.zeros_like(x)
        e[k] = FD_STEP
        grad[k] = (fun(x + e) - fun(x - e)) / (2.0 * FD_STEP)
    return grad


def _random_field(rng: np.random.Generator, dim: int):
    """Spheres plus a point 0.05-1.5 m from the nearest surface (inside the influence mostly)."""
    n = int(rng.integers(1, 5))
    centers = rng.uniform(-2.0, 2.0, (n, dim))
    radii = rng.uniform(0.2, 0.8, n)
    while True:
        x = rng.uniform(-3.0, 3.0, dim)
        gaps = np.linalg.norm(centers - x, axis=1) - radii
        if 0.05 < gaps.min() < 1.5:
            return x, rng.uniform(-3.0, 3.0, dim), centers, radii


def _assert_close(analytic: np.ndarray, numeric: np.ndarray) -> None:
    scale = max(1.0, float(np.max(np.abs(numeric))))
    np.testing.assert_allclose(analytic, numeric, rtol=0.0, atol=FD_RTOL * scale)


def _disjoint_world(rng: np.random.Generator, dim: int, n: int, margin: float):
    """Spheres whose inflated balls are pairwise disjoint, so start and goal are connected."""
    centers, radii = [], []
    while len(centers) < n:
        c, r = rng.uniform(0.0, 10.0, dim), rng.uniform(0.3, 1.0)
        if all(np.linalg.norm(c - c2) > r + r2 + 2 * margin + 0.05
               for c2, r2 in zip(centers, radii)):
            centers.append(c)
            radii.append(r)
    centers, radii = np.array(centers), np.array(radii)

    def free_point() -> np.ndarray:
        while True:
            p = rng.uniform(0.0, 10.0, dim)
            if np.min(np.linalg.norm(centers - p, axis=1) - radii) > margin + 0.02:
                return p
    return centers, radii, free_point(), free_point()


def _assert_valid_leg(res, start, goal, centers, radii, cfg: ApfConfig) -> None:
    assert res.reached, res.reason
    assert res.reason == ''
    assert np.array_equal(res.path[0], start)
    assert np.array_equal(res.path[-1], goal)
    assert path_is_clear(res.path, centers, radii, cfg.safety_margin)
    assert res.min_clearance_m >= cfg.safety_margin
    steps = np.linalg.norm(np.diff(res.path, axis=0), axis=1)
    assert np.all(steps[:-1] >= cfg.thin_distance)  # thinned (the last step may be shorter)


# ---------------------------------------------------------------- potentials

@pytest.mark.parametrize('dim', [2, 3])
def test_gradients_match_central_differences(dim):
    rng = np.random.default_rng(7 + dim)
    paper = ApfConfig(goal_scaled_repulsion=False, repulsion_gain=0.7)
    saturated = ApfConfig(repulsion_gain=1.3)
    plain = ApfConfig(goal_scaling_length=None, goal_scaling_exponent=2.5)
    for _ in range(40):
        x, goal, c, r = _random_field(rng, dim)
        _assert_close(attractive_gradient(x, goal),
                      _central_difference(lambda p: attractive_potential(p, goal), x))
        _assert_close(repulsive_gradient(x, c, r, 1.0),
                      _central_difference(lambda p: repulsive_potential(p, c, r, 1.0), x))
        for length in (None, 0.8):
            _assert_close(
                repulsive_gradient(x, c, r, 1.0, goal, 2.0, length),
                _central_difference(
                    lambda p: repulsive_potential(p, c, r, 1.0, goal, 2.0, length), x))
        for cfg in (paper, saturated, plain):
            _assert_close(total_gradient(x, goal, c, r, cfg),
                          _central_difference(lambda p: total_potential(p, goal, c, r, cfg), x))


def test_paper_potentials_values():
    c, r = np.array([[0.0, 0.0]]), np.array([0.5])
    x = np.array([0.75, 0.0])  # d = 0.25 m from the surface
    assert attractive_potential(x, np.array([3.75, 4.0])) == pytest.approx(25.0)
    assert repulsive_potential(x, c, r, 1.0) == pytest.approx(0.5 * (4.0 - 1.0) ** 2)
    # eq. 4: -(1/d - 1/d0) / d^2 * unit vector
    np.testing.assert_allclose(repulsive_gradient(x, c, r, 1.0), [-(4.0 - 1.0) / 0.0625, 0.0])
    assert repulsive_potential(np.array([2.0, 0.0]), c, r, 1.0) == 0.0  # case B
    assert repulsive_potential(np.array([0.2, 0.0]), c, r, 1.0) == np.inf  # case C
    with pytest.raises(ValueError, match='inside or on obstacle'):
        repulsive_gradient(np.array([0.2, 0.0]), c, r, 1.0)
    goal = np.array([1.0, 0.0])
    cfg = ApfConfig()
    assert total_potential(goal, goal, c, r, cfg) == 0.0  # goal scaling: zero at the goal
    assert total_potential(goal, goal, c, r, ApfConfig(goal_scaled_repulsion=False)) > 0.0


def test_batch_evaluation_matches_points():
    rng = np.random.default_rng(3)
    c, r = np.array([[0.0, 0.0], [2.0, 1.0]]), np.array([0.5, 0.4])
    xs = rng.uniform(-1.0, 3.0, (50, 2))
    goal = np.array([3.0, 3.0])
    cfg = ApfConfig()
    batch = total_potential(xs, goal, c, r, cfg)
    single = [total_potential(x, goal, c, r, cfg) for x in xs]
    np.testing.assert_array_equal(batch, single)
    outside = xs[np.isfinite(batch)]
    np.testing.assert_allclose(total_gradient(outside, goal, c, r, cfg),
                               [total_gradient(x, goal, c, r, cfg) for x in outside])


# ---------------------------------------------------------------- the paper's planner vs plan_leg

@pytest.mark.parametrize('dim', [2, 3])
def test_head_on_trap_paper_stuck_plan_leg_escapes(dim):
    start, goal = np.zeros(dim), np.zeros(dim)
    goal[0] = 5.0
    centers = np.zeros((1, dim))
    centers[0, 0] = 2.5
    radii = np.array([0.5])
    paper = plan_paper(start, goal, centers, radii)
    assert not paper.reached
    assert 'local minimum' in paper.reason
    assert np.linalg.norm(paper.path[-1] - goal) > 3.0  # stuck in front of the sphere
    assert paper.min_clearance_m > 0.0
    cfg = ApfConfig()
    leg = plan_leg(start, goal, centers, radii, cfg)
    _assert_valid_leg(leg, start, goal, centers, radii, cfg)
    assert leg.used_escape
    assert 'local minimum' in leg.direct_failure
    # Shortest way around the inflated sphere (radius R): two tangents and the arc between.
    big_r, half = radii[0] + cfg.safety_margin, 2.5
    shortest = 2.0 * np.sqrt(half ** 2 - big_r ** 2) + big_r * (
        np.pi - 2.0 * np.arccos(big_r / half))
    length = np.sum(np.linalg.norm(np.diff(leg.path, axis=0), axis=1))
    assert shortest < length < 1.15 * shortest  # subgoal hand-over: no detour via ring nodes
    no_escape = plan_leg(start, goal, centers, radii, ApfConfig(escape='none'))
    assert not no_escape.reached
    assert 'local minimum' in no_escape.reason
    assert no_escape.path.shape == (1, dim)  # no garbage path


def test_goal_next_to_obstacle_paper_fails_plan_leg_reaches():
    centers, radii = np.array([[0.0, 0.0]]), np.array([0.5])
    start, goal = np.array([3.0, 0.4]), np.array([0.8, 0.0])  # goal 0.3 m from the surface
    cfg = ApfConfig()
    paper = plan_paper(start, goal, centers, radii, cfg)
    assert not paper.reached
    assert np.linalg.norm(paper.path[-1] - goal) > 10 * cfg.goal_tolerance
    assert 'local minimum' in paper.reason
    leg = plan_leg(start, goal, centers, radii, cfg)
    _assert_valid_leg(leg, start, goal, centers, radii, cfg)
    assert not leg.used_escape  # goal scaling alone makes the goal the minimum
    unscaled = plan_leg(start, goal, centers, radii,
                        ApfConfig(goal_scaled_repulsion=False, escape='none'))
    assert not unscaled.reached


def test_paper_raw_step_jumps_into_sphere_clip_prevents_it():
    # 60 m from the goal the first raw step is 0.02 * 60 = 1.2 m: it lands in the sphere.
    start, goal = np.array([-50.0, 0.0]), np.array([10.0, 0.0])
    centers, radii = np.array([[-48.8, 0.0]]), np.array([0.3])
    raw = plan_paper(start, goal, centers, radii)
    assert not raw.reached
    assert 'enters obstacle' in raw.reason
    assert raw.min_clearance_m < 0.0
    clipped = plan_paper(start, goal, centers, radii, ApfConfig(paper_clip_step=True))
    assert clipped.min_clearance_m > 0.0
    steps = np.linalg.norm(np.diff(clipped.path, axis=0), axis=1)
    assert np.all(steps <= ApfConfig().max_step_length + 1e-12)
    cfg = ApfConfig()
    leg = plan_leg(start, goal, centers, radii, cfg)
    _assert_valid_leg(leg, start, goal, centers, radii, cfg)


@pytest.mark.parametrize('dim', [2, 3])
def test_random_disjoint_worlds_always_reached_and_clear(dim):
    rng = np.random.default_rng(100 + dim)
    cfg = ApfConfig()
    escapes = 0
    for _ in range(30):
        centers, radii, start, goal = _disjoint_world(rng, dim, int(rng.integers(3, 10)),
                                                      cfg.safety_margin)
        res = plan_leg(start, goal, centers, radii, cfg)
        _assert_valid_leg(res, start, goal, centers, radii, cfg)
        escapes += res.used_escape
        paper = plan_paper(start, goal, centers, radii, cfg)
        assert paper.reached == (paper.reason == '')
        if paper.reached:
            assert np.array_equal(paper.path[-1], goal)
    assert escapes < 30  # the escape is a fallback, not the normal path


@pytest.mark.parametrize('dim', [2, 3])
def test_random_overlapping_worlds_never_return_a_colliding_path(dim):
    rng = np.random.default_rng(200 + dim)
    cfg = ApfConfig()
    reached = 0
    for _ in range(15):
        n = int(rng.integers(4, 14))
        centers = rng.uniform(0.0, 10.0, (n, dim))
        radii = rng.uniform(0.3, 1.2, n)
        free = [p for p in rng.uniform(0.0, 10.0, (200, dim))
                if np.min(np.linalg.norm(centers - p, axis=1) - radii) > MARGIN + 0.02]
        start, goal = free[0], free[1]
        res = plan_leg(start, goal, centers, radii, cfg)
        if res.reached:
            reached += 1
            _assert_valid_leg(res, start, goal, centers, radii, cfg)
        else:
            assert res.reason
            assert res.path.shape == (1, dim)
    assert reached >= 10


@pytest.mark.parametrize('enclosed', ['goal', 'start'])
def test_enclosed_point_is_reported_unreachable(enclosed):
    ang = np.linspace(0.0, 2.0 * np.pi, 12, endpoint=False)
    centers = np.column_stack([2.0 * np.cos(ang), 2.0 * np.sin(ang)])
    radii = np.full(12, 0.6)  # neighbours 1.04 m apart: the ring overlaps
    inside, outside = np.array([0.1, -0.2]), np.array([5.0, 0.3])
    start, goal = (outside, inside) if enclosed == 'goal' else (inside, outside)
    res = plan_leg(start, goal, centers, radii)
    assert not res.reached
    assert res.reason.startswith('goal unreachable')
    assert res.path.shape == (1, 2)
    assert np.array_equal(res.path[0], start)


def test_start_inside_margin_is_reported_goal_inside_raises():
    centers, radii = np.array([[0.0, 0.0]]), np.array([1.0])
    res = plan_leg(np.array([1.05, 0.0]), np.array([4.0, 0.0]), centers, radii)
    assert not res.reached
    assert res.reason.startswith('start') and 'safety margin' in res.reason
    assert res.path.shape == (1, 2)
    res = plan_paper(np.array([0.5, 0.0]), np.array([4.0, 0.0]), centers, radii)
    assert not res.reached and 'inside or on obstacle' in res.reason
    with pytest.raises(ValueError, match='goal .* safety margin'):
        plan_leg(np.array([4.0, 0.0]), np.array([1.05, 0.0]), centers, radii)
    with pytest.raises(ValueError, match='goal .* inside or on obstacle'):
        plan_paper(np.array([4.0, 0.0]), np.array([0.5, 0.0]), centers, radii)


def test_start_at_goal_and_no_obstacles():
    goal = np.array([1.0, 2.0])
    res = plan_leg(goal, goal, np.zeros((0, 2)), np.zeros(0))
    assert res.reached and res.path.shape == (1, 2) and res.min_clearance_m == np.inf
    res = plan_leg(np.zeros(3), np.array([3.0, 0.0, 4.0]), [], [])
    assert res.reached and not res.used_escape
    np.testing.assert_array_equal(res.path[-1], [3.0, 0.0, 4.0])


def test_default_world_every_leg_planned():
    world = load_world(WORLD)
    named = dict(zip(world.target_names, world.targets))
    named['dock'] = world.dock
    points = np.array([named[n] for n in MISSION_ORDER])
    cfg = ApfConfig()
    c, r = world.obstacle_centers, world.obstacle_radii
    paper_stuck = []
    for i, (a, b) in enumerate(zip(points[:-1], points[1:])):
        t0 = time.perf_counter()
        leg = plan_leg(a, b, c, r, cfg)
        elapsed_ms = 1e3 * (time.perf_counter() - t0)  # measured, not asserted
        _assert_valid_leg(leg, a, b, c, r, cfg)
        paper = plan_paper(a, b, c, r, cfg)
        if not paper.reached:
            paper_stuck.append(f'{MISSION_ORDER[i]}->{MISSION_ORDER[i + 1]}')
        print(f'{MISSION_ORDER[i]}->{MISSION_ORDER[i + 1]}: plan_leg {elapsed_ms:.1f} ms, '
              f'{len(leg.path)} points, escape {leg.used_escape}, clearance '
              f'{leg.min_clearance_m:.3f} m; paper: {paper.reason or "reached"}')
    print(f'paper APF fails on {len(paper_stuck)} of {len(points) - 1} legs: {paper_stuck}')
    # The world puts O5 next to T4: the paper's field has its minimum displaced off T4.
    assert 'T3->T4' in paper_stuck
    results = plan_legs(points, c, r, cfg)
    assert all(res.reached for res in results)


# ---------------------------------------------------------------- path checks and validation

def test_path_is_clear_is_an_exact_segment_test():
    centers, radii = np.array([[0.0, 0.0, 0.0]]), np.array([1.0])
    through = np.array([[-3.0, 0.5, 0.0], [3.0, 0.5, 0.0]])  # both ends far outside
    assert not path_is_clear(through, centers, radii)
    assert path_clearance(through, centers, radii) == pytest.approx(0.5 - 1.0)
    passing = np.array([[-3.0, 1.2, 0.0], [3.0, 1.2, 0.0]])
    assert path_is_clear(passing, centers, radii, 0.2 - 1e-9)
    assert not path_is_clear(passing, centers, radii, 0.25)
    short = np.array([[-3.0, 0.0, 0.0], [-2.0, 0.0, 0.0]])  # the segment ends before the sphere
    assert path_clearance(short, centers, radii) == pytest.approx(1.0)
    assert path_is_clear(np.array([[0.0, 1.5, 0.0]]), centers, radii, 0.5)


def test_thin_path_keeps_both_ends():
    path = np.array([[0.0, 0.0], [0.0004, 0.0], [0.002, 0.0], [0.0025, 0.0], [0.003, 0.0]])
    thinned = thin_path(path, 1e-3)
    np.testing.assert_array_equal(thinned, [[0.0, 0.0], [0.002, 0.0], [0.003, 0.0]])
    path[-1, 0] = 0.0028  # the last kept interior point is now within 1 mm of the end
    np.testing.assert_array_equal(thin_path(path, 1e-3), [[0.0, 0.0], [0.0028, 0.0]])
    np.testing.assert_array_equal(thin_path(path[:2], 1e-3), path[:2])


def test_safe_steps_never_jump_into_a_sphere():
    # Without the free-ball step limit the first 1.2 m step would land inside the sphere.
    start, goal = np.array([-50.0, 0.0]), np.array([10.0, 0.0])
    centers, radii = np.array([[-48.8, 0.3]]), np.array([0.3])
    cfg = ApfConfig(max_step_length=5.0, escape='none')
    res = plan_leg(start, goal, centers, radii, cfg)
    _assert_valid_leg(res, start, goal, centers, radii, cfg)


def test_colliding_descent_is_never_returned(monkeypatch):
    """A descent that cuts through a sphere must be caught by the final check."""
    def straight_descent(start, goal, *args, **kwargs):
        line = [start + (goal - start) * t for t in np.linspace(0.0, 1.0, 200)[:-1]]
        return line, 'reached', len(line)

    monkeypatch.setattr(apf, '_descend', straight_descent)
    start, goal = np.array([0.0, 0.0]), np.array([5.0, 0.0])
    centers, radii = np.array([[2.5, 0.0]]), np.array([0.5])
    cfg = ApfConfig()
    res = plan_leg(start, goal, centers, radii, cfg)
    _assert_valid_leg(res, start, goal, centers, radii, cfg)
    assert res.used_escape
    assert res.direct_failure == 'descent path failed the clearance check'


def test_failed_sub_legs_fall_back_to_the_graph_route(monkeypatch):
    def stalled_descent(start, goal, *args, **kwargs):
        return [start.copy()], 'stalled', 0

    monkeypatch.setattr(apf, '_descend', stalled_descent)
    start, goal = np.array([0.0, 0.1]), np.array([5.0, -0.2])
    centers, radii = np.array([[2.5, 0.0], [2.4, 1.2]]), np.array([0.5, 0.6])
    cfg = ApfConfig()
    res = plan_leg(start, goal, centers, radii, cfg)
    _assert_valid_leg(res, start, goal, centers, radii, cfg)
    assert res.used_escape
    steps = np.linalg.norm(np.diff(res.path, axis=0), axis=1)
    assert np.all(steps <= cfg.max_step_length + 1e-12)  # straight segments are densified


@pytest.mark.parametrize('start, goal, centers, radii, match', [
    ([np.nan, 0.0], [1.0, 1.0], [[5.0, 5.0]], [1.0], 'start contains NaN'),
    ([0.0, 0.0], [1.0, np.inf], [[5.0, 5.0]], [1.0], 'goal contains NaN'),
    ([0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0], [], [], 'start must have shape'),
    ([0.0, 0.0], [1.0, 1.0, 1.0], [], [], 'goal has 3 coordinates'),
    ([0.0, 0.0], [1.0, 1.0], [[5.0, 5.0, 5.0]], [1.0], 'centers must have shape'),
    ([0.0, 0.0], [1.0, 1.0], [[5.0, 5.0]], [1.0, 2.0], 'radii must have shape'),
    ([0.0, 0.0], [1.0, 1.0], [[5.0, 5.0]], [-1.0], 'radii must be finite and > 0'),
    ([0.0, 0.0], [1.0, 1.0], [[5.0, np.nan]], [1.0], 'centers contain NaN'),
])
def test_bad_inputs_raise(start, goal, centers, radii, match):
    for planner in (plan_leg, plan_paper):
        with pytest.raises(ValueError, match=match):
            planner(np.array(start), np.array(goal), np.array(centers), np.array(radii))


@pytest.mark.parametrize('field, value', [
    ('step_size', 0.0), ('step_size', float('nan')), ('max_steps', 0), ('max_steps', 2.5),
    ('leg_max_steps', True), ('influence_distance', -1.0), ('repulsion_gain', -0.1),
    ('goal_tolerance', 0.0), ('max_step_length', float('inf')), ('safety_margin', -0.01),
    ('goal_scaled_repulsion', 1), ('goal_scaling_exponent', 1.0),
    ('goal_scaling_length', 0.0), ('escape', 'magic'), ('stall_window', 0),
    ('stall_distance', 0.0), ('thin_distance', 0.5), ('paper_clip_step', 'yes'),
])
def test_bad_config_raises_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f'ApfConfig.{field} '):
        ApfConfig(**{field: value})


def test_other_bad_arguments():
    with pytest.raises(ValueError, match='cfg must be an ApfConfig'):
        plan_leg(np.zeros(2), np.ones(2), [], [], cfg={'step_size': 0.01})
    with pytest.raises(ValueError, match='influence must be'):
        repulsive_potential(np.zeros(2), [[3.0, 0.0]], [1.0], 0.0)
    with pytest.raises(ValueError, match='margin must be'):
        path_is_clear(np.zeros((2, 2)), [], [], -1.0)
    with pytest.raises(ValueError, match='path contains NaN'):
        path_clearance(np.array([[0.0, 0.0], [np.nan, 1.0]]), [], [])
    with pytest.raises(ValueError, match='points must have shape'):
        plan_legs(np.zeros((1, 2)), [], [])


@pytest.mark.parametrize('cfg', [ApfConfig(goal_scaled_repulsion=False), ApfConfig(),
                                 ApfConfig(goal_scaling_length=None)],
                         ids=['paper field', 'saturated goal scaling', 'plain rho^n'])
@pytest.mark.parametrize('dim', [2, 3])
def test_descent_inner_loop_gradient_equals_the_total_gradient(cfg, dim):
    # the descent uses a fused per-point gradient; it must be the field of total_gradient
    rng = np.random.default_rng(11)
    centers = 10.0 * rng.random((7, dim))
    radii = 0.2 + 0.5 * rng.random(7)
    goal = 10.0 * rng.random(dim)
    checked = 0
    for x in 10.0 * rng.random((400, dim)):
        gaps = np.linalg.norm(centers - x, axis=1) - radii
        if gaps.min() <= 0.0:
            continue
        grad, gap = apf._point_grad(x.tolist(), goal.tolist(), centers.tolist(),
                                    radii.tolist(), cfg, cfg.goal_scaled_repulsion)
        np.testing.assert_allclose(grad, total_gradient(x, goal, centers, radii, cfg),
                                   rtol=1e-12, atol=1e-12)
        assert gap == pytest.approx(gaps.min(), abs=1e-12)
        checked += 1
    assert checked > 200


@pytest.mark.parametrize('dim', [2, 3])
def test_single_segment_clearance_agrees_with_the_path_clearance(dim):
    rng = np.random.default_rng(12)
    centers = 10.0 * rng.random((6, dim))
    radii = 0.3 + 0.6 * rng.random(6)
    verdicts = set()
    for a, b in 10.0 * rng.random((500, 2, dim)):
        clear = path_clearance(np.array([a, b]), centers, radii) > 0.0
        assert apf._segment_clear(a, b, centers, radii) == clear
        verdicts.add(clear)
    assert verdicts == {True, False}
    assert apf._segment_clear(centers[0] + radii[0] + 0.1, centers[0] + radii[0] + 0.1,
                              centers[:1], radii[:1])  # a point segment outside the sphere
