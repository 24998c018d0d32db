"""Plots of a mission recording (matplotlib, Agg canvas: no display needed).

:func:`plot_trajectory` draws the field: obstacles as circles at true scale, the targets
numbered in visiting order, the dock, every planned APF leg (dashed) and the flown
trajectory (odometry). A 2D world gets the x-y plane; a 3D world the x-y and x-z projections
(a sphere projects to a circle of the same radius).
"""
from __future__ import annotations

import os
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
import numpy as np

from debris_mission.metrics import Recording, TopicNames, load_recording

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


def plot_trajectory(bag_dir: str | os.PathLike, png_path: str | os.PathLike,
                    topics: TopicNames | None = None, title: str | None = None) -> Path:
    """Draw the field and the flown trajectory of a recording into ``png_path``; return it."""
    rec = load_recording(bag_dir, topics)
    projections = [(0, 1)] if rec.dim == 2 else [(0, 1), (0, 2)]
    fig = Figure(figsize=FIGSIZE_2D_IN if rec.dim == 2 else FIGSIZE_3D_IN, dpi=DPI)
    FigureCanvasAgg(fig)
    for n, (i, j) in enumerate(projections, start=1):
        ax = fig.add_subplot(1, len(projections), n)
        _draw_projection(ax, rec, i, j)
        if len(projections) > 1:
            ax.set_title(f'{AXIS_NAMES[i]}-{AXIS_NAMES[j]} projection')
    where = '/'.join(Path(bag_dir).resolve().parts[-2:])   # e.g. <run folder>/bag
    fig.suptitle(title if title is not None else f'Mission trajectory: {where}')
    fig.tight_layout()
    out = Path(png_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format='png')
    return out
