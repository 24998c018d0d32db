"""The composed graph (``mission --composed``, ``debris_bringup composed``): every node of the
graph and the recorder in one process on one executor.

The default mission flown composed must be the separate graph's flight bit for bit (so the
headless loop's, compared as test_graph.py compares it) with a complete bag; the composed
process stops cleanly on SIGINT/SIGTERM mid-flight (the recorder finalizes its bag) and a bad
parameter or graph file is one line and exit status 2.
"""
import json
import os
import re
import subprocess

import pytest
import yaml

from debris_bringup.composed import load_graph
from debris_bringup.config_files import config_file
from debris_bringup.launcher import main as mission_main
from debris_bringup.processes import executable
from debris_core.config import ConfigError
from debris_core.world import load_world
from debris_testing.fixtures import DEADLINE_S, signal_once_spinning
from debris_testing.flights import assert_default_mission_is_headless

EXIT_DEADLINE_S = 20.0  # s, wall: a generous bound on the stop (bag finalized), not a timing
GRAPH_NODES = [('debris_bag', 'recorder'), ('chaser_sim', 'sim_node'),
               ('debris_queue', 'queue_node'), ('apf_planner', 'planner_node'),
               ('nmpc_controller', 'nmpc_node')]


@pytest.fixture(scope='module')
def composed_run(tmp_path_factory):
    """The default mission through ``mission --composed`` (its exit status, its run folder)."""
    run = tmp_path_factory.mktemp('composed')
    code = mission_main(['--composed', '--run-dir', str(run), '--timeout', '300'])
    return code, run


def test_composed_mission_is_the_headless_flight_bit_for_bit(composed_run):
    code, run = composed_run
    graph = json.loads((run / 'metrics.json').read_text())
    assert code == 0, graph
    assert graph['success'] is True and not graph['recording_problems']
    assert_default_mission_is_headless(run)


def test_composed_run_is_one_process_holding_the_recorder_and_the_graph(composed_run):
    _, run = composed_run
    nodes = load_graph(str(run / 'composed.yaml'))
    assert [(n.package, n.executable) for n in nodes] == GRAPH_NODES
    commands = (run / 'commands.txt').read_text().splitlines()[1:]
    assert len(commands) == 1 and commands[0].startswith('composed: ')
    meta = yaml.safe_load((run / 'bag' / 'metadata.yaml').read_text())
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['rosbag2_bagfile_information']['topics_with_message_count']}
    assert counts['/planner/path'] == 7 and counts['/tf_static'] == 1
    for name in ('/chaser/odom', '/chaser/accel_cmd', '/mission/status', '/nmpc/status',
                 '/clock', '/tf', '/debris/targets', '/debris/obstacles'):
        assert counts[name] > 0, name


def write_graph_run(tmp_path, params: dict | None = None) -> tuple:
    """A graph file of the recorder and the four nodes on the default mission's parameters."""
    user = yaml.safe_load(config_file('mission.yaml').read_text())
    user.pop('live_view', None)
    world = load_world(config_file('default_world.yaml'))
    sections = {
        'chaser_sim': {'dim': 2, 'initial_position': [float(v) for v in world.dock],
                       'initial_velocity': [0.0, 0.0]},
        'debris_queue': {'dim': 2, 'world_file': str(config_file('default_world.yaml')),
                         'use_sim_time': True},
        'apf_planner': {'dim': 2, 'use_sim_time': True},
        'nmpc_controller': {'dim': 2, 'use_sim_time': True},
        'recorder': {'output_dir': str(tmp_path / 'bag')},
    }
    for name, values in sections.items():
        user.setdefault(name, {'ros__parameters': {}})['ros__parameters'].update(values)
    for name, values in (params or {}).items():
        user[name]['ros__parameters'].update(values)
    params_file = tmp_path / 'params.yaml'
    params_file.write_text(yaml.safe_dump(user))
    graph = tmp_path / 'composed.yaml'
    graph.write_text(yaml.safe_dump({'nodes': [
        {'package': p, 'executable': e, 'ros_arguments': ['--params-file', str(params_file)]}
        for p, e in GRAPH_NODES]}))
    return graph, params_file


def start(graph, tmp_path, domain: int) -> tuple:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), OPENBLAS_NUM_THREADS='1')
    log = tmp_path / 'composed.log'
    with open(log, 'wb') as out:
        proc = subprocess.Popen([str(executable('debris_bringup', 'composed')), '--graph',
                                 str(graph)], stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env)
    return proc, log


@pytest.mark.parametrize('signame', ['SIGINT', 'SIGTERM'])
def test_composed_process_stops_on_signal_and_finalizes_the_bag(signame, tmp_path, ros_domain):
    graph, _ = write_graph_run(tmp_path)
    proc, log = start(graph, tmp_path, ros_domain)
    code, output = signal_once_spinning(
        proc, ['recorder', 'chaser_sim', 'debris_queue', 'apf_planner', 'nmpc_controller'],
        signame, log, EXIT_DEADLINE_S)
    assert code == 0, output
    assert 'Traceback' not in output
    assert (tmp_path / 'bag' / 'metadata.yaml').exists(), output


def test_composed_bad_parameter_is_one_line_and_exit_2(tmp_path, ros_domain):
    graph, params_file = write_graph_run(tmp_path, {'chaser_sim': {'dt': -1.0}})
    proc, log = start(graph, tmp_path, ros_domain)
    code = proc.wait(timeout=DEADLINE_S * 4)
    lines = [line for line in log.read_text().splitlines()
             if line.strip() and not line.startswith('[INFO]')]
    assert code == 2, lines
    assert len(lines) == 1 and lines[0].startswith('composed: error: ') and 'dt' in lines[0]


@pytest.mark.parametrize('text, words', [
    ('nodes: []', 'nodes: must be a non-empty list'),
    ('nodes: [{package: debris_viz, executable: live_view}]', 'not a node of the graph'),
    ('nodes: [{package: chaser_sim, executable: sim_node, ros_arguments: 3}]',
     'ros_arguments: must be a list of strings'),
    ('executor: multi\nnodes: [{package: chaser_sim, executable: sim_node}]',
     'must map nodes (only) to a list'),
])
def test_bad_graph_file_is_one_line_and_exit_2(text, words, tmp_path):
    graph = tmp_path / 'composed.yaml'
    graph.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(words)):
        load_graph(str(graph))
    proc = subprocess.run([str(executable('debris_bringup', 'composed')), '--graph',
                           str(graph)], capture_output=True, text=True, timeout=DEADLINE_S * 4,
                          stdin=subprocess.DEVNULL)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr + proc.stdout
    assert len(lines) == 1 and words in lines[0] and str(graph) in lines[0]


@pytest.mark.parametrize('extra, words', [
    (['--no-sim'], '--composed needs the simulator'),
    (['--respawn', 'apf_planner'], '--respawn needs separate processes'),
    (['--executor', 'events'], 'the recorder, which runs single_threaded only'),
])
def test_launcher_composed_option_conflicts_are_one_line_and_exit_2(extra, words, tmp_path,
                                                                    capsys):
    assert mission_main(['--composed', *extra, '--run-dir', str(tmp_path / 'run')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
