"""The planner's candidate filters and lazy escape graph equal the computation over every sphere.

The reference ("full") computation is the same code with the filters switched off: no index,
an infinite Verlet skin (every sphere is a candidate of every step) and an infinite first
escape budget (the complete visibility graph at once).
"""
from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest

from apf_planner import apf
from apf_planner.apf import ApfConfig, path_clearance, plan_leg, plan_paper

CFG = ApfConfig()


@contextlib.contextmanager
def full_computation():
    """Switch the filters off inside the ``with`` block."""
    off = {'INDEX_MIN_SPHERES': 10 ** 9, 'VERLET_SKIN_M': math.inf,
           'ESCAPE_FIRST_DETOUR': math.inf}
    saved = {name: getattr(apf, name) for name in off}
    try:
        for name, value in off.items():
            setattr(apf, name, value)
        yield
    finally:
        for name, value in saved.items():
            setattr(apf, name, value)


@pytest.fixture
def indexed(monkeypatch):
    """Use the cKDTree however few the spheres (the small fields here stay quick)."""
    monkeypatch.setattr(apf, 'INDEX_MIN_SPHERES', 1)


def _field(rng: np.random.Generator, dim: int, n: int, size: float, overlap: float = 0.3):
    """Random spheres; a share ``overlap`` may overlap others (concave clusters)."""
    centers, radii = [], []
    while len(centers) < n:
        c, r = rng.uniform(0.0, size, dim), rng.uniform(0.3, 0.9)
        if rng.random() < overlap or all(np.linalg.norm(c - c2) > r + r2 + 0.05
                                         for c2, r2 in zip(centers, radii)):
            centers.append(c)
            radii.append(r)
    return np.array(centers), np.array(radii)


def _free_point(rng, centers, radii, size, dim, margin=0.15):
    while True:
        p = rng.uniform(0.0, size, dim)
        if np.min(np.linalg.norm(centers - p, axis=1) - radii) > margin:
            return p


def _cup(rng: np.random.Generator, dim: int, closed: bool, count: int = 10):
    """``count`` overlapping spheres on an arc (a cup open towards +x, or a ring) around 0."""
    radius = rng.uniform(1.2, 1.8) if count < 10 else rng.uniform(1.5, 2.5)
    span = 2.0 * math.pi if closed else rng.uniform(1.2, 1.6) * math.pi
    angles = math.pi + span * (np.arange(count) / (count - (0 if closed else 1)) - 0.5)
    rim = np.column_stack([np.cos(angles), np.sin(angles)]) * radius
    if dim == 3:  # a ring in the plane z = 0 (3D can fly over it: it only stalls the descent)
        rim = np.column_stack([rim, np.zeros(count)])
    ball = 1.2 * radius * math.sin(span / (2 * (count - (0 if closed else 1))))  # overlap
    return rim + rng.normal(0.0, 0.02, rim.shape), np.full(count, ball)


def _same_result(a, b) -> None:
    np.testing.assert_array_equal(a.path, b.path)
    assert (a.reached, a.reason, a.iterations, a.used_escape, a.direct_failure) == \
        (b.reached, b.reason, b.iterations, b.used_escape, b.direct_failure)
    assert a.min_clearance_m == b.min_clearance_m or (math.isnan(a.min_clearance_m)
                                                      and math.isnan(b.min_clearance_m))


@pytest.mark.parametrize('dim', [2, 3])
def test_candidate_gradient_equals_the_gradient_over_every_sphere(dim, indexed):
    rng = np.random.default_rng(20 + dim)
    centers, radii = _field(rng, dim, 60, 12.0)
    spheres = apf._Spheres(centers, radii)
    goal = rng.uniform(0.0, 12.0, dim)
    checked = 0
    for cfg in (CFG, ApfConfig(goal_scaled_repulsion=False), ApfConfig(influence_distance=2.5)):
        reach = max(cfg.influence_distance, cfg.max_step_length / apf.SAFE_STEP_FRACTION)
        local = apf._Local(spheres, reach)
        x_ref = rng.uniform(0.0, 12.0, dim)
        local.move_to(x_ref.tolist())
        for _ in range(300):  # points within the half skin of the list's reference point
            x = x_ref + rng.uniform(-1.0, 1.0, dim) * 0.49 * apf.VERLET_SKIN_M / math.sqrt(dim)
            if np.min(np.linalg.norm(centers - x, axis=1) - radii) <= 0.0:
                continue
            local.move_to(x.tolist())
            assert local.ref == x_ref.tolist()  # the list is reused, not refreshed
            grad, gap = apf._point_grad(x.tolist(), goal.tolist(), *local.field_lists, cfg,
                                        cfg.goal_scaled_repulsion)
            grad_all, gap_all = apf._point_grad(x.tolist(), goal.tolist(), centers.tolist(),
                                                radii.tolist(), cfg, cfg.goal_scaled_repulsion)
            assert grad == grad_all  # to the last bit
            assert gap == gap_all if gap_all < reach else gap >= reach
            checked += 1
    assert checked > 400


