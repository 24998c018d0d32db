"""The mission graph's description and its parameters: one place for the launcher and the
launch file (no processes here).

What nodes a run starts and in which order, which parameter-file sections exist, what the
launcher derives from the world file and the mode (dimension, the simulator's initial state,
``use_sim_time``, the start gates), the topic remapping rules and the one-thread environment
of every node. No rclpy at import (the headless loop reads parameter files with the rules
here); the two checks that need rclpy's name validation import it where they run.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
import os
from pathlib import Path

from debris_analysis.recording import TopicNames
from debris_core.config import ConfigError, key_name
from debris_core import topics
from debris_core.world import load_world
from debris_core.yaml_input import load_yaml_file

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

# The live view (optional: `mission --view`, `view:=true`): it only listens, nothing awaits it.
VIEWER = ('debris_viz', 'live_view', 'live_view')

SIM_TIME_NODES = ('debris_queue', 'apf_planner', 'nmpc_controller')

WILDCARD = '/**'  # a section every node reads (below its own section)
KNOWN_SECTIONS = {name for _, _, name in GRAPH} | {RECORDER[2], VIEWER[2], WILDCARD}

# Node parameters a run sets itself, and from what: a parameter file that sets one is refused
# (the run would overwrite it), naming what sets it. use_sim_time: every node, the clock mode.
DERIVED = {
    'chaser_sim': {'dim': 'the world file', 'initial_position': "the world file's dock",
                   'initial_velocity': 'the launcher (at rest at the dock)'},
    'debris_queue': {'dim': 'the world file', 'world_file': '--world'},
    'apf_planner': {'dim': 'the world file'},
    'nmpc_controller': {'dim': 'the world file'},
    'recorder': {'output_dir': '--out (the run folder)',
                 'resume': 'the launcher (a restarted recorder resumes its bag)'},
}

# Nothing published before the recorder hears it: the publishers of the graph's streams
# await it by name (their start gates await the contract's consumers anyway).
AWAITED_BY_STREAMS = (RECORDER[2],)
STREAM_PUBLISHERS = ('chaser_sim', 'apf_planner', 'nmpc_controller')

# Topics of the contract a --remap may rename, with the metrics' TopicNames field of each.
REMAPPABLE = {
    topics.TARGETS_TOPIC: 'targets',
    topics.OBSTACLES_TOPIC: 'obstacles',
    topics.PATH_TOPIC: 'path',
    topics.ODOM_TOPIC: 'odom',
    topics.ACCEL_CMD_TOPIC: 'accel_cmd',
    topics.MISSION_STATUS_TOPIC: 'mission_status',
    topics.NMPC_STATUS_TOPIC: 'nmpc_status',
    topics.DIAGNOSTICS_TOPIC: None,
}

# One BLAS/OpenMP thread per node: the NMPC's small dense algebra only loses to thread
# wake-ups on a loaded 2-core machine (p99 solve 5.2 ms with threads, 0.70 ms without).
NODE_ENV_VARS = {'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1'}
NODE_ENV = dict(os.environ, **NODE_ENV_VARS)


class UserError(ConfigError):
    """Bad input from the user (files, arguments): reported as one line, exit status 2."""


def load_params(path: Path) -> dict:
    """Read a ``node_name: ros__parameters:`` YAML file and check its structure."""
    try:
        data = load_yaml_file(path, 'parameter file')
        data = {} if data is None else data
    except ConfigError as exc:
        raise UserError(str(exc)) from None
    if not isinstance(data, dict):
        raise UserError(f'{path}: must map node names to {{ros__parameters: ...}}')
    for section, body in data.items():
        if section not in KNOWN_SECTIONS:
            raise UserError(f'{path}: {key_name(section)}: unknown node name '
                            f'(known: {", ".join(sorted(KNOWN_SECTIONS))})')
        if not isinstance(body, dict) or set(body) != {'ros__parameters'}:
            raise UserError(f'{path}: {section}: must contain exactly ros__parameters')
        if not isinstance(body['ros__parameters'], dict):
            raise UserError(f'{path}: {section}: ros__parameters must map parameter names '
                            f'to values')
    return data


def parse_remaps(rules: list[str]) -> dict[str, str]:
    """Parse ``--remap FROM:=TO`` rules (absolute topic names; FROM a contract topic)."""
    from debris_core.ros.remap import parse_remap_rule  # rclpy: only where it is used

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


def topic_names(remaps: dict[str, str], namespace: str = '/') -> TopicNames:
    """Return the names the recording holds the contract's topics under, after remapping.

    In a ``namespace`` the contract's names are under it; a remapping target is taken as the
    user gave it (absolute), or in the namespace if relative.
    """
    fields = {}
    for topic, field in REMAPPABLE.items():
        if field is None:
            continue
        name = remaps.get(topic, topic)
        fields[field] = (name if name.startswith('/') and topic in remaps
                         else topics.in_namespace('/' + name.lstrip('/'), namespace))
    return TopicNames(**fields)


def check_namespace(namespace: str) -> str:
    """The run's namespace: '/' or an absolute ROS namespace (one-line UserError if not)."""
    from rclpy.validate_namespace import validate_namespace  # rclpy: only where it is used

    try:
        validate_namespace(namespace)
    except Exception as exc:  # rclpy's InvalidNamespaceException (multi-line)
        raise UserError(f'--namespace {namespace!r}: '
                        f'{str(exc).splitlines()[0]}') from None
    return namespace.rstrip('/') or '/'


