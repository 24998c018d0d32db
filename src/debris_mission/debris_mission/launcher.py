"""Mission launcher: fly one mission through the real node graph, record it, measure it.

Each node runs as its own process, started from its installed executable exactly as
``ros2 run <package> <executable>`` would. The launcher writes one run folder::

    runs/<timestamp>/params.yaml      parameters every node got (user file + world-derived)
    runs/<timestamp>/bag/             rosbag2 bag (metadata.yaml + bag_0.mcap)
    runs/<timestamp>/logs/<node>.log  each process's output
    runs/<timestamp>/metrics.json     metrics computed from the bag
    runs/<timestamp>/trajectory.png   field, legs and flown trajectory

It exits 0 only if every target was visited, the chaser is back at the dock and nothing
collided; 1 if the mission failed; 2 on bad input (world or parameter file).
"""
from __future__ import annotations

import argparse
import copy
import datetime
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from ament_index_python.packages import get_package_prefix, PackageNotFoundError
import rclpy
from rclpy.node import Node
import yaml

from debris_core.ros import contract
from debris_core.ros.convert import diagnostic_values
from debris_core.world import load_world, WorldError
from diagnostic_msgs.msg import DiagnosticArray

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
# (package, executable, node name) in start order; the recorder starts first.
RECORDER = ('debris_mission', 'recorder', 'recorder')
GRAPH = (
    ('chaser_sim', 'sim_node', 'chaser_sim'),
    ('debris_queue', 'queue_node', 'debris_queue'),
    ('apf_planner', 'planner_node', 'apf_planner'),
    ('nmpc_controller', 'nmpc_node', 'nmpc_controller'),
)
SIM_TIME_NODES = ('debris_queue', 'apf_planner', 'nmpc_controller')
KNOWN_SECTIONS = {name for _, _, name in GRAPH} | {RECORDER[2], '/**'}
# Subscribers of the odometry the lockstep simulator waits for: planner, NMPC, recorder.
ODOM_SUBSCRIBERS = 3
STOP_GRACE_S = 10.0  # s, wall: SIGINT, then SIGKILL after this


class UserError(Exception):
    """Bad input from the user: reported as one line, exit status 2."""


def executable(package: str, name: str) -> Path:
    """Return the installed executable of a package, as ``ros2 run`` finds it."""
    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise UserError(f'package {package!r} not found on AMENT_PREFIX_PATH '
                        f'(run `make build` and `source scripts/env.sh`)') from None
    path = prefix / 'lib' / package / name
    if not os.access(path, os.X_OK):
        raise UserError(f'{path}: executable missing (rebuild with `make build`)')
    return path


def load_params(path: Path) -> dict:
    """Read a ``node_name: ros__parameters:`` YAML file and check its structure."""
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
    except OSError as exc:
        raise UserError(f'{path}: cannot read parameter file: {exc.strerror}') from None
    except yaml.YAMLError:
        raise UserError(f'{path}: not valid YAML') from None
    if not isinstance(data, dict):
        raise UserError(f'{path}: must map node names to {{ros__parameters: ...}}')
    for section, body in data.items():
        if section not in KNOWN_SECTIONS:
            raise UserError(f'{path}: {section}: unknown node name '
                            f'(known: {", ".join(sorted(KNOWN_SECTIONS))})')
        if not isinstance(body, dict) or set(body) != {'ros__parameters'}:
            raise UserError(f'{path}: {section}: must contain exactly ros__parameters')
    return data


def mission_params(user: dict, world_file: Path, dim: int, dock: list, bag_dir: Path) -> dict:
    """Merge the user's parameters with what the run derives from the world file."""
    params = copy.deepcopy(user)

    def section(name: str) -> dict:
        return params.setdefault(name, {}).setdefault('ros__parameters', {})

    for name in (n for _, _, n in GRAPH):
        section(name)['dim'] = dim
    for name in SIM_TIME_NODES:
        section(name)['use_sim_time'] = True
    section('debris_queue')['world_file'] = str(world_file.resolve())
    sim = section('chaser_sim')
    sim['initial_position'] = [float(v) for v in dock]
    sim['initial_velocity'] = [0.0] * dim
    sim.setdefault('min_odom_subscribers', ODOM_SUBSCRIBERS)
    section('recorder')['output_dir'] = str(bag_dir)
    return params


class StatusMonitor(Node):
    """Follows /mission/status for the launcher (the launcher's own small node)."""

    def __init__(self) -> None:
        super().__init__('mission_launcher')
        self.values: dict[str, str] | None = None
        self.message = ''
        self.create_subscription(DiagnosticArray, contract.MISSION_STATUS_TOPIC, self._on_status,
                                 contract.LATCHED_QOS)

    def _on_status(self, msg: DiagnosticArray) -> None:
        values = diagnostic_values(msg, 'mission')
        if values is not None:
            self.values = values
            self.message = msg.status[0].message


