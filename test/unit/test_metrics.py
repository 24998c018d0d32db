"""Metrics, plots and the analyze command on synthesized recordings with closed-form answers."""
import json
import math
from pathlib import Path

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, Pose, PoseArray, PoseStamped
from nav_msgs.msg import Odometry, Path as PathMsg
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from visualization_msgs.msg import Marker, MarkerArray

from debris_analysis.analyze import main as analyze_main
from debris_bag.writer import BagWriter
from debris_analysis.metrics import (compute_metrics, failed_criteria, held_delta_v,
                                     metrics_from_recording, sample_clearance, smoothness,
                                     total_curvature)
from debris_analysis.plots import (plot_clearance, plot_solve_time, plot_speed_accel,
                                   plot_trajectory)
from debris_analysis.recording import load_recording, Recording, StatusSample
from debris_analysis.report import format_table

WALL0_NS = 1_700_000_000_000_000_000   # ns, log time of sim time 0
WALL_RATE = 2.0                        # wall seconds per sim second in the synthetic runs
TYPES = {'/debris/targets': 'geometry_msgs/msg/PoseArray',
         '/debris/obstacles': 'visualization_msgs/msg/MarkerArray',
         '/planner/path': 'nav_msgs/msg/Path',
         '/chaser/odom': 'nav_msgs/msg/Odometry',
         '/chaser/accel_cmd': 'geometry_msgs/msg/AccelStamped',
         '/mission/status': 'diagnostic_msgs/msg/DiagnosticArray',
         '/nmpc/status': 'diagnostic_msgs/msg/DiagnosticArray'}


def xyz(p) -> list[float]:
    """Three floats (rclpy serializes an int put in a float64 field as garbage)."""
    return [float(v) for v in (list(p) + [0.0])[:3]]


def stamp(t: float) -> Time:
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def log_ns(t: float, extra_ns: int = 0) -> int:
    return WALL0_NS + int(round(t * WALL_RATE * 1e9)) + extra_ns


def pose_array(points) -> PoseArray:
    msg = PoseArray()
    msg.header.frame_id = 'map'
    for p in points:
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = xyz(p)
        msg.poses.append(pose)
    return msg


def markers(spheres) -> MarkerArray:
    msg = MarkerArray()
    for i, (c, r) in enumerate(spheres):
        m = Marker(ns='obstacles', id=i, type=Marker.SPHERE, action=Marker.ADD)
        m.pose.position.x, m.pose.position.y, m.pose.position.z = xyz(c)
        m.scale.x = m.scale.y = m.scale.z = 2.0 * r
        msg.markers.append(m)
    return msg


def path_msg(points) -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = 'map'
    for p in points:
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = xyz(p)
        msg.poses.append(ps)
    return msg


def diagnostic(name: str, t: float, values: dict) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp(t)
    msg.status.append(DiagnosticStatus(name=name, values=[
        KeyValue(key=k, value=str(v)) for k, v in values.items()]))
    return msg


def odom(t: float, p, v) -> Odometry:
    msg = Odometry()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = 'map'
    msg.child_frame_id = 'chaser'
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = xyz(p)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = xyz(v)
    return msg


def accel(t: float, a) -> AccelStamped:
    msg = AccelStamped()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = 'map'
    msg.accel.linear.x, msg.accel.linear.y, msg.accel.linear.z = xyz(a)
    return msg


def write_mission(bag_dir: Path, events: list[tuple[int, str, object]]) -> Path:
    """Write ``(log_ns, topic, message)`` events (any order) as a bag."""
    with BagWriter(bag_dir) as bag:
        for topic, type_name in TYPES.items():
            bag.add_topic(topic, type_name)
        for t_log, topic, msg in sorted(events, key=lambda e: e[0]):
            bag.write(topic, serialize_message(msg), t_log)
    return bag_dir


