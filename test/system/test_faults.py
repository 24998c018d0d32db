"""Faults per node: kill -9 the planner, the queue, the simulator or the recorder mid-mission
(``--respawn`` for it), and a recorder that falls behind when the mission ends.

Each run is the launcher on the small world (two targets, a few seconds of wall time), on the
test's ROS domain (``--open-network``) so the test follows ``/mission/status`` and kills the
node (its pid file) once the first target is visited. What must hold, per node:

* planner: restarted at the last leg the launcher heard of (``start_leg``; one too few when
  the killed planner's last status, the capture, did not reach the launcher), it resumes at
  the leg the test saw and never flies a leg again, the mission completes;
* queue: restarted, it latches the same world again, the mission completes (the simulator is
  frozen meanwhile, so the restart is seen mid-mission however slowly the queue starts);
* simulator: restarted, it refuses the mission under way (it would put the chaser back at the
  dock): the mission ends with that one-line reason, the bag is complete and no odometry
  sample comes from the restarted process;
* recorder: restarted, it continues the bag (every complete chunk of the killed one is kept,
  the latched world is in it once) and the mission completes.

The bag is readable after each. The last test freezes the recorder (SIGSTOP) from the last leg
until well after COMPLETE: the launcher must wait for it before stopping it, so the bag still
ends with COMPLETE. What a killed or frozen recorder could not hear is lost (volatile
streams; the publishers keep a short history): the bag's metrics count it from the
publishers' sequence numbers, and the launcher then claims no success from the bag and says
so in one line.
"""
from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap_ros2.decoder import DecoderFactory
import rclpy
import yaml

from debris_analysis.metrics import compute_metrics
from debris_bag.metadata import find_mcap_file, read_metadata
from debris_bag.repair import TruncatedMcapReader
from debris_bringup.config_files import config_file
from debris_bringup.processes import STOP_GRACE_S
from debris_core import topics
from debris_core.ros import contract, convert
from debris_core.ros.runner import EXIT_REFUSED
from debris_testing.fixtures import DEADLINE_S, wait_for
from debris_testing.worlds import SMALL_WORLD, write_world

MISSION_TIMEOUT_S = 240.0   # s wall, launcher limit (the small mission takes a few seconds)
RECORDER_CHUNK_BYTES = 16 * 1024  # small chunks: a killed recorder loses at most this much


class Watcher:
    """The test's node: the latched /mission/status of the launcher's graph."""

    def __init__(self) -> None:
        self.node = rclpy.create_node('fault_test_watcher')
        self.status: dict[str, str] = {}
        self.launcher: subprocess.Popen | None = None
        self.node.create_subscription(DiagnosticArray, topics.MISSION_STATUS_TOPIC,
                                      self._on_status, contract.LATCHED_QOS)
        self.tours = 0  # /debris/targets messages (one per queue process)
        self.node.create_subscription(PoseArray, topics.TARGETS_TOPIC, self._on_tour,
                                      contract.LATCHED_QOS)
        self.recorded: dict[str, str] = {}  # /recorder/status: newest publish time per topic
        self.node.create_subscription(DiagnosticArray, topics.RECORDER_STATUS_TOPIC,
                                      self._on_recorder_status, contract.LATCHED_QOS)

    def _on_recorder_status(self, msg: DiagnosticArray) -> None:
        self.recorded = convert.diagnostic_values(msg, topics.RECORDER_STATUS_NAME) or {}

    def _on_tour(self, _msg: PoseArray) -> None:
        self.tours += 1

    def _on_status(self, msg: DiagnosticArray) -> None:
        self.status = convert.diagnostic_values(msg, topics.MISSION_STATUS_NAME) or {}

    def spin(self) -> None:
        rclpy.spin_once(self.node, timeout_sec=0.05)

    def wait(self, predicate, what: str, deadline_s: float = MISSION_TIMEOUT_S) -> None:
        """Spin until ``predicate(status)``; fail at once if the launcher ended first."""
        wait_for(lambda: predicate(self.status) or self.launcher.poll() is not None, what,
                 deadline_s, step=self.spin)
        assert predicate(self.status), f'the launcher ended before {what}'


def first_target_visited(status: dict) -> bool:
    return int(status.get('targets_visited', 0)) >= 1 and status.get('state') == 'EXECUTING'


