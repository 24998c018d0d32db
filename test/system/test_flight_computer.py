"""The graph without the simulator, flown against the stand-in flight computer.

The stand-in (``debris_testing.fc_standin``) is a separate process with its own plant (RK4 of
the double integrator), its own topic names, best-effort noisy odometry at 20 Hz, thruster
saturation, a scheduled odometry dropout and its own /clock at ``TIME_SCALE`` x wall time.
The graph is started by the launcher with ``--no-sim --sim-time`` and the odometry and
command topics remapped onto the stand-in's names; the default mission
(config/default_world.yaml, ~120 s of mission time) is flown free running, not in lockstep.
Every check reads the bag (metrics via ``compute_metrics`` with the remapped names).
"""
from __future__ import annotations

import math
import os
import re
from pathlib import Path
import signal
import subprocess
import sys

from geometry_msgs.msg import AccelStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
import yaml

from debris_bringup.config_files import config_file
from debris_core import topics
from debris_core.ros import contract, convert
from debris_core.world import load_world
from debris_testing import fc_standin
from debris_testing.fixtures import stamp_s, wait_for
from debris_bringup.launcher import main as mission_main
from debris_bringup.params import mission_params
from debris_bringup.processes import executable
from debris_analysis.metrics import compute_metrics
from debris_analysis.recording import TopicNames

WORLD = config_file('default_world.yaml')
FC_PARAMS = config_file('flight_computer.yaml')
FC_ODOM, FC_CMD, FC_TRUTH = (fc_standin.FC_ODOM_TOPIC, fc_standin.FC_ACCEL_CMD_TOPIC,
                             fc_standin.FC_TRUTH_TOPIC)
REMAPS = ['--remap', f'{topics.ODOM_TOPIC}:={FC_ODOM}',
          '--remap', f'{topics.ACCEL_CMD_TOPIC}:={FC_CMD}']
TOPICS = TopicNames(odom=FC_ODOM, accel_cmd=FC_CMD)
TRUTH_TOPICS = TopicNames(odom=FC_TRUTH, accel_cmd=FC_CMD)
A_MAX = 0.2                 # m/s^2, thruster saturation of the stand-in (= nmpc.a_max)
# Stand-in clock / wall clock: ~130 s of mission in ~65 s wall. The NMPC's control period
# (0.1 s of stand-in time) is then a 50 ms wall deadline; at 4x (25 ms) a 2-core machine with two
# busy loops beside the graph (make stress) missed it: latency p99 0.17-0.6 s wall, 1 s and more
# of stand-in time flown on an old command, a collision seen (min clearance -0.16 m).
TIME_SCALE = 2.0
# Dropout on the stand-in clock after its first command (the mission's start): the chaser is on the
# straight, obstacle-free leg T1 -> T6, so coasting through it is safe. 3.2 s of stand-in
# time is 1.6 s wall: longer than the NMPC's odom_timeout_s (0.5 s) on either clock.
DROPOUT_START_S, DROPOUT_S = 27.0, 3.2
MISSION_TIMEOUT_S = 240.0   # s wall, launcher limit (the mission takes ~65-80 s)
DEADLINE_S = 60.0           # s wall, for each poll below
STANDIN = ('debris_testing', 'fc_standin')


# -- helpers -----------------------------------------------------------------------------------
def poll(condition, deadline_s: float, what: str, spin=None):
    """Call ``condition`` until it returns a truthy value; fail after ``deadline_s`` s."""
    return wait_for(condition, what, deadline_s, step=spin)


def stop(proc: subprocess.Popen, sig: int = signal.SIGINT, grace_s: float = 30.0) -> int:
    """Signal a process (SIGINT: a clean stop), SIGKILL it if it has not exited in time."""
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def start_standin(log: Path, **params) -> subprocess.Popen:
    """Start the stand-in flight computer (its installed executable) with ``-p`` overrides."""
    cmd = [str(executable(*STANDIN)), '--ros-args']
    for name, value in params.items():
        cmd += ['-p', f'{name}:={yaml.safe_dump(value, default_flow_style=True).strip()}'
                .replace('\n...', '')]
    return subprocess.Popen(cmd, stdout=open(log, 'wb'), stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)


