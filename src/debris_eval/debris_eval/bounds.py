"""The rest-to-rest delta-v of a flight's own legs: :func:`rest_to_rest_delta_v`, summed.

This is not the mission's floor: it is the bang-coast-bang cost of each leg's flown path
length in its flown time, from rest to rest. Under the mission's capture rule a leg ends
anywhere in the capture ball at a small speed, and a shorter path than the flown one may
exist, so a flight can go below it; the floor is the minimum-fuel trajectory
(:mod:`debris_eval.optimum`).

A rest-to-rest transfer over distance ``d`` in time ``T`` needs at least ``2 d / T`` of
delta-v (two impulses); with ``|a| <= a_max`` at least ``a_max T - sqrt(a_max^2 T^2 - 4 a_max
d)`` (bang-coast-bang). :func:`flown_path_bound` sums it over the flown legs (flown path
length and time between captures). The per-axis thruster box ``|a_i| <= a_max`` allows
``|a|`` up to ``a_max sqrt(dim)``, so that is the ``a_max`` of the bound (a bound computed
with a smaller norm would be too high). The legs start and end at the capture speed
(<= 0.05 m/s), not exactly at rest: the bound is the issue's rest-to-rest one;
``boundary_speed_mps`` reports the speeds that make it so.
"""
from __future__ import annotations

import math

import numpy as np

from debris_core.geometry import path_length
from debris_eval.headless import Flight


def rest_to_rest_delta_v(distance_m: float, duration_s: float,
                         a_max: float | None = None) -> float:
    """Minimum delta-v (m/s) of a rest-to-rest transfer over ``distance_m`` in ``duration_s``.

    ``a_max=None``: unbounded acceleration, ``2 d / T``. Else ``|a| <= a_max`` (m/s^2):
    ``a_max T - sqrt(a_max^2 T^2 - 4 a_max d)``; ValueError if ``a_max T^2 < 4 d`` (the
    transfer is impossible in that time).
    """
    d, big_t = float(distance_m), float(duration_s)
    if not math.isfinite(d) or d < 0.0:
        raise ValueError(f'distance_m must be a finite number >= 0, got {distance_m!r}')
    if not math.isfinite(big_t) or big_t <= 0.0:
        raise ValueError(f'duration_s must be a finite number > 0, got {duration_s!r}')
    if a_max is None:
        return 2.0 * d / big_t
    a = float(a_max)
    if not math.isfinite(a) or a <= 0.0:
        raise ValueError(f'a_max must be None or a finite number > 0, got {a_max!r}')
    disc = (a * big_t) ** 2 - 4.0 * a * d
    if disc < 0.0:
        raise ValueError(f'a rest-to-rest transfer of {d:g} m in {big_t:g} s needs '
                         f'|a| >= {4.0 * d / big_t ** 2:g} m/s^2 > a_max = {a:g}')
    return a * big_t - math.sqrt(disc)


def flown_path_bound(flight: Flight, a_max_box: float) -> dict:
    """Sum of the per-leg rest-to-rest delta-v over the legs the flight completed.

    Leg ``k`` runs from the capture of the previous goal (the start for leg 0) to its own
    capture; ``d`` is the flown (odometry) path length, ``T`` the time between the two.
    ``a_max_box`` is the per-axis bound; the norm bound ``a_max_box sqrt(dim)`` is used.
    """
    a_norm = float(a_max_box) * math.sqrt(flight.dim)
    bounds = [0] + list(flight.capture_idx)
    pos = flight.x[:, :flight.dim]
    speed = np.linalg.norm(flight.x[:, flight.dim:], axis=1)
    unbounded, bounded, infeasible = [], [], 0
    for i0, i1 in zip(bounds[:-1], bounds[1:]):
        d = path_length(pos[i0:i1 + 1])
        big_t = float(flight.t[i1] - flight.t[i0])
        unbounded.append(rest_to_rest_delta_v(d, big_t))
        try:
            bounded.append(rest_to_rest_delta_v(d, big_t, a_norm))
        except ValueError:  # only possible thanks to non-zero boundary speeds
            bounded.append(unbounded[-1])
            infeasible += 1
    return {
        'rest_to_rest_mps': float(sum(bounded)),
        'rest_to_rest_unbounded_mps': float(sum(unbounded)),
        'per_leg_mps': [float(v) for v in bounded],
        'a_max_norm_mps2': a_norm,
        'legs': len(bounded),
        'legs_infeasible_at_rest': infeasible,
        'boundary_speed_mps': float(np.sum(speed[list(flight.capture_idx)])) if
        flight.capture_idx else 0.0,
    }


__all__ = ['rest_to_rest_delta_v', 'flown_path_bound']
