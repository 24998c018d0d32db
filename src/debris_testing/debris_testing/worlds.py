"""World descriptions shared by the tests (the mapping a world YAML file holds)."""
from __future__ import annotations

from pathlib import Path

import yaml

from debris_core.world import parse_world, World

# Two targets and two spheres in a 3 x 3 m field: a mission flown in a few seconds of wall time.
SMALL_WORLD = {
    'frame_id': 'map',
    'dock': [0.0, 0.0],
    'targets': [{'name': 'A', 'position': [2.5, 0.6]}, {'name': 'B', 'position': [1.0, 2.2]}],
    'obstacles': [{'name': 'X', 'position': [1.3, 0.3], 'radius': 0.35},
                  {'name': 'Y', 'position': [2.2, 1.6], 'radius': 0.3}],
}

# A short LEO mission in LVLH (m): two targets, two keep-out spheres, with config/leo_mission.yaml.
SMALL_3D_WORLD = {
    'frame_id': 'lvlh',
    'dock': [0.0, 0.0, 0.0],
    'targets': [{'name': 'A', 'position': [25.0, 40.0, 10.0]},
                {'name': 'B', 'position': [-20.0, 30.0, -15.0]}],
    'obstacles': [{'name': 'X', 'position': [12.0, 20.0, 5.0], 'radius': 6.0},
                  {'name': 'Y', 'position': [2.0, 35.0, -2.0], 'radius': 5.0}],
}


def small_world(name: str = 'small') -> World:
    """The parsed :data:`SMALL_WORLD`."""
    return parse_world(SMALL_WORLD, name)


def write_world(data: dict, path: Path) -> Path:
    """Write a world mapping to ``path`` as YAML; return the path."""
    path.write_text(yaml.safe_dump(data), encoding='utf-8')
    return path