def start_launcher(run_dir: Path, *extra: str) -> subprocess.Popen:
    """Start the graph with no simulator, on the stand-in's clock and topic names."""
    cmd = [sys.executable, '-m', 'debris_bringup.launcher', '--no-sim', '--sim-time',
           '--world', str(WORLD), '--fc-params', str(FC_PARAMS), '--run-dir', str(run_dir),
           '--timeout', str(MISSION_TIMEOUT_S), '--no-plot', *REMAPS, *extra]
    run_dir.mkdir(parents=True, exist_ok=True)
    log = open(run_dir.parent / 'launcher.log', 'wb')
    return subprocess.Popen(cmd, cwd=run_dir.parent, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)


class Watcher:
    """The test's own node: graph discovery and the latched /mission/status."""

    def __init__(self) -> None:
        self.node = rclpy.create_node('fc_test_watcher')
        self.status: dict[str, str] | None = None
        self.node.create_subscription(DiagnosticArray, topics.MISSION_STATUS_TOPIC,
                                      self._on_status, contract.LATCHED_QOS)

    def _on_status(self, msg: DiagnosticArray) -> None:
        values = convert.diagnostic_values(msg, 'mission')
        if values is not None:
            self.status = values

    def spin(self) -> None:
        rclpy.spin_once(self.node, timeout_sec=0.05)

    def graph_listening(self) -> bool:
        """True once the recorder subscribes the stand-in's odometry: the launcher starts the
        planner (the mission) once the recorder holds the flight computer's odometry."""
        names = {i.node_name for i in self.node.get_subscriptions_info_by_topic(FC_ODOM)}
        return 'recorder' in names


def fly(tmp: Path, launcher_args: tuple[str, ...] = (), during=None, **standin_params):
    """Start the graph, then the stand-in at the dock once the graph listens; fly; clean up.

    ``during(watcher, run_dir)`` runs while the mission flies. Returns (exit status, run dir).
    """
    dock = [float(v) for v in load_world(WORLD).dock]
    run_dir = tmp / 'run'
    rclpy.init()
    watcher = Watcher()
    launcher = start_launcher(run_dir, *launcher_args)
    standin = None
    try:
        poll(lambda: launcher.poll() is not None or watcher.graph_listening(), DEADLINE_S,
             'the recorder to subscribe the flight computer odometry', watcher.spin)
        assert launcher.poll() is None, (run_dir.parent / 'launcher.log').read_text()
        standin = start_standin(tmp / 'fc_standin.log', time_scale=TIME_SCALE,
                                initial_position=dock, initial_velocity=[0.0, 0.0],
                                seed=7, **standin_params)
        if during is not None:
            during(watcher, run_dir)
        code = launcher.wait(timeout=MISSION_TIMEOUT_S + 60.0)
    finally:
        stop(launcher)
        if standin is not None:
            stop(standin)
        watcher.node.destroy_node()
        rclpy.try_shutdown()
    return code, run_dir


def read_pid(path: Path) -> int | None:
    """The pid the launcher wrote for a node, None while the file is being rewritten."""
    try:
        return int(path.read_text())
    except (OSError, ValueError):
        return None


def messages(bag: Path, topic: str) -> list:
    """Decode every message of ``topic`` in the bag, in log-time order."""
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = reader.iter_decoded_messages(topics=[topic], log_time_order=True)
        return [msg for _, _, _, msg in decoded]


def stamps(msgs: list) -> np.ndarray:
    return np.array([stamp_s(m.header.stamp) for m in msgs])