def _numpy_point_grad(x, goal, centers, radii, cfg, scaled):
    """The descent's inner loop in its former NumPy form (before the Python-float one)."""
    attraction = 2.0 * (x - goal)
    delta = x - centers
    dist_c = np.sqrt((delta * delta).sum(axis=1))
    d = dist_c - radii
    gap = float(d.min())
    active = d < cfg.influence_distance
    if not active.any():
        return attraction, gap
    d_a = d[active]
    bracket = 1.0 / d_a - 1.0 / cfg.influence_distance
    coef = -bracket / (d_a * d_a) / dist_c[active]
    g_rep = coef @ delta[active]
    if scaled:
        exponent, length = cfg.goal_scaling_exponent, cfg.goal_scaling_length
        diff = x - goal
        rho = math.sqrt(float(diff @ diff))
        u = 0.5 * float(bracket @ bracket)
        scale, dfactor = apf._goal_scaling(rho, exponent, length)
        dscale = exponent * rho ** (exponent - 2.0) * dfactor if rho > 0.0 else 0.0
        g_rep = scale * g_rep + (u * dscale) * diff
    return attraction + cfg.repulsion_gain * g_rep, gap


@pytest.mark.parametrize('cfg', [CFG, ApfConfig(goal_scaled_repulsion=False),
                                 ApfConfig(goal_scaling_length=None)],
                         ids=['default', 'paper field', 'plain rho^n'])
@pytest.mark.parametrize('dim', [2, 3])
def test_python_float_gradient_equals_the_numpy_form_to_the_last_bit(dim, cfg):
    """1 to 8 spheres within the influence distance (both sides of SEQUENTIAL_TERMS)."""
    rng = np.random.default_rng(70 + dim)
    counts = set()
    for _ in range(600):
        n = int(rng.integers(1, 9))
        centers = rng.uniform(-1.5, 1.5, (n, dim))
        radii = rng.uniform(0.1, 0.4, n)
        x = rng.uniform(-0.5, 0.5, dim)
        if np.min(np.linalg.norm(centers - x, axis=1) - radii) <= 0.0:
            continue
        goal = rng.uniform(-8.0, 8.0, dim)
        grad, gap = apf._point_grad(x.tolist(), goal.tolist(), centers.tolist(),
                                    radii.tolist(), cfg, cfg.goal_scaled_repulsion)
        grad_np, gap_np = _numpy_point_grad(x, goal, centers, radii, cfg,
                                            cfg.goal_scaled_repulsion)
        assert grad == grad_np.tolist() and gap == gap_np
        counts.add(int(np.sum(np.linalg.norm(centers - x, axis=1) - radii
                              < cfg.influence_distance)))
    assert {1, 2, 3, 4, 5} <= counts


@pytest.mark.parametrize('dim', [2, 3])
def test_candidate_clearance_equals_the_clearance_over_every_sphere(dim, indexed):
    rng = np.random.default_rng(30 + dim)
    centers, radii = _field(rng, dim, 80, 15.0)
    spheres = apf._Spheres(centers, radii)
    assert spheres.indexed
    for _ in range(40):
        a, b = rng.uniform(0.0, 15.0, (2, dim))
        count = int(rng.integers(2, 200))
        path = a + np.linspace(0.0, 1.0, count)[:, None] * (b - a)
        path = path + rng.normal(0.0, 0.05, path.shape)
        expected = apf._clearance(path, centers, radii)
        assert spheres.clearance(path) == expected
        assert path_clearance(path, centers, radii) == expected


@pytest.mark.parametrize('dim', [2, 3])
def test_plan_leg_with_filters_equals_plan_leg_over_every_sphere(dim, monkeypatch):
    rng = np.random.default_rng(40 + dim)
    escapes = 0
    for trial in range(8):
        if trial % 2:  # random spheres, some overlapping
            centers, radii = _field(rng, dim, 12, 6.0, overlap=0.5)
            start = _free_point(rng, centers, radii, 6.0, dim)
            goal = _free_point(rng, centers, radii, 6.0, dim)
        elif dim == 2:  # a cup around the start: the descent stalls, the escape takes over
            centers, radii = _cup(rng, dim, closed=False, count=7)
            start, goal = rng.uniform(-0.2, 0.2, dim), np.zeros(dim)
            goal[0] = -5.0
        else:  # a sphere head-on between start and goal on the x axis (a saddle), clutter
            centers, radii = _field(rng, dim, 6, 6.0, overlap=0.0)
            centers[:, 1:] += np.where(centers[:, 1:] > 3.0, 2.5, -2.5)  # off the axis
            centers[0] = [3.0, 0.0, 0.0]
            start, goal = np.zeros(dim), np.array([6.0, 0.0, 0.0])
        with full_computation():
            reference = plan_leg(start, goal, centers, radii, CFG)
            paper_reference = plan_paper(start, goal, centers, radii, CFG)
        for index_min in (1, 10 ** 9):  # with and without the cKDTree
            monkeypatch.setattr(apf, 'INDEX_MIN_SPHERES', index_min)
            _same_result(plan_leg(start, goal, centers, radii, CFG), reference)
            _same_result(plan_paper(start, goal, centers, radii, CFG), paper_reference)
        escapes += reference.used_escape
    assert escapes >= 3  # the escape graph took part


