"""Plots of a mission recording (matplotlib, Agg canvas: no display needed).

:func:`plot_trajectory` draws the field: obstacles as circles at true scale, the targets
numbered in visiting order, the dock, every planned APF leg (dashed) and the flown
trajectory (odometry). A 2D world gets the x-y plane; a 3D world the x-y and x-z projections
(a sphere projects to a circle of the same radius).

The time plots a person looks at after a flight (sim time on the x axis):

* :func:`plot_speed_accel`: speed |v| of the odometry, and the commanded acceleration per
  axis (held until the next command) against the thruster saturation limit +-``a_max``
  (per axis; not in the bag, so a parameter).
* :func:`plot_solve_time`: histogram of the NMPC solve times (log-spaced bins) with the
  median and the 99th percentile.
* :func:`plot_clearance`: distance from the chaser to the nearest obstacle surface
  (negative inside an obstacle).
* :func:`plot_compare_trajectories`: several recordings' flown trajectories over one field.

Every function takes a bag folder (or ``.mcap``) or an already decoded
:class:`~debris_analysis.recording.Recording`, and returns the path of the PNG it wrote.
"""
from __future__ import annotations

import os
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
import numpy as np

from debris_analysis.metrics import PERCENTILE, sample_clearance, status_values
from debris_analysis.recording import load_recording, NMPC_STATUS_NAME, Recording, TopicNames

DPI = 120
FIGSIZE_2D_IN = (7.5, 7.0)      # inches
FIGSIZE_3D_IN = (14.0, 7.0)     # inches
AXIS_NAMES = ('x', 'y', 'z')
OBSTACLE_STYLE = {'facecolor': '0.55', 'edgecolor': '0.25', 'alpha': 0.45, 'linewidth': 1.0}
LEG_STYLE = {'color': 'tab:orange', 'linestyle': '--', 'linewidth': 1.2}
TRAJECTORY_STYLE = {'color': 'tab:blue', 'linestyle': '-', 'linewidth': 1.8}
TARGET_STYLE = {'color': 'tab:red', 'marker': 'o', 's': 45, 'zorder': 5}
DOCK_STYLE = {'color': 'black', 'marker': '*', 's': 180, 'zorder': 6}
MARGIN_M = 0.5                  # m, space around everything drawn
FIGSIZE_TIME_IN = (10.0, 7.0)   # inches, two stacked time plots
FIGSIZE_ONE_IN = (9.0, 5.0)     # inches, one plot
DEFAULT_A_MAX_MPS2 = 0.2        # m/s^2 per axis, the default mission's thruster saturation
AXIS_COLORS = ('tab:blue', 'tab:green', 'tab:purple')
LIMIT_STYLE = {'color': 'tab:red', 'linestyle': '--', 'linewidth': 1.2}
SURFACE_STYLE = {'color': 'tab:red', 'linestyle': '--', 'linewidth': 1.2}
HIST_BINS = 40
CLEARANCE_MIN_SPAN_M = 0.1      # m, smallest y range of the clearance plot
LIMIT_HEADROOM = 1.25           # y range of the acceleration plot, x the limit
HIST_MIN_MS = 1e-3              # ms, solve times are clipped to this for the log bins
LOG_TICKS = (1.0, 2.0, 5.0)     # labelled ticks per decade of the solve-time axis
RUN_LINESTYLES = ('-', '--', '-.', ':')   # overlaid runs stay visible where they coincide
RUN_COLORS = ('tab:blue', 'tab:orange', 'tab:green', 'tab:purple', 'tab:brown',
              'tab:pink', 'tab:olive', 'tab:cyan', 'tab:gray', 'tab:red')
MARGIN_FRACTION = 0.04          # of the drawn extent, if more than MARGIN_M (large fields)


