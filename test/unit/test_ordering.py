"""Polygon queue ordering (paper Algorithm 1): properties on random and degenerate sets."""
import itertools

import numpy as np
import pytest

from debris_queue.ordering import mission_sequence, polygon_order, tour_length


def segments_cross(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    """True if the closed 2D segments p1-p2 and q1-q2 properly cross or overlap (the oracle)."""
    def orient(a, b, c):
        v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return 0 if abs(v) < 1e-12 else (1 if v > 0 else -1)

    def on_segment(a, b, c):
        return (min(a[0], b[0]) - 1e-12 <= c[0] <= max(a[0], b[0]) + 1e-12
                and min(a[1], b[1]) - 1e-12 <= c[1] <= max(a[1], b[1]) + 1e-12)

    o1, o2 = orient(p1, p2, q1), orient(p1, p2, q2)
    o3, o4 = orient(q1, q2, p1), orient(q1, q2, p2)
    if o1 != o2 and o3 != o4 and 0 not in (o1, o2, o3, o4):
        return True
    return ((o1 == 0 and on_segment(p1, p2, q1)) or (o2 == 0 and on_segment(p1, p2, q2))
            or (o3 == 0 and on_segment(q1, q2, p1)) or (o4 == 0 and on_segment(q1, q2, p2)))


def edges_cross(tour: np.ndarray) -> bool:
    """True if two non-adjacent edges of the closed tour cross or overlap."""
    n = len(tour)
    edges = [(tour[i], tour[(i + 1) % n]) for i in range(n)]
    for i, j in itertools.combinations(range(n), 2):
        if j == i + 1 or (i == 0 and j == n - 1):
            continue  # adjacent edges share a vertex
        if segments_cross(*edges[i], *edges[j]):
            return True
    return False


@pytest.mark.parametrize('seed', range(200))
def test_random_sets_visit_every_point_once_without_crossing(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 25))
    pts = 10.0 * rng.random((n, 2))     # the paper's 10 x 10 field
    order = polygon_order(pts)
    assert sorted(order.tolist()) == list(range(n))
    assert not edges_cross(pts[order])


def test_paper_rule_above_ascending_below_descending():
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [2.0, 3.0], [6.0, 1.0], [7.0, -2.0], [3.0, -1.0]])
    order = polygon_order(pts).tolist()
    # above the x-axis line by ascending x, then below (and the two ends) by descending x
    assert order == [2, 3, 1, 4, 5, 0]


def test_ties_and_points_on_the_line_are_deterministic_and_planar():
    pts = np.array([[0.0, 0.0], [4.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0],
                    [2.0, -1.0], [0.0, 1.0], [4.0, -1.0]])
    order = polygon_order(pts)
    assert sorted(order.tolist()) == list(range(len(pts)))
    assert np.array_equal(order, polygon_order(pts.copy()))
    assert not edges_cross(pts[order])


def test_grid_points_with_many_ties_do_not_cross():
    xs, ys = np.meshgrid(np.arange(4.0), np.arange(3.0))
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    assert not edges_cross(pts[polygon_order(pts)])


def test_mission_sequence_starts_and_ends_at_the_dock():
    rng = np.random.default_rng(7)
    dock = np.array([0.5, 0.5])
    targets = 10.0 * rng.random((8, 2))
    seq = mission_sequence(dock, targets)
    assert sorted(seq) == list(range(8))
    tour = np.vstack([dock, targets[seq]])
    assert not edges_cross(tour)
    # rotating the cycle to the dock keeps the polygon: same length as the raw order
    pts = np.vstack([dock, targets])
    assert tour_length(tour) == pytest.approx(tour_length(pts[polygon_order(pts)]))


def test_single_target_and_vertical_line():
    assert mission_sequence(np.zeros(2), np.array([[1.0, 1.0]])) == [0]
    pts = np.array([[1.0, 0.0], [1.0, 2.0], [1.0, 1.0]])
    assert polygon_order(pts).tolist() == [1, 2, 0]


@pytest.mark.parametrize('bad', [np.zeros((0, 2)), np.array([[np.nan, 1.0]]), np.zeros(3)])
def test_bad_input_raises_value_error(bad):
    with pytest.raises(ValueError):
        polygon_order(bad)


def test_unknown_method_and_3d_rejected():
    with pytest.raises(ValueError, match='unknown ordering'):
        mission_sequence(np.zeros(2), np.ones((2, 2)), 'nearest')
    with pytest.raises(ValueError, match='2D'):
        polygon_order(np.ones((3, 3)))
