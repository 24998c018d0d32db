r"""Mission metrics computed from a recording (a bag folder), never from in-memory state.

The metrics are computed from a :class:`~debris_analysis.recording.Recording`, decoded from
the bag by :func:`debris_analysis.recording.load_recording` (see there how): times ``t`` are
sim time (``header.stamp``), wall times are MCAP log times (receive time); positions,
velocities and accelerations are 3-vectors in the map frame. Odometry samples and commands
are the recording's (distinct stamps), command ``k`` being ``a_k`` at ``t_k``.

| key | definition |
|---|---|
| `targets_total` | poses of the last `/debris/targets` minus the dock at both ends |
| `targets_visited` | `targets_visited` of the last `/mission/status` |
| `targets_reached_odom` | targets with an odometry sample within `capture_radius_m` (check) |
| `final_state` | `state` of the last `/mission/status` |
| `returned_to_dock` | final state `COMPLETE` and `dock_distance_m` <= `capture_radius_m` |
| `dock_distance_m` | odometry position at the end of the flight (+) to the dock, m |
| `dock_distance_last_m` | last odometry position (after the hold at the dock) to the dock, m |
| `collisions` | odometry samples strictly inside any sphere of `/debris/obstacles` |
| `min_clearance_m` | min over samples and spheres of \|p - c\| - r, m (negative inside) |
| `delta_v_mps` | sum of \|a_k\| (t_{k+1} - t_k) up to COMPLETE (+), m/s |
| `path_length_m` | sum of \|p_{i+1} - p_i\| over the odometry samples up to COMPLETE (+), m |
| `mission_time_s` | sim time, first command to first `COMPLETE` status (*), s |
| `wall_time_s` | log (receive) time between the same two messages, s |
| `nmpc_solve_ms` | median and p99 of `solve_ms` of `/nmpc/status` (**) |
| `nmpc_latency_ms` | median and p99 of `latency_ms` of `/nmpc/status` (**) |
| `nmpc_steps` | number of `nmpc` statuses (control steps) |
| `nmpc_fallbacks` | control steps whose `fallback` names a fallback (not '' / false) |
| `nmpc_max_slack_m` | max of `max_slack_m` (keep-out constraint violation), m |
| `legs_planned` | `/planner/path` messages (one per planned leg) |
| `recording_complete` | the world, commands and statuses cover the odometry span (below) |
| `recording_problems` | what is missing, one line each (empty when complete) |
| `success` | all targets visited, returned to the dock, zero collisions, complete recording |

A recording is complete (:func:`recording_problems`) when it holds the world (targets and
obstacles: latched topics, recorded once), when the commands start within ``LATE_PERIODS``
command periods of the first planned leg's stamp and the mission statuses within as many
odometry periods of the first odometry sample, when both streams reach the end of the flight,
and when nothing is missing in between. In between, a stream's publisher counts what it sends
(``seq`` of the mission and NMPC statuses; a restarted node starts again at 1): a jump in the
recorded sequence is a loss, an NMPC status whose command (same stamp) is not recorded is a
loss, and a status that answers an odometry sample the bag does not hold is a loss; a pause of
the publisher itself (an odometry dropout, a killed and restarted node) is not. Recordings
without ``seq`` (older versions) fall back to a gap rule: no hole longer than
``GAP_PERIODS`` periods and ``MIN_GAP_S``. A bag that lost messages (a recorder that joined
late, stopped early or dropped under load) is reported as incomplete, and a mission is never
a success from it.

(+) the flight ends at the COMPLETE instant (the graph holds at the dock until it is
stopped); without a COMPLETE status, at the last odometry sample. The dock is the first pose
of the targets; `dock_distance_m` is taken at the sample the COMPLETE status answered (the one
the planner's capture rule judged), so the live outcome and the bag judge the same sample (a
bag that lost it: the first sample after it, the hold at the dock; it is incomplete then).
Collisions and clearance use every sample.
(*) the COMPLETE status' `odom_stamp` value (integer ns), else its header stamp; a mission
that never completes is timed to its last odometry sample. (**) p99: 99th percentile, linear
interpolation between samples (numpy's default).

The paper's eight metrics (section V, Table I), under `paper`:

| key | definition |
|---|---|
| `path_length_m` | as `path_length_m`, m |
| `fuel` | as `delta_v_mps` (fuel mass is proportional to delta-v for one thruster), m/s |
| `smoothness` | sum of \|a_{k+1} - a_k\|^2 over consecutive commands (eq. 8 term), m^2/s^4 |
| `total_time_s` | as `mission_time_s`, s |
| `max_acceleration_mps2` | max over commands of max(0, a_k . v/\|v\|), m/s^2 (***) |
| `max_deceleration_mps2` | max over commands of max(0, -a_k . v/\|v\|), m/s^2 (***) |
| `waypoints` | number of odometry samples |
| `total_curvature_rad` | sum of turning angles between consecutive displacements, rad (****) |

(***) v: odometry velocity at t_k (the last sample at or before it); samples with v = 0 are
skipped. (****) displacements shorter than `CURVATURE_MIN_SEGMENT_M` (1e-6 m) are dropped;
the angle between segments d1, d2 is atan2(\|d1 x d2\|, d1 . d2).
"""
from __future__ import annotations

