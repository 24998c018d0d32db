"""Shared pytest fixtures and helpers: repository paths, private ROS domains, polling."""
import itertools
import os
from pathlib import Path
import time

import pytest
import rclpy

REPO = Path(__file__).resolve().parents[1]
DEADLINE_S = 30.0        # s, wall: generous bound for every wait (2 shared cores)
POLL_S = 0.05            # s, wall
# ROS domains 0-101 keep the DDS ports below Linux's ephemeral range (ROS 2 docs); the
# environment default takes 1-40, the ros_domain fixture 41-80 (bench/recorder_bench 81-101).
ENV_DOMAIN_BASE, ENV_DOMAIN_SPAN = 1, 40
DOMAIN_BASE, DOMAIN_SPAN = 41, 40
_DOMAINS = itertools.count()


@pytest.fixture
def repo() -> Path:
    """The repository root."""
    return REPO


# Keep every test's DDS traffic on this machine and off other runs' domains.
os.environ.setdefault('ROS_DOMAIN_ID', str(ENV_DOMAIN_BASE + os.getpid() % ENV_DOMAIN_SPAN))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('MPLBACKEND', 'Agg')


@pytest.fixture
def ros_domain():
    """rclpy on a domain of its own (from the pid), for tests that start ROS processes."""
    domain = DOMAIN_BASE + (os.getpid() + next(_DOMAINS)) % DOMAIN_SPAN
    rclpy.init(domain_id=domain)
    yield domain
    rclpy.try_shutdown()


def wait_for(predicate, what: str, deadline_s: float = DEADLINE_S) -> None:
    """Poll ``predicate`` until it holds; AssertionError naming ``what`` after the deadline."""
    deadline = time.monotonic() + deadline_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out waiting for {what}')
        time.sleep(POLL_S)
