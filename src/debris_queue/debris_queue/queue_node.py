"""Queue node: loads the debris world and publishes the ordered targets and the obstacles.

Publishes (latched): ``/debris/targets`` (PoseArray, visiting order, dock first and last),
``/debris/obstacles`` (MarkerArray, SPHERE markers, scale = diameter) and the world's static
frames on ``/tf_static`` (one TFMessage: ``map -> dock`` and ``map -> <target name>``, as
tf2_ros's static broadcaster latches them). The world is static, so all are published once at
start-up; late subscribers get them through transient-local durability.

The ``apf.*`` parameters are the planner's tuning (the launcher copies the planner's block):
the ``tsp_obstacle`` ordering plans its edge costs with them, so the costs are the lengths of
the legs the planner will fly.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from geometry_msgs.msg import PoseArray
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from debris_core import topics
from debris_core.topics import relative
from debris_core.config import ConfigError
from debris_core.ros import contract, convert
from debris_core.ros.params import declare_config, reject_unknown_parameters
from debris_core.ros.runner import run_node
from debris_core.world import load_world
from debris_queue.frames import static_frames
from debris_queue.ordering import mission_sequence
from debris_queue.params import QueueParams

NODE_NAME = 'debris_queue'


class QueueNode(Node):
    """Orders the targets of a world file (paper Algorithm 1) and latches the world."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.params = declare_config(self, '', QueueParams)
        reject_unknown_parameters(self)
        p = self.params
        self.world_file = p.world_file
        self.world = load_world(p.world_file)
        if self.world.dim != p.dim:
            raise ConfigError(f'{p.world_file}: world is {self.world.dim}D but parameter dim '
                              f'is {p.dim}')
        try:
            order = mission_sequence(self.world.dock, self.world.targets, p.ordering,
                                     centers=self.world.obstacle_centers,
                                     radii=self.world.obstacle_radii, apf_config=p.apf)
        except ValueError as exc:  # e.g. polygon ordering of a 3D world
            raise ConfigError(f'{p.world_file}: ordering {p.ordering}: {exc}') from None
        try:
            frames = static_frames(self.world, p.dock_frame_id, p.target_frame_prefix)
        except ValueError as exc:
            raise ConfigError(f'{p.world_file}: static frames: {exc}') from None
        self.order = order
        tour = np.vstack([self.world.dock, self.world.targets[order], self.world.dock])

        self.targets_pub = self.create_publisher(PoseArray, relative(topics.TARGETS_TOPIC),
                                                 contract.LATCHED_QOS)
        self.obstacles_pub = self.create_publisher(MarkerArray, relative(topics.OBSTACLES_TOPIC),
                                                   contract.LATCHED_QOS)
        stamp = self.get_clock().now().to_msg()
        self.targets_msg = convert.pose_array_msg(tour, stamp, self.world.frame_id)
        self.obstacles_msg = convert.obstacle_markers_msg(
            self.world.obstacle_centers, self.world.obstacle_radii, self.world.obstacle_names,
            stamp, self.world.frame_id, self.world.dim)
        self.tf_static_pub = self.create_publisher(TFMessage, relative(topics.TF_STATIC_TOPIC),
                                                   contract.TF_STATIC_QOS)
        self.tf_static_msg = TFMessage(transforms=[
            convert.transform_msg(point, stamp, self.world.frame_id, child)
            for child, point in frames])
        self.targets_pub.publish(self.targets_msg)
        self.obstacles_pub.publish(self.obstacles_msg)
        self.tf_static_pub.publish(self.tf_static_msg)
        names = ' -> '.join(['dock'] + [self.world.target_names[i] for i in order] + ['dock'])
        self.get_logger().info(
            f'{self.world_file}: {len(order)} targets, {len(self.world.obstacle_radii)} '
            f'obstacles, {p.ordering} order: {names}')


def main(args: list[str] | None = None) -> int:
    """Run the queue node."""
    return run_node(QueueNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