import dataclasses
import math
import os
from typing import Mapping

import numpy as np

from debris_core.geometry import path_length
from debris_analysis.recording import load_recording, Recording, StatusSample, TopicNames
from debris_core.geometry import as_xyz
from debris_core.topics import STATE_COMPLETE
from debris_core.units import NS_PER_S

CURVATURE_MIN_SEGMENT_M = 1e-6   # m, shorter displacements carry no direction
SPEED_EPS_MPS = 1e-9             # m/s, below this the velocity direction is undefined
PERCENTILE = 99.0
NO_FALLBACK = ('', 'false', '0', 'no', 'none')  # `fallback` values meaning the solver was used
LATE_PERIODS = 3.0   # commands or statuses starting later than this many periods: lost
GAP_PERIODS = 10.0   # a hole of this many periods in the commands or statuses: lost
STAMP_MATCH_S = 1e-6  # s, two stamps this close are the same stamp (float s of int ns)
MIN_GAP_S = 1.0      # s, and at least this long (odometry dropouts are not recording losses)


def _float(values: Mapping[str, str], key: str) -> float | None:
    try:
        v = float(values[key])
    except (KeyError, ValueError, TypeError):
        return None
    return v if math.isfinite(v) else None


def status_values(samples: list[StatusSample], key: str) -> list[float]:
    """The finite values of ``key`` in status samples (missing or bad values skipped)."""
    return [v for v in (_float(s.values, key) for s in samples) if v is not None]


def sample_clearance(rec: Recording) -> np.ndarray:
    """Distance of each odometry sample to the nearest obstacle surface (N,), m."""
    if len(rec.obstacle_radii) == 0 or len(rec.odom_p) == 0:
        return np.zeros(0)
    dist = np.linalg.norm(rec.odom_p[:, None, :] - rec.obstacle_centers[None], axis=2)
    return np.min(dist - rec.obstacle_radii[None], axis=1)


def _int(values: Mapping[str, str], key: str) -> int | None:
    v = _float(values, key)
    return int(round(v)) if v is not None else None


def _int_value(values: Mapping[str, str], key: str) -> int | None:
    """Parse an integer key-value (``odom_stamp``, ``path_stamp`` in ns; ``seq``)."""
    try:
        return int(str(values[key]).strip())
    except (KeyError, ValueError):
        return None


def median_p99(samples: list[float]) -> dict[str, float | None]:
    """Median and 99th percentile of ``samples`` (None for both when there are none)."""
    if len(samples) == 0:
        return {'median': None, 'p99': None}
    a = np.asarray(samples, dtype=float)
    return {'median': float(np.median(a)), 'p99': float(np.percentile(a, PERCENTILE))}


