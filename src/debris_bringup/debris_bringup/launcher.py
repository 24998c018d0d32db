"""Mission launcher: fly one mission through the real node graph, record it, measure it.

Each node runs as its own process, started from its installed executable exactly as
``ros2 run <package> <executable> --ros-args --params-file <run>/params.yaml [-r FROM:=TO ...]``
would. The launcher writes one run folder::

    runs/<timestamp>/params.yaml      parameters every node got (user file + world-derived)
    runs/<timestamp>/commands.txt     the command line of every process
    runs/<timestamp>/bag/             rosbag2 bag (metadata.yaml + bag_0.mcap)
    runs/<timestamp>/logs/<node>.log  each process's output (<node>.pid: its process id)
    runs/<timestamp>/metrics.json     metrics computed from the bag
    runs/<timestamp>/trajectory.png   field, legs and flown trajectory (unless --no-plot)

Two modes:

* simulator runs (default): ``chaser_sim`` closes the loop, starts at the world's dock and
  publishes ``/clock``; queue, planner and NMPC run on sim time; parameters from ``--params``.
* flight-computer runs (``--no-sim``): no simulator; an external flight computer publishes
  the odometry and consumes the commands (``--remap`` the contract's topics onto its names:
  the rules go to every graph node; the recorder records the real names and the metrics are
  read from them). The flight computer owns the vehicle state. Parameters from
  ``--fc-params`` (default ``config/flight_computer.yaml``); ``--wall-time`` (default: nodes
  on the system clock, no /clock) or ``--sim-time`` (the flight computer publishes /clock).

``--respawn NODE`` restarts a graph process that dies (same command, at most
``MAX_RESPAWNS`` times), as a supervisor on a vehicle would. The recorder runs in both modes.

It exits 0 only if every target was visited, the chaser is back at the dock and nothing
collided; 1 if the mission failed; 2 on bad input (world or parameter file, arguments).
"""
from __future__ import annotations

import argparse
import copy
import datetime
import json
import os
from pathlib import Path
import shlex
import signal
import subprocess
import sys
import threading
import time

from ament_index_python.packages import get_package_prefix, PackageNotFoundError
import rclpy
from rclpy.node import Node
import yaml

from debris_core.ros import contract
from debris_core.ros.convert import diagnostic_values
from debris_core.ros.remap import parse_remap_rule
from debris_bringup.config_files import (config_file, ConfigNotInstalledError, DEFAULT_WORLD,
                                         FLIGHT_COMPUTER_PARAMS, MISSION_PARAMS)
from debris_core.world import load_world, WorldError
from debris_analysis.recording import TopicNames
from diagnostic_msgs.msg import DiagnosticArray

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
# (package, executable, node name) in start order; the recorder starts first.
RECORDER = ('debris_bag', 'recorder', 'recorder')
GRAPH = (
    ('chaser_sim', 'sim_node', 'chaser_sim'),
    ('debris_queue', 'queue_node', 'debris_queue'),
    ('apf_planner', 'planner_node', 'apf_planner'),
    ('nmpc_controller', 'nmpc_node', 'nmpc_controller'),
)
SIMULATOR = 'chaser_sim'
SIM_TIME_NODES = ('debris_queue', 'apf_planner', 'nmpc_controller')
KNOWN_SECTIONS = {name for _, _, name in GRAPH} | {RECORDER[2], '/**'}
# Subscribers of the odometry the lockstep simulator waits for: planner, NMPC, recorder.
ODOM_SUBSCRIBERS = 3
# Nothing published before the recorder hears it: /clock (queue, planner, NMPC, recorder),
# commands (plant, recorder), mission status (NMPC, recorder, this launcher's monitor).
CLOCK_SUBSCRIBERS = 4
CMD_SUBSCRIBERS = 2
STATUS_SUBSCRIBERS = 3
STOP_GRACE_S = 10.0  # s, wall: SIGINT, then SIGKILL after this
MAX_RESPAWNS = 3     # restarts of one --respawn process per run
CLOCK_CHECK_S = 10.0  # s, wall: when to warn that /clock is missing (or present) in FC runs
# Topics of the contract a --remap may rename, with the metrics' TopicNames field of each.
REMAPPABLE = {
    contract.TARGETS_TOPIC: 'targets',
    contract.OBSTACLES_TOPIC: 'obstacles',
    contract.PATH_TOPIC: 'path',
    contract.ODOM_TOPIC: 'odom',
    contract.ACCEL_CMD_TOPIC: 'accel_cmd',
    contract.MISSION_STATUS_TOPIC: 'mission_status',
    contract.NMPC_STATUS_TOPIC: 'nmpc_status',
    contract.DIAGNOSTICS_TOPIC: None,
}


