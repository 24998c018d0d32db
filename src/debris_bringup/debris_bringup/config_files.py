"""The installed parameter and world files (the repository's top-level ``config/``), no ROS.

``colcon build`` installs ``config/*.yaml`` into ``share/debris_bringup/config``; every tool
finds them through the ament index, so commands work from any directory.
"""
from __future__ import annotations

from pathlib import Path

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError

PACKAGE = 'debris_bringup'
CONFIG_DIR = 'config'
MISSION_PARAMS = 'mission.yaml'
FLIGHT_COMPUTER_PARAMS = 'flight_computer.yaml'
DEFAULT_WORLD = 'default_world.yaml'


class ConfigNotInstalledError(LookupError):
    """The bring-up package (and so its config) is not on the ament index."""


def config_dir() -> Path:
    """Return the installed config folder of the bring-up package."""
    try:
        return Path(get_package_share_directory(PACKAGE)) / CONFIG_DIR
    except PackageNotFoundError:
        raise ConfigNotInstalledError(
            f'package {PACKAGE!r} not found on AMENT_PREFIX_PATH (run `make build` and '
            f'`source scripts/env.sh`, or source install/setup.bash)') from None


def config_file(name: str) -> Path:
    """Return the installed config file ``name`` (e.g. ``mission.yaml``)."""
    return config_dir() / name
