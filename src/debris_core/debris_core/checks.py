"""Number checks shared by the cores' validation (no ROS): one rule for "a real number"."""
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


def all_finite(arr: np.ndarray) -> bool:
    """True when every entry of ``arr`` is finite (fast path: a finite sum; exact either way)."""
    return math.isfinite(arr.sum()) or bool(np.isfinite(arr).all())