# One BLAS/OpenMP thread per node: the NMPC's small dense algebra only loses to thread
# wake-ups on a loaded 2-core machine (p99 solve 5.2 ms with threads, 0.70 ms without).
NODE_ENV = dict(os.environ, OMP_NUM_THREADS='1', OPENBLAS_NUM_THREADS='1')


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
        if not isinstance(body['ros__parameters'], dict):
            raise UserError(f'{path}: {section}: ros__parameters must map parameter names '
                            f'to values')
    return data


def parse_remaps(rules: list[str]) -> dict[str, str]:
    """Parse ``--remap FROM:=TO`` rules (absolute topic names; FROM a contract topic)."""
    remaps: dict[str, str] = {}
    for rule in rules:
        try:
            source, target = parse_remap_rule(rule)
        except ValueError as exc:
            raise UserError(f'--remap {exc}') from None
        if source not in REMAPPABLE:
            raise UserError(f'--remap {rule!r}: {source} is not a topic of the graph '
                            f'(remappable: {", ".join(sorted(REMAPPABLE))})')
        if source in remaps:
            raise UserError(f'--remap {rule!r}: {source} is remapped twice')
        remaps[source] = target
    targets = list(remaps.values())
    if len(set(targets)) != len(targets):
        raise UserError('--remap: two topics are remapped onto the same name')
    return remaps


def topic_names(remaps: dict[str, str]) -> TopicNames:
    """Return the names the recording holds the contract's topics under, after remapping."""
    fields = {field: remaps[topic] for topic, field in REMAPPABLE.items()
              if field is not None and topic in remaps}
    return TopicNames(**fields)


def graph_nodes(simulator: bool) -> tuple[tuple[str, str, str], ...]:
    """Return the (package, executable, node name) of the run's graph, in start order."""
    return tuple(spec for spec in GRAPH if simulator or spec[2] != SIMULATOR)


def check_mode_params(path: Path, user: dict, simulator: bool) -> None:
    """Reject what a parameter file must not set in this mode (one-line UserError)."""
    for name, body in user.items():
        if 'use_sim_time' in body['ros__parameters']:
            raise UserError(f'{path}: {name}: use_sim_time is set by the launcher '
                            f'(--sim-time or --wall-time): remove it from the file')
    queue = user.get('debris_queue', {}).get('ros__parameters', {})
    if any(key == 'apf' or key.startswith('apf.') for key in queue):
        raise UserError(f'{path}: debris_queue: apf is copied from apf_planner by the '
                        f'launcher (one planner tuning for the legs and the tsp_obstacle '
                        f'costs): remove it from the file')
    if not simulator and SIMULATOR in user:
        raise UserError(f'{path}: {SIMULATOR}: no simulator runs with --no-sim: remove the '
                        f'section (the flight computer owns the vehicle state)')


def mission_params(user: dict, world_file: Path, dim: int, dock: list, bag_dir: Path,
                   simulator: bool = True, sim_time: bool = True) -> dict:
    """Merge the user's parameters with what the run derives from the world file and mode.

    In simulator runs the simulator starts at rest at the world's dock; in flight-computer
    runs (``simulator`` False) there is no simulator section and the flight computer owns the
    state. ``sim_time`` sets ``use_sim_time`` of the queue, planner and NMPC.
    """
    params = copy.deepcopy(user)

    def section(name: str) -> dict:
        return params.setdefault(name, {}).setdefault('ros__parameters', {})

    for name in (n for _, _, n in graph_nodes(simulator)):
        section(name)['dim'] = dim
    for name in SIM_TIME_NODES:
        section(name)['use_sim_time'] = bool(sim_time)
    section('debris_queue')['world_file'] = str(world_file.resolve())
    for key, value in section('apf_planner').items():  # tsp_obstacle: the planner's legs
        if key == 'apf' or key.startswith('apf.'):
            section('debris_queue')[key] = copy.deepcopy(value)
    if simulator:
        sim = section(SIMULATOR)
        sim['initial_position'] = [float(v) for v in dock]
        sim['initial_velocity'] = [0.0] * dim
        sim.setdefault('min_odom_subscribers', ODOM_SUBSCRIBERS)
        sim.setdefault('min_clock_subscribers', CLOCK_SUBSCRIBERS if sim_time else 0)
    section('nmpc_controller').setdefault('min_cmd_subscribers', CMD_SUBSCRIBERS)
    section('nmpc_controller').setdefault('min_status_subscribers', 1)  # the recorder
    section('apf_planner').setdefault('min_status_subscribers', STATUS_SUBSCRIBERS)
    section('recorder')['output_dir'] = str(bag_dir)
    return params


