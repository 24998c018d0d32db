"""Helpers for the tests' fixtures: one rclpy context, one polling loop."""
from __future__ import annotations

from pathlib import Path
import signal
import subprocess
import time
from typing import Callable, Iterator, TypeVar

from builtin_interfaces.msg import Time
from rcl_interfaces.srv import ListParameters
import rclpy
from rclpy.node import Node

DEADLINE_S = 30.0  # s, wall: generous bound for every wait (2 shared cores)
POLL_S = 0.05      # s, wall
T = TypeVar('T')


def rclpy_context(domain_id: int | None = None) -> Iterator[None]:
    """Initialise rclpy (on ``domain_id`` if given) for one test; shut it down afterwards.

    Use it as the body of a fixture: ``yield from rclpy_context()``.
    """
    if domain_id is None:
        rclpy.init()
    else:
        rclpy.init(domain_id=domain_id)
    try:
        yield
    finally:
        rclpy.try_shutdown()


def wait_for(predicate: Callable[[], T], what: str, deadline_s: float = DEADLINE_S,
             step: Callable[[], object] | None = None) -> T:
    """Poll ``predicate`` until it returns a truthy value and return that value.

    ``AssertionError`` naming ``what`` after ``deadline_s`` of wall time. ``step`` runs
    between two polls (e.g. ``lambda: executor.spin_once(timeout_sec=0.05)``); without it the
    loop sleeps ``POLL_S``. A deadline, not a timing: it only bounds how long a broken test
    hangs.
    """
    deadline = time.monotonic() + deadline_s
    while not (value := predicate()):
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out waiting for {what} ({deadline_s:g} s)')
        if step is None:
            time.sleep(POLL_S)
        else:
            step()
    return value


def stamp_s(stamp: Time) -> float:
    """A ``builtin_interfaces/Time`` in seconds (float: for assertions, not for arithmetic)."""
    return stamp.sec + stamp.nanosec * 1e-9


def node_answers(probe: Node, name: str, proc: subprocess.Popen) -> bool:
    """True once the node ``/name`` answers ``list_parameters`` (its executor spins), or once
    ``proc`` (the process that should host it) has exited, so a wait on it ends either way."""
    if proc.poll() is not None:
        return True
    client = probe.create_client(ListParameters, f'/{name}/list_parameters')
    try:
        if not client.wait_for_service(timeout_sec=0.5):
            return False
        future = client.call_async(ListParameters.Request())
        rclpy.spin_until_future_complete(probe, future, timeout_sec=2.0)
        return future.done() and future.result() is not None
    finally:
        probe.destroy_client(client)


def signal_once_spinning(proc: subprocess.Popen, names: list[str], signame: str, log: Path,
                         exit_deadline_s: float) -> tuple[int, str]:
    """Wait until every node of ``names`` hosted by ``proc`` spins, send it ``signame``
    ('SIGINT', 'SIGTERM') and wait for its exit; ``(exit code, the log's text)``. The process
    is killed if any step fails (no orphan)."""
    probe = rclpy.create_node('signal_probe')
    try:
        for name in names:
            wait_for(lambda n=name: node_answers(probe, n, proc), f'{name} to spin')
        assert proc.poll() is None, log.read_text()
        proc.send_signal(getattr(signal, signame))
        code = proc.wait(timeout=exit_deadline_s)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        probe.destroy_node()
    return code, log.read_text()
