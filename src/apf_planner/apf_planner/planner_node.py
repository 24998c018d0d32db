"""APF planner node: one leg at a time from the chaser's actual state to the next target.

Inputs: ``/debris/targets`` (tour, dock first and last), ``/debris/obstacles``, ``/chaser/odom``.
Outputs: ``/planner/path`` (latched, one leg) and ``/mission/status`` (latched, one message per
odometry sample, stamped with that odometry's time so the controller can synchronise on it in
lockstep runs).

A target counts as visited when the chaser is within ``capture_radius_m`` of it with a speed
below ``capture_speed_mps``; the next leg is then planned from the chaser's measured state. A
leg that cannot be planned is reported (status FAILED, log) and no path is published.
NaN/Inf or absurd odometry is rejected (the last good sample is kept); odometry time going
backwards (a simulator reset) makes the planner re-plan the current leg from the new state.
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray
from geometry_msgs.msg import PoseArray

from apf_planner.apf import ApfConfig, path_is_clear, plan_leg
from debris_core.checks import is_positive_real
from debris_core.geometry import path_length
from debris_core.mission import captured, goal_label
from debris_core.ros import contract, convert
from debris_core.ros.params import declare_config, reject_unknown_parameters
from debris_core.ros.runner import run_node

STATUS_NAME = 'mission'


class PlannerNode(Node):
    """Plans each leg of the tour with the artificial potential field."""

    def __init__(self, **kwargs) -> None:
        super().__init__('apf_planner', **kwargs)
        self.dim = self.declare_parameter('dim', 2).value
        self.capture_radius = self.declare_parameter('capture_radius_m', 0.1).value
        self.capture_speed = self.declare_parameter('capture_speed_mps', 0.05).value
        self.odom_reliability = self.declare_parameter('odom_reliability', 'reliable').value
        self.max_position = self.declare_parameter('max_position_m', 1.0e5).value
        self.min_status_subscribers = self.declare_parameter('min_status_subscribers', 0).value
        self.max_speed = self.declare_parameter('max_speed_mps', 100.0).value
        self.apf = declare_config(self, 'apf', ApfConfig)
        reject_unknown_parameters(self)
        self._validate()

        self.tour: np.ndarray | None = None        # (n_legs + 1, dim), m, map frame
        self.centers = np.zeros((0, self.dim))     # m, map frame
        self.radii = np.zeros(0)                   # m
        self.obstacles_received = False            # no leg is planned before the spheres
        self.frame_id = 'map'
        self.odom: tuple[int, np.ndarray] | None = None   # (stamp ns, state)
        self.leg = 0
        self.leg_stamp_ns = -1                     # stamp of the current leg's path, -1: none
        self.state = contract.STATE_WAITING
        self.reason = ''
        self.rejected_odom = 0

        self.path_pub = self.create_publisher(Path, contract.PATH_TOPIC, contract.LATCHED_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, contract.MISSION_STATUS_TOPIC,
                                                contract.LATCHED_QOS)
        odom_qos = (contract.STREAM_QOS if self.odom_reliability == 'reliable'
                    else contract.SENSOR_QOS)
        self.create_subscription(PoseArray, contract.TARGETS_TOPIC, self._on_targets,
                                 contract.LATCHED_QOS)
        self.create_subscription(MarkerArray, contract.OBSTACLES_TOPIC, self._on_obstacles,
                                 contract.LATCHED_QOS)
        self.create_subscription(Odometry, contract.ODOM_TOPIC, self._on_odom, odom_qos)
        self.work_gc = self.create_guard_condition(self._step)

    def _validate(self) -> None:
        if self.dim not in (2, 3):
            raise ValueError(f'parameter dim: must be 2 or 3, got {self.dim}')
        for name, value in (('capture_radius_m', self.capture_radius),
                            ('capture_speed_mps', self.capture_speed),
                            ('max_position_m', self.max_position),
                            ('max_speed_mps', self.max_speed)):
            if not is_positive_real(value):
                raise ValueError(f'parameter {name}: must be a finite number > 0, got {value!r}')
        if self.odom_reliability not in ('reliable', 'best_effort'):
            raise ValueError("parameter odom_reliability: must be 'reliable' or 'best_effort'")
        if self.min_status_subscribers < 0:
            raise ValueError('parameter min_status_subscribers: must be >= 0')

    # -- subscriptions: convert and store ------------------------------------------------
    def _on_targets(self, msg: PoseArray) -> None:
        try:
            tour = convert.points_from_pose_array(msg, self.dim)
        except ValueError as exc:
            self.get_logger().error(f'rejected {contract.TARGETS_TOPIC}: {exc}')
            return
        if len(tour) < 2:
            self.get_logger().error(f'rejected {contract.TARGETS_TOPIC}: needs the dock and '
                                    f'at least one target, got {len(tour)} poses')
            return
        if self.tour is not None and np.array_equal(tour, self.tour):
            return
        if self.tour is not None:
            self.get_logger().warn('new target tour received: mission restarts at leg 0')
        self.tour = tour
        self.frame_id = msg.header.frame_id or 'map'
        self.leg = 0
        self.leg_stamp_ns = -1
        self.state = contract.STATE_WAITING

    def _on_obstacles(self, msg: MarkerArray) -> None:
        try:
            self.centers, self.radii = convert.obstacles_from_markers(msg, self.dim)
        except ValueError as exc:
            self.get_logger().error(f'rejected {contract.OBSTACLES_TOPIC}: {exc}')
            return
        self.obstacles_received = True

    def _on_odom(self, msg: Odometry) -> None:
        try:
            x = convert.check_state_limits(convert.state_from_odom(msg, self.dim), self.dim,
                                           self.max_position, self.max_speed)
        except ValueError as exc:
            self.rejected_odom += 1
            self.get_logger().warn(f'rejected odometry: {exc}', throttle_duration_sec=1.0)
            return
        stamp_ns = convert.time_ns(msg.header.stamp)
        if self.odom is not None and stamp_ns < self.odom[0] and self.leg_stamp_ns >= 0:
            self.get_logger().warn(f'odometry time went backwards ({self.odom[0] * 1e-9:.3f} s '
                                   f'-> {stamp_ns * 1e-9:.3f} s): re-planning the current leg')
            self.leg_stamp_ns = -1
        self.odom = (stamp_ns, x)
        self.work_gc.trigger()

    # -- work ------------------------------------------------------------------------------
    def _step(self) -> None:
        if self.odom is None:
            return
        stamp_ns, x = self.odom
        if self.state == contract.STATE_WAITING and (
                self.status_pub.get_subscription_count() < self.min_status_subscribers):
            return  # the status consumers (NMPC, recorder) are not matched yet
        if self.tour is not None and self.obstacles_received and self.state not in (
                contract.STATE_COMPLETE, contract.STATE_FAILED):
            self._advance_mission(stamp_ns, x)
        self._publish_status(stamp_ns)

    def _advance_mission(self, stamp_ns: int, x: np.ndarray) -> None:
        pos, vel = x[:self.dim], x[self.dim:]
        if self.leg_stamp_ns >= 0:
            goal = self.tour[self.leg + 1]
            if captured(pos, vel, goal, self.capture_radius, self.capture_speed):
                self.get_logger().info(
                    f'{self._goal_label(self.leg)} reached at t = {stamp_ns * 1e-9:.1f} s '
                    f'(miss {np.linalg.norm(pos - goal):.3f} m, speed '
                    f'{np.linalg.norm(vel):.3f} m/s)')
                self.leg += 1
                self.leg_stamp_ns = -1
                if self.leg == len(self.tour) - 1:
                    self.state = contract.STATE_COMPLETE
                    self.get_logger().info('mission complete: every target visited, at the dock')
                    return
        if self.leg_stamp_ns < 0:
            self._plan(stamp_ns, pos)

    def _plan(self, stamp_ns: int, pos: np.ndarray) -> None:
        goal = self.tour[self.leg + 1]
        self.state = contract.STATE_PLANNING
        try:
            result = plan_leg(pos, goal, self.centers, self.radii, self.apf)
        except ValueError as exc:
            self._fail(f'leg {self.leg} to {self._goal_label(self.leg)}: {exc}')
            return
        if not result.reached:
            self._fail(f'leg {self.leg} to {self._goal_label(self.leg)}: {result.reason}')
            return
        if not path_is_clear(result.path, self.centers, self.radii, 0.0):
            self._fail(f'leg {self.leg}: planned path enters an obstacle (rejected)')
            return
        self.leg_stamp_ns = stamp_ns
        self.path_pub.publish(convert.path_msg(result.path, convert.time_msg_ns(stamp_ns),
                                               self.frame_id))
        self.state = contract.STATE_EXECUTING
        length = path_length(result.path)
        how = ' (local-minimum escape used)' if result.used_escape else ''
        self.get_logger().info(f'leg {self.leg} to {self._goal_label(self.leg)}: '
                               f'{len(result.path)} points, {length:.2f} m{how}')

    def _fail(self, reason: str) -> None:
        self.state = contract.STATE_FAILED
        self.reason = reason
        self.get_logger().error(f'cannot plan {reason}')

    def _goal_label(self, leg: int) -> str:
        return goal_label(leg, len(self.tour) - 1)

    def _publish_status(self, stamp_ns: int) -> None:
        n_legs = 0 if self.tour is None else len(self.tour) - 1
        visited = min(self.leg, max(n_legs - 1, 0))
        level = {contract.STATE_FAILED: DiagnosticStatus.ERROR}.get(self.state,
                                                                    DiagnosticStatus.OK)
        values = {
            'state': self.state,
            'leg': self.leg,
            'legs_total': n_legs,
            'targets_visited': visited,
            'targets_total': max(n_legs - 1, 0),
            'goal': self._goal_label(self.leg) if self.tour is not None and self.leg < n_legs
            else '',
            'capture_radius_m': float(self.capture_radius),
            'odom_stamp': stamp_ns,
            'path_stamp': self.leg_stamp_ns,
        }
        message = self.reason if self.state == contract.STATE_FAILED else self.state
        self.status_pub.publish(convert.diagnostic_msg(
            STATUS_NAME, level, message, values, convert.time_msg_ns(stamp_ns)))


def main(args: list[str] | None = None) -> int:
    """Run the planner node."""
    return run_node(PlannerNode, 'apf_planner', args)


if __name__ == '__main__':
    raise SystemExit(main())
