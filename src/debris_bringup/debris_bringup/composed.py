"""The mission graph in one process: every node on one executor, like a component container.

``ros2 run debris_bringup composed [--graph FILE] --ros-args ...`` builds
the nodes of the graph from their own classes (the same constructors, parameter declarations
and checks the separate executables run: nothing of their logic is here) and spins them
together. Without ``--graph`` it builds the simulator graph (:data:`debris_bringup.params.GRAPH`:
simulator, queue, planner, NMPC) and every node takes the process's ROS arguments, as the nodes
of a container do. With ``--graph`` (what ``mission --composed`` writes: ``composed.yaml`` in
the run folder) it builds the listed nodes in order, each with its own ROS arguments exactly as
its separate process would get them after ``--ros-args``::

    nodes:
      - {package: debris_bag, executable: recorder, ros_arguments: [--params-file, p.yaml]}
      - {package: chaser_sim, executable: sim_node, ros_arguments: [--params-file, p.yaml]}

The executor is one every node of the graph supports (``--executor``; module doc of
:mod:`debris_core.ros.runner`): with the recorder in the graph (as the launcher builds it)
rclpy's ``SingleThreadedExecutor``, without it the events executor by default. Messages
between the nodes still pass the middleware (rclpy has no intra-process transport), so the
lockstep synchronisation, the QoS and the recording are those of the separate graph.

Signals, user errors and exit statuses are :func:`debris_core.ros.runner.run_nodes`'s (as for
one node): SIGINT/SIGTERM stop every node between two callbacks and the recorder finalizes its
bag; a bad parameter or graph file is one line on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
import importlib
from pathlib import Path
import sys
from typing import Callable

from rclpy.node import Node
import yaml

from debris_bringup.params import GRAPH
from debris_core.config import ConfigError
from debris_core.ros.runner import EXECUTORS, EXIT_CONFIG_ERROR, OnExit, run_nodes
from debris_core.yaml_input import load_yaml_file

NAME = 'composed'

# (package, executable) -> (module, Node class, what its main runs after spinning or None)
NODE_CLASSES = {
    ('chaser_sim', 'sim_node'): ('chaser_sim.sim_node', 'SimNode', None),
    ('debris_queue', 'queue_node'): ('debris_queue.queue_node', 'QueueNode', None),
    ('apf_planner', 'planner_node'): ('apf_planner.planner_node', 'PlannerNode', None),
    ('nmpc_controller', 'nmpc_node'): ('nmpc_controller.nmpc_node', 'NmpcNode', None),
    ('debris_bag', 'recorder'): ('debris_bag.recorder_node', 'RecorderNode', '_finish'),
}


@dataclass(frozen=True)
class ComposedNode:
    """One node of the composed process: its executable's class and its ROS arguments."""

    package: str
    executable: str
    ros_arguments: tuple[str, ...] | None = None
    """What follows ``--ros-args`` for this node; None: the process's arguments."""

    def factory(self) -> tuple[Callable[[], Node], OnExit | None]:
        """The node's constructor (with its own arguments) and its ``on_exit``."""
        module_name, class_name, on_exit_name = NODE_CLASSES[(self.package, self.executable)]
        module = importlib.import_module(module_name)
        cls = getattr(module, class_name)
        on_exit = getattr(module, on_exit_name) if on_exit_name else None
        if self.ros_arguments is None:
            return cls, on_exit
        cli_args = ['--ros-args', *self.ros_arguments]
        return (lambda: cls(cli_args=cli_args, use_global_arguments=False)), on_exit

    def executors(self) -> tuple[str, ...]:
        """The executors the node supports (its module's ``EXECUTORS``, else all)."""
        module = importlib.import_module(NODE_CLASSES[(self.package, self.executable)][0])
        return tuple(getattr(module, 'EXECUTORS', EXECUTORS))

    def params_files(self) -> list[str]:
        """The ``--params-file`` paths of the node's own arguments."""
        args = list(self.ros_arguments or ())
        return [value for flag, value in zip(args, args[1:]) if flag == '--params-file']


def write_graph(path: Path, nodes: list[ComposedNode]) -> None:
    """Write a ``--graph`` file (the launcher's ``composed.yaml``)."""
    path.write_text(yaml.safe_dump({'nodes': [
        {'package': n.package, 'executable': n.executable,
         'ros_arguments': list(n.ros_arguments or ())} for n in nodes]}, sort_keys=False),
        encoding='utf-8')


def load_graph(path: str) -> list[ComposedNode]:
    """Read a ``--graph`` file; ConfigError (one line) naming the field if it is wrong."""
    data = load_yaml_file(path, 'graph file')
    if not isinstance(data, dict) or set(data) != {'nodes'}:
        raise ConfigError(f'{path}: must map nodes (only) to a list')
    entries = data.get('nodes')
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f'{path}: nodes: must be a non-empty list')
    nodes = []
    for i, entry in enumerate(entries):
        where = f'{path}: nodes[{i}]'
        if not isinstance(entry, dict) or not {'package', 'executable'} <= set(entry) or not \
                set(entry) <= {'package', 'executable', 'ros_arguments'}:
            raise ConfigError(f'{where}: must map package, executable and ros_arguments')
        key = (entry['package'], entry['executable'])
        if key not in NODE_CLASSES:
            raise ConfigError(f'{where}: {key[0]} {key[1]}: not a node of the graph (known: '
                              f'{", ".join(f"{p} {e}" for p, e in NODE_CLASSES)})')
        arguments = entry.get('ros_arguments', [])
        if not isinstance(arguments, list) or not all(isinstance(a, str) for a in arguments):
            raise ConfigError(f'{where}: ros_arguments: must be a list of strings')
        nodes.append(ComposedNode(*key, tuple(arguments)))
    return nodes


def main(args: list[str] | None = None) -> int:
    """Build the graph's nodes in one process and spin them on one executor."""
    argv = list(sys.argv if args is None else args)
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    own = argv[1:len(argv) - len(ros_args)]
    parser = argparse.ArgumentParser(prog=NAME, description=__doc__.splitlines()[0])
    parser.add_argument('--graph', default=None,
                        help='the nodes and their ROS arguments (YAML; default: simulator, '
                             'queue, planner and NMPC, with the process\'s ROS arguments)')
    parser.add_argument('--executor', default=None,
                        help=f'one of {", ".join(EXECUTORS)} that every node supports '
                             '(default: the first of them)')
    options = parser.parse_args(own)
    nodes: list[ComposedNode] = [ComposedNode(package, exe) for package, exe, _ in GRAPH]
    if options.graph is not None:
        try:
            nodes = load_graph(options.graph)
        except ConfigError as exc:
            print(f'{NAME}: error: {exc}', file=sys.stderr, flush=True)
            return EXIT_CONFIG_ERROR
    supported = [kind for kind in EXECUTORS if all(kind in n.executors() for n in nodes)]
    chosen = [] if options.executor is None else ['--executor', options.executor]
    return run_nodes([n.factory() for n in nodes], NAME, argv[:1] + chosen + ros_args,
                     params_files=[f for n in nodes for f in n.params_files()],
                     executors=supported)


if __name__ == '__main__':
    raise SystemExit(main())