def read_pid(path: Path) -> int | None:
    try:
        return int(path.read_text())
    except (OSError, ValueError):
        return None


def fly(tmp_path: Path, domain: int, fault, *extra: str, recorder: dict | None = None):
    """Fly the small world with the launcher; ``fault(watcher, run_dir)`` runs meanwhile.

    Returns (exit status, run folder, launcher output).
    """
    world = write_world(SMALL_WORLD, tmp_path / 'small.yaml')
    params = config_file('mission.yaml')
    if recorder:
        user = yaml.safe_load(params.read_text())
        user.setdefault('recorder', {}).setdefault('ros__parameters', {}).update(recorder)
        params = tmp_path / 'mission.yaml'
        params.write_text(yaml.safe_dump(user))
    run_dir = tmp_path / 'run'
    cmd = [sys.executable, '-m', 'debris_bringup.launcher', '--world', str(world), '--params',
           str(params), '--run-dir', str(run_dir), '--timeout', str(MISSION_TIMEOUT_S),
           '--no-plot', '--open-network', *extra]
    log = tmp_path / 'launcher.log'
    watcher = Watcher()
    launcher = subprocess.Popen(cmd, stdout=open(log, 'wb'), stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL,
                                env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    watcher.launcher = launcher
    try:
        fault(watcher, run_dir)
        code = launcher.wait(timeout=MISSION_TIMEOUT_S + 60.0)
    finally:
        if launcher.poll() is None:
            launcher.send_signal(signal.SIGINT)
            try:
                launcher.wait(timeout=60.0)
            except subprocess.TimeoutExpired:
                launcher.kill()
                launcher.wait()
        watcher.node.destroy_node()
    return code, run_dir, log.read_text()


def kill_when_first_target_visited(node: str, killed: dict, then=None, freeze: str = ''):
    """A fault: SIGKILL ``node`` after the first capture, wait until it was restarted (and
    ``then(watcher)`` holds, if given). ``freeze``: a node held stopped (SIGSTOP) from just
    before the kill until then: the simulator, so the lockstep mission cannot end first."""
    def fault(watcher: Watcher, run_dir: Path) -> None:
        watcher.wait(first_target_visited, 'the first target to be visited')
        frozen = read_pid(run_dir / 'logs' / f'{freeze}.pid') if freeze else None
        if frozen is not None:
            os.kill(frozen, signal.SIGSTOP)
        try:
            pid_file = run_dir / 'logs' / f'{node}.pid'
            killed['pid'] = read_pid(pid_file)
            killed['status'] = dict(watcher.status)
            killed['recorded'] = dict(watcher.recorded)
            os.kill(killed['pid'], signal.SIGKILL)
            killed['new_pid'] = wait_for(
                lambda: read_pid(pid_file) not in (None, killed['pid']) and read_pid(pid_file),
                f'the launcher to restart {node}', DEADLINE_S, step=watcher.spin)
            if then is not None:
                watcher.wait(lambda _: then(watcher), f'the restarted {node}')
        finally:
            if frozen is not None:
                os.kill(frozen, signal.SIGCONT)
    return fault


def bag_messages(bag: Path, topic: str) -> list:
    with open(find_mcap_file(bag), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(m.log_time, msg) for _, _, m, msg in
                reader.iter_decoded_messages(topics=[topic], log_time_order=True)]


def counts(bag: Path) -> dict[str, int]:
    return {t['topic_metadata']['name']: t['message_count']
            for t in read_metadata(bag)['topics_with_message_count']}


def assert_completed(code: int, run_dir: Path, output: str) -> dict:
    assert code == 0, output
    assert 'Traceback' not in output and 'mission: warning' not in output, output
    metrics = json.loads((run_dir / 'metrics.json').read_text())
    assert metrics['success'] is True and metrics['final_state'] == 'COMPLETE', metrics
    assert metrics['live_outcome'] == 'COMPLETE'
    assert metrics['targets_visited'] == metrics['targets_total'] == 2
    assert metrics['collisions'] == 0
    return metrics


def assert_completed_with_losses(code: int, run_dir: Path, output: str) -> dict:
    """The mission completed live and the bag ends with COMPLETE; what the recorder could not
    hear (killed, or frozen past the publishers' history) is reported as losses counted from
    the publishers' sequence numbers, and then no success is claimed from the bag (exit 1, one
    warning line): the live outcome and the bag never disagree silently."""
    assert 'Traceback' not in output, output
    metrics = json.loads((run_dir / 'metrics.json').read_text())
    assert metrics['final_state'] == 'COMPLETE' and metrics['live_outcome'] == 'COMPLETE'
    assert metrics['targets_visited'] == metrics['targets_total'] == 2
    assert metrics['collisions'] == 0 and metrics['returned_to_dock'] is True
    problems = metrics['recording_problems']
    assert not any(p.startswith('no ') for p in problems), problems  # world and statuses there
    warnings = [line for line in output.splitlines() if line.startswith('mission: warning')]
    if problems:
        assert code == 1 and metrics['success'] is False, output
        assert len(warnings) == 1 and 'the bag is incomplete' in warnings[0], output
    else:
        assert code == 0 and metrics['success'] is True and not warnings, output
    return metrics


def test_killed_planner_resumes_at_its_leg_and_the_mission_completes(tmp_path, ros_domain):
    killed = {}
    code, run_dir, output = fly(tmp_path, ros_domain,
                                kill_when_first_target_visited('apf_planner', killed),
                                '--respawn', 'apf_planner')
    assert_completed(code, run_dir, output)
    assert 'apf_planner exited with status -9: restarting it' in output
    leg = int(killed['status']['leg'])
    assert leg >= 1
    told = [int(n) for n in re.findall(r'start_leg:=(\d+)',
                                       (run_dir / 'commands.txt').read_text())]
    assert len(told) == 1 and told[0] in (leg - 1, leg), told     # the restart's
    log = (run_dir / 'logs' / 'apf_planner.log').read_text()
    assert f'resuming the mission at leg {leg}' in log
    # the restarted planner never planned the legs already flown again
    visited = [int(convert.diagnostic_values(m, 'mission')['targets_visited'])
               for _, m in bag_messages(run_dir / 'bag', topics.MISSION_STATUS_TOPIC)]
    assert min(visited[visited.index(1):]) >= 1


def test_killed_queue_latches_the_same_world_again_and_the_mission_completes(
        tmp_path, ros_domain):
    killed = {}

    def both_heard_the_restarted_queue(watcher: Watcher) -> bool:
        # the test and the recorder (its status: the newest /debris/targets it wrote is a
        # later one than when the queue was killed) match the new writer each on its own;
        # until both did, the simulator stays frozen (seen: the mission ended before the
        # recorder had the new latch, the test had it)
        first = killed['recorded'].get(topics.TARGETS_TOPIC)
        return (watcher.tours >= 2 and first is not None
                and int(watcher.recorded.get(topics.TARGETS_TOPIC, first)) > int(first))

    code, run_dir, output = fly(tmp_path, ros_domain,
                                kill_when_first_target_visited(
                                    'debris_queue', killed,
                                    then=both_heard_the_restarted_queue,
                                    freeze='chaser_sim'),
                                '--respawn', 'debris_queue')
    assert_completed(code, run_dir, output)
    assert 'debris_queue exited with status -9: restarting it' in output
    bag = run_dir / 'bag'
    tours = [[(p.position.x, p.position.y) for p in m.poses]
             for _, m in bag_messages(bag, topics.TARGETS_TOPIC)]
    assert len(tours) == 2 and tours[0] == tours[1]     # the restart latched it again
    assert 'new target tour' not in (run_dir / 'logs' / 'apf_planner.log').read_text()


def test_killed_simulator_refuses_to_restart_mid_mission_and_the_run_ends_cleanly(
        tmp_path, ros_domain):
    killed = {}
    code, run_dir, output = fly(tmp_path, ros_domain,
                                kill_when_first_target_visited('chaser_sim', killed),
                                '--respawn', 'chaser_sim')
    assert code == 1, output
    assert 'Traceback' not in output
    outcome = [line for line in output.splitlines() if line.startswith('mission outcome:')]
    assert len(outcome) == 1 and f'chaser_sim exited with status {EXIT_REFUSED}' in outcome[0]
    assert 'refused to start: a mission is under way' in outcome[0]
    sim_log = (run_dir / 'logs' / 'chaser_sim.log').read_text()
    assert sim_log.strip().splitlines()[-1].startswith('chaser_sim: refused to start')
    # no teleport: every odometry sample comes from the first process, time only goes forward
    bag = run_dir / 'bag'
    stamps = [convert.time_ns(m.header.stamp) for _, m in bag_messages(bag, topics.ODOM_TOPIC)]
    assert stamps == sorted(stamps) and stamps[-1] > 0
    assert stamps[-1] >= int(killed['status']['odom_stamp'])
    metrics = compute_metrics(bag)       # the bag is complete and readable
    assert metrics['success'] is False and metrics['collisions'] == 0


def test_killed_recorder_continues_its_bag_and_the_mission_completes(tmp_path, ros_domain):
    killed = {}
    log = tmp_path / 'run' / 'logs' / 'recorder.log'

    def restarted_recorder_records(_watcher: Watcher) -> bool:
        # both processes write the log: the second 'recording to' is the restarted one's, its
        # subscriptions made. Until then the simulator is frozen: the lockstep mission cannot
        # end before the restarted recorder hears it (seen under load: a bag ending with the
        # latched COMPLETE but without the odometry of the end, so no dock in it).
        return log.read_text().count('recording to ') >= 2

    code, run_dir, output = fly(tmp_path, ros_domain,
                                kill_when_first_target_visited('recorder', killed,
                                                               then=restarted_recorder_records,
                                                               freeze='chaser_sim'),
                                '--respawn', 'recorder',
                                recorder={'chunk_size_bytes': RECORDER_CHUNK_BYTES})
    assert_completed_with_losses(code, run_dir, output)
    assert 'recorder exited with status -9: restarting it' in output
    bag, aside = run_dir / 'bag', run_dir / 'bag.damaged'
    assert 'resumed the unfinished bag' in (run_dir / 'logs' / 'recorder.log').read_text()
    # the killed recorder's file: every complete chunk is in the continued bag
    old = next(aside.glob('*.mcap'))
    old_topics, kept = {}, set()
    with open(old, 'rb') as f:
        reader = TruncatedMcapReader(f, old.stat().st_size)
        for record in reader.records():
            if isinstance(record, Channel):
                old_topics[record.id] = record.topic
            elif isinstance(record, Message):
                kept.add((old_topics[record.channel_id], record.log_time, record.sequence))
    assert old.stat().st_size - reader.valid_bytes <= RECORDER_CHUNK_BYTES  # the chunk in flight
    with open(find_mcap_file(bag), 'rb') as f:
        continued = make_reader(f)
        names = {c.id: c.topic for c in continued.get_summary().channels.values()}
        now = {(names[m.channel_id], m.log_time, m.sequence)
               for _, _, m in continued.iter_messages()}
    assert kept and kept <= now
    n = counts(bag)
    assert n[topics.TARGETS_TOPIC] == 1 and n[topics.OBSTACLES_TOPIC] == 1  # not twice
    odom = [convert.time_ns(m.header.stamp) for _, m in bag_messages(bag, topics.ODOM_TOPIC)]
    assert odom[0] == 0                 # from the start of the mission (the complete chunks)


def test_final_status_is_in_the_bag_though_the_recorder_falls_behind(tmp_path, ros_domain):
    """The recorder is frozen (SIGSTOP) from the last leg until longer than the launcher's
    stop grace after COMPLETE: stopping it then would lose the end of the mission."""
    frozen = {}

    def freeze_recorder(watcher: Watcher, run_dir: Path) -> None:
        watcher.wait(lambda s: int(s.get('targets_visited', 0)) >= 2, 'the last leg')
        frozen['pid'] = read_pid(run_dir / 'logs' / 'recorder.pid')
        os.kill(frozen['pid'], signal.SIGSTOP)
        try:
            watcher.wait(lambda s: s.get('state') == 'COMPLETE', 'COMPLETE')
            time.sleep(STOP_GRACE_S + 2.0)  # the fault: a recorder this far behind
        finally:
            with contextlib.suppress(ProcessLookupError):  # (killed, had nobody waited)
                os.kill(frozen['pid'], signal.SIGCONT)

    code, run_dir, output = fly(tmp_path, ros_domain, freeze_recorder)
    assert_completed_with_losses(code, run_dir, output)
    assert (run_dir / 'bag' / 'metadata.yaml').is_file()  # finished by the recorder itself
    statuses = [convert.diagnostic_values(m, 'mission')
                for _, m in bag_messages(run_dir / 'bag', topics.MISSION_STATUS_TOPIC)]
    assert statuses[-1]['state'] == 'COMPLETE'
