"""The one ``main()`` every executable of the graph uses (rclpy Jazzy conventions).

A node constructor raises :class:`~debris_core.config.ConfigError` (or rclpy's parameter
exceptions) for a user mistake: a bad parameter or world file. That is reported as one line on
stderr and exit status 2, never as a traceback; any other exception is a bug and keeps its
traceback. The process exits 0 after a normal shutdown (SIGINT, SIGTERM).

Signals: rclpy's own handlers shut the context down from inside the signal handler, which can
abort a message take half-way (``RuntimeError`` from the middleware) and leaves no chance to
finish work. Here SIGINT and SIGTERM are blocked in every thread and taken by a helper thread
(``sigwait``) that wakes the executor through a guard condition: the node stops between two
callbacks while the context is still valid, ``on_exit`` runs, then rclpy shuts down. A
second signal interrupts at once. A thread started before the signals were blocked (a BLAS
thread pool started by importing NumPy, say) still receives them: for those, the same stop is
also installed as the process's Python-level handler, so a signal never falls back to the
default action (termination without finishing the work).
"""
from __future__ import annotations

import _thread
import signal
import sys
import threading
from typing import Callable

import rclpy
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from debris_core.config import ConfigError

EXIT_CONFIG_ERROR = 2
USER_ERRORS = (ConfigError, ParameterException, InvalidParameterTypeException,
               InvalidParameterValueException)


class SignalStop:
    """Turns the first SIGINT/SIGTERM into a clean stop of the executor (see module doc)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested = False
        self._trigger: Callable[[], None] | None = None
        self._lock = threading.RLock()  # re-entrant: the Python handler runs on the main thread

    def install(self) -> None:
        """Block the signals (inherited by threads created later) and start the waiter."""
        for sig in self.SIGNALS:  # for threads that existed before the block (module doc)
            signal.signal(sig, self._on_signal)
        signal.pthread_sigmask(signal.SIG_BLOCK, self.SIGNALS)
        threading.Thread(target=self._wait, name='signal-stop', daemon=True).start()

    def attach(self, trigger: Callable[[], None]) -> bool:
        """Register what wakes the executor; False if a stop was already requested."""
        with self._lock:
            self._trigger = trigger
            return not self.requested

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


def run_node(factory: Callable[[], Node], name: str, args: list[str] | None = None,
             on_exit: Callable[[Node], None] | None = None) -> int:
    """Initialise rclpy, build the node with ``factory`` and spin it until a signal."""
    stop = SignalStop()
    stop.install()  # before rclpy.init, so the middleware's threads inherit the signal mask
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        try:
            node = factory()
        except USER_ERRORS as exc:
            print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
            return EXIT_CONFIG_ERROR
        wake = node.create_guard_condition(_raise_interrupt)
        if stop.attach(wake.trigger):
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            if on_exit is not None:
                try:
                    on_exit(node)
                except (KeyboardInterrupt, ExternalShutdownException):
                    pass
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
