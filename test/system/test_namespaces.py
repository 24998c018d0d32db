"""Two chasers in two namespaces on one domain: each its own world; neither hears the other."""
from pathlib import Path
import subprocess
import sys

import numpy as np
import yaml

from debris_analysis.recording import load_recording
from debris_bringup.params import topic_names
from debris_testing.bags import transforms
from debris_testing.worlds import SMALL_WORLD, write_world

MIRRORED = dict(SMALL_WORLD, targets=[{'name': 'A', 'position': [-2.5, 0.6]},
                                      {'name': 'B', 'position': [-1.0, 2.2]}],
                obstacles=[{'name': 'X', 'position': [-1.3, 0.3], 'radius': 0.35},
                           {'name': 'Y', 'position': [-2.2, 1.6], 'radius': 0.3}])
MISSION_TIMEOUT_S = 300
DEADLINE_S = 600  # s, wall: both missions in parallel on 2 cores


def frame_pairs(bag_dir: Path, topic: str) -> set[tuple[str, str]]:
    """The (parent, child) frames of the transforms recorded on ``topic``."""
    return {(t.header.frame_id, t.child_frame_id) for t in transforms(bag_dir, topic)}


def test_two_chasers_in_two_namespaces_share_a_domain(tmp_path):
    runs = {}
    for ns, world in (('/c1', SMALL_WORLD), ('/c2', MIRRORED)):
        world_file = write_world(world, tmp_path / f'{ns[1:]}.yaml')
        run_dir = tmp_path / ns[1:]
        log = open(tmp_path / f'{ns[1:]}.log', 'wb')
        proc = subprocess.Popen(
            [sys.executable, '-m', 'debris_bringup.launcher', '--world', str(world_file),
             '--namespace', ns, '--run-dir', str(run_dir), '--no-plot',
             '--timeout', str(MISSION_TIMEOUT_S)],
            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        runs[ns] = (proc, run_dir, world)
    for ns, (proc, _, _) in runs.items():
        assert proc.wait(timeout=DEADLINE_S) == 0, (tmp_path / f'{ns[1:]}.log').read_text()
    for ns, (_, run_dir, world) in runs.items():
        metrics = yaml.safe_load((run_dir / 'metrics.json').read_text())
        assert metrics['success'] and metrics['recording_complete'], metrics
        meta = yaml.safe_load((run_dir / 'bag' / 'metadata.yaml').read_text())
        recorded = [t['topic_metadata']['name']
                    for t in meta['rosbag2_bagfile_information']['topics_with_message_count']]
        assert recorded and all(name.startswith(ns + '/') for name in recorded), recorded
        # a TF tree per namespace, with the frame names of the root namespace
        assert frame_pairs(run_dir / 'bag', f'{ns}/tf') == {('map', 'chaser')}
        assert frame_pairs(run_dir / 'bag', f'{ns}/tf_static') == {
            ('map', 'dock'), *(('map', t['name']) for t in world['targets'])}
        # the run's own world and only its own odometry: the other chaser flies mirrored
        rec = load_recording(run_dir / 'bag', topic_names({}, ns))
        expected = np.array([t['position'] for t in world['targets']])
        assert np.allclose(np.sort(rec.targets[:, 0]), np.sort(expected[:, 0]))
        side = np.sign(expected[0, 0])
        assert np.all(side * rec.odom_p[:, 0] >= -0.05)  # never on the other chaser's side
        params = yaml.safe_load((run_dir / 'params.yaml').read_text())
        assert set(params) == {f'{ns}/{n}' for n in ('chaser_sim', 'debris_queue',
                                                     'apf_planner', 'nmpc_controller',
                                                     'recorder')}
