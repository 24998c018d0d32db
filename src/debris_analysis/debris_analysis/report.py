"""Plain-text tables of mission metrics (:func:`format_table`, :func:`format_comparison`).

The rows are the keys of :func:`debris_analysis.metrics.metrics_from_recording` (defined in
``debris_analysis.metrics``): the mission section, then the paper's eight metrics.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

METRICS_FILE = 'metrics.json'  # written next to the bag by analyze and the launcher

MISSION_ROWS = (  # (key, label, unit): the table of format_table
    ('success', 'success', ''),
    ('recording_complete', 'recording complete', ''),
    ('final_state', 'final state', ''),
    ('targets_visited', 'targets visited', ''),
    ('targets_total', 'targets total', ''),
    ('returned_to_dock', 'returned to dock', ''),
    ('dock_distance_m', 'distance to dock at end', 'm'),
    ('dock_distance_last_m', 'distance to dock when stopped', 'm'),
    ('collisions', 'collisions (samples inside)', ''),
    ('min_clearance_m', 'min clearance', 'm'),
    ('delta_v_mps', 'delta-v', 'm/s'),
    ('path_length_m', 'path length', 'm'),
    ('mission_time_s', 'mission time (sim)', 's'),
    ('wall_time_s', 'wall time', 's'),
    ('nmpc_solve_ms', 'NMPC solve median / p99', 'ms'),
    ('nmpc_latency_ms', 'NMPC latency median / p99', 'ms'),
    ('nmpc_fallbacks', 'NMPC fallbacks', ''),
    ('legs_planned', 'legs planned', ''),
)
PAPER_ROWS = (
    ('path_length_m', 'path length', 'm'),
    ('fuel', 'fuel (delta-v)', 'm/s'),
    ('smoothness', 'smoothness', 'm^2/s^4'),
    ('total_time_s', 'total time', 's'),
    ('max_acceleration_mps2', 'max acceleration', 'm/s^2'),
    ('max_deceleration_mps2', 'max deceleration', 'm/s^2'),
    ('waypoints', 'waypoints', ''),
    ('total_curvature_rad', 'total curvature', 'rad'),
)


def format_value(value: Any) -> str:
    """Format one metric for a table: '-' for None, yes/no, floats to 6 significant digits."""
    if value is None:
        return '-'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, dict):
        return ' / '.join(format_value(value.get(k)) for k in ('median', 'p99'))
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


def format_table(metrics: Mapping[str, Any]) -> str:
    """Return the metrics as a two-section plain-text table (mission, paper's eight)."""
    return format_comparison([metrics], ['value'])


def format_comparison(metrics: Sequence[Mapping[str, Any]], labels: Sequence[str]) -> str:
    """Return the metrics of several runs side by side, one column per run (``labels``)."""
    if len(metrics) != len(labels):
        raise ValueError('give one label per metrics mapping')
    lines = []
    tables = (('mission', MISSION_ROWS, None), ('paper metrics', PAPER_ROWS, 'paper'))
    for title, rows, section in tables:
        sources = [m if section is None else m.get(section, {}) for m in metrics]
        body = [(label, [format_value(src.get(key)) for src in sources], unit)
                for key, label, unit in rows if any(key in src for src in sources)]
        width = max([len(r[0]) for r in body] + [len(title)])
        cols = [max([len(lab)] + [len(r[1][k]) for r in body]) for k, lab in enumerate(labels)]
        header = '  '.join(f'{lab:>{w}}' for lab, w in zip(labels, cols))
        lines.append(f'{title:<{width}}  ' + header + '  unit')
        lines.append(f'{"-" * width}  ' + '  '.join('-' * w for w in cols) + '  ----')
        for label, values, unit in body:
            lines.append((f'{label:<{width}}  ' + '  '.join(f'{v:>{w}}' for v, w in
                                                            zip(values, cols))
                          + f'  {unit}').rstrip())
        lines.append('')
    return '\n'.join(lines).rstrip('\n')
