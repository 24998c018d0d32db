"""Shared pytest configuration of the three test levels (unit/, node/, system/).

Every test is marked with its level (the folder it lives in), so ``pytest -m unit`` or
``make test-unit`` runs one level. Helpers shared by the levels live in ``debris_testing``.
"""
import itertools
import os
from pathlib import Path

import pytest

from debris_testing.fixtures import rclpy_context

REPO = Path(__file__).resolve().parents[1]
LEVELS = ('unit', 'node', 'system')
# ROS domains 0-101 keep the DDS ports below Linux's ephemeral range (ROS 2 docs); the
# environment default takes 1-40, the ros_domain fixture 41-80 (bench/recorder_bench 81-101).
ENV_DOMAIN_BASE, ENV_DOMAIN_SPAN = 1, 40
DOMAIN_BASE, DOMAIN_SPAN = 41, 40
_DOMAINS = itertools.count()

# Keep every test's DDS traffic on this machine and off other runs' domains.
os.environ.setdefault('ROS_DOMAIN_ID', str(ENV_DOMAIN_BASE + os.getpid() % ENV_DOMAIN_SPAN))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('MPLBACKEND', 'Agg')


def pytest_collection_modifyitems(config, items) -> None:
    """Mark each test with its level, the name of the folder below test/ it lives in."""
    for item in items:
        parts = Path(str(item.fspath)).resolve().relative_to(REPO / 'test').parts
        if parts and parts[0] in LEVELS:
            item.add_marker(getattr(pytest.mark, parts[0]))


@pytest.fixture
def repo() -> Path:
    """The repository root."""
    return REPO


@pytest.fixture
def ros_domain():
    """rclpy on a domain of its own (from the pid), for tests that start ROS processes."""
    domain = DOMAIN_BASE + (os.getpid() + next(_DOMAINS)) % DOMAIN_SPAN
    for _ in rclpy_context(domain):
        yield domain
