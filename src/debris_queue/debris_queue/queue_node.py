"""Queue node: loads the debris world and publishes the ordered targets and the obstacles.

Publishes (latched): ``/debris/targets`` (PoseArray, visiting order, dock first and last) and
``/debris/obstacles`` (MarkerArray, SPHERE markers, scale = diameter). The world is static, so
both are published once at start-up; late subscribers get them through transient-local
durability.

The ``apf.*`` parameters are the planner's tuning (the launcher copies the planner's block):
the ``tsp_obstacle`` ordering plans its edge costs with them, so the costs are the lengths of
the legs the planner will fly.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from apf_planner.apf import ApfConfig
from debris_core.ros import contract, convert
from debris_core.ros.params import declare_config, reject_unknown_parameters
from debris_core.ros.runner import run_node
from debris_core.world import load_world
from debris_queue.ordering import mission_sequence, ORDERING_METHODS
from geometry_msgs.msg import PoseArray
from visualization_msgs.msg import MarkerArray


class QueueNode(Node):
    """Orders the targets of a world file (paper Algorithm 1) and latches the world."""

    def __init__(self, **kwargs) -> None:
        super().__init__('debris_queue', **kwargs)
        self.world_file = self.declare_parameter('world_file', '').value
        self.ordering = self.declare_parameter('ordering', 'polygon').value
        self.dim = self.declare_parameter('dim', 2).value
        self.apf = declare_config(self, 'apf', ApfConfig)  # tsp_obstacle edge costs
        reject_unknown_parameters(self)
        if not self.world_file:
            raise ValueError('parameter world_file: required (path of the world YAML)')
        if self.ordering not in ORDERING_METHODS:
            raise ValueError(f'parameter ordering: must be one of {list(ORDERING_METHODS)}, '
                             f'got {self.ordering!r}')
        self.world = load_world(self.world_file)
        if self.world.dim != self.dim:
            raise ValueError(f'{self.world_file}: world is {self.world.dim}D but parameter dim '
                             f'is {self.dim}')
        order = mission_sequence(self.world.dock, self.world.targets, self.ordering,
                                 centers=self.world.obstacle_centers,
                                 radii=self.world.obstacle_radii, apf_config=self.apf)
        self.order = order
        tour = np.vstack([self.world.dock, self.world.targets[order], self.world.dock])

        self.targets_pub = self.create_publisher(PoseArray, contract.TARGETS_TOPIC,
                                                 contract.LATCHED_QOS)
        self.obstacles_pub = self.create_publisher(MarkerArray, contract.OBSTACLES_TOPIC,
                                                   contract.LATCHED_QOS)
        stamp = self.get_clock().now().to_msg()
        self.targets_msg = convert.pose_array_msg(tour, stamp, self.world.frame_id)
        self.obstacles_msg = convert.obstacle_markers_msg(
            self.world.obstacle_centers, self.world.obstacle_radii, self.world.obstacle_names,
            stamp, self.world.frame_id, self.world.dim)
        self.targets_pub.publish(self.targets_msg)
        self.obstacles_pub.publish(self.obstacles_msg)
        names = ' -> '.join(['dock'] + [self.world.target_names[i] for i in order] + ['dock'])
        self.get_logger().info(
            f'{self.world_file}: {len(order)} targets, {len(self.world.obstacle_radii)} '
            f'obstacles, {self.ordering} order: {names}')


def main(args: list[str] | None = None) -> int:
    """Run the queue node."""
    return run_node(QueueNode, 'debris_queue', args)


if __name__ == '__main__':
    raise SystemExit(main())
