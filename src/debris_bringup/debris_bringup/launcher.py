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
  ``--fc-params`` (default: the installed ``flight_computer.yaml``); ``--wall-time``
  (default: nodes on the system clock, no /clock) or ``--sim-time`` (the flight computer
  publishes /clock).

Network (:mod:`debris_bringup.network`): a simulator run is isolated, on a ROS domain no
participant on this machine uses and with localhost-only discovery (``--open-network``: the
caller's ``ROS_DOMAIN_ID`` and discovery settings, e.g. to watch the run from another
shell); a flight-computer run uses the caller's settings, which must reach the flight
computer (same ``ROS_DOMAIN_ID``; ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` or
``ROS_STATIC_PEERS`` if it is another machine). ``commands.txt`` records them.

``--respawn NODE`` restarts a graph process that dies (same command, at most
``MAX_RESPAWNS`` times), as a supervisor on a vehicle would: the planner is told the leg to
resume at (the last ``/mission/status``), the recorder continues its bag (its complete chunks
are kept), queue and NMPC pick up from the latched topics and the odometry; a restarted
simulator refuses a mission under way (exit status 3, not restarted again: the mission ends
with its one-line reason). The recorder runs in both modes.
``--composed`` (simulator runs) starts the recorder and the graph's nodes in ONE process on one
executor (``debris_bringup composed``, like a component container: the nodes' own classes with
the arguments their processes would get; ``composed.yaml`` in the run folder lists them): the
same lockstep flight, bit for bit, with less CPU (``make bench-graph``); the separate
processes stay the default.
``--executor NAME`` spins every node process that supports it on that executor (``events``,
the nodes' default, or ``single_threaded``; :mod:`debris_core.ros.runner`); the recorder, and
so the composed process that holds it, always runs ``single_threaded``.
``--view`` also starts the live view (``debris_viz live_view``: the run in Foxglove on
``ws://localhost:8765``, section ``live_view`` of the parameter file); without it nothing of
the run depends on the live view or the Foxglove SDK.

Ending: once the outcome is known (COMPLETE, FAILED, a process that died, the time-out) the
launcher waits until the recorder reports (``/recorder/status``) that the bag holds the last
status it saw and the streams past it (at most ``RECORDING_WAIT_S``, else one warning line),
then stops the recorder, then the graph. The exit status comes from the bag's metrics; if the
live outcome and the bag disagree, one warning line says so (``metrics.json`` keeps
``live_outcome``). A bag a dead recorder left unfinished is repaired before the metrics.

It exits 0 only if every target was visited, the chaser is back at the dock and nothing
collided; 1 if the mission failed; 2 on bad input (world or parameter file, arguments).

This module is the supervision (monitor, report, command line); the graph's description and
parameters are :mod:`debris_bringup.params` (shared with the launch file), the processes
:mod:`debris_bringup.processes`.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import importlib.util
import json
import os
from pathlib import Path
import re
import signal
import sys
import threading
import time

import rclpy
from rclpy.node import Node
import yaml

from diagnostic_msgs.msg import DiagnosticArray

from debris_analysis.recording import TopicNames
from debris_bag.qos import message_times
from debris_bag.repair import repair_bag, unfinished_bag
from debris_bringup.composed import ComposedNode, NODE_CLASSES, write_graph
from debris_bringup.config_files import (config_file, ConfigNotInstalledError, DEFAULT_WORLD,
                                         FLIGHT_COMPUTER_PARAMS, MISSION_PARAMS)
from debris_bringup.network import (describe, isolated_network, NETWORK_VARIABLES,
                                    process_network, with_network)
from debris_bringup.params import (check_mode_params, check_namespace, describe_graph,
                                   EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, load_params, NodeSpec,
                                   parse_remaps, RECORDER, SIMULATOR,
                                   topic_names, UserError, VIEWER)
from debris_bringup.processes import Graph
from debris_core import topics
from debris_core.topics import STATE_COMPLETE, STATE_EXECUTING, STATE_PLANNING
from debris_core.ros.runner import EXECUTORS, EXIT_REFUSED
from debris_core.ros import contract
from debris_core.ros.convert import diagnostic_values
from debris_core.config import ConfigError

MAX_RESPAWNS = 3     # restarts of one --respawn process per run
RECORDING_WAIT_S = 30.0  # s, wall: at most this long for the recorder to hold the final status
PLANNER = 'apf_planner'  # the node whose restart needs the mission's progress (resume_args)
RESUMABLE_STATES = (STATE_PLANNING, STATE_EXECUTING)
CLOCK_CHECK_S = 10.0  # s, wall: when to warn that /clock is missing (or present) in FC runs
VIEW_ADDRESS = re.compile(r'live view on (ws://\S+)')  # the line the live view logs
COMPOSED = ('debris_bringup', 'composed', 'composed')  # the --composed process
COMPOSED_GRAPH = 'composed.yaml'  # its graph file, in the run folder


class StatusMonitor(Node):
    """Follows /mission/status and /recorder/status for the launcher (its own small node)."""

    def __init__(self, status_topic: str = topics.MISSION_STATUS_TOPIC,
                 clock_topic: str = topics.CLOCK_TOPIC,
                 recorder_topic: str = topics.RECORDER_STATUS_TOPIC) -> None:
        super().__init__('mission_launcher')
        self.clock_topic = clock_topic
        self.status_topic = status_topic
        self.values: dict[str, str] | None = None
        self.message = ''
        self.status_publish_ns: int | None = None  # publish time of the status in ``values``
        self.recorded: dict[str, int] = {}  # topic -> newest publish time the bag holds, ns
        self.received = 0  # mission statuses taken
        self.create_subscription(DiagnosticArray, status_topic, self._on_status,
                                 contract.LATCHED_QOS)
        self.create_subscription(DiagnosticArray, recorder_topic,
                                 self._on_recorder, contract.LATCHED_QOS)

    def clock_publishers(self) -> int:
        """Return the number of /clock publishers in the graph."""
        return len(self.get_publishers_info_by_topic(self.clock_topic))

    def drain(self, quiet_s: float = 0.1, limit_s: float = 2.0) -> None:
        """Take the messages already under way (e.g. the last statuses a node that just died
        sent): spin until ``quiet_s`` passes without one, at most ``limit_s`` (wall)."""
        deadline = time.monotonic() + limit_s
        seen = -1
        while self.received != seen and time.monotonic() < deadline:
            seen = self.received
            rclpy.spin_once(self, timeout_sec=quiet_s)

    def _on_status(self, msg: DiagnosticArray, info: dict) -> None:
        self.received += 1
        values = diagnostic_values(msg, topics.MISSION_STATUS_NAME)
        if values is not None:
            self.values = values
            self.message = msg.status[0].message
            self.status_publish_ns = message_times(info)[1]

    def _on_recorder(self, msg: DiagnosticArray) -> None:
        values = diagnostic_values(msg, topics.RECORDER_STATUS_NAME) or {}
        try:
            self.recorded = {k: int(v) for k, v in values.items() if k.startswith('/')}
        except ValueError:
            pass  # not this project's recorder: nothing to wait for

    def behind(self, streams: list[str], target_ns: int | None) -> list[str]:
        """Topics the recorder has not written up to the status published at ``target_ns``.

        The mission status itself, and each stream the bag already holds that still has a
        publisher: the stream's writer published past that status (see module doc). The
        graph goes on after the outcome, so the target is the outcome's status, not the
        newest one (a moving target a loaded recorder never reaches).
        """
        if target_ns is None:
            return []
        target = target_ns
        late = [] if self.recorded.get(self.status_topic, -1) >= target else [self.status_topic]
        return late + [t for t in streams if t in self.recorded and self.recorded[t] < target
                       and self.count_publishers(t) > 0]


def run(args: argparse.Namespace) -> int:
    """Fly one mission; return the exit status."""
    simulator = not args.no_sim
    remaps = parse_remaps(args.remap)
    namespace = check_namespace(args.namespace)
    user_params = load_params(Path(args.params))
    check_mode_params(Path(args.params), user_params, simulator)
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S-%f')
    run_dir = Path(args.out) / stamp if args.out_is_parent else Path(args.out)
    bag_dir = run_dir / 'bag'
    params_file = run_dir / 'params.yaml'
    params, specs = describe_graph(Path(args.world), user_params, params_file, bag_dir,
                                   simulator=simulator, sim_time=args.clock == 'sim',
                                   namespace=namespace, remaps=remaps, view=args.view)
    nodes = [s.name for s in specs if s.name != RECORDER[2]]
    if args.view:
        check_view()
    known = [s.name for s in specs]  # the recorder can be respawned too
    for name in args.respawn:
        if name not in known:
            raise UserError(f'--respawn {name}: not a node of this run (nodes: '
                            f'{", ".join(known)})')
    logs = run_dir / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    params_file.write_text(yaml.safe_dump(params, sort_keys=True), encoding='utf-8')
    # simulator runs are isolated unless opened; flight-computer runs use the caller's network
    network = isolated_network() if simulator and not args.open_network else {}
    node_env = with_network(os.environ, network)
    if args.executor is not None:
        specs = [with_executor(spec, args.executor) for spec in specs]
    hosted: list[str] = []
    if args.composed:
        specs, hosted = composed_specs(specs, run_dir / COMPOSED_GRAPH)
    commands_file = run_dir / 'commands.txt'
    commands_file.write_text(
        '# environment: ' + ' '.join(f'{k}={node_env.get(k, "")}' for k in NETWORK_VARIABLES)
        + '\n', encoding='utf-8')
    mode = 'simulator' if simulator else 'flight computer (no simulator)'
    mode += ', composed' if args.composed else ''
    print(f'run folder: {run_dir} ({mode}, nodes on {args.clock} time, '
          f'{describe(node_env)})', flush=True)

    with process_network(network):  # the launcher's own node on the graph's network
        rclpy.init(args=[])  # not sys.argv: rcl would take --remap's FROM:=TO for itself
        names = topic_names(remaps, namespace)
        monitor = StatusMonitor(names.mission_status,
                                topics.in_namespace(topics.CLOCK_TOPIC, namespace),
                                topics.in_namespace(topics.RECORDER_STATUS_TOPIC, namespace))
        graph = Graph(logs, commands_file, env=node_env)
        graph.host(COMPOSED[2], hosted)
        outcome = 'timeout'
        t0 = time.monotonic()
        try:
            for spec in specs:  # the recorder first: it records the real (remapped) names
                if spec.name == PLANNER and not simulator and RECORDER[2] in known:
                    if not await_recorded_odometry(monitor, graph, names.odom,
                                                   t0 + args.timeout):
                        outcome = (f'timeout: no odometry on {names.odom} recorded'
                                   if graph.alive(RECORDER[2]) else 'the recorder exited')
                        break
                graph.start(spec)
            else:
                outcome = supervise(args, graph, monitor, simulator, t0 + args.timeout)
            wait_for_recording(monitor, graph,
                               [names.odom, names.accel_cmd, names.nmpc_status])
        finally:
            # The recorder first: the graph keeps the vehicle under control (the NMPC holds
            # it on the last goal) and every latched writer stays alive while the recorder
            # drains, so the bag ends with the state the launcher saw.
            graph.stop([RECORDER[2]])
            graph.stop(nodes)
            monitor.destroy_node()
            rclpy.try_shutdown()
    wall = time.monotonic() - t0
    print(f'mission outcome: {outcome} ({wall:.1f} s wall)', flush=True)
    prefix = '' if namespace == '/' else f'{namespace}/'
    plant = params.get(prefix + SIMULATOR, {}).get('ros__parameters', {})
    controller = params.get(prefix + 'nmpc_controller', {}).get('ros__parameters', {})
    a_max = plant.get('a_max', controller.get('nmpc', {}).get('a_max'))
    return report(run_dir, bag_dir, graph, names, plot=not args.no_plot, a_max=a_max,
                  outcome=outcome)


def with_executor(spec: NodeSpec, executor: str) -> NodeSpec:
    """``spec`` asking for ``executor`` (``--executor``) if its executable supports it."""
    if (spec.package, spec.executable) in NODE_CLASSES:
        node = ComposedNode(spec.package, spec.executable)
        if executor not in node.executors():
            return spec  # the recorder: single_threaded only (it needs the message info)
    return dataclasses.replace(spec, arguments=spec.arguments + ('--executor', executor))


def composed_specs(specs: list[NodeSpec], graph_file: Path) -> tuple[list[NodeSpec], list[str]]:
    """``--composed``: the nodes of ``specs`` that the composed process can build go into
    ``graph_file``, in their start order and with their own ROS arguments; return the
    processes to start (the others, e.g. the live view, then the composed one) and the names
    of the nodes it hosts."""
    inner = [s for s in specs if (s.package, s.executable) in NODE_CLASSES]
    write_graph(graph_file, [ComposedNode(s.package, s.executable, s.ros_arguments)
                             for s in inner])
    outer = [s for s in specs if s not in inner]
    composed = NodeSpec(*COMPOSED, ros_arguments=(), arguments=('--graph', str(graph_file)))
    return outer + [composed], [s.name for s in inner]


def await_recorded_odometry(monitor: StatusMonitor, graph: Graph, odom_topic: str,
                            deadline: float) -> bool:
    """Flight-computer mode: hold the planner (the mission's start) until the recorder holds
    the navigation source's odometry, so the bag has the flight from its first sample (a
    recorder that discovers a running flight computer later than the planner would miss it).

    One line while waiting; False if the recorder died or ``deadline`` (monotonic s) passed.
    """
    print(f'  waiting for the flight computer\'s odometry on {odom_topic} to be recorded '
          f'before the planner starts', flush=True)
    while odom_topic not in monitor.recorded:
        if not graph.alive(RECORDER[2]) or time.monotonic() >= deadline:
            return False
        rclpy.spin_once(monitor, timeout_sec=0.05)
    return True


def wait_for_recording(monitor: StatusMonitor, graph: Graph, streams: list[str],
                       deadline_s: float = RECORDING_WAIT_S) -> bool:
    """Before the recorder is stopped: wait until it holds the last status the launcher saw.

    The recorder reports the newest publish time it wrote per topic (``/recorder/status``);
    the wait ends when its mission status reaches the one the outcome was decided on and every
    stream it records with a live publisher is past it (so the samples around the final status
    are in the bag too), when the recorder died, or after ``deadline_s`` of wall time with one
    warning line naming what is missing. Returns True if the bag holds it all.
    """
    deadline = time.monotonic() + deadline_s
    target_ns = monitor.status_publish_ns  # the outcome's status: later ones do not move it
    while (late := monitor.behind(streams, target_ns)) and time.monotonic() < deadline:
        if not graph.alive(RECORDER[2]):
            return False
        rclpy.spin_once(monitor, timeout_sec=0.05)
    if late:
        print(f'mission: warning: the recorder did not write {", ".join(late)} up to the '
              f'final status within {deadline_s:g} s: stopping it anyway (the bag may end '
              f'before the outcome)', file=sys.stderr, flush=True)
    return not late


def check_view() -> None:
    """The live view can start: the Foxglove SDK is installed (its executable: at start)."""
    if importlib.util.find_spec('foxglove') is None:
        raise UserError('--view: the Foxglove SDK is not installed (pip install foxglove-sdk, '
                        'pinned in requirements.txt)')


def announce_view(logs: Path) -> bool:
    """Print the live view's address once it has logged it; return whether it has."""
    log = logs / f'{VIEWER[2]}.log'
    match = VIEW_ADDRESS.search(log.read_text(errors='replace')) if log.exists() else None
    if match:
        print(f'live view: {match.group(1)} (Foxglove: Open connection -> Foxglove '
              f'WebSocket)', flush=True)
    return match is not None


def supervise(args: argparse.Namespace, graph: Graph, monitor: StatusMonitor, simulator: bool,
              deadline: float) -> str:
    """Follow the mission until it ends, a process dies for good or the deadline passes."""
    visited, t_first = -1, None
    clock_checked = simulator
    clock_check_at = time.monotonic() + CLOCK_CHECK_S
    view_pending = args.view
    while time.monotonic() < deadline:
        rclpy.spin_once(monitor, timeout_sec=0.2)
        if view_pending:
            view_pending = not announce_view(graph.logs)
        for name, code in graph.dead():
            detail = graph.last_line(name)
            if code == EXIT_BAD_INPUT:  # the node refused its parameters: name the file
                prefix = f'{name}: error: '
                reason = detail[len(prefix):] if detail.startswith(prefix) else detail
                raise UserError(f'{args.params}: {name}: {reason}')
            if (name in args.respawn and code != EXIT_REFUSED
                    and graph.respawns.get(name, 0) < MAX_RESPAWNS):
                print(f'  {name} exited with status {code}: restarting it '
                      f'({graph.respawns.get(name, 0) + 1}/{MAX_RESPAWNS})', flush=True)
                monitor.drain()  # the restart resumes from the last status it sent
                graph.restart(name, resume_args(name, monitor.values))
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
        if v['state'] == topics.STATE_COMPLETE:
            return v['state']
        if v['state'] == topics.STATE_FAILED:
            return f'FAILED: {monitor.message}'
    return 'timeout'


def resume_args(name: str, status: dict[str, str] | None) -> list[str]:
    """ROS arguments a restarted node needs to pick the mission up where it was.

    The planner resumes at the leg of the last ``/mission/status`` (a restarted planner
    would otherwise fly the tour from its first target again). The other nodes pick up from
    the latched topics and the current odometry; the recorder resumes its bag (``resume``
    is set for it in every run); a restarted simulator refuses a mission under way.
    """
    if name != PLANNER or not status or status.get('state') not in RESUMABLE_STATES:
        return []
    return ['-p', f'start_leg:={int(status.get("leg", 0))}']


def report(run_dir: Path, bag_dir: Path, graph: Graph, topics: TopicNames | None = None,
           plot: bool = True, a_max: float | None = None, outcome: str | None = None) -> int:
    """Compute metrics (and the plots) from the recording; return the exit status.

    The exit status is the bag's (the metrics' ``success``). If the live ``outcome`` and the
    bag disagree (COMPLETE live but not in the bag, or the other way round; COMPLETE in both
    but no success from the bag's metrics), one warning line says so and ``metrics.json`` keeps
    both (``live_outcome``).
    """
    from debris_analysis.metrics import compute_metrics, failed_criteria
    from debris_analysis.report import format_table, METRICS_FILE

    if unfinished_bag(bag_dir):  # the recorder died (and was not restarted): repair it
        try:
            repaired = repair_bag(bag_dir)
        except ValueError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return EXIT_FAILED
        print(f'mission: warning: the recorder did not finish the bag (it said: '
              f'{graph.last_line(RECORDER[2])}): repaired it, {repaired.message_count} '
              f'messages in {repaired.chunks} complete chunks', file=sys.stderr, flush=True)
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
    if outcome is not None:
        live_complete = outcome == STATE_COMPLETE
        problems = metrics.get('recording_problems') or []
        if live_complete != (metrics.get('final_state') == STATE_COMPLETE):
            print(f'mission: warning: the live outcome was {outcome} but the bag\'s final '
                  f'state is {metrics.get("final_state")} (success from the bag: '
                  f'{"yes" if metrics.get("success") else "no"})', file=sys.stderr,
                  flush=True)
        elif live_complete and problems:
            print(f'mission: warning: the live outcome was {outcome} but the bag is '
                  f'incomplete, so no success is claimed from it ({len(problems)} problems, '
                  f'first: {problems[0]})', file=sys.stderr, flush=True)
        elif live_complete and not metrics.get('success'):
            print(f'mission: warning: the live outcome was {outcome} but the bag\'s metrics '
                  f'say no success: {"; ".join(failed_criteria(metrics))}', file=sys.stderr,
                  flush=True)
        metrics['live_outcome'] = outcome
        (run_dir / METRICS_FILE).write_text(json.dumps(metrics, indent=2) + '\n')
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
    parser.add_argument('--namespace', default='/',
                        help='run the whole graph under this namespace (e.g. /c1): its '
                             'topics, nodes, /clock and recording; two chasers share a domain')
    parser.add_argument('--open-network', dest='open_network', action='store_true',
                        help='simulator runs: use the environment\'s ROS_DOMAIN_ID and '
                             'discovery settings (default: a free domain, localhost '
                             'discovery); flight-computer runs always do')
    parser.add_argument('--respawn', action='append', default=[], metavar='NODE',
                        help='restart this graph node if its process dies (repeatable)')
    parser.add_argument('--composed', action='store_true',
                        help='simulator runs: the recorder and every node of the graph in '
                             'one process on one executor (debris_bringup composed); '
                             'default: one process per node')
    parser.add_argument('--executor', default=None, choices=EXECUTORS,
                        help='the executor of every node process that supports it (default: '
                             'each node\'s own, events; the recorder runs single_threaded)')
    parser.add_argument('--view', action='store_true',
                        help='serve the run live to Foxglove (debris_viz live_view, default '
                             'ws://localhost:8765; section live_view of the parameter file)')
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
    except ConfigError as exc:  # UserError, WorldError: the user's files and arguments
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
    if args.composed and args.no_sim:
        return '--composed needs the simulator (the flight computer\'s graph is separate)'
    if args.composed and args.respawn:
        return '--respawn needs separate processes: not with --composed'
    recorder_runs = ComposedNode(*RECORDER[:2]).executors()
    if args.composed and args.executor is not None and args.executor not in recorder_runs:
        return (f'--executor {args.executor}: not with --composed (the composed process holds '
                f'the recorder, which runs {", ".join(recorder_runs)} only)')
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