@pytest.mark.parametrize('detour', [1.05, apf.ESCAPE_FIRST_DETOUR])
@pytest.mark.parametrize('dim', [2, 3])
def test_lazy_escape_finds_the_routes_of_the_complete_graph(dim, detour, indexed, monkeypatch):
    """Concave clusters (cups) with start or goal inside, some closed: same route or none.

    Small first budgets make the first graph's route longer than its budget (a rebuild).
    """
    monkeypatch.setattr(apf, 'ESCAPE_FIRST_DETOUR', detour)
    rng = np.random.default_rng(50 + dim)
    found = unreachable = 0
    for trial in range(8 if dim == 2 else 4):
        closed = dim == 2 and trial % 4 == 3
        centers, radii = _cup(rng, dim, closed, count=10 if dim == 2 else 6)
        clutter_c, clutter_r = _field(rng, dim, 5 if dim == 2 else 3, 8.0, overlap=0.0)
        keep = np.min(np.linalg.norm(clutter_c[:, None] - centers[None], axis=-1)
                      - clutter_r[:, None] - radii[None], axis=1) > 0.3
        centers = np.vstack([centers, clutter_c[keep] - 4.0])
        radii = np.concatenate([radii, clutter_r[keep]])
        inside = rng.uniform(-0.3, 0.3, dim)
        outside = np.zeros(dim)
        outside[0] = -6.0
        outside[1] = rng.uniform(-1.0, 1.0)
        if np.min(np.linalg.norm(centers - outside, axis=1) - radii) < 0.2:
            continue
        start, goal = (inside, outside) if trial % 2 else (outside, inside)
        inflated = apf._Spheres(centers, radii).with_radii(radii + CFG.safety_margin)
        route, nodes = apf._graph_route(start, goal, inflated)
        with full_computation():
            full_inflated = apf._Spheres(centers, radii).with_radii(radii + CFG.safety_margin)
            route_full, nodes_full = apf._graph_route(start, goal, full_inflated)
        assert (route is None) == (route_full is None)
        if route is None:
            assert nodes == nodes_full  # the complete graph was searched
            unreachable += 1
        else:
            np.testing.assert_array_equal(np.array(route), np.array(route_full))
            assert len(route) > 2
            found += 1
    assert found >= 3
    if dim == 2:
        assert unreachable >= 1


def test_unreachable_goal_is_still_reported_with_the_complete_graph(indexed):
    rng = np.random.default_rng(61)
    centers, radii = _cup(rng, 2, closed=True)
    res = plan_leg(np.zeros(2), np.array([-6.0, 0.0]), centers, radii, CFG)
    assert not res.reached and res.reason.startswith('goal unreachable')
    n_nodes = 2 + apf.RING_POINTS_2D * len(radii)  # at most: ring nodes inside others drop
    count = int(res.reason.split('visibility graph of ')[1].split()[0])
    assert 2 < count <= n_nodes


def test_a_first_route_longer_than_its_budget_is_replaced_by_the_shortest(monkeypatch):
    """The first ellipse's route is not the shortest here: the rebuilt graph finds it."""
    start, goal = np.array([2.6, 0.4]), np.array([0.1, 3.8])
    centers = np.array([[3.7, 4.1], [2.3, 2.6], [3.2, 5.0], [4.3, 0.8], [1.5, 1.9], [3.1, 3.1],
                        [2.2, 4.4], [2.0, 1.0], [0.4, 4.3], [1.6, 4.2], [0.2, 2.1]])
    radii = np.array([0.6, 0.6, 0.5, 0.9, 0.4, 0.8, 0.9, 0.4, 0.3, 0.7, 0.5])
    inflated = apf._Spheres(centers, radii).with_radii(radii + CFG.safety_margin)
    with full_computation():
        complete, _ = apf._graph_route(start, goal, inflated)
    graphs = []
    ellipse_route = apf._ellipse_route

    def spy(*args):
        out = ellipse_route(*args)
        graphs.append((args[-1], out[2]))  # (budget, route length)
        return out

    monkeypatch.setattr(apf, '_ellipse_route', spy)
    monkeypatch.setattr(apf, 'ESCAPE_FIRST_DETOUR', 1.05)
    route, _ = apf._graph_route(start, goal, inflated)
    np.testing.assert_array_equal(np.array(route), np.array(complete))
    (budget, first), (_, final) = graphs
    assert budget < final < first  # the first route was longer than its budget and than the best