def mission_status(t: float, state: str, visited: int, total: int, capture: float,
                   extra_ns: int = 0, seq: int | None = None) -> tuple[int, str, DiagnosticArray]:
    values = {'state': state, 'leg': visited, 'legs_total': total + 1,
              'targets_visited': visited, 'targets_total': total, 'goal': '0 0',
              'capture_radius_m': capture, 'odom_stamp': int(round(t * 1e9)),
              'path_stamp': 0}
    if seq is not None:   # the planner's count of statuses sent
        values['seq'] = seq
    # header stamp later than odom_stamp: the metrics must time the mission by odom_stamp
    return (log_ns(t, extra_ns), '/mission/status', diagnostic('mission', t + 0.5, values))


# --- straight line at constant acceleration -------------------------------------------------

A = 0.1      # m/s^2, along +x
DT = 0.1     # s
N = 51       # odometry samples, t = 0 .. 5 s
SPHERE_IN = ((0.6, 0.05, 0.0), 0.1)     # crossed by the line: some samples inside
SPHERE_FAR = ((0.5, 3.0, 0.0), 0.5)     # clearance 2.5 m from the line
CAPTURE = 0.2


@pytest.fixture
def line_bag(tmp_path):
    return write_mission(tmp_path / 'line', line_events())


def line_events(nmpc_seq=None) -> list:
    """The straight-line flight; ``nmpc_seq(i)`` adds command i's NMPC status with that seq."""
    events = [(log_ns(0.0, -3), '/debris/targets',
               pose_array([(0, 0), (1.25, 0), (0, 0)])),
              (log_ns(0.0, -2), '/debris/obstacles', markers([SPHERE_IN, SPHERE_FAR])),
              (log_ns(0.0, -1), '/planner/path', path_msg([(0, 0), (0.6, 0.3), (1.25, 0)])),
              mission_status(0.0, 'EXECUTING', 0, 1, CAPTURE, seq=1)]
    for i in range(N):
        t = i * DT
        events.append((log_ns(t), '/chaser/odom',
                       odom(t, (0.5 * A * t * t, 0.0, 0.0), (A * t, 0.0, 0.0))))
        if i < N - 1:
            events.append((log_ns(t, 1000), '/chaser/accel_cmd', accel(t, (A, 0.0, 0.0))))
            if nmpc_seq is not None:
                values = {'solve_ms': 1.0, 'latency_ms': 2.0, 'fallback': '',
                          'seq': nmpc_seq(i)}
                events.append((log_ns(t, 1500), '/nmpc/status', diagnostic('nmpc', t, values)))
        if 0 < i < N - 1:  # the planner answers every sample
            events.append(mission_status(t, 'EXECUTING', 0, 1, CAPTURE, seq=i + 1))
    # the simulator re-sent the initial odometry once: one sample, not two
    events.append((log_ns(0.0, 10), '/chaser/odom', odom(0.0, (0, 0, 0), (0, 0, 0))))
    t_end = (N - 1) * DT
    events.append(mission_status(t_end, 'COMPLETE', 1, 1, CAPTURE, 5000, seq=N))
    return events


def test_straight_line_metrics_match_closed_form(line_bag):
    m = compute_metrics(line_bag)
    t_end = (N - 1) * DT
    x = 0.5 * A * (np.arange(N) * DT) ** 2
    clearance = np.hypot(x - SPHERE_IN[0][0], SPHERE_IN[0][1]) - SPHERE_IN[1]
    assert m['targets_total'] == 1 and m['targets_visited'] == 1
    assert m['final_state'] == 'COMPLETE'
    assert m['returned_to_dock'] is False      # ends at the target, 1.25 m from the dock
    assert m['dock_distance_m'] == pytest.approx(1.25, abs=1e-12)
    assert m['success'] is False
    assert m['collisions'] == int(np.count_nonzero(clearance < 0)) == 5
    assert m['min_clearance_m'] == pytest.approx(clearance.min(), abs=1e-12)
    assert m['delta_v_mps'] == pytest.approx(A * t_end, rel=1e-12)
    assert m['path_length_m'] == pytest.approx(0.5 * A * t_end ** 2, rel=1e-12)
    assert m['mission_time_s'] == pytest.approx(t_end, abs=1e-9)
    assert m['wall_time_s'] == pytest.approx(WALL_RATE * t_end + 4000e-9, abs=1e-9)
    assert m['legs_planned'] == 1
    assert m['odom_samples'] == N and m['commands'] == N - 1
    p = m['paper']
    assert p['path_length_m'] == m['path_length_m']
    assert p['fuel'] == m['delta_v_mps']
    assert p['smoothness'] == 0.0
    assert p['total_time_s'] == m['mission_time_s']
    assert p['max_acceleration_mps2'] == pytest.approx(A, rel=1e-12)
    assert p['max_deceleration_mps2'] == 0.0
    assert p['waypoints'] == N
    assert p['total_curvature_rad'] == 0.0
    assert m['nmpc_solve_ms'] == {'median': None, 'p99': None}
    json.dumps(m)   # every value is JSON-serializable


