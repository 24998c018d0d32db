"""Target queue ordering: the paper's polygon algorithm (Algorithm 1).

The polygon method splits the points by the line through the minimum-x and the maximum-x point,
visits the points strictly above that line by ascending x, then the points below or on it by
descending x, and closes the loop. Every point strictly above lies in the open upper half-plane
and every other point in the closed lower one, and each chain is x-monotone, so the closed
polygon has no two crossing edges.

Ties and degenerate cases (not specified by the paper, fixed here so results are repeatable):

* minimum-x point: the lowest y among the points of minimum x; maximum-x point: the highest y
  among the points of maximum x;
* "above" is decided with the exact sign of a cross product (no slope division, so a vertical
  line is no special case): a point on the line counts as below, as in the paper's ``else``;
* equal x inside a chain: the upper chain goes by ascending y, the lower chain by descending y;
* all points on one vertical line: they all count as below and are visited top to bottom (the
  only closed tour of collinear points retraces itself).

The dock takes part in the polygon like any other point; the cycle is then rotated so that it
starts and ends at the dock, which keeps the polygon (and its non-crossing property) unchanged.
"""
from __future__ import annotations

import numpy as np

ORDERING_METHODS = ('polygon',)


def polygon_order(points: np.ndarray) -> np.ndarray:
    """Return the paper's polygon visiting order of ``points`` (shape ``(n, 2)``), as indices.

    The order is a cycle without the closing repetition: the tour is ``order + order[:1]``.
    """
    pts = _as_points(points)
    if pts.shape[1] != 2:
        raise ValueError(f'polygon ordering is defined for 2D points, got dim {pts.shape[1]}')
    n = len(pts)
    x, y = pts[:, 0], pts[:, 1]
    # lexsort sorts by the last key first.
    i_min = int(np.lexsort((y, x))[0])          # min x, then lowest y
    i_max = int(np.lexsort((-y, -x))[0])        # max x, then highest y
    a, b = pts[i_min], pts[i_max]
    cross = (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
    above = np.flatnonzero(cross > 0.0)
    below = np.flatnonzero(~(cross > 0.0))
    above = above[np.lexsort((y[above], x[above]))]       # ascending x, then ascending y
    below = below[np.lexsort((-y[below], -x[below]))]     # descending x, then descending y
    order = np.concatenate([above, below]).astype(int)
    assert len(order) == n
    return order


def mission_sequence(dock: np.ndarray, targets: np.ndarray,
                     method: str = 'polygon') -> list[int]:
    """Return the target indices in visiting order for a tour that starts and ends at the dock."""
    if method not in ORDERING_METHODS:
        raise ValueError(f'unknown ordering method {method!r}; known: {list(ORDERING_METHODS)}')
    dock = np.asarray(dock, dtype=float).reshape(1, -1)
    tg = _as_points(targets)
    if dock.shape[1] != tg.shape[1]:
        raise ValueError(f'dock has {dock.shape[1]} coordinates, targets have {tg.shape[1]}')
    order = polygon_order(np.vstack([dock, tg]))
    k = int(np.flatnonzero(order == 0)[0])
    rotated = np.roll(order, -k)
    return [int(i) - 1 for i in rotated[1:]]


def tour_length(points: np.ndarray) -> float:
    """Length of the closed tour through ``points`` in the given order (m)."""
    pts = _as_points(points)
    return float(np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1).sum())


def segments_cross(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    """True if the closed 2D segments p1-p2 and q1-q2 properly cross or overlap."""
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


def _as_points(points: np.ndarray) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or len(pts) == 0:
        raise ValueError(f'points must be a non-empty (n, dim) array, got shape {pts.shape}')
    if not np.all(np.isfinite(pts)):
        raise ValueError('points must be finite (NaN or Inf found)')
    return pts