def nmpc_statuses(bag: Path) -> list[tuple[float, dict]]:
    out = []
    for msg in messages(bag, topics.NMPC_STATUS_TOPIC):
        values = convert.diagnostic_values(msg, 'nmpc')
        if values is not None:
            out.append((stamp_s(msg.header.stamp), values))
    return out


def topic_info(bag: Path) -> dict:
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}


def assert_mission_succeeded(run_dir: Path) -> dict:
    bag = run_dir / 'bag'
    m = compute_metrics(bag, TOPICS)
    assert m['success'] is True, m
    assert m['targets_visited'] == m['targets_total'] == 6
    assert m['returned_to_dock'] is True and m['dock_distance_m'] <= m['capture_radius_m']
    assert m['collisions'] == 0 and m['min_clearance_m'] > 0.0
    truth = compute_metrics(bag, TRUTH_TOPICS)  # the stand-in's noise-free state
    assert truth['collisions'] == 0 and truth['min_clearance_m'] > 0.0
    assert (run_dir / 'metrics.json').exists()
    return m


# -- the stand-in on its own ------------------------------------------------------------------
def test_rk4_double_integrator_matches_the_closed_form():
    x0 = np.array([1.0, -2.0, 0.3, -0.1])      # m, m/s
    a = np.array([0.2, -0.15])                 # m/s^2
    t = 1.37                                   # s
    x = fc_standin.propagate(x0, a, t, max_step=0.01)
    expected = np.concatenate([x0[:2] + x0[2:] * t + 0.5 * a * t * t, x0[2:] + a * t])
    np.testing.assert_allclose(x, expected, rtol=0.0, atol=1e-12)
    assert fc_standin.propagate(x0, a, 0.0, 0.01) is x0


@pytest.mark.parametrize('field,value,rule', [
    ('dim', 4, 'must be 2 or 3'),
    ('initial_position', [0.0], 'must be 2 finite numbers'),
    ('a_max', 0.0, 'must be a finite number > 0'),
    ('odom_rate_hz', math.inf, 'must be a finite number > 0'),
    ('time_scale', -1.0, 'must be a finite number >= 0'),
    ('dropout_duration_s', math.nan, 'must be a finite number >= 0'),
    ('seed', -3, 'must be >= 0'),
])
def test_standin_config_rejects_bad_values(field, value, rule):
    with pytest.raises(ValueError, match=rf'^{field}: {rule}'):
        fc_standin.StandinConfig(**{field: value})