class StatusMonitor(Node):
    """Follows /mission/status for the launcher (the launcher's own small node)."""

    def __init__(self, status_topic: str = contract.MISSION_STATUS_TOPIC) -> None:
        super().__init__('mission_launcher')
        self.values: dict[str, str] | None = None
        self.message = ''
        self.create_subscription(DiagnosticArray, status_topic, self._on_status,
                                 contract.LATCHED_QOS)

    def clock_publishers(self) -> int:
        """Return the number of /clock publishers in the graph."""
        return len(self.get_publishers_info_by_topic(contract.CLOCK_TOPIC))

    def _on_status(self, msg: DiagnosticArray) -> None:
        values = diagnostic_values(msg, 'mission')
        if values is not None:
            self.values = values
            self.message = msg.status[0].message


class Graph:
    """The child processes of one run."""

    def __init__(self, logs: Path, params_file: Path, remaps: dict[str, str] | None = None,
                 commands_file: Path | None = None) -> None:
        self.logs = logs
        self.params_file = params_file
        self.remaps = dict(remaps or {})
        self.commands_file = commands_file
        self.procs: dict[str, subprocess.Popen] = {}
        self.commands: dict[str, list[str]] = {}
        self.respawns: dict[str, int] = {}

    def command(self, package: str, exe: str, remap: bool = True) -> list[str]:
        """Return the command line of one node: parameter file, then the remapping rules."""
        cmd = [str(executable(package, exe)), '--ros-args', '--params-file',
               str(self.params_file)]
        if remap:
            for source, target in self.remaps.items():
                cmd += ['-r', f'{source}:={target}']
        return cmd

    def start(self, package: str, exe: str, name: str, remap: bool = True) -> None:
        """Start one node process with the run's parameter file (and remapping rules)."""
        self.commands[name] = self.command(package, exe, remap)
        if self.commands_file is not None:
            with open(self.commands_file, 'a', encoding='utf-8') as f:
                f.write(f'{name}: {shlex.join(self.commands[name])}\n')
        self._spawn(name, 'wb')

    def restart(self, name: str) -> None:
        """Start a process again with the same command (its log is appended to)."""
        self.respawns[name] = self.respawns.get(name, 0) + 1
        self._spawn(name, 'ab')

    def _spawn(self, name: str, mode: str) -> None:
        log = open(self.logs / f'{name}.log', mode)
        proc = subprocess.Popen(self.commands[name], stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True,
                                env=NODE_ENV)
        log.close()
        self.procs[name] = proc
        (self.logs / f'{name}.pid').write_text(f'{proc.pid}\n', encoding='utf-8')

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
    simulator = not args.no_sim
    remaps = parse_remaps(args.remap)
    world_file = Path(args.world)
    world = load_world(world_file)
    user_params = load_params(Path(args.params))
    check_mode_params(Path(args.params), user_params, simulator)
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S-%f')
    run_dir = Path(args.out) / stamp if args.out_is_parent else Path(args.out)
    bag_dir = run_dir / 'bag'
    params = mission_params(user_params, world_file, world.dim, list(world.dock), bag_dir,
                            simulator=simulator, sim_time=args.clock == 'sim')
    nodes = graph_nodes(simulator)
    for name in args.respawn:
        if name not in {n for _, _, n in nodes}:
            raise UserError(f'--respawn {name}: not a node of this run (nodes: '
                            f'{", ".join(n for _, _, n in nodes)})')
    logs = run_dir / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    params_file = run_dir / 'params.yaml'
    params_file.write_text(yaml.safe_dump(params, sort_keys=True), encoding='utf-8')
    commands_file = run_dir / 'commands.txt'
    commands_file.write_text('', encoding='utf-8')
    mode = 'simulator' if simulator else 'flight computer (no simulator)'
    print(f'run folder: {run_dir} ({mode}, nodes on {args.clock} time)', flush=True)

    rclpy.init(args=[])  # not sys.argv: rcl would take --remap's FROM:=TO for itself
    monitor = StatusMonitor(remaps.get(contract.MISSION_STATUS_TOPIC,
                                       contract.MISSION_STATUS_TOPIC))
    graph = Graph(logs, params_file, remaps, commands_file)
    outcome = 'timeout'
    t0 = time.monotonic()
    try:
        graph.start(*RECORDER, remap=False)  # records the real (remapped) names
        for spec in nodes:
            graph.start(*spec)
        outcome = supervise(args, graph, monitor, simulator, t0 + args.timeout)
    finally:
        # The recorder first: the graph keeps the vehicle under control (the NMPC holds it on
        # the last goal) and every latched writer stays alive while the recorder drains, so
        # the bag ends with the state the launcher saw.
        graph.stop([RECORDER[2]])
        graph.stop([n for _, _, n in nodes])
        monitor.destroy_node()
        rclpy.try_shutdown()
    wall = time.monotonic() - t0
    print(f'mission outcome: {outcome} ({wall:.1f} s wall)', flush=True)
    plant = params.get(SIMULATOR, {}).get('ros__parameters', {})
    a_max = plant.get('a_max', params.get('nmpc_controller', {}).get('ros__parameters', {})
                      .get('nmpc', {}).get('a_max'))
    return report(run_dir, bag_dir, graph, topic_names(remaps), plot=not args.no_plot,
                  a_max=a_max)