def node_arguments(namespace: str, remaps: dict[str, str], remap: bool = True) -> list[str]:
    """The ``--ros-args`` rules of one graph node: namespace, /clock in it, the remappings.

    A remapping's FROM is given relative (the nodes create the contract's topics relative to
    their namespace), so one rule serves the root and any namespace.
    """
    args = []
    if namespace != '/':
        args += ['-r', f'__ns:={namespace}']
        if remap:  # the graph's nodes: their /clock is the run's
            args += ['-r', f'{topics.CLOCK_TOPIC}:={namespace}{topics.CLOCK_TOPIC}']
    if remap:
        for source, target in remaps.items():
            args += ['-r', f'{topics.relative(source)}:={target}']
    return args


def namespaced(params: dict, namespace: str) -> dict:
    """The parameter file of a run in ``namespace``: sections keyed by the full node names.

    The recorder then records the run's own topics (the contract's under the namespace) and
    discovers nothing else (another graph on the domain is not its business).
    """
    if namespace == '/':
        return params
    out = {f'{namespace}/{name}': body for name, body in params.items()}
    recorder = out.setdefault(f'{namespace}/{RECORDER[2]}', {}).setdefault(
        'ros__parameters', {})
    recorder.setdefault('topics', [f'{namespace}{name}:{kind}'
                                   for name, kind in topics.TOPIC_TYPES.items()])
    recorder.setdefault('discover_all_topics', False)
    return out


def graph_nodes(simulator: bool) -> tuple[tuple[str, str, str], ...]:
    """Return the (package, executable, node name) of the run's graph, in start order."""
    return tuple(spec for spec in GRAPH if simulator or spec[2] != SIMULATOR)


def check_mode_params(path: Path, user: dict, simulator: bool) -> None:
    """Reject what a parameter file must not set in this mode (one-line UserError).

    The one set of rules of a parameter file's content, for the launcher, the launch file and
    the headless loop: what the run derives (``DERIVED``, ``use_sim_time``), the planner
    tuning the queue copies, the simulator's section without a simulator.
    """
    for name, body in user.items():
        if 'use_sim_time' in body['ros__parameters']:
            raise UserError(f'{path}: {name}: use_sim_time is set by the launcher '
                            f'(--sim-time or --wall-time): remove it from the file')
        derived = (DERIVED.get(name, {}) if name != WILDCARD
                   else {k: v for keys in DERIVED.values() for k, v in keys.items()})
        for key in body['ros__parameters']:
            if key in derived:
                raise UserError(f'{path}: {name}: {key} is set by the run from '
                                f'{derived[key]}: remove it from the file')
    queue = user.get('debris_queue', {}).get('ros__parameters', {})
    if any(key == 'apf' or key.startswith('apf.') for key in queue):
        raise UserError(f'{path}: debris_queue: apf is copied from apf_planner by the '
                        f'launcher (one planner tuning for the legs and the tsp_obstacle '
                        f'costs): remove it from the file')
    if not simulator and SIMULATOR in user:
        raise UserError(f'{path}: {SIMULATOR}: no simulator runs with --no-sim: remove the '
                        f'section (the flight computer owns the vehicle state)')


