"""TF from another process: the simulator's ``map -> chaser`` and the queue's static frames.

The queue and the simulator run as their installed executables (``ros2 run``) in processes
of their own; this test process subscribes as tf2_ros's listener does (/tf: reliable,
volatile, depth 100; /tf_static: transient_local, depth 100) and, in lockstep, answers every
odometry sample with a command so that the chaser moves. /tf_static is subscribed only after
the queue has published it: it must arrive latched.
"""
from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import time

from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from debris_bringup.processes import executable
from debris_core import topics
from debris_core.ros import contract, convert
from debris_testing.fixtures import wait_for
from debris_testing.worlds import SMALL_WORLD, small_world, write_world

# ros2/geometry2 jazzy, tf2_msgs/msg/TFMessage (= `ros2 topic info -v /tf` on stock Jazzy)
STOCK_TFMESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'
N_SAMPLES = 40              # odometry samples (stamps) compared
COMMAND = (0.05, -0.02)     # m/s^2: the chaser accelerates, every sample is a new position
START = [0.5, -0.25]        # m, the simulator's initial position
LISTENER = 'tf_listener_test'  # the test's node: the lockstep simulator awaits it by name


def start(package: str, name: str, log: Path, domain: int, *params: str) -> subprocess.Popen:
    cmd = [str(executable(package, name)), '--ros-args']
    for param in params:
        cmd += ['-p', param]
    return subprocess.Popen(cmd, stdout=open(log, 'wb'), stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, env=dict(os.environ,
                                                               ROS_DOMAIN_ID=str(domain)))


def stop(procs: list[subprocess.Popen], grace_s: float = 5.0) -> None:
    """SIGINT every process, SIGKILL those still running after ``grace_s`` (not tested here)."""
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace_s
    for proc in procs:
        try:
            proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class Listener:
    """Subscribes to /tf and the odometry and answers every odometry sample with COMMAND."""

    def __init__(self, node):
        self.node = node
        self.tf: list[TFMessage] = []
        self.tf_static: list[TFMessage] = []
        self.odom: dict[int, Odometry] = {}
        self.cmd_pub = node.create_publisher(AccelStamped, topics.ACCEL_CMD_TOPIC,
                                             contract.STREAM_QOS)
        node.create_subscription(TFMessage, topics.TF_TOPIC, self.tf.append,
                                 contract.TF_QOS)
        node.create_subscription(Odometry, topics.ODOM_TOPIC, self.on_odom,
                                 contract.STREAM_QOS)

    def listen_static(self):
        self.node.create_subscription(TFMessage, topics.TF_STATIC_TOPIC, self.tf_static.append,
                                      contract.TF_STATIC_LISTENER_QOS)

    def on_odom(self, msg: Odometry):
        stamp_ns = convert.time_ns(msg.header.stamp)
        if stamp_ns in self.odom:
            return          # the re-sent initial sample
        self.odom[stamp_ns] = msg
        self.cmd_pub.publish(convert.accel_msg(np.array(COMMAND), msg.header.stamp, 'map'))


@pytest.fixture
def graph(tmp_path, ros_domain):
    world_file = write_world(SMALL_WORLD, tmp_path / 'world.yaml')
    procs = []
    try:
        queue_log = tmp_path / 'queue.log'
        procs.append(start('debris_queue', 'queue_node', queue_log, ros_domain,
                           f'world_file:={world_file}'))
        wait_for(lambda: 'targets' in queue_log.read_text() or procs[0].poll() is not None,
                 'the queue to publish the world')
        assert procs[0].poll() is None, queue_log.read_text()
        sim_log = tmp_path / 'sim.log'
        yield procs, queue_log, sim_log, lambda: procs.append(start(
            'chaser_sim', 'sim_node', sim_log, ros_domain, 'await_consumers:=false',
            f'await_nodes:=[{LISTENER}]',
            f'initial_position:=[{START[0]}, {START[1]}]'))
    finally:
        stop(procs)


def test_tf_and_latched_tf_static_reach_another_process(graph):
    procs, queue_log, sim_log, start_sim = graph
    node = rclpy.create_node(LISTENER)
    listener = Listener(node)
    listener.listen_static()        # after the queue published: latched delivery
    start_sim()

    def spin():
        rclpy.spin_once(node, timeout_sec=0.05)
        for proc, log in zip(procs, (queue_log, sim_log)):
            assert proc.poll() is None, log.read_text()

    wait_for(lambda: listener.tf_static, 'the latched /tf_static', step=spin)
    wait_for(lambda: len(listener.odom) > N_SAMPLES and len(listener.tf) > N_SAMPLES // 2,
             'odometry and /tf', step=spin)

    # the dynamic transform: one per new odometry stamp, that stamp, that position
    world = small_world()
    tf_stamps = []
    for msg in listener.tf:
        assert len(msg.transforms) == 1
        t = msg.transforms[0]
        assert (t.header.frame_id, t.child_frame_id) == ('map', 'chaser')
        stamp_ns = convert.time_ns(t.header.stamp)
        odom = listener.odom[stamp_ns]                  # KeyError: a stamp of no odometry
        p = odom.pose.pose.position
        tr, q = t.transform.translation, t.transform.rotation
        assert (tr.x, tr.y, tr.z) == (p.x, p.y, p.z)    # exactly the odometry's values
        assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 1.0)
        tf_stamps.append(stamp_ns)
    assert tf_stamps == sorted(set(tf_stamps))          # once per stamp, in order
    # at the odometry rate: every odometry stamp from the first transform received on has one
    odom_stamps = sorted(s for s in listener.odom if s >= tf_stamps[0])
    assert tf_stamps == odom_stamps[:len(tf_stamps)]
    first = listener.tf[0].transforms[0].transform.translation
    last = listener.tf[-1].transforms[0].transform.translation
    assert (last.x, last.y) != (first.x, first.y)       # the chaser moved
    assert listener.odom[0].pose.pose.position.x == START[0]

    # the static frames: one latched message, the world's frame -> dock and every target
    static = listener.tf_static[-1].transforms
    assert [(t.header.frame_id, t.child_frame_id) for t in static] == [
        ('map', 'dock'), ('map', 'A'), ('map', 'B')]
    for t, point in zip(static, [world.dock, *world.targets]):
        tr = t.transform.translation
        assert [tr.x, tr.y, tr.z] == [*point, 0.0]
        assert t.transform.rotation.w == 1.0

    # as seen on the graph: the stock Jazzy type (hash) and tf2_ros's QoS
    for topic, durability in ((topics.TF_TOPIC, DurabilityPolicy.VOLATILE),
                              (topics.TF_STATIC_TOPIC, DurabilityPolicy.TRANSIENT_LOCAL)):
        infos = node.get_publishers_info_by_topic(topic)
        assert len(infos) == 1, topic
        assert infos[0].topic_type == 'tf2_msgs/msg/TFMessage'
        assert str(infos[0].topic_type_hash) == STOCK_TFMESSAGE_HASH
        assert infos[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
        assert infos[0].qos_profile.durability == durability
    node.destroy_node()