class Graph:
    """The child processes of one run."""

    def __init__(self, logs: Path, params_file: Path) -> None:
        self.logs = logs
        self.params_file = params_file
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, package: str, exe: str, name: str) -> None:
        """Start one node process with the run's parameter file."""
        log = open(self.logs / f'{name}.log', 'wb')
        cmd = [str(executable(package, exe)), '--ros-args', '--params-file',
               str(self.params_file)]
        self.procs[name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, start_new_session=True)
        log.close()

    def dead(self) -> list[tuple[str, int]]:
        """Return the processes that exited, with their exit codes."""
        return [(n, p.returncode) for n, p in self.procs.items() if p.poll() is not None]

    def stop(self, names: list[str]) -> None:
        """SIGINT the named processes, wait for them, SIGKILL any that hang."""
        live = [self.procs[n] for n in names if n in self.procs and self.procs[n].poll() is None]
        for p in live:
            p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_GRACE_S
        for p in live:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

    def last_line(self, name: str) -> str:
        """Return the last non-empty output line of a process (its error, if it failed)."""
        lines = (self.logs / f'{name}.log').read_text(errors='replace').strip().splitlines()
        return lines[-1] if lines else '(no output)'


def run(args: argparse.Namespace) -> int:
    """Fly one mission; return the exit status."""
    world_file = Path(args.world)
    world = load_world(world_file)
    user_params = load_params(Path(args.params))
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S-%f')
    run_dir = Path(args.out) / stamp if args.out_is_parent else Path(args.out)
    logs = run_dir / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    bag_dir = run_dir / 'bag'
    params = mission_params(user_params, world_file, world.dim, list(world.dock), bag_dir)
    params_file = run_dir / 'params.yaml'
    params_file.write_text(yaml.safe_dump(params, sort_keys=True), encoding='utf-8')
    print(f'run folder: {run_dir}', flush=True)

    rclpy.init()
    monitor = StatusMonitor()
    graph = Graph(logs, params_file)
    outcome = 'timeout'
    t0 = time.monotonic()
    try:
        graph.start(*RECORDER)
        for spec in GRAPH:
            graph.start(*spec)
        visited = -1
        deadline = t0 + args.timeout
        while time.monotonic() < deadline:
            rclpy.spin_once(monitor, timeout_sec=0.2)
            dead = graph.dead()
            if dead:
                name, code = dead[0]
                detail = graph.last_line(name)
                outcome = f'{name} exited with status {code}: {detail}'
                if code == EXIT_BAD_INPUT:
                    raise UserError(detail)
                break
            v = monitor.values
            if v is None:
                continue
            if int(v.get('targets_visited', 0)) != visited:
                visited = int(v.get('targets_visited', 0))
                print(f'  t = {int(v["odom_stamp"]) * 1e-9:7.1f} s  targets visited '
                      f'{visited}/{v["targets_total"]}  state {v["state"]}', flush=True)
            if v['state'] in (contract.STATE_COMPLETE, contract.STATE_FAILED):
                outcome = v['state'] if v['state'] == contract.STATE_COMPLETE else \
                    f'FAILED: {monitor.message}'
                break
    finally:
        graph.stop([name for _, _, name in GRAPH])
        graph.stop([RECORDER[2]])
        monitor.destroy_node()
        rclpy.try_shutdown()
    wall = time.monotonic() - t0
    print(f'mission outcome: {outcome} ({wall:.1f} s wall)', flush=True)
    return report(run_dir, bag_dir, graph)


def report(run_dir: Path, bag_dir: Path, graph: Graph) -> int:
    """Compute metrics and plots from the recording; return the exit status."""
    from debris_mission.metrics import compute_metrics, format_table
    from debris_mission.plots import plot_trajectory

    if not (bag_dir / 'metadata.yaml').exists():
        print(f'error: no finished recording in {bag_dir}: recorder said: '
              f'{graph.last_line(RECORDER[2])}', file=sys.stderr)
        return EXIT_FAILED
    metrics = compute_metrics(bag_dir)
    (run_dir / 'metrics.json').write_text(json.dumps(metrics, indent=2, sort_keys=True) + '\n')
    plot_trajectory(bag_dir, run_dir / 'trajectory.png')
    print(format_table(metrics))
    print(f'wrote {run_dir / "metrics.json"}, {run_dir / "trajectory.png"}, {bag_dir}')
    return EXIT_OK if metrics.get('success') else EXIT_FAILED


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (``ros2 run debris_mission mission`` / ``make mission``)."""
    parser = argparse.ArgumentParser(prog='mission', description=__doc__.splitlines()[0])
    parser.add_argument('--world', default='config/default_world.yaml', help='world YAML')
    parser.add_argument('--params', default='config/mission.yaml', help='parameter YAML')
    parser.add_argument('--out', default='runs', help='folder for run folders (default runs/)')
    parser.add_argument('--run-dir', dest='run_dir', default=None,
                        help='exact run folder to write (instead of runs/<timestamp>)')
    parser.add_argument('--timeout', type=float, default=900.0,
                        help='wall-clock limit for the mission in s (default 900)')
    args = parser.parse_args(argv)
    args.out_is_parent = args.run_dir is None
    if args.run_dir is not None:
        args.out = args.run_dir
    if not args.timeout > 0:
        print('mission: error: --timeout must be > 0', file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return run(args)
    except (UserError, WorldError) as exc:
        print(f'mission: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return EXIT_FAILED


if __name__ == '__main__':
    raise SystemExit(main())
