"""Whole-graph tests: fly a small mission through the real processes and read the bag back."""
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from debris_mission.launcher import main as mission_main

SMALL_WORLD = {
    'frame_id': 'map',
    'dock': [0.0, 0.0],
    'targets': [{'name': 'A', 'position': [2.5, 0.6]}, {'name': 'B', 'position': [1.0, 2.2]}],
    'obstacles': [{'name': 'X', 'position': [1.3, 0.3], 'radius': 0.35},
                  {'name': 'Y', 'position': [2.2, 1.6], 'radius': 0.3}],
}


@pytest.fixture(scope='module')
def small_world(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('world') / 'small.yaml'
    path.write_text(yaml.safe_dump(SMALL_WORLD))
    return path


def fly(world: Path, run_dir: Path, repo: Path) -> int:
    return mission_main(['--world', str(world), '--params', str(repo / 'config/mission.yaml'),
                         '--run-dir', str(run_dir), '--timeout', '300'])


def odometry(bag_dir: Path) -> np.ndarray:
    mcap_file = next(bag_dir.glob('*.mcap'))
    rows = []
    with open(mcap_file, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=['/chaser/odom']):
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            rows.append([msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                         p.x, p.y, v.x, v.y])
    return np.array(rows)


@pytest.fixture(scope='module')
def two_runs(small_world, tmp_path_factory):
    repo = Path(__file__).resolve().parents[1]
    runs = [tmp_path_factory.mktemp(f'run{i}') for i in range(2)]
    codes = [fly(small_world, run, repo) for run in runs]
    return codes, runs


def test_small_mission_succeeds_and_metrics_say_so(two_runs):
    codes, runs = two_runs
    assert codes == [0, 0]
    metrics = yaml.safe_load((runs[0] / 'metrics.json').read_text())
    assert metrics['success'] is True
    assert metrics['targets_visited'] == metrics['targets_total'] == 2
    assert metrics['returned_to_dock'] is True
    assert metrics['collisions'] == 0 and metrics['min_clearance_m'] > 0.0
    assert (runs[0] / 'trajectory.png').stat().st_size > 10_000


def test_bag_holds_every_topic_of_the_contract_and_decodes(two_runs):
    _, runs = two_runs
    bag = runs[0] / 'bag'
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    for name in ('/debris/targets', '/debris/obstacles', '/planner/path', '/chaser/odom',
                 '/chaser/accel_cmd', '/mission/status', '/nmpc/status', '/clock'):
        assert topics[name]['message_count'] > 0, name
    assert topics['/planner/path']['message_count'] == 3       # dock -> A -> B -> dock
    odom = odometry(bag)
    assert len(odom) == topics['/chaser/odom']['message_count']
    assert np.all(np.isfinite(odom))


def complete_time(run: Path) -> float:
    metrics = yaml.safe_load((run / 'metrics.json').read_text())
    return metrics['mission_time_s']


def test_lockstep_is_deterministic(two_runs):
    _, runs = two_runs
    assert complete_time(runs[0]) == complete_time(runs[1])
    # the initial odometry is re-sent until the graph is up (np.unique drops the copies), and
    # the chaser holds at the dock after COMPLETE until the launcher stops the graph: compare
    # the flight up to the COMPLETE instant
    t_end = complete_time(runs[0])
    a, b = (np.unique(odometry(r / 'bag'), axis=0) for r in runs)
    a, b = a[a[:, 0] <= t_end], b[b[:, 0] <= t_end]
    assert len(a) > 100
    np.testing.assert_array_equal(a, b)


def test_bad_world_is_one_line_error_and_exit_2(tmp_path, capsys, repo):
    world = dict(SMALL_WORLD, targets=[{'name': 'A', 'position': [1.3, 0.35]}])
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(world))
    assert fly(path, tmp_path / 'run', repo) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'targets[0].position' in err[0] and 'inside' in err[0]
