"""Geometry shared by the planner, the controller and the metrics: paths against spheres."""
from __future__ import annotations

import math

import numpy as np

PAIR_CHUNK = 4096  # segments per vectorised batch (bounds memory for long paths)


def segment_gaps(a: np.ndarray, b: np.ndarray, centers: np.ndarray,
                 radii: np.ndarray) -> np.ndarray:
    """Distance from segments a-b (shape (..., dim)) to sphere surfaces, shape (..., n)."""
    ab = b - a
    denom = np.sum(ab * ab, axis=-1)[..., None]  # (..., 1)
    ac = centers - a[..., None, :]  # (..., n, dim)
    t = np.sum(ac * ab[..., None, :], axis=-1) / np.where(denom > 0.0, denom, 1.0)
    t = np.clip(np.where(denom > 0.0, t, 0.0), 0.0, 1.0)
    closest = a[..., None, :] + t[..., None] * ab[..., None, :]
    return np.linalg.norm(closest - centers, axis=-1) - radii


def as_xyz(points: np.ndarray) -> np.ndarray:
    """Return points (n, 2 or 3) as (n, 3), z = 0 for 2D (the graph's messages are 3D)."""
    pts = np.asarray(points, dtype=float)
    pts = pts.reshape(len(pts), -1) if pts.size else np.zeros((0, 3))
    out = np.zeros((len(pts), 3))
    out[:, :pts.shape[1]] = pts
    return out


def xyz(v: np.ndarray) -> tuple[float, float, float]:
    """Return one point (2 or 3 entries) as an (x, y, z) tuple, z = 0 for 2D."""
    v = np.asarray(v, dtype=float).ravel()
    return (float(v[0]), float(v[1]), float(v[2]) if v.shape[0] > 2 else 0.0)


def path_length(points: np.ndarray) -> float:
    """Return the length of the polyline through ``points`` (n, d), m."""
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def path_remainder(points: np.ndarray, position: np.ndarray) -> np.ndarray:
    """The part of the polyline ``points`` (n, d) after the point nearest to ``position``.

    Returns the projection of ``position`` onto the polyline followed by the remaining
    vertices (the last one is always kept).
    """
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return points.copy()
    a, b = points[:-1], points[1:]
    ab = b - a
    denom = np.sum(ab * ab, axis=1)
    t = np.clip(np.sum((position - a) * ab, axis=1) / np.where(denom > 0.0, denom, 1.0),
                0.0, 1.0)
    closest = a + t[:, None] * ab
    k = int(np.argmin(np.linalg.norm(closest - position, axis=1)))
    return np.vstack([closest[k], points[k + 1:]])


def path_clearance(path: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> float:
    """Smallest distance (m) from any segment of ``path`` to any sphere surface (< 0: inside)."""
    if centers.shape[0] == 0:
        return math.inf
    if len(path) == 1:
        return float(np.min(np.linalg.norm(centers - path[0], axis=1) - radii))
    best = math.inf
    for lo in range(0, len(path) - 1, PAIR_CHUNK):
        hi = min(lo + PAIR_CHUNK, len(path) - 1)
        gaps = segment_gaps(path[lo:hi], path[lo + 1:hi + 1], centers, radii)
        best = min(best, float(np.min(gaps)))
    return best
