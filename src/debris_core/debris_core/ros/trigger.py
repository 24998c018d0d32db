"""A node's work step, run by the executor that spins the node (never in a subscription).

Subscriptions store what they received and call :meth:`WorkTrigger.trigger`; the work then
runs as a callback of its own in the node's executor, once for any number of triggers before
it ran (a trigger during the work runs it once more afterwards):

* on rclpy's Python executors (``SingleThreadedExecutor``, also before the node is added to
  any executor) through a guard condition of the node, created at the first trigger;
* on ``rclpy.experimental.EventsExecutor``, which refuses guard conditions in this rclpy
  (7.1.5), as a task of the executor (``create_task``).

Which one is decided at each trigger from ``node.executor``, so a node class does not know
which executor runs it (:mod:`debris_core.ros.runner` chooses).
"""
from __future__ import annotations

from typing import Callable

from rclpy.executors import Executor
from rclpy.node import Node


class WorkTrigger:
    """Runs ``work`` in the executor of ``node`` after :meth:`trigger` (coalesced)."""

    def __init__(self, node: Node, work: Callable[[], None]) -> None:
        self._node = node
        self._work = work
        self._guard = None  # the guard condition (Python executors), created at first use
        self._scheduled = False  # a task is queued (EventsExecutor)

    def trigger(self) -> None:
        """Ask for one run of the work after the current callback."""
        executor = self._node.executor
        if executor is None or isinstance(executor, Executor):
            if self._guard is None:
                self._guard = self._node.create_guard_condition(self._work)
            self._guard.trigger()
        elif not self._scheduled:
            self._scheduled = True
            executor.create_task(self._run)

    def _run(self) -> None:
        self._scheduled = False  # a trigger from inside the work queues the next run
        self._work()