def test_standin_node_saturates_times_out_and_drops_odometry(tmp_path):
    """Saturation, command time-out, dropout and best-effort odometry, seen from outside."""
    rclpy.init()
    node = rclpy.create_node('fc_probe')
    got = {'odom': [], 'truth': [], 'reliable_odom': []}
    node.create_subscription(Odometry, FC_ODOM, got['odom'].append, contract.SENSOR_QOS)
    node.create_subscription(Odometry, FC_ODOM, got['reliable_odom'].append,
                             contract.STREAM_QOS)  # a reliable reader: incompatible
    node.create_subscription(Odometry, FC_TRUTH, got['truth'].append, contract.STREAM_QOS)
    pub = node.create_publisher(AccelStamped, FC_CMD, contract.STREAM_QOS)
    standin = start_standin(tmp_path / 'standin.log', time_scale=TIME_SCALE,
                            initial_position=[1.0, 2.0], dropout_start_s=16.0,
                            dropout_duration_s=2.0, command_timeout_s=0.5)
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.01)  # noqa: E731
    try:
        poll(lambda: pub.get_subscription_count() > 0 and got['truth'], DEADLINE_S,
             'the stand-in', spin)
        t_now = lambda: stamp_s(got['truth'][-1].header.stamp)  # noqa: E731
        t_cmd_start = t_now()
        # 1.0 m/s^2 along x is beyond a_max: the thrusters give 0.2 m/s^2.
        poll(lambda: (pub.publish(convert.accel_msg([1.0, 0.0], convert.time_msg(0.0), 'map'))
                      or t_now() > t_cmd_start + 2.0), DEADLINE_S, 'commands to be flown', spin)
        t_cmd_end = t_now()
        pub.publish(convert.accel_msg([0.0, 0.0], convert.time_msg(0.0), 'other_frame'))
        poll(lambda: t_now() > max(t_cmd_end, t_cmd_start + 18.0) + 1.0, DEADLINE_S,
             'coasting', spin)
    finally:
        stop(standin)
        node.destroy_node()
        rclpy.try_shutdown()
    truth = got['truth']
    t = stamps(truth)
    v = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y] for m in truth])
    accel = np.diff(v[:, 0]) / np.diff(t)
    assert accel.max() == pytest.approx(A_MAX, abs=1e-6)      # saturated, never above
    assert np.all(np.abs(v[:, 1]) < 1e-12)
    coasting = t > t_cmd_end + 0.5 + 0.3                       # after the command time-out
    assert np.ptp(v[coasting, 0]) < 1e-12 and v[coasting, 0][0] > 0.2
    p0 = truth[0].pose.pose.position
    assert (p0.x, p0.y) == pytest.approx((1.0, 2.0), abs=0.05)
    odom_t = stamps(got['odom'])
    assert odom_t[0] < 15.0, 'the probe heard the odometry only after the dropout start'
    gaps = np.diff(odom_t)
    assert gaps.max() == pytest.approx(2.0, abs=0.15)           # the dropout, on its clock
    # 16 s after the first command it took: one sent between t_cmd_start and t_cmd_end
    assert t_cmd_start + 16.0 - 0.15 <= odom_t[np.argmax(gaps)] <= t_cmd_end + 16.0
    assert np.median(gaps) == pytest.approx(1.0 / 20.0, rel=0.1)  # odom_rate_hz default
    assert got['reliable_odom'] == []                           # published best effort
    log = (tmp_path / 'standin.log').read_text()
    assert 'rejected command' in log and 'other_frame' in log


# -- the launcher's flight-computer mode --------------------------------------------------------
def test_fc_params_have_no_simulator_and_follow_the_clock_choice(tmp_path):
    user = yaml.safe_load(FC_PARAMS.read_text())
    assert 'chaser_sim' not in user
    assert user['nmpc_controller']['ros__parameters']['sync_with_planner'] is False
    for name in ('nmpc_controller', 'apf_planner'):
        assert user[name]['ros__parameters']['odom_reliability'] == 'best_effort'
    for sim_time in (False, True):
        params = mission_params(user, WORLD, 2, [0.0, 0.0], tmp_path / 'bag',
                                simulator=False, sim_time=sim_time)
        assert 'chaser_sim' not in params
        for name in ('debris_queue', 'apf_planner', 'nmpc_controller'):
            assert params[name]['ros__parameters']['use_sim_time'] is sim_time


