"""Whole-graph tests: fly missions through the real processes and read the bags back.

The default mission is flown twice: the two runs must agree bit for bit (lockstep), and with
the headless loop, which composes the same cores without DDS.
"""
import json
from pathlib import Path
import subprocess

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
import yaml

from debris_analysis.metrics import held_delta_v
from debris_bringup.config_files import config_file
from debris_bringup.launcher import main as mission_main
from debris_bringup.processes import executable
from debris_core.world import load_world
from debris_testing.bags import transforms
from debris_testing.flights import assert_default_mission_is_headless
from debris_testing.worlds import SMALL_3D_WORLD, SMALL_WORLD, write_world


def fly(world: Path, run_dir: Path, params: Path | None = None, timeout_s: float = 300.0) -> int:
    return mission_main(['--world', str(world), '--params',
                         str(params or config_file('mission.yaml')),
                         '--run-dir', str(run_dir), '--timeout', str(timeout_s)])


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
def two_runs(tmp_path_factory):
    """The default mission twice: as ``ros2 run debris_bringup mission`` with no path
    arguments from a directory outside the repository, and in-process with the files."""
    runs = [tmp_path_factory.mktemp(f'run{i}') for i in range(2)]
    elsewhere = tmp_path_factory.mktemp('elsewhere')
    first = subprocess.run([str(executable('debris_bringup', 'mission')), '--run-dir',
                            str(runs[0]), '--timeout', '300'], cwd=elsewhere,
                           stdin=subprocess.DEVNULL, capture_output=True, timeout=600)
    codes = [first.returncode, fly(config_file('default_world.yaml'), runs[1])]
    return codes, runs


def test_small_mission_succeeds_and_metrics_say_so(two_runs):
    codes, runs = two_runs
    assert codes == [0, 0]
    metrics = yaml.safe_load((runs[0] / 'metrics.json').read_text())
    assert metrics['success'] is True
    assert metrics['targets_visited'] == metrics['targets_total'] == 6
    assert metrics['returned_to_dock'] is True
    assert metrics['collisions'] == 0 and metrics['min_clearance_m'] > 0.0
    assert (runs[0] / 'trajectory.png').stat().st_size > 10_000


def test_bag_holds_every_topic_of_the_contract_and_decodes(two_runs):
    _, runs = two_runs
    bag = runs[0] / 'bag'
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    for name in ('/debris/targets', '/debris/obstacles', '/planner/path', '/chaser/odom',
                 '/chaser/accel_cmd', '/mission/status', '/nmpc/status', '/clock', '/tf',
                 '/tf_static'):
        assert topics[name]['message_count'] > 0, name
    assert topics['/planner/path']['message_count'] == 7       # dock, 6 targets, dock
    assert topics['/tf_static']['message_count'] == 1          # latched, all static frames
    odom = odometry(bag)
    assert len(odom) == topics['/chaser/odom']['message_count']
    assert np.all(np.isfinite(odom))


def test_bag_holds_the_chaser_transform_of_every_odometry_sample_and_the_world_frames(
        two_runs):
    _, runs = two_runs
    bag = runs[0] / 'bag'
    odom = {row[0]: row[1:3] for row in odometry(bag)}         # stamp (s) -> x, y (m)
    tf = transforms(bag, '/tf')
    assert {(t.header.frame_id, t.child_frame_id) for t in tf} == {('map', 'chaser')}
    stamps = [t.header.stamp.sec + t.header.stamp.nanosec * 1e-9 for t in tf]
    # once per sample, from the first step to the last (the recorder may stop between the
    # last sample's odometry and its transform: one step, 0.1 s; stamps in float seconds)
    step_s = 0.1 + 1e-9
    assert stamps == sorted(set(stamps)) and stamps[0] <= step_s
    assert max(odom) - stamps[-1] <= step_s
    assert stamps == sorted(s for s in odom if stamps[0] <= s <= stamps[-1])
    for t, stamp in zip(tf, stamps):
        tr = t.transform.translation
        assert [tr.x, tr.y] == list(odom[stamp]) and tr.z == 0.0
    world = load_world(config_file('default_world.yaml'))
    static = {t.child_frame_id: t for t in transforms(bag, '/tf_static')}
    assert list(static) == ['dock', *world.target_names]
    for name, point in zip(static, [world.dock, *world.targets]):
        tr = static[name].transform.translation
        assert static[name].header.frame_id == 'map' and [tr.x, tr.y] == list(point)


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


def test_headless_and_graph_fly_the_default_world_bit_for_bit(two_runs):
    _, runs = two_runs
    graph, headless, _, rec = assert_default_mission_is_headless(runs[0])
    # both measure the flight up to COMPLETE with metrics_from_recording
    assert headless['path_length_m'] == pytest.approx(graph['path_length_m'], rel=1e-12)
    for key, value in graph['paper'].items():
        assert headless['paper'][key] == pytest.approx(value, rel=1e-12), key
    t_end = headless['mission_time_s']
    before = rec.cmd_t < t_end - 1e-9
    assert headless['delta_v_mps'] == pytest.approx(
        held_delta_v(rec.cmd_t[before], rec.cmd_a[before], t_end), rel=1e-12)


def test_bad_world_is_one_line_error_and_exit_2(tmp_path, capsys):
    world = dict(SMALL_WORLD, targets=[{'name': 'A', 'position': [1.3, 0.35]}])
    path = write_world(world, tmp_path / 'bad.yaml')
    assert fly(path, tmp_path / 'run') == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'targets[0].position' in err[0] and 'inside' in err[0]


def test_short_3d_cw_mission_through_the_graph(tmp_path):
    world = write_world(SMALL_3D_WORLD, tmp_path / 'small_3d.yaml')
    run = tmp_path / 'run'
    code = fly(world, run, config_file('leo_mission.yaml'), timeout_s=180.0)
    metrics = json.loads((run / 'metrics.json').read_text())
    assert code == 0, metrics
    assert metrics['success'] is True and metrics['collisions'] == 0
    assert metrics['targets_visited'] == metrics['targets_total'] == 2
    assert metrics['min_clearance_m'] > 0.0
    # measured: 1406 s, 2.23 m/s (a flight disturbed by foreign commands took 4100 s, 24.8 m/s)
    assert metrics['mission_time_s'] < 2000.0 and metrics['delta_v_mps'] < 4.0
    assert (run / 'trajectory.png').stat().st_size > 0
    params = yaml.safe_load((run / 'params.yaml').read_text())
    assert params['chaser_sim']['ros__parameters']['dim'] == 3
