"""Time-parametrised reference along a planned polyline, for the NMPC horizon.

A :class:`PathReference` turns one planned leg (a polyline of waypoints in the map frame, m)
into the position and velocity reference the NMPC tracks over its horizon. The chaser is
projected onto the polyline (arc length ``s``, monotone: progress never goes back, so a path
that comes close to itself cannot make the reference jump back), then the reference advances
along the arc with the speed profile

    v(s, t) = min(v_cruise, sqrt(2 a_ref (L - s)), v_0 + a_ref t)

(``L`` the path length, ``v_0`` the current along-track speed): a start ramp from the current
speed, a cruise phase and a braking phase that ends at rest exactly at the final waypoint. The
profile is integrated in closed form (piecewise constant acceleration ``+a_ref``, ``0``,
``-a_ref``), so positions and velocities are consistent to round-off.
"""
from __future__ import annotations

import bisect
import math
import numbers

import numpy as np

from debris_core.checks import all_finite, is_positive_real
from debris_core.dynamics import SUPPORTED_DIMS

DEFAULT_WINDOW_M = 2.0  # m of arc ahead of the last progress searched by the projection
MIN_SEGMENT_M = 1e-9  # m, consecutive waypoints closer than this are merged


class PathReference:
    """Reference generator along one polyline leg (map frame, SI units).

    ``points`` is an ``(M, dim)`` array of waypoints (``M >= 1``, ``dim`` 2 or 3),
    ``v_cruise`` the cruise speed in m/s and ``a_ref`` the reference acceleration and
    deceleration in m/s^2 (keep it below the thruster bound so the NMPC can follow).
    ``window_m`` bounds how far ahead of the last progress the projection looks (m), so
    neither a backward nor a long forward jump along a self-approaching path can happen.
    """

    def __init__(self, points: np.ndarray, v_cruise: float, a_ref: float,
                 window_m: float = DEFAULT_WINDOW_M) -> None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[0] < 1 or pts.shape[1] not in SUPPORTED_DIMS:
            raise ValueError(
                f'points must have shape (M >= 1, dim in {SUPPORTED_DIMS}), got {pts.shape}')
        if not np.all(np.isfinite(pts)):
            raise ValueError('points must be finite (no NaN or inf)')
        for name, value in (('v_cruise', v_cruise), ('a_ref', a_ref), ('window_m', window_m)):
            if not is_positive_real(value):
                raise ValueError(f'{name} must be a finite positive number, got {value!r}')
        keep = [0]
        for i in range(1, pts.shape[0]):
            if np.linalg.norm(pts[i] - pts[keep[-1]]) > MIN_SEGMENT_M:
                keep.append(i)
        if keep[-1] != pts.shape[0] - 1:
            keep[-1] = pts.shape[0] - 1  # the goal is always the last waypoint given
        self._points = pts[keep].copy()
        self._points.setflags(write=False)
        seg = np.diff(self._points, axis=0)  # (M - 1, dim), m
        self._seg_len = np.linalg.norm(seg, axis=1)  # m
        self._seg_dir = seg / self._seg_len[:, None] if seg.shape[0] else seg
        self._arc = np.concatenate([[0.0], np.cumsum(self._seg_len)])  # m, at each waypoint
        # per-call scalar look-ups go through bisect on lists (no NumPy call overhead)
        self._arc_list = self._arc.tolist()
        self._seg_start = self._arc[:-1]  # m, arc length at each segment's first point
        self._seg_origin = self._points[:-1]  # m, each segment's first point
        self.v_cruise = float(v_cruise)
        self.a_ref = float(a_ref)
        self.window_m = float(window_m)
        self._progress = 0.0  # m, monotone arc length of the last projection
        self._speed_samples: tuple[np.ndarray, np.ndarray] | None = None  # (s, v) last horizon

    @property
    def dim(self) -> int:
        """Number of spatial axes."""
        return int(self._points.shape[1])

    @property
    def points(self) -> np.ndarray:
        """The waypoints actually used (consecutive duplicates merged), read-only."""
        return self._points

    @property
    def goal(self) -> np.ndarray:
        """Final waypoint, where the reference comes to rest (m)."""
        return self._points[-1].copy()

    @property
    def length(self) -> float:
        """Total arc length ``L`` of the polyline (m)."""
        return float(self._arc[-1])

    @property
    def progress(self) -> float:
        """Arc length of the last projection (m); never decreases."""
        return self._progress

    def project(self, position: np.ndarray) -> float:
        """Project ``position`` onto the path, update the monotone progress, return it (m)."""
        self._progress = self._project(self._check_position(position))
        return self._progress

    def horizon(self, position: np.ndarray, n: int, dt: float,
                velocity: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Reference for the next ``n`` steps of ``dt`` s: ``(ref_pos, ref_vel)``, each (n, dim).

        Sample ``k`` (0-based) is the reference at time ``(k + 1) dt`` from now. The start
        speed of the ramp is the along-track component of ``velocity`` (m/s) when given, else
        the speed the previous call's profile had at the current progress (0 at the first
        call). Updates the monotone progress.
        """
        if type(n) is not int and (isinstance(n, bool) or not isinstance(n, numbers.Integral)):
            raise ValueError(f'n must be an integer >= 1, got {n!r}')
        if n < 1:
            raise ValueError(f'n must be an integer >= 1, got {n!r}')
        if not (type(dt) is float and 0.0 < dt < math.inf) and not is_positive_real(dt):
            raise ValueError(f'dt must be a finite positive number of seconds, got {dt!r}')
        s0 = self.project(position)
        if velocity is not None:
            vel = np.asarray(velocity, dtype=float)
            if vel.shape != (self.dim,) or not all_finite(vel):
                raise ValueError(f'velocity must be a finite array of shape ({self.dim},), '
                                 f'got shape {vel.shape}')
            v0 = max(0.0, float(vel @ self._tangent(s0)))
        elif self._speed_samples is not None:
            s_samples, v_samples = self._speed_samples
            v0 = float(np.interp(s0, s_samples, v_samples))
        else:
            v0 = 0.0
        s, v = self._profile(s0, v0, n, float(dt))
        self._speed_samples = (np.array([s0] + s), np.array([v0] + v))
        ref_pos, tangent = self._points_at(s)
        return ref_pos, self._speed_samples[1][1:, None] * tangent

    # --- internals -------------------------------------------------------------------------

    def _check_position(self, position: np.ndarray) -> np.ndarray:
        pos = np.asarray(position, dtype=float)
        if pos.shape != (self.dim,) or not all_finite(pos):
            raise ValueError(f'position must be a finite array of shape ({self.dim},), '
                             f'got shape {pos.shape}')
        return pos

    def _project(self, pos: np.ndarray) -> float:
        """Closest arc length to ``pos`` within ``[progress, progress + window]``."""
        if self._seg_len.size == 0:
            return 0.0
        lo, hi = self._progress, min(self.length, self._progress + self.window_m)
        # only the segments overlapping [lo, hi] (start <= hi and end >= lo)
        arc = self._arc_list
        i0 = bisect.bisect_left(arc, lo, 1) - 1
        i1 = min(bisect.bisect_right(arc, hi, 0, len(arc) - 1), self._seg_len.size)
        if i1 <= i0:
            return self._progress
        start, length = self._seg_start[i0:i1], self._seg_len[i0:i1]
        origin, direction = self._seg_origin[i0:i1], self._seg_dir[i0:i1]
        # arc length of the foot of the perpendicular on each segment, kept on the segment
        # and inside the window [lo, hi]
        along = ((pos - origin) * direction).sum(axis=1)  # m, along each segment
        arc_foot = np.minimum(np.maximum(start + along, np.maximum(start, lo)),
                              np.minimum(start + length, hi))
        foot = origin + (arc_foot - start)[:, None] * direction
        miss = pos - foot
        best = int(np.argmin((miss * miss).sum(axis=1)))  # first: smallest arc
        return max(self._progress, float(arc_foot[best]))

    def _segment(self, s: float) -> int:
        """Index of the segment holding arc ``s`` (a vertex belongs to the next segment)."""
        idx = bisect.bisect_right(self._arc_list, s) - 1
        return min(max(idx, 0), self._seg_len.size - 1)

    def _points_at(self, s: list[float]) -> tuple[np.ndarray, np.ndarray]:
        """Points and unit tangents at the ascending arc lengths ``s`` (m)."""
        if self._seg_len.size == 0:
            return (np.repeat(self._points[-1:], len(s), axis=0),
                    np.zeros((len(s), self.dim)))
        arc_s = np.array(s)
        idx = np.minimum(np.maximum(self._arc.searchsorted(arc_s, side='right') - 1, 0),
                         self._seg_len.size - 1)
        direction = self._seg_dir[idx]
        pts = self._seg_origin[idx] + (arc_s - self._seg_start[idx])[:, None] * direction
        if s[-1] >= self.length:
            pts[arc_s >= self.length] = self._points[-1]
        return pts, direction

    def _tangent(self, s: float) -> np.ndarray:
        if self._seg_len.size == 0:
            return np.zeros(self.dim)
        return self._seg_dir[self._segment(s)]

    def _profile(self, s0: float, v0: float, n: int,
                 dt: float) -> tuple[list[float], list[float]]:
        """Arc length (m) and speed (m/s) at ``(k + 1) dt``, k < n, of the profile from ``s0``.

        Scalar arithmetic: ``n`` is the NMPC horizon (tens of samples), where NumPy's per-call
        overhead would dominate.
        """
        a, length = self.a_ref, self.length
        dist = max(length - s0, 0.0)  # m to go
        v0 = min(v0, self.v_cruise, math.sqrt(2.0 * a * dist))
        v_peak = min(self.v_cruise, math.sqrt(a * dist + 0.5 * v0 * v0))
        d_acc = (v_peak * v_peak - v0 * v0) / (2.0 * a)  # m
        d_dec = v_peak * v_peak / (2.0 * a)  # m
        t1 = (v_peak - v0) / a  # s, end of the ramp
        t2 = t1 + (max(dist - d_acc - d_dec, 0.0) / v_peak if v_peak > 0.0 else 0.0)
        t3 = t2 + v_peak / a  # s, at rest on the goal
        s_out: list[float] = []
        v_out: list[float] = []
        for k in range(1, n + 1):
            t = dt * k  # s
            if t < t1:  # ramp
                s, v = s0 + v0 * t + 0.5 * a * t * t, v0 + a * t
            elif t < t2:  # cruise
                s, v = s0 + d_acc + v_peak * (t - t1), v_peak
            elif t < t3:  # brake
                tau = t - t2
                s, v = s0 + dist - d_dec + v_peak * tau - 0.5 * a * tau * tau, v_peak - a * tau
            else:  # at rest on the goal
                s, v = length, 0.0
            s_out.append(min(s, length))
            v_out.append(max(v, 0.0))
        return s_out, v_out
