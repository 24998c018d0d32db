"""Checks shared by the cores' validation (no ROS): one rule for "a real number" and for the
obstacle arrays (spheres) the planner and the controller take."""
from __future__ import annotations

import math
import numbers

import numpy as np


def is_real(value: object) -> bool:
    """True for a real number, Python or NumPy, that is not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def is_finite_real(value: object) -> bool:
    """True for a finite real number (not a bool, not NaN or inf)."""
    return is_real(value) and math.isfinite(value)


def is_positive_real(value: object) -> bool:
    """True for a finite, strictly positive real number (not a bool)."""
    return is_finite_real(value) and value > 0.0


def is_frame_id(value: object) -> bool:
    """True for a name tf2 accepts as a frame: a non-empty string, no leading '/', no spaces."""
    return (isinstance(value, str) and bool(value) and not value.startswith('/')
            and not any(c.isspace() for c in value))


def all_finite(arr: np.ndarray) -> bool:
    """True when every entry of ``arr`` is finite (fast path: a finite sum; exact either way)."""
    return math.isfinite(np.add.reduce(arr, axis=None)) or bool(np.isfinite(arr).all())


def check_obstacles(centers: np.ndarray, radii: np.ndarray, dim: int | None = None, *,
                    allow_zero_radius: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(centers (M, dim), radii (M,))`` as float arrays after checking the spheres.

    ``dim`` None takes the dimension from ``centers`` (an empty ``centers`` without columns
    then gives shape (0, 0)). Radii must be > 0 m, or >= 0 m with ``allow_zero_radius``
    (points). Raises ``ValueError`` naming the array and the rule.
    """
    c = np.asarray(centers, dtype=float)
    r = np.asarray(radii, dtype=float)
    if dim is None:
        dim = c.shape[1] if c.ndim == 2 else 0
    if c.size == 0 and r.size == 0:
        return np.zeros((0, dim)), np.zeros(0)
    if c.ndim != 2 or c.shape[1] != dim or dim == 0:
        raise ValueError(f'obstacle_centers must have shape (M, {dim or "dim"}), got {c.shape}')
    if r.shape != (c.shape[0],):
        raise ValueError(f'obstacle_radii must have shape ({c.shape[0]},) to match '
                         f'obstacle_centers, got {r.shape}')
    if not all_finite(c):
        raise ValueError('obstacle_centers contain NaN or inf (must be finite)')
    low = float(r.min())
    if not all_finite(r) or low < 0.0 or (low == 0.0 and not allow_zero_radius):
        bad = ~np.isfinite(r) | ((r < 0.0) if allow_zero_radius else (r <= 0.0))
        index = int(np.flatnonzero(bad)[0])
        rule = '>= 0' if allow_zero_radius else '> 0'
        raise ValueError(f'obstacle_radii must be finite and {rule} m, got {float(r[index])} '
                         f'at index {index}')
    return c, r
