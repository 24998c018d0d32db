"""Simulator node: acceleration commands in, odometry, TF and /clock out.

With every odometry sample the node broadcasts the transform ``frame_id -> child_frame_id``
(``map -> chaser``) on /tf, stamped with the odometry stamp and carrying the odometry
position (tf2_ros's broadcaster QoS; once per stamp: the re-sent initial sample is not
repeated). The static frames of the world (dock, targets) are the queue node's.

Modes:

* ``lockstep`` (default): simulated time advances by one step ``dt`` only when the command
  answering the current odometry (its ``header.stamp`` equals the odometry stamp) has arrived,
  or when ``lockstep_timeout_s`` of wall time passed without it. Runs go as fast as the graph
  computes and are repeatable. The clock does not start before the odometry's consumers
  (planner and NMPC, by name: ``await_consumers``) and the ``await_nodes`` (e.g. the recorder:
  nothing is lost) subscribe to it and the first command has arrived; until then the
  initial odometry is re-sent every ``start_resend_period_s`` (wall).
* ``realtime``: one step per ``dt`` of wall time with the latest command.

A command older than ``command_timeout_s`` of simulated time is not applied (thrusters off);
a command in another frame than ``frame_id``, with NaN/Inf, or stamped ahead of the simulated
time (it cannot answer an odometry sample that was not published) is rejected and counted.

The simulator owns the vehicle state: restarted in the middle of a mission (its process was
killed and a supervisor started it again) it would put the chaser back at
``initial_position``. Before its first odometry it therefore asks the planner (the node that
owns ``/mission/status``, :data:`~debris_core.topics.PRODUCERS`) for the mission status on its
``get_mission_status`` service: a mission under way (any state but WAITING) makes it refuse to
start: one line on stderr, exit status 3 (:class:`~debris_core.ros.runner.NodeExit`), which
the launcher does not restart. A question and its answer, not a latched sample: nothing tells
a subscriber that a latched sample is still in transit (a loaded machine delayed one past any
settling time). It waits for the planner's service as long as the planner node is in the
graph (a planner that dies meanwhile is asked again once it is back); no planner node in the
graph (after the ``await_consumers``, the planner by default) means no mission under way.
"""
from __future__ import annotations

import time

from diagnostic_msgs.srv import SelfTest
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from tf2_msgs.msg import TFMessage

from chaser_sim.params import SimParams
from chaser_sim.plant import make_plant
from debris_core import topics
from debris_core.topics import relative
from debris_core.ros import contract, convert
from debris_core.ros.params import apply_changes, declare_config, reject_unknown_parameters
from debris_core.ros.gates import awaited, missing_subscribers
from debris_core.ros.runner import NodeExit, run_node
from debris_core.ros.trigger import WorkTrigger
from debris_core.status import MissionStatus
from debris_core.units import NS_PER_S

NODE_NAME = 'chaser_sim'
# s, wall: how often the lockstep watchdog looks at the time-outs (their resolution). Every
# wake costs the executor's walk over the node's entities (1.3 ms of CPU measured on a loaded
# 2-core machine): at 5 ms a quarter of a core went to polling beside the flight.
POLL_PERIOD_S = 0.05


