"""Signals: SignalStop (debris_core.ros.runner) on its own, and every node as ``ros2 run``
starts it.

The first SIGINT/SIGTERM runs the attached stop; a second one, or one before anything is
attached, interrupts the main thread with KeyboardInterrupt: never a traceback. The process
imports NumPy (through debris_core), so its BLAS threads, started before the signals are
blocked, may take a signal: the Python-level handler path is exercised too.

Each node of the graph is then started from its installed executable WITHOUT the launcher's
environment (no ``OPENBLAS_NUM_THREADS``/``OMP_NUM_THREADS``: NumPy's OpenBLAS starts its
thread pool, which takes the signal), left idle (it answers a parameter service: it spins,
with nothing to do) and sent SIGINT or SIGTERM: it exits 0 within a generous deadline, on its
default executor and (every node but the recorder) on the other one.
"""
import os
import subprocess
import sys
import textwrap

import pytest
import yaml

from debris_bringup.processes import executable
from debris_bag import recorder_node
from debris_core.ros.runner import EXECUTORS
from debris_testing.fixtures import DEADLINE_S, signal_once_spinning
from debris_testing.worlds import SMALL_WORLD, write_world

EXIT_DEADLINE_S = 10.0  # s, wall: a generous bound on the stop, not a timing measurement
# (package, executable, node name): every node of the graph, the recorder and the stand-in.
NODES = (('chaser_sim', 'sim_node', 'chaser_sim'),
         ('debris_queue', 'queue_node', 'debris_queue'),
         ('apf_planner', 'planner_node', 'apf_planner'),
         ('nmpc_controller', 'nmpc_node', 'nmpc_controller'),
         ('debris_bag', 'recorder', 'recorder'),
         ('debris_testing', 'fc_standin', 'fc_standin'))
THREAD_LIMITS = ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS')

SCRIPT = textwrap.dedent('''
    import os, signal, sys, threading, time
    from debris_core.ros.runner import SignalStop
    sig = getattr(signal, sys.argv[1])
    stop = SignalStop()
    stop.install()
    stopped = threading.Event()
    if sys.argv[2] == 'attached':
        assert stop.attach(stopped.set)
        os.kill(os.getpid(), sig)
        while not stopped.wait(0.01):  # the main thread runs bytecode, as a spin loop does:
            pass                       # a signal a BLAS thread took runs the handler then
        print('stopped', flush=True)
    try:
        os.kill(os.getpid(), sig)
        while True:
            time.sleep(0.01)
    except KeyboardInterrupt:
        print('interrupted', flush=True)
''')


@pytest.mark.parametrize('signame', ['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('attached', ['attached', 'none'])
def test_signal_stops_then_interrupts(signame, attached):
    proc = subprocess.run([sys.executable, '-c', SCRIPT, signame, attached],
                          capture_output=True, text=True, timeout=DEADLINE_S)
    assert proc.returncode == 0, proc.stderr
    expected = (['stopped'] if attached == 'attached' else []) + ['interrupted']
    assert proc.stdout.split() == expected
    assert proc.stderr == ''


def node_params(name: str, tmp_path) -> dict:
    """The least a node needs to start idle (the queue its world, the recorder a folder)."""
    if name == 'debris_queue':
        return {'world_file': str(write_world(SMALL_WORLD, tmp_path / 'world.yaml'))}
    if name == 'recorder':
        return {'output_dir': str(tmp_path / 'bag')}
    return {}


# the executors each node supports, its default first (the recorder: single_threaded only)
SUPPORTED = {name: recorder_node.EXECUTORS if name == recorder_node.NODE_NAME else EXECUTORS
             for _, _, name in NODES}
# every node on its default executor, and those that support another one on that too
RUNS = [(*node, None) for node in NODES] + [(*node, kind) for node in NODES
                                            for kind in SUPPORTED[node[2]][1:]]


@pytest.mark.parametrize('signame', ['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('package,exe,name,executor', RUNS,
                         ids=[n + (f'-{e}' if e else '') for _, _, n, e in RUNS])
def test_idle_node_started_without_the_launcher_environment_stops_on_signal(
        package, exe, name, executor, signame, tmp_path, ros_domain):
    params = tmp_path / 'params.yaml'
    params.write_text(yaml.safe_dump({name: {'ros__parameters': node_params(name, tmp_path)}}))
    env = {k: v for k, v in os.environ.items() if k not in THREAD_LIMITS}
    env['ROS_DOMAIN_ID'] = str(ros_domain)
    log = tmp_path / f'{name}.log'
    own = [] if executor is None else ['--executor', executor]
    with open(log, 'wb') as out:
        proc = subprocess.Popen([str(executable(package, exe)), *own, '--ros-args',
                                 '--params-file', str(params)], stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
    code, output = signal_once_spinning(proc, [name], signame, log, EXIT_DEADLINE_S)
    assert code == 0, output
    assert 'Traceback' not in output
    expected = executor or SUPPORTED[name][0]
    assert f'spinning on the {expected} executor' in output