def mission_params(user: dict, world_file: Path, dim: int, dock: list, bag_dir: Path,
                   simulator: bool = True, sim_time: bool = True,
                   remaps: dict[str, str] | None = None) -> dict:
    """Merge the user's parameters with what the run derives from the world file and mode.

    In simulator runs the simulator starts at rest at the world's dock; in flight-computer
    runs (``simulator`` False) there is no simulator section and the flight computer owns the
    state. ``sim_time`` sets ``use_sim_time`` of the queue, planner and NMPC. The recorder
    resumes its bag if it is restarted (``--respawn recorder``) and, with ``remaps``, records
    the contract under the remapped names from the start (latched ones transient_local).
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
    for name in (n for n in STREAM_PUBLISHERS if simulator or n != SIMULATOR):
        section(name).setdefault('await_nodes', list(AWAITED_BY_STREAMS))
    if not simulator:  # the commands go to the flight computer, whose nodes are its own
        section('nmpc_controller').setdefault('await_consumers', False)
    recorder = section(RECORDER[2])
    recorder['output_dir'] = str(bag_dir)
    recorder['resume'] = True  # a restarted recorder continues the bag a killed one left
    return params


@dataclass(frozen=True)
class NodeSpec:
    """One process of the graph, as ``ros2 run`` (or a launch file's ``Node``) starts it."""

    package: str
    """The ament package."""
    executable: str
    """Its executable."""
    name: str
    """The node's name (its parameter-file section, in the run's namespace)."""
    ros_arguments: tuple[str, ...]
    """What follows ``--ros-args``: the parameter file and the remapping rules."""
    env: tuple[tuple[str, str], ...] = tuple(NODE_ENV_VARS.items())
    """Environment variables set for the process (one BLAS thread)."""
    arguments: tuple[str, ...] = ()
    """The executable's own arguments, before ``--ros-args`` (the composed process's)."""


def describe_graph(world_file: Path, user: dict, params_file: Path, bag_dir: Path, *,
                   simulator: bool = True, sim_time: bool = True, namespace: str = '/',
                   remaps: dict[str, str] | None = None, record: bool = True,
                   view: bool = False) -> tuple[dict, list[NodeSpec]]:
    """The graph of one run: its parameter file's content and its nodes in start order.

    The one description the launcher starts and ``launch/mission.launch.py`` adapts: the
    world file (validated) gives the dimension and the dock, the mode the simulator and the
    clock, ``namespace`` and ``remaps`` the rules of every node, ``record`` the recorder
    (started first, awaited by the streams' publishers), ``view`` the live view (next, so its
    trail starts with the first odometry; nothing awaits it). ``params_file`` is where the
    caller writes the returned content.
    """
    world = load_world(world_file)
    params = mission_params(user, Path(world_file), world.dim, list(world.dock), bag_dir,
                            simulator=simulator, sim_time=sim_time)
    if not record:
        params.pop(RECORDER[2], None)
        for name in STREAM_PUBLISHERS:
            body = params.get(name, {}).get('ros__parameters', {})
            if body.get('await_nodes') == list(AWAITED_BY_STREAMS):
                body.pop('await_nodes')
    if not view:  # the file holds the sections of the nodes that run
        params.pop(VIEWER[2], None)
    remaps = dict(remaps or {})
    names = topic_names(remaps, namespace)
    if record and any(params.get(name, {}).get('ros__parameters', {}).get('odom_reliability')
                      == 'best_effort' for name in params):
        # the odometry source may publish best effort: recorded so from its first sample
        params[RECORDER[2]]['ros__parameters'].setdefault('best_effort_topics', [names.odom])
    if record and (remaps or namespace != '/'):  # the run's names from the start
        recorder = params[RECORDER[2]]['ros__parameters']
        run_name = {topic: getattr(names, field) for topic, field in REMAPPABLE.items()
                    if field is not None}
        if remaps:
            recorder.setdefault('topics', [
                f'{run_name.get(name, topics.in_namespace(name, namespace))}:{kind}'
                for name, kind in topics.TOPIC_TYPES.items()])
        recorder.setdefault('latched_topics', [run_name.get(name, topics.in_namespace(
            name, namespace)) for name in topics.LATCHED_TOPICS])
    common = ('--params-file', str(params_file))
    specs = []
    if record:
        specs.append(NodeSpec(*RECORDER, ros_arguments=common + tuple(
            node_arguments(namespace, remaps, remap=False))))
    if view:  # it hears the graph's (remapped) names, as the graph's nodes do
        specs.append(NodeSpec(*VIEWER, ros_arguments=common + tuple(
            node_arguments(namespace, remaps))))
    for package, exe, name in graph_nodes(simulator):
        specs.append(NodeSpec(package, exe, name, ros_arguments=common + tuple(
            node_arguments(namespace, remaps))))
    return namespaced(params, namespace), specs
