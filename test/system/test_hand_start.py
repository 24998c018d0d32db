"""A graph started by hand, node by node as ``ros2 run`` starts it, records a complete bag.

No launcher: the recorder first, then the queue, the planner, the NMPC and the simulator,
each from its installed executable with the shared ``config/mission.yaml`` and only what the
launcher would derive (the world file, the dock as the initial position, sim time, and
``await_nodes: [recorder]`` on the three stream publishers); no start-gate counts. The start
gates by name keep the streams from starting before their consumers and the recorder, so the
bag must say complete and the mission a success. Without the recorder in ``await_nodes`` a
stream may start before discovery matched the recorder (make test saw the first 9 s of
odometry missing from the bag: it then says incomplete, as it must).
"""
import os
import signal
import subprocess

import rclpy
from diagnostic_msgs.msg import DiagnosticArray

from debris_analysis.metrics import compute_metrics
from debris_bringup.config_files import config_file
from debris_bringup.processes import executable
from debris_core import topics
from debris_core.ros import contract, convert
from debris_core.status import MissionStatus
from debris_core.world import load_world
from debris_testing.fixtures import wait_for
from debris_testing.processes import start_recorder
from debris_testing.worlds import SMALL_WORLD, write_world

MISSION_DEADLINE_S = 300.0  # s, wall: a generous bound for the small mission, not a measurement
STOP_DEADLINE_S = 20.0      # s, wall: each process ends after SIGINT


def start(package: str, exe: str, log, domain: int, *args: str) -> subprocess.Popen:
    """Start a node from its installed executable, as ``ros2 run`` does."""
    mission = str(config_file('mission.yaml'))
    with open(log, 'wb') as out:
        return subprocess.Popen(
            [str(executable(package, exe)), '--ros-args', '--params-file', mission, *args],
            stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))


def test_a_graph_started_by_hand_records_a_complete_bag(tmp_path, ros_domain):
    world_file = write_world(SMALL_WORLD, tmp_path / 'world.yaml')
    dock = ','.join(repr(float(v)) for v in load_world(world_file).dock)
    bag = tmp_path / 'bag'
    procs = {}
    statuses = []
    probe = rclpy.create_node('hand_start_probe')

    def on_status(msg: DiagnosticArray) -> None:
        values = convert.diagnostic_values(msg, topics.MISSION_STATUS_NAME)
        if values is not None:
            statuses.append(MissionStatus.from_values(values))

    probe.create_subscription(DiagnosticArray, topics.MISSION_STATUS_TOPIC, on_status,
                              contract.LATCHED_QOS)
    try:
        procs['recorder'], _ = start_recorder({'output_dir': str(bag)}, tmp_path,
                                              domain=ros_domain)
        sim_time = ('-p', 'use_sim_time:=true')
        recorded = ('-p', 'await_nodes:=[recorder]')
        procs['queue'] = start('debris_queue', 'queue_node', tmp_path / 'queue.log',
                               ros_domain, '-p', f'world_file:={world_file}')
        procs['planner'] = start('apf_planner', 'planner_node', tmp_path / 'planner.log',
                                 ros_domain, *sim_time, *recorded)
        procs['nmpc'] = start('nmpc_controller', 'nmpc_node', tmp_path / 'nmpc.log',
                              ros_domain, *sim_time, *recorded)
        procs['sim'] = start('chaser_sim', 'sim_node', tmp_path / 'sim.log', ros_domain,
                             '-p', f'initial_position:=[{dock}]', *recorded)
        wait_for(lambda: any(s.state in topics.TERMINAL_STATES for s in statuses)
                 or any(p.poll() is not None for p in procs.values()),
                 'the mission to end', MISSION_DEADLINE_S,
                 step=lambda: rclpy.spin_once(probe, timeout_sec=0.1))
        alive = {name: p.poll() for name, p in procs.items()}
        assert all(code is None for code in alive.values()), alive
        assert statuses[-1].state == topics.STATE_COMPLETE, statuses[-1]
        procs['recorder'].send_signal(signal.SIGINT)
        assert procs['recorder'].wait(timeout=STOP_DEADLINE_S) == 0
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=STOP_DEADLINE_S)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        probe.destroy_node()
    metrics = compute_metrics(bag)
    assert metrics['recording_problems'] == [], metrics['recording_problems']
    assert metrics['recording_complete'] and metrics['success'], metrics
