"""TSP orderings (debris_queue.ordering): valid tours, never longer than the polygon tour."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from debris_queue.ordering import (mission_sequence, obstacle_cost_matrix, ORDERING_METHODS,
                                   polygon_order, TSP_COST_LEVELS, tour_cost, tour_length,
                                   tsp_order)


def quantum(points: np.ndarray) -> float:
    """Worst-case extra length from rounding the costs to fast-tsp's integer levels, m."""
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    return len(points) * d.max() / TSP_COST_LEVELS


def test_the_three_methods_are_offered():
    assert ORDERING_METHODS == ('polygon', 'tsp', 'tsp_obstacle')


@pytest.mark.parametrize('seed', range(60))
def test_tsp_tour_is_valid_and_never_longer_than_the_polygon_tour(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 16))
    pts = 10.0 * rng.random((n, 2))
    order = tsp_order(pts)
    assert order[0] == 0 and sorted(order.tolist()) == list(range(n))
    assert tour_length(pts[order]) <= tour_length(pts[polygon_order(pts)]) + quantum(pts)


@pytest.mark.parametrize('seed', range(5))
def test_tsp_is_optimal_against_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    pts = 10.0 * rng.random((7, 2))
    best = min(tour_length(pts[[0, *p]]) for p in itertools.permutations(range(1, 7)))
    assert tour_length(pts[tsp_order(pts)]) == pytest.approx(best, abs=quantum(pts))


def test_convex_polygon_is_visited_around_its_hull_clockwise():
    ang = np.deg2rad(np.array([0, 200, 60, 300, 120, 250, 30]))
    pts = np.column_stack([np.cos(ang), np.sin(ang)]) * 3.0 + 5.0
    order = tsp_order(pts)
    seq = ang[order]
    # hull order, clockwise: the angle decreases (mod 2 pi) step by step over exactly one turn
    steps = np.mod(seq - np.roll(seq, -1), 2.0 * np.pi)
    assert steps.sum() == pytest.approx(2.0 * np.pi)


def test_large_set_uses_the_heuristic_and_beats_the_polygon():
    rng = np.random.default_rng(5)
    pts = 10.0 * rng.random((30, 2))
    order = tsp_order(pts, time_budget_s=0.3)
    assert sorted(order.tolist()) == list(range(30))
    assert tour_length(pts[order]) < tour_length(pts[polygon_order(pts)])


def test_mission_sequence_tsp_works_in_3d_and_polygon_names_the_alternative():
    rng = np.random.default_rng(3)
    targets = 10.0 * rng.random((6, 3))
    seq = mission_sequence(np.zeros(3), targets, 'tsp')
    assert sorted(seq) == list(range(6))
    with pytest.raises(ValueError, match="'tsp'"):
        mission_sequence(np.zeros(3), targets, 'polygon')


def test_tsp_obstacle_is_optimal_for_the_planned_costs_and_reroutes():
    # a wall of spheres between the dock side and the far side: straight lines lie
    dock = np.array([0.0, 0.0])
    targets = np.array([[4.0, 0.5], [4.0, 3.5], [0.5, 4.0], [2.0, 2.0]])
    centers = np.array([[2.0, 0.9], [2.0, 3.1], [3.2, 2.0]])
    radii = np.array([0.5, 0.5, 0.5])
    points = np.vstack([dock, targets])
    cost = obstacle_cost_matrix(points, centers, radii)
    euclid = np.linalg.norm(points[:, None] - points[None], axis=-1)
    assert np.all(cost >= euclid - 1e-9) and np.allclose(cost, cost.T)
    seq = mission_sequence(dock, targets, 'tsp_obstacle', centers=centers, radii=radii)
    cycle = [0] + [i + 1 for i in seq]
    best = min(tour_cost([0, *p], cost) for p in itertools.permutations(range(1, 5)))
    assert tour_cost(cycle, cost) == pytest.approx(best, abs=5 * cost.max() / TSP_COST_LEVELS)
    # the same answer from a precomputed matrix
    assert mission_sequence(dock, targets, 'tsp_obstacle', cost=cost) == seq


def test_tsp_obstacle_needs_the_obstacles_and_costs_are_checked():
    with pytest.raises(ValueError, match='needs the obstacles'):
        mission_sequence(np.zeros(2), np.ones((3, 2)) * [1, 2], 'tsp_obstacle')
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    bad = np.ones((4, 4)) - np.eye(4)
    bad[0, 1] = 5.0
    with pytest.raises(ValueError, match='symmetric'):
        tsp_order(pts, bad)
    with pytest.raises(ValueError, match='shape'):
        tsp_order(pts, np.zeros((3, 3)))
