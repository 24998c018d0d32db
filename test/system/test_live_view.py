"""The live view seen by a Foxglove WebSocket client: in a mission, and against a stand-in.

The mission test flies the small world with ``mission --view`` and connects as Foxglove does
while it flies: the scene and the chaser's pose arrive and match the recording. The node test
starts the live view alone in ``/c1`` and publishes the contract's topics itself (the small
world, a leg, the mission status, a flight along the leg with the NMPC's statuses): the
advertised channels and schemas, then the decoded scene and status records, exactly.
"""
import dataclasses
import os
from pathlib import Path
import re
import signal
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry, Path as PathMsg
import numpy as np
import pytest
import rclpy
from visualization_msgs.msg import MarkerArray
import yaml

from debris_analysis.recording import load_recording
from debris_bringup.config_files import config_file
from debris_core import topics
from debris_core.ros import contract, convert
from debris_core.status import MissionStatus, NmpcStatus
from debris_testing.fixtures import wait_for
from debris_testing.foxglove_client import FoxgloveClient
from debris_testing.worlds import SMALL_WORLD, small_world, write_world
from debris_viz import scene

NAMESPACE = '/c1'
STOP_S = 15.0  # s, wall: deadline for the node to exit after SIGINT
ADDRESS = re.compile(r'live view on (ws://[\d.]+:\d+)')
MISSION_TIMEOUT_S = 300  # s, wall: the launcher's limit for the small mission
VIEW_DEADLINE_S = 120.0  # s, wall: bound for the live view to come up and serve (2 cores)
LAUNCHER_ADDRESS = re.compile(r'^live view: (ws://[\d.]+:\d+)', re.MULTILINE)
EXPECTED = {scene.WORLD_CHANNEL: ('protobuf', 'foxglove.SceneUpdate'),
            scene.PATH_CHANNEL: ('protobuf', 'foxglove.SceneUpdate'),
            scene.TRAIL_CHANNEL: ('protobuf', 'foxglove.SceneUpdate'),
            scene.CHASER_CHANNEL: ('protobuf', 'foxglove.SceneUpdate'),
            scene.TF_CHANNEL: ('protobuf', 'foxglove.FrameTransforms'),
            scene.MISSION_STATUS_CHANNEL: ('json', 'debris.MissionStatus'),
            scene.NMPC_STATUS_CHANNEL: ('json', 'debris.NmpcStatus')}


def _start(ros_domain: int, log: Path, *args: str) -> subprocess.Popen:
    with open(log, 'wb') as out:
        return subprocess.Popen(
            [sys.executable, '-m', 'debris_viz.live_view', '--ros-args', *args],
            stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=dict(os.environ, ROS_DOMAIN_ID=str(ros_domain)))


class _Graph:
    """The test's stand-in for the graph in /c1: latched world, leg, status; a flight."""

    def __init__(self) -> None:
        self.node = rclpy.create_node('graph_standin', namespace=NAMESPACE)
        self.world = small_world()
        self.tour = np.vstack([self.world.dock, self.world.targets, self.world.dock])
        self.leg = np.linspace(self.world.dock, self.world.targets[0], 5)
        stamp = convert.time_msg(0.0)
        pub = self.node.create_publisher
        self.latched = [pub(PoseArray, topics.relative(topics.TARGETS_TOPIC),
                            contract.LATCHED_QOS),
                        pub(MarkerArray, topics.relative(topics.OBSTACLES_TOPIC),
                            contract.LATCHED_QOS),
                        pub(PathMsg, topics.relative(topics.PATH_TOPIC), contract.LATCHED_QOS),
                        pub(DiagnosticArray, topics.relative(topics.MISSION_STATUS_TOPIC),
                            contract.LATCHED_QOS)]
        self.mission = MissionStatus(state='EXECUTING', leg=0, legs_total=3, targets_visited=0,
                                     targets_total=2, goal='target 1', capture_radius_m=0.1,
                                     odom_stamp=0, path_stamp=0)
        for publisher, msg in zip(self.latched, (
                convert.pose_array_msg(self.tour, stamp, 'map'),
                convert.obstacle_markers_msg(self.world.obstacle_centers,
                                             self.world.obstacle_radii, ('X', 'Y'), stamp,
                                             'map', 2),
                convert.path_msg(self.leg, stamp, 'map'),
                convert.diagnostic_msg(topics.MISSION_STATUS_NAME, DiagnosticStatus.OK,
                                       'flying', self.mission.to_values(), stamp))):
            publisher.publish(msg)
        self.odom = pub(Odometry, topics.relative(topics.ODOM_TOPIC), contract.STREAM_QOS)
        self.nmpc = pub(DiagnosticArray, topics.relative(topics.NMPC_STATUS_TOPIC),
                        contract.STREAM_QOS)
        self.status = NmpcStatus(solve_ms=0.4, latency_ms=2.5, sync_wait_ms=1.0, iterations=1,
                                 solver_status='Solve_Succeeded', fallback='', max_slack_m=0.0)
        self.steps = 0
        self.positions = []
        self.stamps_ns = []

    def fly(self) -> None:
        """One odometry sample along the leg (0.1 s, 0.2 m/s along x) and one NMPC status."""
        t = 0.1 * self.steps
        x = np.array([0.02 * self.steps, 0.0, 0.2, 0.0])
        stamp = convert.time_msg(t)
        self.odom.publish(convert.odom_msg(x, 2, stamp, 'map', 'chaser'))
        self.nmpc.publish(convert.diagnostic_msg(topics.NMPC_STATUS_NAME, DiagnosticStatus.OK,
                                                 '', self.status.to_values(), stamp))
        self.positions.append(x[:2].tolist())
        self.stamps_ns.append(convert.time_ns(stamp))
        self.steps += 1
        rclpy.spin_once(self.node, timeout_sec=0.0)