def supervise(args: argparse.Namespace, graph: Graph, monitor: StatusMonitor, simulator: bool,
              deadline: float) -> str:
    """Follow the mission until it ends, a process dies for good or the deadline passes."""
    visited, t_first = -1, None
    clock_checked = simulator
    clock_check_at = time.monotonic() + CLOCK_CHECK_S
    while time.monotonic() < deadline:
        rclpy.spin_once(monitor, timeout_sec=0.2)
        for name, code in graph.dead():
            detail = graph.last_line(name)
            if code == EXIT_BAD_INPUT:
                raise UserError(detail)
            if name in args.respawn and graph.respawns.get(name, 0) < MAX_RESPAWNS:
                print(f'  {name} exited with status {code}: restarting it '
                      f'({graph.respawns.get(name, 0) + 1}/{MAX_RESPAWNS})', flush=True)
                graph.restart(name)
                continue
            return f'{name} exited with status {code}: {detail}'
        if not clock_checked and time.monotonic() >= clock_check_at:
            clock_checked = True
            clocks = monitor.clock_publishers()
            if args.clock == 'sim' and clocks == 0:
                print('mission: warning: --sim-time but nothing publishes /clock: the nodes '
                      'stay at t = 0 (use --wall-time for a flight computer without /clock)',
                      file=sys.stderr, flush=True)
            elif args.clock == 'wall' and clocks > 0:
                print('mission: warning: --wall-time but /clock is published: if the flight '
                      'computer stamps odometry with that clock, use --sim-time',
                      file=sys.stderr, flush=True)
        v = monitor.values
        if v is None:
            continue
        stamp_s = int(v.get('odom_stamp', 0)) * 1e-9
        t_first = stamp_s if t_first is None else t_first
        if int(v.get('targets_visited', 0)) != visited:
            visited = int(v.get('targets_visited', 0))
            print(f'  t = {stamp_s - t_first:7.1f} s  targets visited '
                  f'{visited}/{v["targets_total"]}  state {v["state"]}', flush=True)
        if v['state'] == contract.STATE_COMPLETE:
            return v['state']
        if v['state'] == contract.STATE_FAILED:
            return f'FAILED: {monitor.message}'
    return 'timeout'


