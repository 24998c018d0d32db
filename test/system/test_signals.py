"""SignalStop (debris_core.ros.runner) in a process of its own, signals to itself.

The first SIGINT/SIGTERM runs the attached stop; a second one, or one before anything is
attached, interrupts the main thread with KeyboardInterrupt: never a traceback. The process
imports NumPy (through debris_core), so its BLAS threads, started before the signals are
blocked, may take a signal: the Python-level handler path is exercised too.
"""
import subprocess
import sys
import textwrap

import pytest

from debris_testing.fixtures import DEADLINE_S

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