def _draw_projection(ax, rec: Recording, i: int, j: int) -> None:
    """Draw the field projected on axes ``i`` (horizontal) and ``j`` (vertical)."""
    for k, (c, r) in enumerate(zip(rec.obstacle_centers, rec.obstacle_radii)):
        ax.add_patch(Circle((c[i], c[j]), r, label='obstacles' if k == 0 else None,
                            **OBSTACLE_STYLE))
    for k, leg in enumerate(rec.legs):
        if len(leg):
            ax.plot(leg[:, i], leg[:, j], label='planned legs (APF)' if k == 0 else None,
                    **LEG_STYLE)
    if len(rec.odom_p):
        ax.plot(rec.odom_p[:, i], rec.odom_p[:, j], label='flown (odometry)',
                **TRAJECTORY_STYLE)
    if len(rec.targets):
        ax.scatter(rec.targets[:, i], rec.targets[:, j], label='targets (visiting order)',
                   **TARGET_STYLE)
        for n, p in enumerate(rec.targets, start=1):
            ax.annotate(str(n), (p[i], p[j]), textcoords='offset points', xytext=(6, 6),
                        fontsize=10, fontweight='bold', color='tab:red', zorder=7)
    if rec.dock is not None:
        ax.scatter([rec.dock[i]], [rec.dock[j]], label='dock', **DOCK_STYLE)
    _set_limits(ax, rec, i, j)
    ax.set_aspect('equal', adjustable='box')
    ax.set_xlabel(f'{AXIS_NAMES[i]} [m]')
    ax.set_ylabel(f'{AXIS_NAMES[j]} [m]')
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.legend(loc='best', fontsize=8)


def _set_limits(ax, rec: Recording, i: int, j: int) -> None:
    lo, hi = [], []
    for points in [rec.targets, rec.odom_p] + rec.legs:
        if len(points):
            lo.append(points[:, [i, j]].min(axis=0))
            hi.append(points[:, [i, j]].max(axis=0))
    if rec.dock is not None:
        lo.append(rec.dock[[i, j]])
        hi.append(rec.dock[[i, j]])
    if len(rec.obstacle_radii):
        lo.append((rec.obstacle_centers[:, [i, j]] - rec.obstacle_radii[:, None]).min(axis=0))
        hi.append((rec.obstacle_centers[:, [i, j]] + rec.obstacle_radii[:, None]).max(axis=0))
    if not lo:
        return
    lo_xy, hi_xy = np.min(lo, axis=0), np.max(hi, axis=0)
    center = 0.5 * (lo_xy + hi_xy)
    extent = float(np.max(hi_xy - lo_xy))   # m, same scale on both axes
    half = 0.5 * extent + max(MARGIN_M, MARGIN_FRACTION * extent)
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)


def _load(source: str | os.PathLike | Recording, topics: TopicNames | None) -> Recording:
    return source if isinstance(source, Recording) else load_recording(source, topics)


def bag_label(source: str | os.PathLike | Recording) -> str:
    """Short name of a bag for titles and tables: ``<run folder>/bag`` (last two parts)."""
    if isinstance(source, Recording):
        return 'recording'
    return '/'.join(Path(source).resolve().parts[-2:])


def _save(fig: Figure, png_path: str | os.PathLike) -> Path:
    fig.tight_layout()
    out = Path(png_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format='png')
    return out


