"""Shared pytest fixtures: paths of the repository."""
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def repo() -> Path:
    """The repository root."""
    return REPO


# Keep every test's DDS traffic on this machine and off other runs' domains.
os.environ.setdefault('ROS_DOMAIN_ID', str(20 + os.getpid() % 150))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('MPLBACKEND', 'Agg')
