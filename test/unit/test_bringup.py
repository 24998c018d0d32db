"""The graph's one description: what the launcher starts and what the launch file adapts."""
from pathlib import Path
import runpy
import sys
import types

import pytest

from debris_bringup.config_files import config_dir, config_file
from debris_bringup.params import describe_graph, load_params, parse_remaps, UserError
from debris_testing.worlds import SMALL_WORLD, write_world


def test_the_description_starts_the_recorder_first_and_every_node_with_its_rules(tmp_path):
    world = write_world(SMALL_WORLD, tmp_path / 'w.yaml')
    user = load_params(config_file('mission.yaml'))
    content, specs = describe_graph(world, user, tmp_path / 'p.yaml', tmp_path / 'bag',
                                    namespace='/c1',
                                    remaps=parse_remaps(['/chaser/odom:=/fc/nav/odom']))
    assert [s.name for s in specs] == ['recorder', 'chaser_sim', 'debris_queue', 'apf_planner',
                                       'nmpc_controller']
    for spec in specs:
        args = list(spec.ros_arguments)
        assert args[:2] == ['--params-file', str(tmp_path / 'p.yaml')]
        assert '__ns:=/c1' in args and dict(spec.env)['OPENBLAS_NUM_THREADS'] == '1'
        remapped = 'chaser/odom:=/fc/nav/odom' in args      # FROM relative: any namespace
        assert remapped == (spec.name != 'recorder')         # the recorder records real names
    sim = content['/c1/chaser_sim']['ros__parameters']
    assert sim['initial_position'] == [0.0, 0.0] and sim['await_nodes'] == ['recorder']
    assert content['/c1/debris_queue']['ros__parameters']['world_file'] == str(world.resolve())


def test_without_recording_nothing_awaits_a_recorder(tmp_path):
    world = write_world(SMALL_WORLD, tmp_path / 'w.yaml')
    content, specs = describe_graph(world, {}, tmp_path / 'p.yaml', tmp_path / 'bag',
                                    record=False)
    assert 'recorder' not in [s.name for s in specs] and 'recorder' not in content
    assert all('await_nodes' not in body['ros__parameters'] for body in content.values())


def test_the_live_view_is_an_option_after_the_recorder_with_the_graphs_rules(tmp_path):
    world = write_world(SMALL_WORLD, tmp_path / 'w.yaml')
    user = load_params(config_file('mission.yaml'))
    remaps = parse_remaps(['/chaser/odom:=/fc/nav/odom'])
    plain_content, plain = describe_graph(world, user, tmp_path / 'p.yaml', tmp_path / 'bag',
                                          remaps=remaps)
    content, specs = describe_graph(world, user, tmp_path / 'p.yaml', tmp_path / 'bag',
                                    namespace='/c1', remaps=remaps, view=True)
    assert 'live_view' not in [s.name for s in plain] + list(plain_content)  # the default
    view = specs[1]
    assert (view.package, view.executable, view.name) == ('debris_viz', 'live_view',
                                                          'live_view')
    assert [s.name for s in specs[2:]] == [s.name for s in plain[1:]]
    assert {'__ns:=/c1', 'chaser/odom:=/fc/nav/odom'} <= set(view.ros_arguments)
    assert content['/c1/live_view']['ros__parameters']['port'] > 0   # config/mission.yaml


def test_a_bad_world_is_one_config_error(tmp_path):
    bad = write_world(dict(SMALL_WORLD, dock=[0.0]), tmp_path / 'bad.yaml')
    with pytest.raises(ValueError, match='dock'):
        describe_graph(bad, {}, tmp_path / 'p.yaml', tmp_path / 'bag')
    with pytest.raises(UserError, match='not a topic of the graph'):
        parse_remaps(['/not/ours:=/x'])