def _new_figure(size: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _no_data(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha='center', va='center', fontsize=12,
            color='0.4')


def plot_trajectory(bag_dir: str | os.PathLike | Recording, png_path: str | os.PathLike,
                    topics: TopicNames | None = None, title: str | None = None) -> Path:
    """Draw the field and the flown trajectory of a recording into ``png_path``; return it."""
    rec = _load(bag_dir, topics)
    projections = [(0, 1)] if rec.dim == 2 else [(0, 1), (0, 2)]
    fig = _new_figure(FIGSIZE_2D_IN if rec.dim == 2 else FIGSIZE_3D_IN)
    for n, (i, j) in enumerate(projections, start=1):
        ax = fig.add_subplot(1, len(projections), n)
        _draw_projection(ax, rec, i, j)
        if len(projections) > 1:
            ax.set_title(f'{AXIS_NAMES[i]}-{AXIS_NAMES[j]} projection')
    fig.suptitle(title if title is not None else f'Mission trajectory: {bag_label(bag_dir)}')
    return _save(fig, png_path)


def plot_speed_accel(source: str | os.PathLike | Recording, png_path: str | os.PathLike,
                     a_max: float = DEFAULT_A_MAX_MPS2, topics: TopicNames | None = None,
                     title: str | None = None) -> Path:
    """Speed (odometry) and commanded acceleration per axis with the limit +-``a_max``."""
    if not (np.isfinite(a_max) and a_max > 0):
        raise ValueError(f'a_max must be a finite number > 0, got {a_max!r}')
    rec = _load(source, topics)
    fig = _new_figure(FIGSIZE_TIME_IN)
    ax_v = fig.add_subplot(2, 1, 1)
    ax_a = fig.add_subplot(2, 1, 2, sharex=ax_v)
    if len(rec.odom_t):
        speed = np.linalg.norm(rec.odom_v[:, :rec.dim], axis=1)
        ax_v.plot(rec.odom_t, speed, color='tab:blue', linewidth=1.4, label='|v| (odometry)')
        ax_v.set_ylim(bottom=0.0, top=max(1e-3, 1.1 * float(np.max(speed))))
        ax_v.legend(loc='best', fontsize=9)
    else:
        _no_data(ax_v, 'no odometry')
    ax_v.set_ylabel('speed [m/s]')
    ax_v.set_title('Speed')
    peak = 0.0   # m/s^2, largest commanded component
    if len(rec.cmd_t):
        t_end = max(float(rec.cmd_t[-1]), float(rec.odom_t[-1]) if len(rec.odom_t) else 0.0)
        t = np.append(rec.cmd_t, t_end)   # each command held to the next, the last to the end
        for k in range(rec.dim):
            a = np.append(rec.cmd_a[:, k], rec.cmd_a[-1, k])
            ax_a.step(t, a, where='post', color=AXIS_COLORS[k], linewidth=1.1,
                      label=f'a_{AXIS_NAMES[k]} commanded')
        peak = float(np.max(np.abs(rec.cmd_a[:, :rec.dim])))
        beyond = np.abs(rec.cmd_a[:, :rec.dim]) > a_max * (1 + 1e-9)
        over = int(np.count_nonzero(np.any(beyond, axis=1)))
        ax_a.set_title(f'Commanded acceleration (peak {peak:.3g} m/s\u00b2 per axis; '
                       f'{over} of {len(rec.cmd_t)} commands beyond the limit)')
    else:
        _no_data(ax_a, 'no commands')
        ax_a.set_title('Commanded acceleration')
    ax_a.axhline(a_max, label=f'saturation \u00b1{a_max:g} m/s\u00b2 (per axis)',
                 **LIMIT_STYLE)
    ax_a.axhline(-a_max, **LIMIT_STYLE)
    bound = LIMIT_HEADROOM * max(a_max, peak)
    ax_a.set_ylim(-bound, bound)
    ax_a.set_xlabel('sim time t [s]')
    ax_a.set_ylabel('acceleration [m/s\u00b2]')
    ax_a.legend(loc='best', fontsize=9, ncol=2)
    for ax in (ax_v, ax_a):
        ax.grid(True, linewidth=0.4, alpha=0.6)
    fig.suptitle(title if title is not None else f'Speed and acceleration: {bag_label(source)}')
    return _save(fig, png_path)


def plot_solve_time(source: str | os.PathLike | Recording, png_path: str | os.PathLike,
                    topics: TopicNames | None = None, title: str | None = None) -> Path:
    """Histogram of the NMPC solve times (``solve_ms`` of /nmpc/status), log-spaced bins."""
    rec = _load(source, topics)
    solve = np.asarray(status_values(rec.nmpc, 'solve_ms'))
    fig = _new_figure(FIGSIZE_ONE_IN)
    ax = fig.add_subplot(1, 1, 1)
    if len(solve):
        clipped = np.maximum(solve, HIST_MIN_MS)
        lo, hi = float(np.min(clipped)), float(np.max(clipped))
        hi = hi if hi > lo else lo * 10.0
        bins = np.geomspace(lo, hi, HIST_BINS + 1)
        ax.hist(clipped, bins=bins, color='tab:blue', alpha=0.8, edgecolor='white',
                linewidth=0.5, label=f'{len(solve)} control steps')
        ax.set_xscale('log')
        ax.xaxis.set_major_locator(LogLocator(base=10.0, subs=LOG_TICKS))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f'{v:g}'))
        ax.xaxis.set_minor_formatter(NullFormatter())
        median, p99 = float(np.median(solve)), float(np.percentile(solve, PERCENTILE))
        ax.axvline(median, color='black', linewidth=1.5, label=f'median {median:.3g} ms')
        ax.axvline(p99, color='tab:red', linestyle='--', linewidth=1.5,
                   label=f'p{PERCENTILE:g} {p99:.3g} ms')
        ax.axvline(hi, color='0.4', linestyle=':', linewidth=1.2, label=f'max {hi:.3g} ms')
        ax.legend(loc='upper right', fontsize=9)
    else:
        _no_data(ax, f'no {NMPC_STATUS_NAME} status with solve_ms')
    ax.set_xlabel('solve time per control step [ms] (log scale)')
    ax.set_ylabel('control steps')
    ax.grid(True, which='both', linewidth=0.4, alpha=0.5)
    fig.suptitle(title if title is not None else f'NMPC solve time: {bag_label(source)}')
    return _save(fig, png_path)


