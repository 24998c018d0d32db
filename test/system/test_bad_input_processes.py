"""Bad input through the processes: the launcher and each node, started as a user would, given
a world or parameter file that is not UTF-8, binary, an anchor bomb, nested too deep, or holds a
finite but absurd number (1e300 m) or NaN/Inf: one line on stderr, exit status 2, never a
traceback, and no node crashes (a node refusing a parameter exits 2 with its one line; the
launcher passes that line on).
"""
import os
import subprocess
import sys

import pytest

from debris_bringup.processes import executable
from debris_testing.fixtures import DEADLINE_S

LATIN1 = 'apf_planner:\n  ros__parameters:\n    capture_radius_m: 0.1  # caf\u00e9\n'.encode(
    'latin-1')
BINARY = bytes(range(256)) * 8
ANCHOR_BOMB = b'a: &a ["x","x"]\nb: &b [*a,*a]\nc: &c [*b,*b]\nd: [*c,*c]\n'
DEEP = b'[' * 5000 + b']' * 5000


def world_text(position: str) -> bytes:
    return f'dock: [0.0, 0.0]\ntargets:\n  - position: [{position}, 1.0]\n'.encode()


def run(cmd, tmp_path, domain=None, timeout=DEADLINE_S * 4):
    env = dict(os.environ, OPENBLAS_NUM_THREADS='1')
    if domain is not None:
        env['ROS_DOMAIN_ID'] = str(domain)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path,
                          stdin=subprocess.DEVNULL, timeout=timeout)
    return proc.returncode, proc.stdout, proc.stderr


def assert_one_line(code, out, err, *words):
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, (out, err)
    assert 'Traceback' not in out + err
    assert len(lines) == 1 and all(w in lines[0] for w in words), lines


@pytest.mark.parametrize('option, content, words', [
    ('--world', world_text('0.0').replace(b'0.0]', b'0.0]  # caf\xe9'), 'not UTF-8 text'),
    ('--world', BINARY, 'not UTF-8 text'),
    ('--world', world_text('1.0e+300'), 'targets[0].position[0]: |1e+300| m is beyond'),
    ('--world', world_text('.nan'), 'targets[0].position[0]'),
    ('--world', world_text('-.inf'), 'targets[0].position[0]'),
    ('--params', LATIN1, 'not UTF-8 text'),
    ('--params', BINARY, 'not UTF-8 text'),
    ('--params', ANCHOR_BOMB, 'alias *a is not supported'),
    ('--params', DEEP, 'nested deeper than'),
], ids=['world_latin1', 'world_binary', 'world_1e300', 'world_nan', 'world_inf',
        'params_latin1', 'params_binary', 'params_anchor_bomb', 'params_deep'])
def test_launcher_bad_file_is_one_line_and_exit_2(option, content, words, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_bytes(content)
    code, out, err = run([sys.executable, '-m', 'debris_bringup.launcher', option, str(bad),
                          '--run-dir', str(tmp_path / 'run')], tmp_path)
    assert_one_line(code, out, err, 'mission: error: ', str(bad), words)
    assert not (tmp_path / 'run' / 'logs').exists()  # refused before anything started


def test_launcher_absurd_node_parameter_is_the_nodes_one_line(tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('apf_planner:\n  ros__parameters:\n    apf:\n'
                      '      goal_scaling_exponent: 1.0e+300\n')
    code, out, err = run([sys.executable, '-m', 'debris_bringup.launcher', '--params',
                          str(params), '--run-dir', str(tmp_path / 'run'), '--no-plot'],
                         tmp_path)
    # the planner and the queue (its tsp_obstacle costs) both take the apf section: the
    # launcher names whichever refuses it first
    assert_one_line(code, out, err, 'mission: error: ', ': parameter '
                    'apf.goal_scaling_exponent: must be in [1, 16]')
    assert err.startswith((f'mission: error: {params}: apf_planner: ',
                           f'mission: error: {params}: debris_queue: '))
    log = (tmp_path / 'run' / 'logs' / 'apf_planner.log').read_text()
    assert 'Traceback' not in log


@pytest.mark.parametrize('package, exe, arguments, content, words', [
    ('apf_planner', 'planner_node', ['--params-file', '{bad}'], BINARY, 'not UTF-8 text'),
    ('nmpc_controller', 'nmpc_node', ['--params-file', '{bad}'], LATIN1, 'not UTF-8 text'),
    ('chaser_sim', 'sim_node', ['--params-file', '{bad}'], ANCHOR_BOMB, 'alias'),
    ('debris_bag', 'recorder', ['--params-file', '{bad}'], DEEP, 'nested deeper'),
    ('debris_queue', 'queue_node', ['-p', 'world_file:={bad}'], BINARY, 'not UTF-8 text'),
    ('debris_queue', 'queue_node', ['-p', 'world_file:={bad}'], world_text('1.0e+300'),
     '|1e+300| m is beyond'),
    ('chaser_sim', 'sim_node', ['-p', 'initial_position:=[1.0e+300, 0.0]'], b'',
     'parameter initial_position: each |value| must be <= 100000 m'),
    ('nmpc_controller', 'nmpc_node', ['-p', 'v_cruise_mps:=1.0e+300'], b'',
     'parameter v_cruise_mps: must be in'),
], ids=['planner_binary', 'nmpc_latin1', 'sim_anchor_bomb', 'recorder_deep', 'queue_binary',
        'queue_1e300', 'sim_1e300', 'nmpc_1e300'])
def test_node_bad_input_is_one_line_and_exit_2(package, exe, arguments, content, words,
                                               tmp_path, ros_domain):
    bad = tmp_path / 'bad.yaml'
    bad.write_bytes(content)
    cmd = [str(executable(package, exe)), '--ros-args',
           *[a.format(bad=bad) for a in arguments]]
    code, out, err = run(cmd, tmp_path, ros_domain)
    assert_one_line(code, out, err, words)


@pytest.mark.parametrize('package, exe, executor, words', [
    ('apf_planner', 'planner_node', 'multi_threaded',
     "--executor: must be one of events, single_threaded here, got 'multi_threaded'"),
    ('debris_bag', 'recorder', 'events',
     "--executor: must be one of single_threaded here, got 'events'"),
], ids=['unknown', 'unsupported'])
def test_node_bad_executor_is_one_line_and_exit_2(package, exe, executor, words, tmp_path):
    code, out, err = run([str(executable(package, exe)), '--executor', executor], tmp_path)
    assert_one_line(code, out, err, words)