class _Recorder:
    """Stands for a launch/launch_ros class: keeps the arguments it was built with."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Config:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


def test_the_launch_file_adapts_the_description(tmp_path, monkeypatch):
    """launch and launch_ros are not on PyPI: the file runs on modules that record its calls."""
    fake = {'launch': types.ModuleType('launch'),
            'launch.actions': types.ModuleType('launch.actions'),
            'launch.substitutions': types.ModuleType('launch.substitutions'),
            'launch_ros': types.ModuleType('launch_ros'),
            'launch_ros.actions': types.ModuleType('launch_ros.actions')}
    fake['launch'].LaunchDescription = _Recorder
    fake['launch.actions'].DeclareLaunchArgument = _Recorder
    fake['launch.actions'].OpaqueFunction = _Recorder
    fake['launch.substitutions'].LaunchConfiguration = _Config
    fake['launch_ros.actions'].Node = _Recorder
    for name, module in fake.items():
        monkeypatch.setitem(sys.modules, name, module)
    launch_file = config_dir().parent / 'launch' / 'mission.launch.py'
    description = runpy.run_path(str(launch_file))['generate_launch_description']()
    declared, opaque = description.args[0][:-1], description.args[0][-1]
    assert {d.args[0] for d in declared} == {'world', 'params', 'no_sim', 'sim_time', 'record',
                                             'run_dir', 'namespace', 'remaps', 'view'}
    context = {'world': str(write_world(SMALL_WORLD, tmp_path / 'w.yaml')), 'params': '',
               'no_sim': 'false', 'sim_time': 'false', 'record': 'true',
               'run_dir': str(tmp_path / 'run'), 'namespace': '/',
               'remaps': '/chaser/odom:=/x/odom', 'view': 'true'}
    nodes = opaque.kwargs['function'](context)
    _, specs = describe_graph(Path(context['world']), load_params(config_file('mission.yaml')),
                              tmp_path / 'run' / 'params.yaml', tmp_path / 'run' / 'bag',
                              remaps=parse_remaps(['/chaser/odom:=/x/odom']), view=True)
    assert [(n.kwargs['package'], n.kwargs['executable'], n.kwargs['ros_arguments'])
            for n in nodes] == [(s.package, s.executable, list(s.ros_arguments)) for s in specs]
    assert (tmp_path / 'run' / 'params.yaml').exists()


def test_view_without_the_foxglove_sdk_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    from debris_bringup import launcher
    find_spec = launcher.importlib.util.find_spec
    monkeypatch.setattr(launcher.importlib.util, 'find_spec',
                        lambda name, *a: None if name == 'foxglove' else find_spec(name, *a))
    world = write_world(SMALL_WORLD, tmp_path / 'w.yaml')
    code = launcher.main(['--world', str(world), '--run-dir', str(tmp_path / 'run'), '--view'])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and 'pip install foxglove-sdk' in err[0]
    assert not (tmp_path / 'run').exists()  # nothing started


def test_a_best_effort_odometry_source_is_recorded_best_effort_from_the_start(tmp_path):
    world = write_world(SMALL_WORLD, tmp_path / 'w.yaml')
    fc = load_params(config_file('flight_computer.yaml'))
    content, _ = describe_graph(world, fc, tmp_path / 'p.yaml', tmp_path / 'bag',
                                simulator=False,
                                remaps=parse_remaps(['/chaser/odom:=/fc/nav/odom']))
    assert content['recorder']['ros__parameters']['best_effort_topics'] == ['/fc/nav/odom']
    content, _ = describe_graph(world, load_params(config_file('mission.yaml')),
                                tmp_path / 'p.yaml', tmp_path / 'bag')
    assert 'best_effort_topics' not in content['recorder']['ros__parameters']


@pytest.mark.parametrize('simulator', [True, False])
def test_what_the_run_overwrites_is_what_a_parameter_file_may_not_set(tmp_path, simulator):
    """mission_params assigns (overwrites) exactly the keys of DERIVED and use_sim_time; the
    keys it only fills in when absent (the start gates) stay the user's."""
    from debris_bringup.params import DERIVED, mission_params
    user_set = {'await_nodes', 'await_consumers'}  # setdefault: a file may set them
    run = mission_params({}, tmp_path / 'w.yaml', 2, [0.0, 0.0], tmp_path / 'bag',
                         simulator=simulator)
    for name, body in run.items():
        written = set(body['ros__parameters']) - user_set - {'use_sim_time'}
        assert written == set(DERIVED.get(name, {})), name
    assert set(DERIVED) - {'chaser_sim'} <= set(run)
    assert ('chaser_sim' in run) == simulator
