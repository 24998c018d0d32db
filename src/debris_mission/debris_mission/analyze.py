"""``analyze BAG_DIR [--out DIR]``: metrics table, ``metrics.json`` and ``trajectory.png``.

Reads any recording of the graph (a rosbag2 bag folder, or an ``.mcap`` file), prints the
metrics table and writes ``metrics.json`` and ``trajectory.png`` into ``--out`` (default:
the folder that holds the bag, i.e. next to the recording). Exit status: 0, or 1 with
``--require-success`` when the mission did not succeed, 2 on a bad bag or argument.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

from debris_mission.metrics import compute_metrics, format_table
from debris_mission.plots import plot_trajectory

PROG = 'analyze'
METRICS_FILE = 'metrics.json'
TRAJECTORY_FILE = 'trajectory.png'
EXIT_OK = 0
EXIT_MISSION_FAILED = 1
EXIT_ERROR = 2


def analyze(bag_dir: str | Path, out_dir: str | Path | None = None) -> tuple[dict, Path, Path]:
    """Compute the metrics of ``bag_dir``, write both files; return (metrics, json, png)."""
    bag = Path(bag_dir)
    out = Path(out_dir) if out_dir is not None else bag.resolve().parent
    metrics = compute_metrics(bag)
    out.mkdir(parents=True, exist_ok=True)
    json_path = out / METRICS_FILE
    json_path.write_text(json.dumps(metrics, indent=2) + '\n', encoding='utf-8')
    png_path = plot_trajectory(bag, out / TRAJECTORY_FILE)
    return metrics, json_path, png_path


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('bag_dir', help='rosbag2 bag folder (metadata.yaml + .mcap) or .mcap')
    parser.add_argument('--out', default=None,
                        help='folder for metrics.json and trajectory.png (default: next to '
                             'the bag)')
    parser.add_argument('--require-success', action='store_true',
                        help='exit 1 unless every target was visited, the chaser returned to '
                             'the dock and nothing collided')
    args = parser.parse_args(argv)
    try:
        metrics, json_path, png_path = analyze(args.bag_dir, args.out)
    except (ValueError, OSError) as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr, flush=True)
        return EXIT_ERROR
    print(format_table(metrics))
    print(f'\nwrote {json_path} and {png_path}')
    if args.require_success and not metrics['success']:
        return EXIT_MISSION_FAILED
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
