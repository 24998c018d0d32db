"""``ros2 launch debris_bringup mission.launch.py``: the mission graph on a stock Jazzy install.

A thin adapter of :func:`debris_bringup.params.describe_graph`, the one description the
project's launcher starts: the same nodes, parameters, remapping rules and environment (one
BLAS thread). Arguments:

* ``world`` (default: the installed default_world.yaml), ``params`` (default: the installed
  mission.yaml, or flight_computer.yaml with ``no_sim:=true``);
* ``no_sim`` (``false``): no simulator, a flight computer owns the vehicle; the nodes then run
  on the system clock unless ``sim_time:=true``;
* ``record`` (``true``): the recorder, first, into ``run_dir``/bag; ``run_dir`` (default
  ``runs/<timestamp>``);
* ``namespace`` (``/``): the whole graph under it; ``remaps``: ``FROM:=TO`` rules separated by
  spaces (FROM a topic of the contract, e.g. ``/chaser/odom:=/fc/nav/odom``);
* ``view`` (``false``): also the live view (``debris_viz live_view``, Foxglove on
  ``ws://localhost:8765``; needs ``pip install foxglove-sdk``).

The launcher (``ros2 run debris_bringup mission``) adds what a launch file does not: the
supervision (the outcome, respawns) and the metrics of the recording; analyse a launched
run's bag with ``ros2 run debris_analysis analyze <run_dir>/bag``.
"""
import datetime
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
import yaml

from debris_bringup.config_files import (config_file, DEFAULT_WORLD, FLIGHT_COMPUTER_PARAMS,
                                         MISSION_PARAMS)
from debris_bringup.params import (check_mode_params, check_namespace, describe_graph,
                                   load_params, parse_remaps)

TRUE = ('true', '1', 'yes')


def _nodes(context):
    arg = {name: LaunchConfiguration(name).perform(context) for name in
           ('world', 'params', 'no_sim', 'sim_time', 'record', 'run_dir', 'namespace',
            'remaps', 'view')}
    simulator = arg['no_sim'].lower() not in TRUE
    params_path = Path(arg['params'] or config_file(
        MISSION_PARAMS if simulator else FLIGHT_COMPUTER_PARAMS))
    user = load_params(params_path)
    check_mode_params(params_path, user, simulator)
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S-%f')
    run_dir = Path(arg['run_dir'] or Path('runs') / stamp).resolve()
    run_dir.mkdir(parents=True, exist_ok=True)
    params_file = run_dir / 'params.yaml'
    content, specs = describe_graph(
        Path(arg['world'] or config_file(DEFAULT_WORLD)), user, params_file, run_dir / 'bag',
        simulator=simulator,
        sim_time=simulator or arg['sim_time'].lower() in TRUE,
        namespace=check_namespace(arg['namespace'] or '/'),
        remaps=parse_remaps(arg['remaps'].split()),
        record=arg['record'].lower() in TRUE,
        view=arg['view'].lower() in TRUE)
    params_file.write_text(yaml.safe_dump(content, sort_keys=True), encoding='utf-8')
    return [Node(package=s.package, executable=s.executable, output='screen',
                 ros_arguments=list(s.ros_arguments), additional_env=dict(s.env))
            for s in specs]


def generate_launch_description() -> LaunchDescription:
    """The launch arguments (module docstring) and the graph's nodes."""
    defaults = {'world': '', 'params': '', 'no_sim': 'false', 'sim_time': 'false',
                'record': 'true', 'run_dir': '', 'namespace': '/', 'remaps': '',
                'view': 'false'}
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=value) for name, value in defaults.items()]
        + [OpaqueFunction(function=_nodes)])