def _ids(update) -> dict:
    return {e.id: e for e in update.entities} if update is not None else {}


def test_foxglove_sees_a_mission_fly(ros_domain, tmp_path):
    """``mission --view``: a client connecting mid-flight gets the world and the chaser."""
    world_file = write_world(SMALL_WORLD, tmp_path / 'world.yaml')
    params = yaml.safe_load(config_file('mission.yaml').read_text())
    params['live_view']['ros__parameters']['port'] = 0  # a free port: the launcher prints it
    params_file = tmp_path / 'mission.yaml'
    params_file.write_text(yaml.safe_dump(params))
    run_dir, log = tmp_path / 'run', tmp_path / 'mission.log'
    with open(log, 'wb') as out:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'debris_bringup.launcher', '--world', str(world_file),
             '--params', str(params_file), '--run-dir', str(run_dir), '--view', '--no-plot',
             '--timeout', str(MISSION_TIMEOUT_S)],
            stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=dict(os.environ, ROS_DOMAIN_ID=str(ros_domain)))
    try:
        url = wait_for(lambda: LAUNCHER_ADDRESS.search(log.read_text()),
                       'the live view address from the launcher', VIEW_DEADLINE_S).group(1)
        with FoxgloveClient(url) as client:
            wait_for(lambda: set(EXPECTED) <= set(client.channels), 'the advertised channels',
                     VIEW_DEADLINE_S, step=client.poll)
            client.subscribe(sorted(EXPECTED))

            def scene_and_pose():
                world = _ids(client.latest(scene.WORLD_CHANNEL))
                return ('obstacles' in world and 'targets' in world
                        and client.latest(scene.CHASER_CHANNEL) is not None
                        and client.latest(scene.TF_CHANNEL) is not None
                        and (client.latest(scene.MISSION_STATUS_CHANNEL) or {}).get(
                            'state') == topics.STATE_EXECUTING)

            wait_for(scene_and_pose, 'the scene and the chaser in flight', VIEW_DEADLINE_S,
                     step=client.poll)
        world = _ids(client.latest(scene.WORLD_CHANNEL))
        tfs = [(r.log_time_ns, r.message.transforms[0])
               for r in client.received[scene.TF_CHANNEL]]
        chasers = [r.message.entities[0] for r in client.received[scene.CHASER_CHANNEL]]
        mission = client.latest(scene.MISSION_STATUS_CHANNEL)
        assert proc.wait(timeout=MISSION_TIMEOUT_S + 60) == 0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=STOP_S * 3)
    assert [[s.pose.position.x, s.pose.position.y] for s in world['obstacles'].spheres] == \
        [o['position'] for o in SMALL_WORLD['obstacles']]
    assert [t.text for t in world['targets'].texts] == ['dock', '1', '2']
    assert mission['targets_total'] == 2 and mission['legs_total'] == 3
    # the pose shown is the recorded odometry at the stamp it carries (map -> chaser)
    rec = load_recording(run_dir / 'bag')
    odom_ns = np.round(rec.odom_t * 1e9).astype(np.int64)
    for stamp_ns, tf in tfs:
        assert (tf.parent_frame_id, tf.child_frame_id) == ('map', 'chaser')
        k, = np.flatnonzero(odom_ns == stamp_ns)
        assert [tf.translation.x, tf.translation.y, tf.translation.z] == rec.odom_p[k].tolist()
    assert all(c.id == 'chaser' for c in chasers)