def total_curvature(points: np.ndarray, min_segment: float = CURVATURE_MIN_SEGMENT_M) -> float:
    """Return the sum of turning angles (rad) between consecutive segments > ``min_segment``."""
    d = np.diff(np.asarray(points, dtype=float), axis=0)
    d = d[np.linalg.norm(d, axis=1) > min_segment] if len(d) else d
    if len(d) < 2:
        return 0.0
    d3 = as_xyz(d)
    cross = np.linalg.norm(np.cross(d3[:-1], d3[1:]), axis=1)
    dot = np.sum(d3[:-1] * d3[1:], axis=1)
    return float(np.sum(np.arctan2(cross, dot)))


def held_delta_v(t: np.ndarray, a: np.ndarray, t_end: float) -> float:
    """Return the integral of |a| dt, each command held to the next, the last to ``t_end``."""
    t = np.asarray(t, dtype=float)
    if len(t) == 0:
        return 0.0
    dt = np.diff(np.append(t, max(t_end, t[-1])))
    return float(np.sum(np.linalg.norm(np.asarray(a, dtype=float), axis=1) * dt))


def smoothness(a: np.ndarray) -> float:
    """Return the sum of |a_{k+1} - a_k|^2 over consecutive commands (eq. 8 term)."""
    a = np.asarray(a, dtype=float)
    if len(a) < 2:
        return 0.0
    return float(np.sum(np.diff(a, axis=0) ** 2))


def along_track(rec: Recording) -> np.ndarray:
    """Return a_k . v/|v| per command, v the last odometry velocity at or before t_k."""
    if len(rec.cmd_t) == 0 or len(rec.odom_t) == 0:
        return np.zeros(0)
    idx = np.searchsorted(rec.odom_t, rec.cmd_t, side='right') - 1
    valid = idx >= 0
    v = rec.odom_v[np.clip(idx, 0, None)]
    speed = np.linalg.norm(v, axis=1)
    valid &= speed > SPEED_EPS_MPS
    return np.sum(rec.cmd_a[valid] * v[valid], axis=1) / speed[valid]


def _window(rec: Recording, t_end: float) -> Recording:
    """The odometry up to ``t_end`` (s) and the commands before it."""
    k_odom = rec.odom_t <= t_end
    k_cmd = rec.cmd_t < t_end
    if not np.any(k_odom):
        return rec
    return dataclasses.replace(
        rec, odom_t=rec.odom_t[k_odom], odom_p=rec.odom_p[k_odom], odom_v=rec.odom_v[k_odom],
        odom_log_ns=rec.odom_log_ns[k_odom], cmd_t=rec.cmd_t[k_cmd], cmd_a=rec.cmd_a[k_cmd],
        cmd_log_ns=rec.cmd_log_ns[k_cmd])


def recording_problems(rec: Recording, t_end: float | None = None) -> list[str]:
    """What a recording misses against its own odometry span (empty: complete), one line each.

    ``t_end`` (s) ends the checked span (the COMPLETE instant; default the last odometry).
    """
    problems = []
    if len(rec.odom_t) == 0:
        return ['no odometry']
    if rec.dock is None:
        problems.append('no /debris/targets message (the world is missing)')
    if not rec.obstacles_recorded:
        problems.append('no /debris/obstacles message (the world is missing)')
    end = float(rec.odom_t[-1]) if t_end is None else float(t_end)
    odom_period = float(np.median(np.diff(rec.odom_t))) if len(rec.odom_t) > 1 else 0.0
    status_t = np.array(sorted({_int_value(s.values, 'odom_stamp') or 0
                                for s in rec.mission}), dtype=float) / NS_PER_S
    mission_seq = _sequence_problems('mission statuses', rec.mission)
    if len(status_t) == 0:
        problems.append('no /mission/status message')
    else:
        problems += _coverage('mission statuses', status_t, float(rec.odom_t[0]), end,
                              odom_period, counted=mission_seq is not None)
        problems += mission_seq or []
        problems += _unrecorded_odometry(rec, status_t, end)
    planned = [_int_value(s.values, 'path_stamp') for s in rec.mission]
    planned = [p for p in planned if p is not None and p >= 0]
    if planned:
        first_leg = min(planned) / NS_PER_S
        if len(rec.cmd_t) == 0:
            problems.append(f'no command although a leg was planned at {first_leg:.2f} s')
        else:
            nmpc_seq = _sequence_problems('NMPC statuses', rec.nmpc) if rec.nmpc else None
            period = float(np.median(np.diff(rec.cmd_t))) if len(rec.cmd_t) > 1 else 0.0
            problems += _coverage('commands', rec.cmd_t, first_leg, end, period,
                                  counted=nmpc_seq is not None)
            if nmpc_seq is not None:
                problems += nmpc_seq + _unrecorded_commands(rec, end)
    return problems


