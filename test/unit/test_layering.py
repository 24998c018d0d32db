"""The cores never import rclpy: algorithms and mission logic run without ROS.

Every module of ``src/*/<package>/`` is a core unless it is part of the ROS layer listed here
(the nodes, the runner and contract helpers, the launcher, the recorder and player nodes).
A new module is checked by default. All of them are imported in one fresh interpreter (an
import already done by this test process must not hide one) and ``rclpy`` is looked up in
``sys.modules`` after each.
"""
from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

SRC = Path(__file__).resolve().parents[2] / 'src'

# The ROS layer: what translates messages, synchronises and times (rclpy allowed).
ROS_LAYER = {
    'apf_planner.planner_node', 'chaser_sim.sim_node', 'debris_queue.queue_node',
    'nmpc_controller.nmpc_node', 'debris_viz.live_view',
    'debris_bag.player', 'debris_bag.qos', 'debris_bag.recorder_node', 'debris_bag.replay_node',
    'debris_bringup.composed', 'debris_bringup.launcher',
    'debris_core.ros.contract', 'debris_core.ros.convert', 'debris_core.ros.gates',
    'debris_core.ros.params', 'debris_core.ros.remap', 'debris_core.ros.runner',
    'debris_core.ros.trigger',
}
TEST_SUPPORT = 'debris_testing'  # the tests' helpers: not a core

PROBE = '''
import json, importlib, sys
found = []
for name in json.loads(sys.argv[1]):
    importlib.import_module(name)
    if 'rclpy' in sys.modules:
        found.append(name)
        break
print(json.dumps(found))
'''


def core_modules() -> list[str]:
    """Dotted names of every module of the packages' Python sources outside the ROS layer."""
    names = []
    for package_dir in sorted(p for p in SRC.glob('*/*') if (p / '__init__.py').is_file()):
        if package_dir.name == TEST_SUPPORT or package_dir.parent.name != package_dir.name:
            continue
        for path in sorted(package_dir.rglob('*.py')):
            parts = path.relative_to(package_dir.parent).with_suffix('').parts
            if parts[-1] == '__init__':
                parts = parts[:-1]
            name = '.'.join(parts)
            if name not in ROS_LAYER:
                names.append(name)
    return names


def test_the_layer_list_names_modules_that_exist():
    every = {'.'.join(p.relative_to(d.parent).with_suffix('').parts)
             for d in SRC.glob('*/*') if (d / '__init__.py').is_file()
             for p in d.rglob('*.py')}
    assert ROS_LAYER <= every, sorted(ROS_LAYER - every)


def test_no_core_module_imports_rclpy():
    names = core_modules()
    assert len(names) > 40, names  # the packages were found
    out = subprocess.run([sys.executable, '-c', PROBE, json.dumps(names)], check=True,
                         capture_output=True, text=True, timeout=300)
    first = json.loads(out.stdout.strip().splitlines()[-1])
    assert first == [], f'{first[0]} imports rclpy (directly or through a core it imports)'