def plot_clearance(source: str | os.PathLike | Recording, png_path: str | os.PathLike,
                   topics: TopicNames | None = None, title: str | None = None) -> Path:
    """Clearance to the nearest obstacle surface against sim time (negative = inside)."""
    rec = _load(source, topics)
    c = sample_clearance(rec)
    fig = _new_figure(FIGSIZE_ONE_IN)
    ax = fig.add_subplot(1, 1, 1)
    if len(c):
        ax.plot(rec.odom_t, c, color='tab:blue', linewidth=1.4, label='nearest surface')
        if np.any(c < 0.0):
            ax.fill_between(rec.odom_t, c, 0.0, where=c < 0.0, color='tab:red', alpha=0.35,
                            interpolate=True, label='inside an obstacle')
        k = int(np.argmin(c))
        ax.plot([rec.odom_t[k]], [c[k]], 'o', color='black', zorder=5,
                label=f'minimum {c[k]:.3g} m at t = {rec.odom_t[k]:.1f} s')
        span = max(float(np.max(c)) - min(0.0, float(np.min(c))), CLEARANCE_MIN_SPAN_M)
        ax.set_ylim(min(0.0, float(np.min(c))) - 0.08 * span, float(np.max(c)) + 0.08 * span)
        ax.axhline(0.0, label='obstacle surface', **SURFACE_STYLE)
        ax.legend(loc='best', fontsize=9)
    else:
        _no_data(ax, 'no odometry or no obstacles')
    ax.set_xlabel('sim time t [s]')
    ax.set_ylabel('clearance [m]')
    ax.grid(True, linewidth=0.4, alpha=0.6)
    fig.suptitle(title if title is not None else
                 f'Clearance to the nearest obstacle: {bag_label(source)}')
    return _save(fig, png_path)


def plot_compare_trajectories(sources: list, labels: list[str], png_path: str | os.PathLike,
                              topics: TopicNames | None = None,
                              title: str | None = None) -> Path:
    """Overlay the flown trajectories of several recordings on the first one's field."""
    if not sources or len(sources) != len(labels):
        raise ValueError('give one label per recording (and at least one recording)')
    recs = [_load(s, topics) for s in sources]
    dim = max(r.dim for r in recs)
    projections = [(0, 1)] if dim == 2 else [(0, 1), (0, 2)]
    fig = _new_figure(FIGSIZE_2D_IN if dim == 2 else FIGSIZE_3D_IN)
    field = Recording(dock=recs[0].dock, targets=recs[0].targets,
                      obstacle_centers=recs[0].obstacle_centers,
                      obstacle_radii=recs[0].obstacle_radii)
    for n, (i, j) in enumerate(projections, start=1):
        ax = fig.add_subplot(1, len(projections), n)
        _draw_projection(ax, field, i, j)
        for k, (rec, label) in enumerate(zip(recs, labels)):
            if len(rec.odom_p):
                ax.plot(rec.odom_p[:, i], rec.odom_p[:, j],
                        color=RUN_COLORS[k % len(RUN_COLORS)],
                        linestyle=RUN_LINESTYLES[k % len(RUN_LINESTYLES)], linewidth=1.8,
                        alpha=0.85, label=label)
        everything = Recording(dock=field.dock, targets=field.targets,
                               obstacle_centers=field.obstacle_centers,
                               obstacle_radii=field.obstacle_radii,
                               odom_p=np.vstack([r.odom_p for r in recs]))
        _set_limits(ax, everything, i, j)
        ax.legend(loc='best', fontsize=8)
        if len(projections) > 1:
            ax.set_title(f'{AXIS_NAMES[i]}-{AXIS_NAMES[j]} projection')
    fig.suptitle(title if title is not None else f'{len(recs)} flights compared')
    return _save(fig, png_path)