@pytest.mark.parametrize('args,needle', [
    (['--fc-params', str(FC_PARAMS)], '--fc-params needs --no-sim'),
    (['--wall-time'], '--wall-time needs --no-sim'),
    (['--no-sim', '--params', 'config/mission.yaml'], '--params is for simulator runs'),
    (['--no-sim', '--remap', '/chaser/odom=/fc/nav/odom'], 'must be FROM:=TO'),
    (['--no-sim', '--remap', '/chaser/odm:=/fc/nav/odom'], 'not a topic of the graph'),
    (['--no-sim', '--remap', '/chaser/odom:=fc nav'], "TO 'fc nav'"),
    (['--no-sim', '--remap', '/chaser/odom:=/a', '--remap', '/chaser/odom:=/b'],
     'remapped twice'),
    (['--no-sim', '--fc-params', str(config_file('mission.yaml'))], 'chaser_sim: no simulator'),
    (['--no-sim', '--respawn', 'chaser_sim'], '--respawn chaser_sim: not a node'),
])
def test_bad_flight_computer_input_is_one_line_and_exit_2(args, needle, tmp_path, capsys):
    code = mission_main(['--world', str(WORLD), '--run-dir', str(tmp_path / 'run'), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith('mission: error: ') and needle in err[0], err
    assert not (tmp_path / 'run' / 'logs').exists()  # nothing was started


def test_use_sim_time_in_a_parameter_file_is_rejected(tmp_path, capsys):
    user = yaml.safe_load(FC_PARAMS.read_text())
    user['apf_planner']['ros__parameters']['use_sim_time'] = True
    path = tmp_path / 'fc.yaml'
    path.write_text(yaml.safe_dump(user))
    code = mission_main(['--no-sim', '--world', str(WORLD), '--fc-params', str(path),
                         '--run-dir', str(tmp_path / 'run')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert f'{path}: apf_planner: use_sim_time is set by the launcher' in err[0]


def test_the_queue_gets_the_planner_apf_block_and_may_not_set_its_own(tmp_path, capsys):
    user = yaml.safe_load((config_file('mission.yaml')).read_text())
    params = mission_params(user, WORLD, 2, [0.0, 0.0], tmp_path / 'bag')
    planner = params['apf_planner']['ros__parameters']['apf']
    assert params['debris_queue']['ros__parameters']['apf'] == planner
    user['debris_queue']['ros__parameters']['apf'] = {'safety_margin': 0.3}
    path = tmp_path / 'mission.yaml'
    path.write_text(yaml.safe_dump(user))
    code = mission_main(['--world', str(WORLD), '--params', str(path),
                         '--run-dir', str(tmp_path / 'run')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert f'{path}: debris_queue: apf is copied from apf_planner by the launcher' in err[0]


# -- whole missions ----------------------------------------------------------------------------
def test_default_mission_flies_against_the_standin_without_simulator(tmp_path):
    code, run_dir = fly(tmp_path, dropout_start_s=DROPOUT_START_S, dropout_duration_s=DROPOUT_S)
    log = (tmp_path / 'launcher.log').read_text()
    assert code == 0, log
    m = assert_mission_succeeded(run_dir)
    assert m['legs_planned'] == 7
    bag = run_dir / 'bag'
    info = topic_info(bag)
    # No simulator: nothing on the contract's own odometry/command names, no simulator log.
    assert info.get(topics.ODOM_TOPIC, {}).get('message_count', 0) == 0
    assert info.get(topics.ACCEL_CMD_TOPIC, {}).get('message_count', 0) == 0
    assert not (run_dir / 'logs' / 'chaser_sim.log').exists()
    params = yaml.safe_load((run_dir / 'params.yaml').read_text())
    assert 'chaser_sim' not in params
    assert params['nmpc_controller']['ros__parameters']['use_sim_time'] is True
    commands = (run_dir / 'commands.txt').read_text()
    assert f'-r {topics.relative(topics.ODOM_TOPIC)}:={FC_ODOM}' in commands  # (FROM relative)
    # The odometry in the bag came from a best-effort publisher.
    offered = info[FC_ODOM]['topic_metadata']['offered_qos_profiles']
    assert [q['reliability'] for q in offered] == ['best_effort']

    # The dropout: one gap of its length in the odometry, starting at its start time.
    odom_t = stamps(messages(bag, FC_ODOM))
    gaps = np.diff(odom_t)
    i = int(np.argmax(gaps))
    assert gaps[i] == pytest.approx(DROPOUT_S, abs=0.2)
    # it starts DROPOUT_START_S after the first command the stand-in took (both logged), at
    # an odometry tick; that command is not before the first one published (the stand-in's
    # subscription may match the NMPC's publisher later than the recorder's did: seen under
    # load, 4 s later)
    standin_log = (tmp_path / 'fc_standin.log').read_text()
    logged = re.search(r'odometry dropout starts at t = ([0-9.]+) s', standin_log)
    taken = re.search(r'first command at t = ([0-9.]+) s', standin_log)
    assert logged and taken, 'the stand-in did not log its first command and its dropout'
    assert odom_t[i] == pytest.approx(float(logged.group(1)), abs=0.1)
    dropout_t, first_taken_t = float(logged.group(1)), float(taken.group(1))
    # (at the first odometry tick from then on: 0.05 s later unless the host is starved)
    assert first_taken_t + DROPOUT_START_S <= dropout_t < first_taken_t + DROPOUT_START_S + 3.0
    first_cmd_t = stamps(messages(bag, FC_CMD))[0]
    assert first_cmd_t <= first_taken_t + 0.1
    gap_start, gap_end = odom_t[i], odom_t[i + 1]
    # During it the NMPC holds (brake/zero thrust, reported 'odom_stale'); afterwards it
    # tracks again from fresh odometry.
    status = nmpc_statuses(bag)
    stale = [t for t, v in status if v['fallback'] == 'odom_stale' and gap_start < t < gap_end]
    assert stale, 'no hold commanded during the odometry dropout'
    assert min(stale) - gap_start <= 0.5 * TIME_SCALE + 0.5  # within its odom_timeout_s
    resumed = [t for t, v in status if t > gap_end and v['fallback'] != 'odom_stale']
    assert len(resumed) > 100
    # Every command is finite and within the thruster bounds.
    cmds = messages(bag, FC_CMD)
    a = np.array([[c.accel.linear.x, c.accel.linear.y, c.accel.linear.z] for c in cmds])
    assert len(a) > 500 and np.all(np.isfinite(a)) and np.all(np.abs(a) <= A_MAX + 1e-9)


def test_killed_and_restarted_nmpc_completes_the_mission(tmp_path):
    killed = {}

    def kill_nmpc_at_first_target(watcher: Watcher, run_dir: Path) -> None:
        pid_file = run_dir / 'logs' / 'nmpc_controller.pid'
        # Just after target 1 is captured (speed < capture_speed_mps): the next leg is the
        # straight, obstacle-free T1 -> T6, so the uncontrolled chaser drifts safely.
        poll(lambda: watcher.status and int(watcher.status['targets_visited']) >= 1,
             MISSION_TIMEOUT_S, 'target 1 to be visited', watcher.spin)
        killed['pid'] = read_pid(pid_file)
        killed['visited'] = int(watcher.status['targets_visited'])
        os.kill(killed['pid'], signal.SIGKILL)
        killed['new_pid'] = poll(lambda: read_pid(pid_file) not in (None, killed['pid'])
                                 and read_pid(pid_file), DEADLINE_S,
                                 'the launcher to restart the NMPC', watcher.spin)

    code, run_dir = fly(tmp_path, ('--respawn', 'nmpc_controller'),
                        during=kill_nmpc_at_first_target)
    log = (tmp_path / 'launcher.log').read_text()
    assert code == 0, log
    assert 'nmpc_controller exited with status -9: restarting it' in log
    assert killed['visited'] < 6 and killed['new_pid'] != killed['pid']
    m = assert_mission_succeeded(run_dir)
    assert m['legs_planned'] == 7  # the planner kept the mission: no leg planned again
    nmpc_log = (run_dir / 'logs' / 'nmpc_controller.log').read_text()
    assert nmpc_log.count('NMPC sqp_daqp') == 2  # two processes wrote the log
    # The kill shows as a gap in the commands; the restarted process flew the rest.
    cmd_t = stamps(messages(run_dir / 'bag', FC_CMD))
    gaps = np.diff(cmd_t)
    i = int(np.argmax(gaps))
    assert gaps[i] > 1.0                        # s of stand-in time without any command
    assert len(cmd_t) - (i + 1) > 300           # ... and the rest of the mission after it