def _sequence_problems(what: str, samples: list[StatusSample]) -> list[str] | None:
    """Losses seen in the publishers' ``seq`` counts (None: the statuses carry none)."""
    seqs = [_int_value(s.values, 'seq') for s in sorted(samples, key=lambda s: s.log_ns)]
    if not seqs or any(q is None or q <= 0 for q in seqs):
        return None
    out = []
    if seqs[0] > 1:   # the publisher sent some before the first one recorded
        out.append(f'{what}: the first {seqs[0] - 1} not recorded (the first recorded is seq '
                   f'{seqs[0]})')
    lost, first_at = 0, None
    for k in range(1, len(seqs)):
        jump = seqs[k] - seqs[k - 1] - 1
        if jump > 0:   # (a smaller seq: a restarted publisher, nothing lost)
            lost += jump
            first_at = seqs[k - 1] if first_at is None else first_at
    if lost:
        out.append(f'{what}: {lost} missing from the publishers\' sequence (first after '
                   f'seq {first_at})')
    return out


def _unrecorded_odometry(rec: Recording, status_t: np.ndarray, end: float) -> list[str]:
    """Statuses that answer odometry samples the bag does not hold."""
    answered = status_t[(status_t <= end) & (status_t > 0)]
    missing = answered[~_held(rec.odom_t, answered)]
    if len(missing):
        return [f'odometry: {len(missing)} samples answered by a status are not recorded '
                f'(first at {missing[0]:.2f} s)']
    return []


def _unrecorded_commands(rec: Recording, end: float) -> list[str]:
    """NMPC statuses whose command (same stamp) the bag does not hold."""
    sent = np.array(sorted({s.t_s for s in rec.nmpc if s.t_s < end}), dtype=float)
    missing = sent[~_held(rec.cmd_t, sent)]
    if len(missing):
        return [f'commands: {len(missing)} sent (their NMPC status is recorded) are not '
                f'recorded (first at {missing[0]:.2f} s)']
    return []


def _held(stamps_s: np.ndarray, wanted_s: np.ndarray) -> np.ndarray:
    """Which of ``wanted_s`` are in ``stamps_s`` (s; equal within STAMP_MATCH_S, as both come
    from integer-ns stamps through float seconds)."""
    held = np.sort(np.asarray(stamps_s, dtype=float))
    wanted = np.asarray(wanted_s, dtype=float)
    if len(held) == 0:
        return np.zeros(len(wanted), dtype=bool)
    k = np.searchsorted(held, wanted)
    below = held[np.clip(k - 1, 0, len(held) - 1)]
    above = held[np.clip(k, 0, len(held) - 1)]
    return np.minimum(np.abs(wanted - below), np.abs(above - wanted)) <= STAMP_MATCH_S