def report(run_dir: Path, bag_dir: Path, graph: Graph, topics: TopicNames | None = None,
           plot: bool = True, a_max: float | None = None) -> int:
    """Compute metrics (and the plots) from the recording; return the exit status."""
    from debris_analysis.metrics import compute_metrics
    from debris_analysis.report import format_table, METRICS_FILE

    if not (bag_dir / 'metadata.yaml').exists():
        print(f'error: no finished recording in {bag_dir}: recorder said: '
              f'{graph.last_line(RECORDER[2])}', file=sys.stderr)
        return EXIT_FAILED
    try:
        if plot:
            from debris_analysis import analyze  # matplotlib: slow to import
            metrics, _, _ = analyze.analyze(bag_dir, run_dir,
                                            **({'a_max': a_max} if a_max else {}), topics=topics)
            written = ', '.join([METRICS_FILE, analyze.TRAJECTORY_FILE,
                                 analyze.SPEED_ACCEL_FILE, analyze.SOLVE_TIME_FILE,
                                 analyze.CLEARANCE_FILE])
        else:
            metrics = compute_metrics(bag_dir, topics)
            (run_dir / METRICS_FILE).write_text(json.dumps(metrics, indent=2) + '\n')
            written = METRICS_FILE
    except ValueError as exc:  # e.g. no odometry on the (remapped) topic
        print(f'error: {exc}', file=sys.stderr)
        return EXIT_FAILED
    print(format_table(metrics))
    print(f'wrote {written} in {run_dir}; bag {bag_dir}')
    return EXIT_OK if metrics.get('success') else EXIT_FAILED


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (``ros2 run debris_bringup mission`` / ``make mission``)."""
    parser = argparse.ArgumentParser(prog='mission', description=__doc__.splitlines()[0])
    parser.add_argument('--world', default=None,
                        help=f'world YAML (default: the installed {DEFAULT_WORLD})')
    parser.add_argument('--params', default=None,
                        help=f'parameter YAML of simulator runs (default: the installed '
                             f'{MISSION_PARAMS})')
    parser.add_argument('--out', default='runs', help='folder for run folders (default runs/)')
    parser.add_argument('--run-dir', dest='run_dir', default=None,
                        help='exact run folder to write (instead of runs/<timestamp>)')
    parser.add_argument('--timeout', type=float, default=900.0,
                        help='wall-clock limit for the mission in s (default 900)')
    parser.add_argument('--no-sim', '--flight-computer', dest='no_sim', action='store_true',
                        help='no simulator: fly with an external flight computer')
    parser.add_argument('--fc-params', dest='fc_params', default=None,
                        help=f'parameter YAML of --no-sim runs (default: the installed '
                             f'{FLIGHT_COMPUTER_PARAMS})')
    parser.add_argument('--remap', action='append', default=[], metavar='FROM:=TO',
                        help='rename a topic of the graph (repeatable), e.g. '
                             '/chaser/odom:=/fc/nav/odom')
    clock = parser.add_mutually_exclusive_group()
    clock.add_argument('--sim-time', dest='clock', action='store_const', const='sim',
                       help='nodes on /clock time (default with the simulator)')
    clock.add_argument('--wall-time', dest='clock', action='store_const', const='wall',
                       help='nodes on the system clock, no /clock (default with --no-sim)')
    parser.add_argument('--respawn', action='append', default=[], metavar='NODE',
                        help='restart this graph node if its process dies (repeatable)')
    parser.add_argument('--no-plot', dest='no_plot', action='store_true',
                        help='do not draw trajectory.png (metrics only)')
    args = parser.parse_args(argv)
    args.out_is_parent = args.run_dir is None
    if args.run_dir is not None:
        args.out = args.run_dir
    try:
        error = resolve_mode(args)
    except ConfigNotInstalledError as exc:
        error = str(exc)
    if error:
        print(f'mission: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    # SIGTERM, like SIGINT, stops the graph cleanly (signal handlers: main thread only).
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _interrupt) if in_main else None
    try:
        return run(args)
    except (UserError, WorldError) as exc:
        print(f'mission: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return EXIT_FAILED
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def resolve_mode(args: argparse.Namespace) -> str:
    """Fill in the mode-dependent defaults of ``args``; return an error message or ''."""
    if not args.timeout > 0:
        return '--timeout must be > 0'
    if args.no_sim:
        if args.params is not None:
            return '--params is for simulator runs: give --fc-params with --no-sim'
        args.params = args.fc_params or str(config_file(FLIGHT_COMPUTER_PARAMS))
        args.clock = args.clock or 'wall'
    else:
        if args.fc_params is not None:
            return '--fc-params needs --no-sim (it is the flight-computer parameter file)'
        if args.clock == 'wall':
            return '--wall-time needs --no-sim (the simulator publishes /clock)'
        args.params = args.params or str(config_file(MISSION_PARAMS))
        args.clock = 'sim'
    if args.world is None:
        args.world = str(config_file(DEFAULT_WORLD))
    return ''


if __name__ == '__main__':
    raise SystemExit(main())
