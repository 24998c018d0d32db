"""How `make build` chooses to build interfaces/tf2_msgs: only where no installed prefix has it.

scripts/interface_paths.sh prints the colcon base paths of the packages of interfaces/ that no
prefix of AMENT_PREFIX_PATH has on its ament index, the workspace's own install/ not counted.
It runs here in a copy of the workspace's layout (the script, interfaces/), so that the
workspace's install/ can be made up.
"""
from pathlib import Path
import shutil
import subprocess

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def workspace(tmp_path) -> Path:
    ws = tmp_path / 'ws'
    (ws / 'scripts').mkdir(parents=True)
    shutil.copy(REPO / 'scripts' / 'interface_paths.sh', ws / 'scripts')
    shutil.copytree(REPO / 'interfaces', ws / 'interfaces')
    return ws


def prefix(root: Path, *packages: str) -> Path:
    """An install prefix whose ament index lists ``packages``."""
    index = root / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    for package in packages:
        (index / package).touch()
    return root


def interface_paths(ws: Path, *prefixes: Path) -> list[str]:
    env = {'PATH': '/usr/bin:/bin', 'AMENT_PREFIX_PATH': ':'.join(map(str, prefixes))}
    out = subprocess.run(['bash', str(ws / 'scripts' / 'interface_paths.sh')], env=env,
                         capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_tf2_msgs_is_built_where_no_prefix_has_it(workspace, tmp_path):
    wheels = prefix(tmp_path / 'venv', 'rclpy', 'geometry_msgs')   # the PyPI wheels
    assert interface_paths(workspace, wheels) == ['interfaces/tf2_msgs']
    assert interface_paths(workspace) == ['interfaces/tf2_msgs']


def test_tf2_msgs_of_an_installed_prefix_is_used(workspace, tmp_path):
    jazzy = prefix(tmp_path / 'opt_ros_jazzy', 'rclpy', 'tf2_msgs')  # a stock Jazzy install
    wheels = prefix(tmp_path / 'venv', 'rclpy')
    assert interface_paths(workspace, wheels, jazzy) == []


def test_the_workspace_own_build_of_tf2_msgs_does_not_count(workspace, tmp_path):
    own = prefix(workspace / 'install' / 'tf2_msgs', 'tf2_msgs')   # an earlier `make build`
    wheels = prefix(tmp_path / 'venv', 'rclpy')
    assert interface_paths(workspace, own, wheels) == ['interfaces/tf2_msgs']
