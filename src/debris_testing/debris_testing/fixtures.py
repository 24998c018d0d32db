"""Helpers for the tests' fixtures: one rclpy context, one polling loop."""
from __future__ import annotations

import time
from typing import Callable, Iterator, TypeVar

from builtin_interfaces.msg import Time
import rclpy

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