def _coverage(what: str, stamps: np.ndarray, start: float, end: float,
              period: float, counted: bool = False) -> list[str]:
    """Problems of a stream that should cover [start, end] every ``period`` seconds.

    ``counted``: its publisher's ``seq`` shows the losses at the start and inside (a late
    first message is then the publisher waiting, not a loss), so only the end is checked.
    """
    out = []
    late = max(LATE_PERIODS * period, 1e-9)
    if not counted and stamps[0] > start + late:
        out.append(f'{what} start at {stamps[0]:.2f} s, the span at {start:.2f} s '
                   f'({stamps[0] - start:.2f} s missing)')
    inside = stamps[stamps <= end + late]
    if not counted and len(inside) > 1:
        holes = np.diff(inside)
        k = int(np.argmax(holes))
        if holes[k] > max(GAP_PERIODS * period, MIN_GAP_S):
            out.append(f'{what} have a {holes[k]:.2f} s gap after {inside[k]:.2f} s')
    if len(inside) and inside[-1] < end - max(GAP_PERIODS * period, MIN_GAP_S):
        out.append(f'{what} end at {inside[-1]:.2f} s, the span at {end:.2f} s')
    return out


def failed_criteria(metrics: Mapping) -> list[str]:
    """Why ``metrics`` (of :func:`metrics_from_recording`) say no success, one phrase each.

    The success rule itself: ``success`` is True exactly when this is empty (all targets
    visited, back at the dock, no collision, a complete recording).
    """
    out = []
    total, visited = metrics.get('targets_total') or 0, metrics.get('targets_visited') or 0
    if total <= 0:
        out.append('no targets in the recording')
    elif visited < total:
        out.append(f'{visited} of {total} targets visited')
    if not metrics.get('returned_to_dock'):
        distance, capture = metrics.get('dock_distance_m'), metrics.get('capture_radius_m')
        if distance is None or capture is None:
            out.append('not back at the dock (no dock or capture radius in the recording)')
        else:
            out.append(f'not back at the dock ({distance:.3f} m from it at the end, capture '
                       f'radius {capture:g} m, final state {metrics.get("final_state")})')
    if metrics.get('collisions'):
        out.append(f'{metrics["collisions"]} odometry samples inside an obstacle')
    problems = metrics.get('recording_problems') or []
    if problems:
        out.append(f'the recording is incomplete ({problems[0]})')
    return out


def compute_metrics(bag_dir: str | os.PathLike, topics: TopicNames | None = None) -> dict:
    """Return the mission metrics of a recording (see the module docstring for definitions)."""
    return metrics_from_recording(load_recording(bag_dir, topics), str(bag_dir))


