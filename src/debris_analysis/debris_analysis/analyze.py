"""``analyze BAG_DIR [--out DIR]``: metrics table, ``metrics.json`` and the plots of a flight.

Reads any recording of the graph (a rosbag2 bag folder, or an ``.mcap`` file), prints the
metrics table and writes into ``--out`` (default: the folder that holds the bag, i.e. next to
the recording):

* ``metrics.json``: the metrics (:func:`debris_analysis.metrics.compute_metrics`'s code);
* ``trajectory.png``: the field with obstacles, targets, the APF legs and the flown path;
* ``speed_accel.png``: speed, and commanded acceleration per axis against the saturation
  limit ``--a-max`` (m/s^2; default 0.2, the default mission's; it is not in the bag);
* ``solve_time.png``: histogram of the NMPC solve times;
* ``clearance.png``: distance to the nearest obstacle surface against time.

``analyze --compare BAG1 BAG2 ... --out DIR`` tabulates the metrics of two or more bags side
by side (printed, and ``comparison.json``) and overlays their flown trajectories on the first
bag's field (``comparison_trajectories.png``).

Exit status: 0, or 1 with ``--require-success`` when a mission did not succeed, 2 on a bad
bag or argument.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
from typing import Sequence

from debris_analysis.metrics import metrics_from_recording
from debris_analysis.plots import (bag_label, DEFAULT_A_MAX_MPS2, plot_clearance,
                                   plot_compare_trajectories, plot_solve_time,
                                   plot_speed_accel, plot_trajectory)
from debris_analysis.recording import load_recording, TopicNames
from debris_analysis.report import format_comparison, format_table, METRICS_FILE

PROG = 'analyze'
TRAJECTORY_FILE = 'trajectory.png'
SPEED_ACCEL_FILE = 'speed_accel.png'
SOLVE_TIME_FILE = 'solve_time.png'
CLEARANCE_FILE = 'clearance.png'
COMPARISON_FILE = 'comparison.json'
COMPARISON_PLOT_FILE = 'comparison_trajectories.png'
EXIT_OK = 0
EXIT_MISSION_FAILED = 1
EXIT_ERROR = 2
MIN_COMPARED = 2


def analyze(bag_dir: str | Path, out_dir: str | Path | None = None,
            a_max: float = DEFAULT_A_MAX_MPS2,
            topics: TopicNames | None = None) -> tuple[dict, Path, Path]:
    """Compute the metrics of ``bag_dir`` and write every file; return (metrics, json, png).

    The bag is decoded once; the returned png is the trajectory plot (the other plots are
    written next to it, see the module docstring).
    """
    bag = Path(bag_dir)
    out = Path(out_dir) if out_dir is not None else bag.resolve().parent
    rec = load_recording(bag, topics)
    metrics = metrics_from_recording(rec, str(bag))
    out.mkdir(parents=True, exist_ok=True)
    json_path = out / METRICS_FILE
    json_path.write_text(json.dumps(metrics, indent=2) + '\n', encoding='utf-8')
    name = bag_label(bag)
    png_path = plot_trajectory(rec, out / TRAJECTORY_FILE, title=f'Mission trajectory: {name}')
    plot_speed_accel(rec, out / SPEED_ACCEL_FILE, a_max=a_max,
                     title=f'Speed and acceleration: {name}')
    plot_solve_time(rec, out / SOLVE_TIME_FILE, title=f'NMPC solve time: {name}')
    plot_clearance(rec, out / CLEARANCE_FILE, title=f'Clearance to the nearest obstacle: {name}')
    return metrics, json_path, png_path


def unique_labels(bags: Sequence[Path]) -> list[str]:
    """Short, distinct labels for bags: ``<run>/bag``, numbered when two are the same."""
    names = [bag_label(b) for b in bags]
    return [f'{i + 1}: {n}' if names.count(n) > 1 else n for i, n in enumerate(names)]


def compare(bags: Sequence[str | Path], out_dir: str | Path) -> tuple[list[dict], list[str],
                                                                      Path, Path]:
    """Metrics of every bag (same code as :func:`analyze`), table data and overlay plot.

    Returns (metrics per bag, labels, comparison.json, comparison_trajectories.png).
    """
    if len(bags) < MIN_COMPARED:
        raise ValueError(f'--compare needs at least {MIN_COMPARED} bags, got {len(bags)}')
    paths = [Path(b) for b in bags]
    labels = unique_labels(paths)
    recs = [load_recording(p) for p in paths]
    metrics = [metrics_from_recording(r, str(p)) for r, p in zip(recs, paths)]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    json_path = out / COMPARISON_FILE
    json_path.write_text(json.dumps(
        {'runs': [{'label': lab, 'bag': str(p), 'metrics': m}
                  for lab, p, m in zip(labels, paths, metrics)]}, indent=2) + '\n',
        encoding='utf-8')
    png_path = plot_compare_trajectories(recs, labels, out / COMPARISON_PLOT_FILE)
    return metrics, labels, json_path, png_path


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('bag_dir', nargs='?', default=None,
                        help='rosbag2 bag folder (metadata.yaml + .mcap) or .mcap')
    parser.add_argument('--compare', nargs='+', default=None, metavar='BAG',
                        help='compare two or more bags (needs --out)')
    parser.add_argument('--out', default=None,
                        help='folder for the files (default: next to the bag)')
    parser.add_argument('--a-max', type=float, default=DEFAULT_A_MAX_MPS2, dest='a_max',
                        help='thruster saturation per axis drawn on the acceleration plot, '
                             f'm/s^2 (default {DEFAULT_A_MAX_MPS2:g})')
    parser.add_argument('--require-success', action='store_true',
                        help='exit 1 unless every target was visited, the chaser returned to '
                             'the dock and nothing collided (every bag with --compare)')
    args = parser.parse_args(argv)
    try:
        if not (math.isfinite(args.a_max) and args.a_max > 0):
            raise ValueError(f'--a-max must be a finite number > 0, got {args.a_max}')
        if (args.bag_dir is None) == (args.compare is None):
            raise ValueError('give either one BAG_DIR or --compare BAG1 BAG2 ...')
        if args.compare is not None:
            if args.out is None:
                raise ValueError('--compare needs --out DIR')
            metrics_list, labels, json_path, png_path = compare(args.compare, args.out)
        else:
            metrics, json_path, png_path = analyze(args.bag_dir, args.out, args.a_max)
            metrics_list = [metrics]
    except (ValueError, OSError) as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr, flush=True)
        return EXIT_ERROR
    if args.compare is not None:
        for metrics, label in zip(metrics_list, labels):
            if metrics['recording_problems']:
                print(f'recording incomplete ({label}): '
                      f'{"; ".join(metrics["recording_problems"])}', flush=True)
        print(format_comparison(metrics_list, labels))
        print(f'\nwrote {json_path} and {png_path}')
    else:
        out = png_path.parent
        problems = metrics_list[0]['recording_problems']
        if problems:  # first line: the numbers below come from an incomplete recording
            print(f'recording incomplete: {"; ".join(problems)}', flush=True)
        print(format_table(metrics_list[0]))
        print(f'\nwrote {json_path}, {png_path}, {out / SPEED_ACCEL_FILE}, '
              f'{out / SOLVE_TIME_FILE} and {out / CLEARANCE_FILE}')
    if args.require_success and not all(m['success'] for m in metrics_list):
        return EXIT_MISSION_FAILED
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