# --- closed square back to the dock ---------------------------------------------------------

SIDE = 1.0
STEP = 0.25      # m between samples, speed 1 m/s -> 0.25 s per sample
CORNERS = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)]


def square_samples():
    points, velocities = [], []
    for (x0, y0), (x1, y1) in zip(CORNERS[:-1], CORNERS[1:]):
        direction = ((x1 - x0) / SIDE, (y1 - y0) / SIDE)
        for k in range(int(SIDE / STEP)):
            s = k * STEP
            points.append((x0 + direction[0] * s, y0 + direction[1] * s, 0.0))
            velocities.append((direction[0], direction[1], 0.0))
    points.append((0.0, 0.0, 0.0))
    velocities.append((0.0, 0.0, 0.0))
    return points, velocities


FALLBACKS = {10: 'brake', 20: 'shifted_plan', 30: 'True'}   # steps that did not use the solver


def square_events() -> list:
    """The closed square's recording: three targets, back at the dock, complete."""
    points, velocities = square_samples()
    events = [(log_ns(0.0, -2), '/debris/targets', pose_array(CORNERS)),
              (log_ns(0.0, -1), '/debris/obstacles', markers([])),
              mission_status(0.0, 'EXECUTING', 0, 3, CAPTURE)]
    for leg in range(4):
        events.append((log_ns(leg, -1), '/planner/path',
                       path_msg([CORNERS[leg], CORNERS[leg + 1]])))
    for i, (p, v) in enumerate(zip(points, velocities)):
        t = i * STEP
        events.append((log_ns(t), '/chaser/odom', odom(t, p, v)))
        sign = 1.0 if i % 2 == 0 else -1.0
        events.append((log_ns(t, 100), '/chaser/accel_cmd', accel(t, (sign, 0.0, 0.0))))
        if 0 < i < len(points) - 1:  # the planner answers every sample
            events.append(mission_status(t, 'EXECUTING', min(int(t // 1.0), 3), 3, CAPTURE))
    for k in range(1, 101):   # solve 1..100 ms, latency twice that
        t = k * 0.01
        values = {'solve_ms': float(k), 'latency_ms': 2.0 * k, 'iterations': 5,
                  'solver_status': 'Solve_Succeeded',
                  'fallback': FALLBACKS.get(k, '' if k % 2 else 'False'),
                  'max_slack_m': 0.05 if k == 50 else 0.0}
        events.append((log_ns(t, 200), '/nmpc/status', diagnostic('nmpc', t, values)))
    t_end = (len(points) - 1) * STEP
    events.append(mission_status(t_end, 'COMPLETE', 3, 3, CAPTURE, 300))
    return events


@pytest.fixture
def square_bag(tmp_path):
    return write_mission(tmp_path / 'square', square_events())


def test_closed_square_metrics_match_closed_form(square_bag):
    m = compute_metrics(square_bag)
    points, _ = square_samples()
    k = len(points)                            # 17 samples, 17 commands
    assert m['success'] is True
    assert m['returned_to_dock'] is True and m['dock_distance_m'] == 0.0
    assert m['targets_total'] == 3 and m['targets_visited'] == 3
    assert m['targets_reached_odom'] == 3
    assert m['collisions'] == 0 and m['min_clearance_m'] is None
    assert m['path_length_m'] == pytest.approx(4 * SIDE, rel=1e-12)
    assert m['delta_v_mps'] == pytest.approx(1.0 * STEP * (k - 1), rel=1e-12)  # last held 0
    assert m['legs_planned'] == 4
    p = m['paper']
    assert p['waypoints'] == k
    assert p['total_curvature_rad'] == pytest.approx(3 * math.pi / 2, rel=1e-12)
    # |(+1) - (-1)|^2 between consecutive commands; the command stamped at the COMPLETE
    # instant acts after the mission and is not part of the flight
    assert p['smoothness'] == pytest.approx(4.0 * (k - 2), rel=1e-12)
    assert p['max_acceleration_mps2'] == pytest.approx(1.0)   # +1 along +x on the first side
    assert p['max_deceleration_mps2'] == pytest.approx(1.0)
    assert m['nmpc_steps'] == 100 and m['nmpc_fallbacks'] == 3
    assert m['nmpc_max_slack_m'] == pytest.approx(0.05)
    assert m['nmpc_solve_ms']['median'] == pytest.approx(50.5)
    assert m['nmpc_solve_ms']['p99'] == pytest.approx(1 + 0.99 * 99)     # linear interpolation
    assert m['nmpc_latency_ms']['median'] == pytest.approx(101.0)
    assert m['nmpc_latency_ms']['p99'] == pytest.approx(2 * (1 + 0.99 * 99))
    assert m['mission_time_s'] == pytest.approx((k - 1) * STEP)


def test_helpers_on_small_cases():
    assert total_curvature(np.array([[0, 0], [1, 0], [1, 1]])) == pytest.approx(math.pi / 2)
    # a repeated point (zero-length segment) does not count as a turn
    assert total_curvature(np.array([[0, 0], [1, 0], [1, 0], [2, 0]])) == 0.0
    assert total_curvature(np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1]])) == \
        pytest.approx(math.pi / 2)
    commands = np.array([[3, 4, 0], [1, 0, 0], [0, 2, 0]])
    assert held_delta_v(np.array([0.0, 1.0, 3.0]), commands, 4.0) == 5 + 2 + 2
    assert smoothness(np.array([[0, 0, 0], [1, 2, 0], [1, 2, 2]])) == 5 + 4


def test_format_table_lists_mission_and_paper_metrics(square_bag):
    text = format_table(compute_metrics(square_bag))
    assert 'success' in text and 'yes' in text
    for label in ('path length', 'fuel (delta-v)', 'smoothness', 'total time',
                  'max acceleration', 'max deceleration', 'waypoints', 'total curvature'):
        assert label in text
    assert '50.5 / 99.01' in text


def test_plot_and_analyze_write_files(square_bag, tmp_path, capsys):
    png = plot_trajectory(square_bag, tmp_path / 'plot' / 'trajectory.png')
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    width_2d = int.from_bytes(png.read_bytes()[16:20], 'big')
    out = tmp_path / 'report'
    assert analyze_main([str(square_bag), '--out', str(out), '--require-success']) == 0
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['success'] is True and metrics['paper']['waypoints'] == 17
    assert (out / 'trajectory.png').stat().st_size > 0
    assert 'total curvature' in capsys.readouterr().out
    assert load_recording(square_bag).dim == 2
    assert width_2d == 900


def test_three_d_world_gets_two_projections(tmp_path):
    events = [(log_ns(0.0, -1), '/debris/targets',
               pose_array([(0, 0, 0), (1, 1, 1), (0, 0, 0)])),
              (log_ns(0.0, -1), '/debris/obstacles', markers([((0.5, 0.5, 0.2), 0.1)]))]
    for i in range(5):
        t = 0.1 * i
        events.append((log_ns(t), '/chaser/odom', odom(t, (t, t, t), (1.0, 1.0, 1.0))))
    bag = write_mission(tmp_path / 'b3', events)
    rec = load_recording(bag)
    assert rec.dim == 3
    np.testing.assert_array_equal(rec.targets, [[1.0, 1.0, 1.0]])
    np.testing.assert_array_equal(rec.obstacle_centers, [[0.5, 0.5, 0.2]])
    np.testing.assert_allclose(rec.obstacle_radii, [0.1], rtol=1e-15)
    png = plot_trajectory(bag, tmp_path / 't3.png')
    assert int.from_bytes(png.read_bytes()[16:20], 'big') == 1680   # two panels side by side


def test_failed_mission_exits_one_with_require_success(line_bag, tmp_path):
    assert analyze_main([str(line_bag), '--out', str(tmp_path / 'o')]) == 0
    assert analyze_main([str(line_bag), '--out', str(tmp_path / 'o'),
                         '--require-success']) == 1


def test_bad_bags_give_one_line_errors(tmp_path, capsys):
    with pytest.raises(ValueError, match='no such bag directory'):
        compute_metrics(tmp_path / 'missing')
    empty = write_mission(tmp_path / 'empty', [])
    with pytest.raises(ValueError, match='no odometry'):
        compute_metrics(empty)
    assert analyze_main([str(tmp_path / 'missing')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('analyze: error:') and err.count('\n') == 1


# --- the plots a person looks at, and the comparison of several runs -----------------------

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def test_analyze_writes_the_time_plots_from_one_decoding(square_bag, tmp_path, capsys):
    out = tmp_path / 'report'
    assert analyze_main([str(square_bag), '--out', str(out), '--a-max', '0.5']) == 0
    for name in ('trajectory.png', 'speed_accel.png', 'solve_time.png', 'clearance.png'):
        data = (out / name).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000, name
    assert 'speed_accel.png' in capsys.readouterr().out


def test_clearance_is_the_distance_to_the_nearest_surface(line_bag):
    rec = load_recording(line_bag)
    x = 0.5 * A * (np.arange(N) * DT) ** 2
    expected = np.minimum(np.hypot(x - SPHERE_IN[0][0], SPHERE_IN[0][1]) - SPHERE_IN[1],
                          np.hypot(x - SPHERE_FAR[0][0], SPHERE_FAR[0][1]) - SPHERE_FAR[1])
    np.testing.assert_allclose(sample_clearance(rec), expected, rtol=0, atol=1e-12)
    assert sample_clearance(Recording()).shape == (0,)


def test_plots_of_an_empty_recording_say_so_instead_of_failing(tmp_path):
    rec = Recording()
    for plot, name in ((plot_speed_accel, 'sa.png'), (plot_solve_time, 'st.png'),
                       (plot_clearance, 'cl.png')):
        assert plot(rec, tmp_path / name).read_bytes()[:8] == PNG_MAGIC
    with pytest.raises(ValueError, match='a_max'):
        plot_speed_accel(rec, tmp_path / 'x.png', a_max=0.0)


def test_compare_tabulates_the_same_metrics_side_by_side(line_bag, square_bag, tmp_path,
                                                         capsys):
    out = tmp_path / 'cmp'
    assert analyze_main(['--compare', str(line_bag), str(square_bag), '--out', str(out)]) == 0
    table = capsys.readouterr().out
    runs = json.loads((out / 'comparison.json').read_text())['runs']
    assert [r['metrics'] for r in runs] == [json.loads(json.dumps(compute_metrics(b)))
                                            for b in (line_bag, square_bag)]
    labels = [r['label'] for r in runs]
    assert labels[0].endswith('/line') and labels[1].endswith('/square')
    header = table.splitlines()[0]
    assert header.split()[0] == 'mission' and labels[0] in header and labels[1] in header
    row = next(line for line in table.splitlines() if line.startswith('path length'))
    assert row.split()[2:4] == [f'{0.5 * A * ((N - 1) * DT) ** 2:.6g}', f'{4 * SIDE:.6g}']
    assert (out / 'comparison_trajectories.png').read_bytes()[:8] == PNG_MAGIC
    assert analyze_main(['--compare', str(line_bag), str(square_bag), '--out', str(out),
                         '--require-success']) == 1     # the line run did not succeed


def test_analyze_argument_errors_are_one_line(line_bag, tmp_path, capsys):
    for args in (['--compare', str(line_bag), '--out', str(tmp_path)],
                 [str(line_bag), '--compare', str(line_bag), str(line_bag)],
                 ['--compare', str(line_bag), str(line_bag)],
                 [str(line_bag), '--a-max', '0']):
        assert analyze_main(args) == 2, args
        err = capsys.readouterr().err
        assert err.startswith('analyze: error:') and err.count('\n') == 1, err


def test_flight_metrics_stop_at_complete_and_safety_metrics_do_not():
    t = np.arange(0.0, 2.01, 0.5)                               # COMPLETE at t = 1.0 s
    p = np.column_stack([t, np.zeros_like(t), np.zeros_like(t)])
    p[-1] = [5.0, 5.0, 0.0]                                     # after COMPLETE: into a sphere
    status = {'state': 'COMPLETE', 'targets_visited': '1', 'targets_total': '1',
              'capture_radius_m': '0.1', 'odom_stamp': str(1_000_000_000)}
    rec = Recording(
        dock=np.zeros(3), targets=np.array([[1.0, 0.0, 0.0]]),
        obstacle_centers=np.array([[5.0, 5.0, 0.0]]), obstacle_radii=np.array([0.5]),
        odom_t=t, odom_p=p, odom_v=np.zeros_like(p),
        odom_log_ns=(t * 1e9).astype(np.int64), cmd_t=t, cmd_a=np.ones((len(t), 3)),
        cmd_log_ns=(t * 1e9).astype(np.int64),
        mission=[StatusSample(t_s=1.0, log_ns=1_000_000_000, values=status)])
    m = metrics_from_recording(rec)
    assert m['path_length_m'] == pytest.approx(1.0)             # 0 -> 1 m only
    assert m['delta_v_mps'] == pytest.approx(math.sqrt(3.0) * 1.0)  # 2 commands x 0.5 s
    assert m['collisions'] == 1                                  # but every sample is checked


def _without(bag_dir: Path, out: Path, drop) -> Path:
    """A copy of a bag without the messages ``drop(topic, log_ns, msg)`` selects."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    events = []
    with open(next(bag_dir.glob('*.mcap')), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, _msg in reader.iter_decoded_messages(log_time_order=True):
            if not drop(channel.topic, message.log_time, _msg):
                events.append((message.log_time, channel.topic, message.data))
    with BagWriter(out) as bag:
        for topic, type_name in TYPES.items():
            bag.add_topic(topic, type_name)
        for t_log, topic, data in events:
            bag.write(topic, data, t_log)
    return out


def test_a_recording_that_lost_its_first_commands_is_incomplete_and_no_success(
        line_bag, tmp_path, capsys):
    assert compute_metrics(line_bag)['recording_complete'] is True
    first_fifth = 0.2 * (N - 1) * DT  # s: the first 20 % of the commands
    cut = _without(line_bag, tmp_path / 'cut',
                   lambda topic, _, msg: topic == '/chaser/accel_cmd'
                   and msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec < first_fifth)
    m = compute_metrics(cut)
    assert m['recording_complete'] is False and m['success'] is False
    assert any(p.startswith('commands start at') for p in m['recording_problems'])
    assert analyze_main([str(cut), '--out', str(tmp_path / 'out')]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith('recording incomplete: commands start at')
    saved = json.loads((tmp_path / 'out' / 'metrics.json').read_text())
    assert saved['recording_complete'] is False and saved['success'] is False


def test_a_recording_without_the_latched_world_or_with_a_status_gap_is_incomplete(
        line_bag, tmp_path):
    no_world = _without(line_bag, tmp_path / 'no_world',
                        lambda topic, _, __: topic in ('/debris/targets', '/debris/obstacles'))
    problems = compute_metrics(no_world)['recording_problems']
    assert any('/debris/targets' in p for p in problems)
    assert any('/debris/obstacles' in p for p in problems)
    hole = _without(line_bag, tmp_path / 'hole',
                    lambda topic, _, msg: topic == '/mission/status'
                    and 1.0 < msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec < 3.2)
    assert any(p.startswith('mission statuses: 21 missing')
               for p in compute_metrics(hole)['recording_problems'])
    one = _without(line_bag, tmp_path / 'one',
                   lambda topic, _, msg: topic == '/mission/status'
                   and abs(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec - 2.5) < 1e-6)
    assert any(p.startswith('mission statuses: 1 missing')
               for p in compute_metrics(one)['recording_problems'])


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_a_pause_of_the_publishers_is_not_a_recording_loss(tmp_path):
    """An odometry dropout (nothing to answer) and a restarted NMPC (its seq starts again)."""
    dropout = [(log_t, topic, msg) for log_t, topic, msg in line_events(lambda i: i + 1)
               if not (topic in ('/chaser/odom', '/chaser/accel_cmd', '/nmpc/status',
                                 '/mission/status')
                       and 1.5 < _stamp_s(msg) - (0.5 if topic == '/mission/status' else 0)
                       < 3.5)]
    for topic in ('/mission/status', '/nmpc/status'):  # the publishers counted what they sent
        sent = [msg for _, name, msg in dropout if name == topic]
        for seq, msg in enumerate(sent, start=1):
            next(kv for kv in msg.status[0].values if kv.key == 'seq').value = str(seq)
    paused = write_mission(tmp_path / 'dropout', dropout)
    m = compute_metrics(paused)
    assert m['recording_problems'] == [] and m['recording_complete'] is True
    # the NMPC killed at 1.5 s and restarted at 3.5 s: no commands in between, seq from 1
    restart = [(log_t, topic, msg) for log_t, topic, msg in
               line_events(lambda i: i + 1 if i * DT < 1.5 else i - 34)
               if not (topic in ('/chaser/accel_cmd', '/nmpc/status')
                       and 1.5 <= _stamp_s(msg) < 3.5)]
    m = compute_metrics(write_mission(tmp_path / 'restart', restart))
    assert m['recording_problems'] == [] and m['recording_complete'] is True
    # a free-running navigation source: the planner and the NMPC waited for their consumers
    # until 1.0 s, then counted from 1; the same bag without their first sent statuses is not
    late = [(log_t, topic, msg) for log_t, topic, msg in line_events(lambda i: i - 9)
            if not (topic in ('/chaser/accel_cmd', '/nmpc/status', '/mission/status')
                    and _stamp_s(msg) - (0.5 if topic == '/mission/status' else 0) < 0.95)]
    sent = [msg for _, name, msg in late if name == '/mission/status']
    for seq, msg in enumerate(sent, start=1):
        next(kv for kv in msg.status[0].values if kv.key == 'seq').value = str(seq)
    bag = write_mission(tmp_path / 'late', late)
    assert compute_metrics(bag)['recording_problems'] == []
    cut = _without(bag, tmp_path / 'cut', lambda topic, _, msg:
                   topic in ('/chaser/accel_cmd', '/nmpc/status', '/mission/status')
                   and _stamp_s(msg) - (0.5 if topic == '/mission/status' else 0) < 1.25)
    assert compute_metrics(cut)['recording_problems'] == [
        'mission statuses: the first 3 not recorded (the first recorded is seq 4)',
        'NMPC statuses: the first 3 not recorded (the first recorded is seq 4)']


def test_lost_commands_nmpc_statuses_and_odometry_are_found_by_their_publishers_counts(
        tmp_path):
    bag = write_mission(tmp_path / 'full', line_events(lambda i: i + 1))
    assert compute_metrics(bag)['recording_problems'] == []
    one_cmd = _without(bag, tmp_path / 'cmd', lambda topic, _, msg: topic == '/chaser/accel_cmd'
                       and abs(_stamp_s(msg) - 2.0) < 1e-6)
    assert compute_metrics(one_cmd)['recording_problems'] == [
        'commands: 1 sent (their NMPC status is recorded) are not recorded (first at 2.00 s)']
    both = _without(bag, tmp_path / 'both', lambda topic, _, msg:
                    topic in ('/chaser/accel_cmd', '/nmpc/status')
                    and 2.0 < _stamp_s(msg) < 2.45)
    assert compute_metrics(both)['recording_problems'] == [
        "NMPC statuses: 4 missing from the publishers' sequence (first after seq 21)"]
    odom = _without(bag, tmp_path / 'odom', lambda topic, _, msg: topic == '/chaser/odom'
                    and abs(_stamp_s(msg) - 3.0) < 1e-6)
    assert compute_metrics(odom)['recording_problems'] == [
        'odometry: 1 samples answered by a status are not recorded (first at 3.00 s)']


def test_the_dock_is_judged_on_the_sample_complete_answered_not_on_the_hold_after_it(tmp_path):
    """Captured at the dock, then held (drifting out) until the graph was stopped."""
    events = square_events()
    t_end = (len(square_samples()[0]) - 1) * STEP
    for k, x in enumerate((0.1, 0.3), start=1):   # after COMPLETE, beyond CAPTURE at the end
        t = t_end + k * STEP
        events.append((log_ns(t), '/chaser/odom', odom(t, (x, 0.0, 0.0), (0.8, 0.0, 0.0))))
        events.append((log_ns(t, 100), '/chaser/accel_cmd', accel(t, (0.0, 0.0, 0.0))))
    m = compute_metrics(write_mission(tmp_path / 'hold', events))
    assert m['returned_to_dock'] is True and m['success'] is True
    assert m['dock_distance_m'] == 0.0
    assert m['dock_distance_last_m'] == pytest.approx(0.3, abs=1e-12)
    assert failed_criteria(m) == []


def test_failed_criteria_name_every_reason_success_is_refused(line_bag, square_bag):
    assert failed_criteria(compute_metrics(square_bag)) == []
    m = compute_metrics(line_bag)
    reasons = failed_criteria(m)
    assert m['success'] is False and len(reasons) == 2
    assert reasons[0].startswith('not back at the dock (1.250 m from it at the end')
    assert reasons[1] == '5 odometry samples inside an obstacle'
    m.update(targets_visited=0, recording_problems=['no /mission/status message'])
    assert failed_criteria(m)[0] == '0 of 1 targets visited'
    assert failed_criteria(m)[-1] == 'the recording is incomplete (no /mission/status message)'


def test_the_launcher_says_in_one_line_when_a_live_complete_is_no_success_in_the_bag(
        line_bag, tmp_path, capsys):
    from debris_bringup.launcher import report
    code = report(tmp_path, line_bag, graph=None, plot=False, outcome='COMPLETE')
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1, err
    assert err[0] == ("mission: warning: the live outcome was COMPLETE but the bag's metrics say "
                      "no success: not back at the dock (1.250 m from it at the end, capture "
                      "radius 0.2 m, final state COMPLETE); 5 odometry samples inside an "
                      "obstacle")
    metrics = json.loads((tmp_path / 'metrics.json').read_text())
    assert metrics['live_outcome'] == 'COMPLETE' and metrics['success'] is False


def test_a_bag_that_lost_the_complete_sample_judges_the_dock_on_the_hold_after_it(tmp_path):
    """The recorder fell behind: the sample COMPLETE answered is not in the bag (incomplete),
    the samples before it are on the way in, the ones after it the hold at the dock."""
    t_end = (len(square_samples()[0]) - 1) * STEP
    events = [e for e in square_events()
              if not (e[1] == '/chaser/odom' and abs(e[0] - log_ns(t_end)) < 1000)]
    for k in (1, 2):
        t = t_end + k * STEP
        events.append((log_ns(t), '/chaser/odom', odom(t, (0.01 * k, 0.0, 0.0), (0.0, 0.0, 0.0))))
    m = compute_metrics(write_mission(tmp_path / 'lost', events))
    assert m['returned_to_dock'] is True and m['dock_distance_m'] == pytest.approx(0.01)
    assert m['dock_distance_last_m'] == pytest.approx(0.02)
    assert m['success'] is False and m['recording_complete'] is False   # the loss is reported
