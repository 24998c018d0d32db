"""The one ``main()`` every executable of the graph uses (rclpy Jazzy conventions).

A node constructor raises :class:`~debris_core.config.ConfigError` (or rclpy's parameter
exceptions) for a user mistake: a bad parameter or world file. That is reported as one line on
stderr and exit status 2, never as a traceback. So is a ``--params-file`` that is not a
YAML text (read first with :func:`debris_core.yaml_input.load_yaml_file`, the project's one
reader: binary, not UTF-8, huge, nested, aliases) and any other ROS argument rcl refuses (its
message without source locations; rcl logs its own line before it). Any other exception is a
bug and keeps its traceback. The process exits 0 after a normal shutdown (SIGINT, SIGTERM).

Signals: rclpy's own handlers shut the context down from inside the signal handler, which can
abort a message take half-way (``RuntimeError`` from the middleware) and leaves no chance to
finish work. Here SIGINT and SIGTERM are blocked in every thread and taken by a helper thread
(``sigwait``) that wakes the executor through a guard condition: the node stops between two
callbacks while the context is still valid, ``on_exit`` runs, then rclpy shuts down. A
second signal interrupts at once. A thread started before the signals were blocked (a BLAS
thread pool started by importing NumPy, say) still receives them: for those, the same stop is
also installed as the process's Python-level handler, so a signal never falls back to the
default action (termination without finishing the work). Python runs that handler in the main
thread only when the main thread next executes bytecode, and an idle node's main thread waits
in the executor without a time-out: so the C-level handler also writes the signal to a pipe
(``signal.set_wakeup_fd``) whose reader thread wakes the executor through a second guard
condition (a no-op callback), and the Python handler runs at once. Every signal is handled
once: by ``sigwait`` if no thread can take it, else by the Python handler.

A callback that must end the node for a reason (not a user mistake in a file: a state in which
the node refuses to run) raises :class:`NodeExit`: one line on stderr, its exit status.

Executors (``--executor NAME`` among the executable's own arguments, before ``--ros-args``):

* ``events`` (the default where the executable supports it and rclpy has it):
  ``rclpy.experimental.EventsExecutor``, whose wait and dispatch are C++. Measured on the
  project's 2-core machine (``make bench-graph``; a two-process ping-pong: about 0.33 against
  1.1 ms of CPU per message and side) it is what makes the lockstep graph fast. In this rclpy
  (7.1.5) it refuses guard conditions (the nodes' work runs through
  :class:`~debris_core.ros.trigger.WorkTrigger`, this module's stop through tasks), its
  ``spin()`` ran no callback (checked: the loop here calls ``spin_once``) and it does not pass
  a subscription's message info (the recorder, whose log times come from it, runs
  ``single_threaded`` only).
* ``single_threaded``: :class:`~rclpy.executors.SingleThreadedExecutor` (what ``rclpy.spin``
  uses). Not rclpy's ``MultiThreadedExecutor``: with it the composed graph stalled for whole
  lockstep time-outs (a work trigger not picked up until the next wake), which breaks the
  lockstep's repeatability.

An executor the executable does not support, or an unknown name, is one line and exit 2.
"""
from __future__ import annotations

import _thread
import os
import re
import signal
import sys
import threading
from typing import Callable, Sequence

import rclpy
from rclpy.context import Context
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from debris_core.config import ConfigError
from debris_core.yaml_input import load_yaml_file

EXIT_CONFIG_ERROR = 2
EVENTS = 'events'
SINGLE_THREADED = 'single_threaded'
EXECUTORS = (EVENTS, SINGLE_THREADED)
"""The executors a node process can spin on, the preferred first."""
SPIN_PERIOD_S = 1.0  # s, wall: the events executor's spin_once time-out (a stop wakes it)
EXIT_REFUSED = 3  # NodeExit's default: the node refused to go on (a supervisor must not retry)
USER_ERRORS = (ConfigError, ParameterException, InvalidParameterTypeException,
               InvalidParameterValueException)


class NodeExit(Exception):
    """Raised in a callback to end the node: ``message`` is printed as one line, then exit."""

    def __init__(self, message: str, code: int = EXIT_REFUSED) -> None:
        super().__init__(message)
        self.code = code