def test_foxglove_sees_the_graph_in_a_namespace(ros_domain, tmp_path):
    log = tmp_path / 'live_view.log'
    proc = _start(ros_domain, log, '-r', f'__ns:={NAMESPACE}', '-p', 'port:=0',
                  '-p', 'scene_rate_hz:=10.0')
    graph = _Graph()
    try:
        url = wait_for(lambda: ADDRESS.search(log.read_text()), 'the live view address',
                       step=graph.fly).group(1)
        with FoxgloveClient(url) as client:
            advertised = wait_for(
                lambda: set(EXPECTED) <= set(client.channels) and client.channels,
                'the advertised channels', step=client.poll)
            assert {t: (c.encoding, c.schema_name) for t, c in advertised.items()} == EXPECTED
            assert advertised[scene.MISSION_STATUS_CHANNEL].schema_encoding == 'jsonschema'
            client.subscribe(sorted(EXPECTED))

            def everything():
                world = _ids(client.latest(scene.WORLD_CHANNEL))
                trail = _ids(client.latest(scene.TRAIL_CHANNEL)).get('trail')
                return ('obstacles' in world and 'targets' in world
                        and client.latest(scene.PATH_CHANNEL) is not None
                        and trail is not None and len(trail.lines[0].points) >= 3
                        and client.latest(scene.CHASER_CHANNEL) is not None
                        and client.latest(scene.TF_CHANNEL) is not None
                        and client.latest(scene.MISSION_STATUS_CHANNEL) is not None
                        and client.latest(scene.NMPC_STATUS_CHANNEL) is not None)

            wait_for(everything, 'the scene and the statuses',
                     step=lambda: (graph.fly(), client.poll()))
            world = _ids(client.latest(scene.WORLD_CHANNEL))
            spheres = world['obstacles'].spheres
            assert [[s.pose.position.x, s.pose.position.y] for s in spheres] == \
                graph.world.obstacle_centers.tolist()
            assert [s.size.x for s in spheres] == pytest.approx(2 * graph.world.obstacle_radii)
            assert [t.text for t in world['targets'].texts] == ['dock', '1', '2']
            path = _ids(client.latest(scene.PATH_CHANNEL))['path'].lines[0].points
            assert [[p.x, p.y] for p in path] == graph.leg.tolist()
            trail = _ids(client.latest(scene.TRAIL_CHANNEL))['trail'].lines[0].points
            assert all([p.x, p.y] in graph.positions for p in trail)
            tf, = client.latest(scene.TF_CHANNEL).transforms
            assert (tf.parent_frame_id, tf.child_frame_id) == ('map', 'chaser')
            assert [tf.translation.x, tf.translation.y] in graph.positions
            assert client.latest(scene.MISSION_STATUS_CHANNEL) == dict(
                dataclasses.asdict(graph.mission), message='flying')
            nmpc = client.latest(scene.NMPC_STATUS_CHANNEL)
            assert nmpc['solve_ms'] == 0.4 and nmpc['iterations'] == 1
            # stamped with the graph's time: the stamp of the odometry it shows
            latest = client.received[scene.TF_CHANNEL][-1].log_time_ns
            assert latest == tf.timestamp.seconds * 10**9 + tf.timestamp.nanos
            assert latest in graph.stamps_ns

        # a client connecting late gets the latched world on its first tick
        with FoxgloveClient(url) as late:
            wait_for(lambda: scene.WORLD_CHANNEL in late.channels, 'the world channel',
                     step=late.poll)
            late.subscribe([scene.WORLD_CHANNEL])
            world = wait_for(lambda: _ids(late.latest(scene.WORLD_CHANNEL)),
                             'the world for a late client', step=late.poll)
            assert len(world['obstacles'].spheres) == 2
    finally:
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=STOP_S)
        graph.node.destroy_node()
    assert code == 0, log.read_text()


def test_a_port_in_use_is_one_line_and_exit_2(ros_domain, tmp_path):
    first = _start(ros_domain, tmp_path / 'first.log', '-p', 'port:=0')
    try:
        url = wait_for(lambda: ADDRESS.search((tmp_path / 'first.log').read_text()),
                       'the first live view').group(1)
        port = url.rsplit(':', 1)[1]
        second = _start(ros_domain, tmp_path / 'second.log', '-p', f'port:={port}')
        assert second.wait(timeout=STOP_S * 2) == 2
        out = (tmp_path / 'second.log').read_text()
        assert f'port {port}: cannot serve the live view' in out and 'Traceback' not in out
    finally:
        first.send_signal(signal.SIGINT)
        assert first.wait(timeout=STOP_S) == 0