def metrics_from_recording(rec: Recording, source: str = '<recording>',
                           check_recording: bool = True) -> dict:
    """Return the mission metrics of a decoded :class:`Recording` (or one filled in memory).

    The one implementation behind :func:`compute_metrics`; the headless mission loop
    (``debris_eval.headless``) fills a :class:`Recording` from its arrays and calls this,
    so the graph and the headless runs are measured by the same code. ``check_recording``
    False skips :func:`recording_problems` (for a synthetic recording that has no status
    stream, e.g. the paper's measure of a planned path).
    """
    if len(rec.odom_t) == 0:
        raise ValueError(f'{source}: the recording has no odometry')
    final = rec.mission[-1].values if rec.mission else {}
    final_state = final.get('state')
    capture = _float(final, 'capture_radius_m')
    complete = next((s for s in rec.mission if s.values.get('state') == STATE_COMPLETE), None)

    # Obstacles: clearance of every sample to every sphere surface.
    clearance = sample_clearance(rec)  # m, per sample
    collisions = int(np.count_nonzero(clearance < 0.0))
    min_clearance = float(np.min(clearance)) if len(clearance) else None

    targets_total = len(rec.targets) if rec.dock is not None else _int(final, 'targets_total')
    targets_total = targets_total or 0
    targets_visited = _int(final, 'targets_visited') or 0
    reached = None
    if capture is not None and len(rec.targets):
        d = np.linalg.norm(rec.odom_p[:, None, :] - rec.targets[None], axis=2)
        reached = int(np.count_nonzero(np.min(d, axis=0) <= capture))

    # Time: first command -> first COMPLETE status (else the last odometry sample).
    t_start = float(rec.cmd_t[0]) if len(rec.cmd_t) else float(rec.odom_t[0])
    log_start = int(rec.cmd_log_ns[0]) if len(rec.cmd_t) else int(rec.odom_log_ns[0])
    if complete is not None:
        stamp_ns = _int_value(complete.values, 'odom_stamp')
        t_end = stamp_ns / NS_PER_S if stamp_ns is not None else complete.t_s
        log_end = complete.log_ns
    else:
        t_end, log_end = float(rec.odom_t[-1]), int(rec.odom_log_ns[-1])

    # At the dock: judged on the sample the planner judged (the COMPLETE status answers it),
    # as the capture rule did live; if the bag lost that sample (then it is incomplete), on the
    # first one after it (the hold at the dock), else the last one. What the chaser did while
    # held there until the graph was stopped is dock_distance_last_m.
    k_end = min(int(np.searchsorted(rec.odom_t, t_end - STAMP_MATCH_S)), len(rec.odom_t) - 1)
    dock_distance = dock_distance_last = None
    if rec.dock is not None:
        dock_distance = float(np.linalg.norm(rec.odom_p[k_end] - rec.dock))
        dock_distance_last = float(np.linalg.norm(rec.odom_p[-1] - rec.dock))
    returned = bool(final_state == STATE_COMPLETE and capture is not None
                    and dock_distance is not None and dock_distance <= capture)
    mission_time = max(0.0, t_end - t_start)
    wall_time = max(0, log_end - log_start) / NS_PER_S

    # The flight: what happened up to COMPLETE (the graph holds at the dock until it is
    # stopped, and that tail is no part of the mission); safety metrics use every sample.
    flight = _window(rec, t_end) if complete is not None else rec
    delta_v = held_delta_v(flight.cmd_t, flight.cmd_a, float(flight.odom_t[-1]))
    length = path_length(flight.odom_p)
    along = along_track(flight)
    solve = status_values(rec.nmpc, 'solve_ms')
    latency = status_values(rec.nmpc, 'latency_ms')
    slack = status_values(rec.nmpc, 'max_slack_m')
    fallbacks = sum(1 for s in rec.nmpc
                    if str(s.values.get('fallback', '')).strip().lower() not in NO_FALLBACK)
    problems = recording_problems(rec, t_end) if check_recording else []
    metrics = {
        'success': False,  # below: no criterion failed (failed_criteria, the one rule)
        'recording_complete': not problems,
        'recording_problems': problems,
        'final_state': final_state,
        'targets_total': int(targets_total),
        'targets_visited': int(targets_visited),
        'targets_reached_odom': reached,
        'returned_to_dock': returned,
        'dock_distance_m': dock_distance,
        'dock_distance_last_m': dock_distance_last,
        'capture_radius_m': capture,
        'collisions': collisions,
        'min_clearance_m': min_clearance,
        'delta_v_mps': delta_v,
        'path_length_m': length,
        'mission_time_s': mission_time,
        'wall_time_s': wall_time,
        'nmpc_solve_ms': median_p99(solve),
        'nmpc_latency_ms': median_p99(latency),
        'nmpc_steps': len(rec.nmpc),
        'nmpc_fallbacks': fallbacks,
        'nmpc_max_slack_m': max(slack) if slack else None,
        'legs_planned': len(rec.legs),
        'legs_total': _int(final, 'legs_total'),
        'odom_samples': int(len(rec.odom_t)),
        'commands': int(len(rec.cmd_t)),
        'paper': {
            'path_length_m': length,
            'fuel': delta_v,
            'smoothness': smoothness(flight.cmd_a),
            'total_time_s': mission_time,
            'max_acceleration_mps2': float(max(0.0, np.max(along))) if len(along) else 0.0,
            'max_deceleration_mps2': float(max(0.0, np.max(-along))) if len(along) else 0.0,
            'waypoints': int(len(flight.odom_t)),
            'total_curvature_rad': total_curvature(flight.odom_p),
        },
    }
    metrics['success'] = not failed_criteria(metrics)
    return metrics