class SignalStop:
    """Turns the first SIGINT/SIGTERM into a clean stop of the executor (see module doc)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested = False
        self._trigger: Callable[[], None] | None = None
        self._nudge: Callable[[], None] | None = None
        self._lock = threading.RLock()  # re-entrant: the Python handler runs on the main thread

    def install(self) -> None:
        """Block the signals (inherited by threads created later) and start the waiters.

        Call from the main thread (Python's handlers and the wake-up pipe live there).
        """
        for sig in self.SIGNALS:  # for threads that existed before the block (module doc)
            signal.signal(sig, self._on_signal)
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)  # the C-level handler must never block
        signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        signal.pthread_sigmask(signal.SIG_BLOCK, self.SIGNALS)
        threading.Thread(target=self._wait, name='signal-stop', daemon=True).start()
        threading.Thread(target=self._wake_main, args=(read_fd,), name='signal-wake',
                         daemon=True).start()

    def attach(self, trigger: Callable[[], None],
               nudge: Callable[[], None] | None = None) -> bool:
        """Register what stops the executor (``trigger``) and what merely wakes it (``nudge``).

        Returns False if a stop was already requested.
        """
        with self._lock:
            self._trigger = trigger
            self._nudge = nudge
            return not self.requested

    def _wake_main(self, read_fd: int) -> None:
        """A thread that was not blocking the signal took it: wake the main thread's wait."""
        while os.read(read_fd, 512):
            with self._lock:
                nudge = self._nudge
            if nudge is not None:
                nudge()

    def _wait(self) -> None:
        while True:
            signal.sigwait(self.SIGNALS)
            if not self._request():
                _thread.interrupt_main()  # runs _on_signal in the main thread, which raises

    def _on_signal(self, signum: int, frame: object) -> None:
        if not self._request():
            raise KeyboardInterrupt  # not interrupt_main: it would call this handler again

    def _request(self) -> bool:
        """Wake the executor on the first signal (True); False: interrupt the main thread."""
        with self._lock:
            again, self.requested = self.requested, True
            trigger = self._trigger
        if again or trigger is None:
            return False
        trigger()
        return True


def _raise_interrupt() -> None:
    raise KeyboardInterrupt


def _rcl_message(exc: Exception) -> str:
    """rcl's error as one line, without its source locations (``, at /path/file.c:123``)."""
    return ' '.join(re.sub(r',? at \S+:\d+', '', str(exc)).split())


def _params_files(argv: list[str]) -> list[str]:
    """The ``--params-file`` paths among the ROS arguments of ``argv``."""
    files, in_ros_args = [], False
    for arg, following in zip(argv, argv[1:] + ['']):
        if arg == '--ros-args':
            in_ros_args = True
        elif arg == '--':
            in_ros_args = False
        elif in_ros_args and arg == '--params-file' and following:
            files.append(following)
    return files


def _pass() -> None:
    """The nudge's callback: nothing (waking the executor is the point)."""


def make_executor(kind: str, context: Context | None = None):
    """A new executor of ``kind`` (one of :data:`EXECUTORS`) on ``context`` (default: rclpy's)."""
    if kind == EVENTS:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == SINGLE_THREADED:
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor {kind!r} (one of {", ".join(EXECUTORS)})')


Spinning = tuple[Callable[[], None], Callable[[], None], Callable[[], None]]


def _spinning(kind: str, spinner, first: Node) -> Spinning:
    """What stops ``spinner`` and what merely wakes it (callable from any thread), and its
    spin loop.

    Single-threaded: two guard conditions of the first node, ``spin()``. Events (no guard
    conditions): tasks of the executor, which wake its ``spin_once`` (checked from another
    thread), and a ``spin_once`` loop (its ``spin()`` ran no callback: module doc).
    """
    if kind == SINGLE_THREADED:
        wake = first.create_guard_condition(_raise_interrupt)
        nudge = first.create_guard_condition(_pass)  # the pending Python handler then runs
        return wake.trigger, nudge.trigger, spinner.spin

    def spin() -> None:
        while spinner.context.ok():
            spinner.spin_once(timeout_sec=SPIN_PERIOD_S)
    return (lambda: spinner.create_task(_raise_interrupt),
            lambda: spinner.create_task(_pass), spin)


NodeFactory = Callable[[], Node]
OnExit = Callable[[Node], None]


def events_executor_available() -> bool:
    """Does this rclpy have ``rclpy.experimental.EventsExecutor``?"""
    try:
        from rclpy.experimental import EventsExecutor  # noqa: F401
    except ImportError:
        return False
    return True


def executor_choice(argv: Sequence[str], supported: Sequence[str] = EXECUTORS) -> str:
    """The executor named by ``--executor`` among ``argv``'s own (non-ROS) arguments.

    Without the option: the first of ``supported`` this rclpy has. ``ConfigError`` (one line)
    for a name that is not in ``supported`` or an executor this rclpy lacks.
    """
    own, in_ros_args = [], False
    for arg in argv[1:]:  # the executable's own: outside every --ros-args ... -- block
        if arg == '--ros-args':
            in_ros_args = True
        elif in_ros_args and arg == '--':
            in_ros_args = False
        elif not in_ros_args:
            own.append(arg)
    choice = None
    for i, arg in enumerate(own):
        if arg == '--executor':
            if i + 1 >= len(own):
                raise ConfigError(f'--executor: needs a value (one of {", ".join(supported)})')
            choice = own[i + 1]
        elif arg.startswith('--executor='):
            choice = arg.split('=', 1)[1]
    have_events = events_executor_available()
    if choice is None:
        usable = [kind for kind in supported if kind != EVENTS or have_events]
        if not usable:
            raise ConfigError(f'no executor: this one needs {", ".join(supported)}, which this '
                              'rclpy does not have')
        return usable[0]
    if choice not in supported:
        raise ConfigError(f'--executor: must be one of {", ".join(supported)} here, '
                          f'got {choice!r}')
    if choice == EVENTS and not have_events:
        raise ConfigError('--executor: events needs rclpy.experimental.EventsExecutor, which '
                          'this rclpy does not have (use single_threaded)')
    return choice


def run_node(factory: NodeFactory, name: str, args: list[str] | None = None,
             on_exit: OnExit | None = None, executors: Sequence[str] = EXECUTORS) -> int:
    """Initialise rclpy, build the node with ``factory`` and spin it until a signal.

    ``executors`` are the executors the node supports, its default first (module doc).
    Returns the exit status: 0 after a signal, 2 for a user error at construction (or a bad
    ``--executor``), a :class:`NodeExit`'s code when a callback ended the node.
    """
    return run_nodes([(factory, on_exit)], name, args, executors=executors)


def run_nodes(nodes: Sequence[tuple[NodeFactory, OnExit | None]], name: str,
              args: list[str] | None = None, params_files: Sequence[str] = (),
              executors: Sequence[str] = EXECUTORS) -> int:
    """:func:`run_node` for several nodes in one process, spun on one executor.

    ``nodes`` are built in order (each ``on_exit`` runs after spinning, in the same order);
    ``params_files`` are checked like the ``--params-file`` paths of ``args`` (nodes built
    with their own arguments name theirs); ``executors`` are those every node supports. A
    user error in any constructor is one line and exit status 2.
    """
    argv = list(sys.argv if args is None else args)
    try:
        kind = executor_choice(argv, executors)
        for path in [*_params_files(argv), *params_files]:
            load_yaml_file(path, 'parameter file')  # one line for any byte stream
    except ConfigError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
        return EXIT_CONFIG_ERROR
    stop = SignalStop()
    stop.install()  # before rclpy.init, so the middleware's threads inherit the signal mask
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as exc:  # the ROS arguments: e.g. a --params-file rcl cannot parse
        print(f'{name}: error: {_rcl_message(exc)}', file=sys.stderr, flush=True)
        return EXIT_CONFIG_ERROR
    built: list[tuple[Node, OnExit | None]] = []
    spinner = None
    code = 0
    try:
        try:
            for factory, on_exit in nodes:
                built.append((factory(), on_exit))
        except USER_ERRORS as exc:
            print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
            return EXIT_CONFIG_ERROR
        except _rclpy.RCLError as exc:  # a node's own ROS arguments
            print(f'{name}: error: {_rcl_message(exc)}', file=sys.stderr, flush=True)
            return EXIT_CONFIG_ERROR
        built[0][0].get_logger().info(f'spinning on the {kind} executor')
        spinner = make_executor(kind, built[0][0].context)
        for node, _ in built:
            spinner.add_node(node)
        wake, nudge, spin = _spinning(kind, spinner, built[0][0])
        if stop.attach(wake, nudge):
            spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except NodeExit as exc:
        print(f'{name}: {exc}', file=sys.stderr, flush=True)
        code = exc.code
    finally:
        if spinner is not None:
            spinner.shutdown()
        for node, on_exit in built:
            if on_exit is not None:
                try:
                    on_exit(node)
                except (KeyboardInterrupt, ExternalShutdownException):
                    pass
        for node, _ in built:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