class SimNode(Node):
    """Steps the plant (chaser_sim.plant) and publishes odometry and /clock."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.params = declare_config(self, '', SimParams)
        reject_unknown_parameters(self)
        apply_changes(self, '', lambda: self.params, self._apply_params)
        p = self.params
        self.dim = p.dim
        x0 = np.concatenate([np.asarray(p.initial_position, dtype=float),
                             np.asarray(p.initial_velocity, dtype=float)])
        self.sim = make_plant(p, p.dim, x0)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)

        self.cmd: np.ndarray | None = None   # m/s^2, map frame, latest valid command
        self.cmd_stamp_ns = -1               # odometry stamp the latest command answers
        self.started = False
        self.timeouts = 0
        self.rejected = 0
        self.last_publish_wall = 0.0
        self.tf_stamp_ns = -1                # stamp of the latest broadcast transform

        self.odom_pub = self.create_publisher(Odometry, relative(topics.ODOM_TOPIC),
                                              contract.STREAM_QOS)
        self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK_TOPIC, contract.CLOCK_QOS)
        self.tf_pub = self.create_publisher(TFMessage, relative(topics.TF_TOPIC), contract.TF_QOS)
        self.cmd_sub = self.create_subscription(AccelStamped, relative(topics.ACCEL_CMD_TOPIC),
                                                self._on_command, contract.STREAM_QOS)
        self.planner = topics.PRODUCERS[topics.MISSION_STATUS_TOPIC]
        self.status_client = self.create_client(
            SelfTest, f'{self.planner}/{topics.MISSION_STATUS_SERVICE}',
            qos_profile=contract.SERVICE_QOS)
        self.status_query = None        # the pending get_mission_status request (a Future)
        self.published = False          # the first odometry went out (the state is ours)
        self.step_work = WorkTrigger(self, self._on_step_ready)
        self.odom_awaited = awaited(self, topics.ODOM_TOPIC, p.await_consumers, p.await_nodes)

        if p.mode == 'lockstep':
            self.timer = self.create_timer(POLL_PERIOD_S, self._lockstep_watchdog,
                                           clock=self.wall)
        else:
            self.timer = self.create_timer(p.dt, self._realtime_tick, clock=self.wall)
        self.get_logger().info(
            f'{p.mode} simulation of {p.model} ({p.dim}D), dt {p.dt} s, '
            f'|a_i| <= {p.a_max} m/s^2, start at {list(p.initial_position)}')

    def _apply_params(self, params: SimParams) -> None:
        """A run-time change of the time-outs: used from the next timer tick on."""
        self.params = params

    # -- the restart check (module doc) -----------------------------------------------------
    def _may_start(self) -> bool:
        """True once the planner said no mission is under way, or no planner is in the graph."""
        present = (self.planner, self.get_namespace()) in self.get_node_names_and_namespaces()
        query = self.status_query
        if query is None:
            if not present:
                return True
            if self.status_client.service_is_ready():
                self.status_query = self.status_client.call_async(SelfTest.Request())
            else:
                self.get_logger().info(f'waiting for {self.status_client.srv_name} before the '
                                       f'first odometry', throttle_duration_sec=5.0)
            return False
        if not query.done():
            if not (present and self.status_client.service_is_ready()):
                self.status_client.remove_pending_request(query)
                self.status_query = None  # the planner died before answering: ask the next
            return False
        status = self._answered_status(query.result())
        if status.state == topics.STATE_WAITING:
            return True
        raise NodeExit(
            f'refused to start: a mission is under way ({self.planner} reports {status.state}, '
            f'leg {status.leg} of {status.legs_total}, t = {status.odom_stamp / NS_PER_S:.1f} '
            f's): the simulator owns the vehicle state and would put the chaser back at '
            f'initial_position {list(self.params.initial_position)}; start a new mission')

    def _answered_status(self, answer: SelfTest.Response | None) -> MissionStatus:
        """The planner's answer as a MissionStatus; NodeExit if it holds none (unknown)."""
        values = None if answer is None else convert.diagnostic_values(
            answer, topics.MISSION_STATUS_NAME)
        try:
            if values is None:
                raise ValueError(f'no {topics.MISSION_STATUS_NAME!r} status')
            return MissionStatus.from_values(values)
        except ValueError as exc:
            raise NodeExit(f'refused to start: {self.status_client.srv_name} answered '
                           f'without a valid mission status ({exc}), so whether a mission is '
                           f'under way is unknown') from None

    def _on_command(self, msg: AccelStamped) -> None:
        try:
            u = convert.accel_from_msg(msg, self.dim)
            if msg.header.frame_id != self.params.frame_id:
                raise ValueError(f'frame {msg.header.frame_id!r}, expected '
                                 f'{self.params.frame_id!r}')
            if convert.time_ns(msg.header.stamp) > self.sim.t_ns:
                raise ValueError(f'stamped {convert.time_ns(msg.header.stamp) / NS_PER_S:.3f} '
                                 f's, ahead of the simulated time {self.sim.t:.3f} s')
        except ValueError as exc:
            self.rejected += 1
            self.get_logger().warn(f'rejected command: {exc}', throttle_duration_sec=1.0)
            return
        self.cmd = u
        self.cmd_stamp_ns = convert.time_ns(msg.header.stamp)
        if self.params.mode == 'lockstep' and self.cmd_stamp_ns == self.sim.t_ns:
            self.step_work.trigger()

    # -- work ------------------------------------------------------------------------------
    def _on_step_ready(self) -> None:
        if self.cmd_stamp_ns != self.sim.t_ns:
            return  # already advanced (time-out) or a stale trigger
        if not self.started:
            self.started = True
            self.get_logger().info('first command received: simulated clock started')
        self._advance(self.cmd)

    def _lockstep_watchdog(self) -> None:
        now = time.monotonic()
        if not self.started:
            missing = missing_subscribers(self, self.odom_pub, self.odom_awaited)
            if missing or not (self.published or self._may_start()):
                if missing:
                    self.get_logger().info(f'waiting for {", ".join(sorted(set(missing)))} before '
                                           f'the first odometry',
                                           throttle_duration_sec=5.0)
                return
            if now - self.last_publish_wall >= self.params.start_resend_period_s:
                self._publish()
            return
        if now - self.last_publish_wall >= self.params.lockstep_timeout_s:
            self.timeouts += 1
            self.get_logger().warn(
                f'no command for t = {self.sim.t:.3f} s within {self.params.lockstep_timeout_s} s '
                f'(wall): stepping with the held command ({self.timeouts} time-outs)',
                throttle_duration_sec=2.0)
            self._advance(self._held_command())

    def _realtime_tick(self) -> None:
        if self.published or self._may_start():
            self._advance(self._held_command())

    def _held_command(self) -> np.ndarray:
        age_s = (self.sim.t_ns - self.cmd_stamp_ns) / NS_PER_S
        if self.cmd is None or age_s > self.params.command_timeout_s:
            return np.zeros(self.dim)
        return self.cmd

    def _advance(self, u: np.ndarray) -> None:
        max_sim_time_s = self.params.max_sim_time_s
        if max_sim_time_s > 0.0 and self.sim.t >= max_sim_time_s:
            if self.timer is not None:
                self.get_logger().warn(f'max_sim_time_s {max_sim_time_s} reached: '
                                       f'simulation stopped')
                self.timer.cancel()
                self.timer = None
            return
        self.sim.step(u)
        self._publish()

    def _publish(self) -> None:
        stamp = convert.time_msg(self.sim.t)
        self.clock_pub.publish(ClockMsg(clock=stamp))
        p = self.params
        self.odom_pub.publish(convert.odom_msg(self.sim.x, self.dim, stamp, p.frame_id,
                                               p.child_frame_id))
        if self.sim.t_ns != self.tf_stamp_ns:
            self.tf_stamp_ns = self.sim.t_ns
            self.tf_pub.publish(TFMessage(transforms=[convert.transform_msg(
                self.sim.x[:self.dim], stamp, p.frame_id, p.child_frame_id)]))
        self.last_publish_wall = time.monotonic()
        self.published = True


def main(args: list[str] | None = None) -> int:
    """Run the simulator node."""
    return run_node(SimNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
