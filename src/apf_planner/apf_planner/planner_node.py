"""APF planner node: one leg at a time from the chaser's actual state to the next target.

Inputs: ``/debris/targets`` (tour, dock first and last), ``/debris/obstacles``, ``/chaser/odom``.
Outputs: ``/planner/path`` (latched, one leg) and ``/mission/status`` (latched, one message per
odometry sample, stamped with that odometry's time so the controller can synchronise on it in
lockstep runs). Service ``~/get_mission_status`` (diagnostic_msgs/srv/SelfTest) answers with the
mission status as it stands (the values of the last ``/mission/status``, or WAITING before the
first): a restarted simulator asks it whether a mission is under way, an answer a latched
sample cannot give (it may still be in transit when nothing says so).

The mission logic (legs, captures, planning, status values) is
:class:`~debris_core.supervisor.MissionSupervisor` with an
:class:`~apf_planner.leg_planner.ApfLegPlanner`; this node converts messages, publishes and
logs. NaN/Inf or absurd odometry is rejected (the last good sample is kept).
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from diagnostic_msgs.srv import SelfTest
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from apf_planner.leg_planner import ApfLegPlanner
from apf_planner.params import PlannerParams
from debris_core import topics
from debris_core.topics import relative
from debris_core.geometry import path_length
from debris_core.ros import contract, convert
from debris_core.ros.params import apply_changes, declare_config, reject_unknown_parameters
from debris_core.ros.gates import awaited, missing_subscribers
from debris_core.ros.runner import run_node
from debris_core.ros.trigger import WorkTrigger
from debris_core.supervisor import MissionSupervisor, Observation

NODE_NAME = 'apf_planner'


class PlannerNode(Node):
    """Plans each leg of the tour with the artificial potential field."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.params = declare_config(self, '', PlannerParams)
        reject_unknown_parameters(self)
        apply_changes(self, '', lambda: self.params, self._apply_params)
        p = self.params
        self.dim = p.dim
        self.supervisor = MissionSupervisor(ApfLegPlanner(p.apf), p.capture_radius_m,
                                            p.capture_speed_mps, p.dim, p.start_leg)
        if p.start_leg:
            self.get_logger().warn(f'resuming the mission at leg {p.start_leg}')
        self.frame_id = 'map'
        self.odom: tuple[int, np.ndarray] | None = None   # (stamp ns, state [p, v])
        self.rejected_odom = 0
        self.statuses_sent = 0   # /mission/status messages published (their seq)

        self.path_pub = self.create_publisher(Path, relative(topics.PATH_TOPIC),
                                              contract.LATCHED_QOS)
        self.status_pub = self.create_publisher(
            DiagnosticArray, relative(topics.MISSION_STATUS_TOPIC), contract.STATUS_QOS)
        self.create_subscription(PoseArray, relative(topics.TARGETS_TOPIC), self._on_targets,
                                 contract.LATCHED_QOS)
        self.create_subscription(MarkerArray, relative(topics.OBSTACLES_TOPIC),
                                 self._on_obstacles, contract.LATCHED_QOS)
        self.create_subscription(Odometry, relative(topics.ODOM_TOPIC), self._on_odom,
                                 contract.odom_qos(p.odometry.odom_reliability))
        self.create_service(SelfTest, f'~/{topics.MISSION_STATUS_SERVICE}', self._on_status_query,
                            qos_profile=contract.SERVICE_QOS)
        self.work = WorkTrigger(self, self._step)
        self.status_awaited = awaited(self, topics.MISSION_STATUS_TOPIC, p.await_consumers,
                                      p.await_nodes)

    def _apply_params(self, params: PlannerParams) -> None:
        """A run-time change of the capture rule or the odometry limits: from the next sample."""
        self.params = params
        self.supervisor.capture_radius_m = params.capture_radius_m
        self.supervisor.capture_speed_mps = params.capture_speed_mps

    # -- subscriptions: convert and store ------------------------------------------------
    def _on_targets(self, msg: PoseArray) -> None:
        try:
            tour = convert.points_from_pose_array(msg, self.dim)
            restarted = self.supervisor.set_tour(tour)
        except ValueError as exc:
            self.get_logger().error(f'rejected {topics.TARGETS_TOPIC}: {exc}')
            return
        if restarted:
            self.get_logger().warn('new target tour received: mission restarts at leg 0')
        self.frame_id = msg.header.frame_id or 'map'

    def _on_obstacles(self, msg: MarkerArray) -> None:
        try:
            self.supervisor.set_obstacles(*convert.obstacles_from_markers(msg, self.dim))
        except ValueError as exc:
            self.get_logger().error(f'rejected {topics.OBSTACLES_TOPIC}: {exc}')

    def _on_odom(self, msg: Odometry) -> None:
        try:
            x = self.params.odometry.check(convert.state_from_odom(msg, self.dim), self.dim)
        except ValueError as exc:
            self.rejected_odom += 1
            self.get_logger().warn(f'rejected odometry: {exc}', throttle_duration_sec=1.0)
            return
        self.odom = (convert.time_ns(msg.header.stamp), x)
        self.work.trigger()

    # -- work ------------------------------------------------------------------------------
    def _step(self) -> None:
        if self.odom is None:
            return
        stamp_ns, x = self.odom
        if self.supervisor.state == topics.STATE_WAITING:
            missing = missing_subscribers(self, self.status_pub, self.status_awaited)
            if missing:  # the status consumers (NMPC, recorder) are not there yet
                self.get_logger().info(f'waiting for {", ".join(missing)} before the first '
                                       f'status', throttle_duration_sec=5.0)
                return
        self._report(stamp_ns, self.supervisor.observe(stamp_ns, x))
        self.statuses_sent += 1
        self.status_pub.publish(self._status_msg(stamp_ns))

    def _status_msg(self, stamp_ns: int) -> DiagnosticArray:
        """The mission status answering the sample at ``stamp_ns`` (the last one sent's seq)."""
        status = self.supervisor.status(stamp_ns, self.statuses_sent)
        failed = status.state == topics.STATE_FAILED
        return convert.diagnostic_msg(
            topics.MISSION_STATUS_NAME,
            DiagnosticStatus.ERROR if failed else DiagnosticStatus.OK,
            self.supervisor.reason if failed else status.state, status.to_values(),
            convert.time_msg_ns(stamp_ns))

    def _on_status_query(self, request: SelfTest.Request,
                         response: SelfTest.Response) -> SelfTest.Response:
        """``~/get_mission_status``: the status as of the last odometry sample (module doc)."""
        last = self.supervisor.last_stamp_ns
        msg = self._status_msg(0 if last is None else last)
        response.id = self.get_fully_qualified_name()
        response.passed = bytes([msg.status[0].level != DiagnosticStatus.ERROR])
        response.status = list(msg.status)
        return response

    def _report(self, stamp_ns: int, obs: Observation) -> None:
        """Log what the sample changed and publish a newly planned leg."""
        log = self.get_logger()
        sup = self.supervisor
        if obs.time_reset:
            log.warn(f'odometry time went backwards (to {stamp_ns * 1e-9:.3f} s): '
                     f're-planning the current leg')
        if obs.resumed_at is not None:
            log.warn(f'resuming the mission at leg {obs.resumed_at}: the chaser is at '
                     f'{obs.capture.goal} already (reached before this planner started)')
        if obs.capture is not None:
            c = obs.capture
            log.info(f'{c.goal} reached at t = {stamp_ns * 1e-9:.1f} s (miss {c.miss_m:.3f} m, '
                     f'speed {c.speed_mps:.3f} m/s)')
            if sup.state == topics.STATE_COMPLETE:
                log.info('mission complete: every target visited, at the dock')
        if obs.plan is None:
            return
        if obs.plan.path is None:
            log.error(f'cannot plan {sup.reason}')
            return
        self.path_pub.publish(convert.path_msg(obs.plan.path, convert.time_msg_ns(stamp_ns),
                                               self.frame_id))
        how = ' (local-minimum escape used)' if obs.plan.used_escape else ''
        log.info(f'leg {obs.leg} to {sup.goal}: {len(obs.plan.path)} points, '
                 f'{path_length(obs.plan.path):.2f} m{how}')


def main(args: list[str] | None = None) -> int:
    """Run the planner node."""
    return run_node(PlannerNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
