"""NMPC node: tracks the current leg under thruster saturation and keep-out constraints.

Inputs: ``/planner/path`` (one leg), ``/chaser/odom``, ``/debris/obstacles`` and, in lockstep
runs, ``/mission/status`` (the planner's answer to each odometry sample). Outputs:
``/chaser/accel_cmd`` (one command per control period, stamped with the odometry it answers)
and ``/nmpc/status`` (solve time, latency odometry-in to command-out, solver status, fallback).

The control law (the leg and its check, the reference, the solver, the control period, the
dead-reckoning brake) is :class:`~nmpc_controller.controller.LegController`; this node
converts messages, synchronises with the planner, times and publishes.

The control step runs when odometry arrives (a work trigger of the subscription,
:mod:`debris_core.ros.trigger`: the odometry-to-command latency is the solve time, not a
timer phase), at most once per ``control_period_s`` of odometry time. With
``sync_with_planner`` the step for an odometry sample waits until the planner's status for
that same sample (and the path it names) has arrived, which makes lockstep runs repeatable;
``sync_timeout_s`` (wall) bounds the wait.

Faults it survives (each counted, logged and reported on ``/nmpc/status`` and ``/diagnostics``):

* odometry older than ``odom_timeout_s`` of node time (ROS time: sim time when a clock is
  published, else wall time; in lockstep the clock stops with the odometry, so nothing is
  ever injected there): brake within the bounds on the state dead reckoned from the last
  sample (the prediction model over the elapsed node time), then hold zero thrust; the NMPC
  resumes on the first fresh sample;
* NaN/Inf or absurd odometry (``max_position_m``, ``max_speed_mps``): rejected, last good
  state kept; no command is ever computed from it and no NaN is ever published;
* odometry that arrives late (free running, a flight computer): the state is predicted to
  the node's clock with the last command held, up to ``delay_compensation_max_s``; older or
  future-stamped samples are used as sampled and counted (``/diagnostics``);
* odometry time going backwards (a simulator reset): warm start and progress are dropped;
* a path entering an obstacle: rejected, the previous leg is kept (a path that arrives
  before ``/debris/obstacles`` is held until it can be checked);
* solver failure: the solver's fallback (shifted previous plan, else braking);
* losing the planner: after ``sync_timeout_s`` the NMPC keeps tracking the last leg, whose
  reference ends at rest on its goal;
* a restart of this node: the path, obstacles and mission status are latched topics, so a
  new process picks the mission up from them and the next odometry sample.
"""
from __future__ import annotations

import dataclasses
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from debris_core import topics
from debris_core.topics import relative
from debris_core.ros import contract, convert
from debris_core.ros.params import apply_changes, declare_config, reject_unknown_parameters
from debris_core.ros.gates import awaited, missing_subscribers
from debris_core.ros.runner import run_node
from debris_core.ros.trigger import WorkTrigger
from debris_core.status import MissionStatus, NmpcStatus, NO_PATH
from debris_core.units import NS_PER_S
from nmpc_controller.controller import ControlStep, LegController, PathRejected
from nmpc_controller.params import ControllerParams

NODE_NAME = 'nmpc_controller'
DIAGNOSTICS_PERIOD_S = 1.0  # s, wall
STALE_STATUS = NmpcStatus(solve_ms=0.0, latency_ms=0.0, sync_wait_ms=0.0, iterations=0,
                          solver_status='odom_stale', fallback='odom_stale', max_slack_m=0.0)


class NmpcNode(Node):
    """Runs the NMPC once per control period on the newest odometry."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.params = declare_config(self, '', ControllerParams)
        reject_unknown_parameters(self)
        apply_changes(self, '', lambda: self.params, self._apply_params)
        p = self.params
        self.dim = p.dim
        self.config = p.nmpc
        self.controller = LegController(p.nmpc, p.dim, p.v_cruise_mps, p.a_ref_mps2,
                                        reference=p.reference, trajectory=p.trajectory,
                                        estimator=p.kalman if p.estimator == 'kalman' else None,
                                        delay_compensation_max_s=p.delay_compensation_max_s)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)

        self.odom: tuple[int, np.ndarray, float] | None = None  # stamp ns, state, wall s
        self.odom_received_ns = 0                               # node time of the last sample
        self.path_candidate: tuple[int, np.ndarray] | None = None  # received, not yet checked
        self.obstacles_received = False
        self.status: MissionStatus | None = None                # latest planner status
        self.wait_started: float | None = None
        self.pending = False                                    # odometry not yet handled
        self.counters = {'steps': 0, 'fallbacks': 0, 'overruns': 0, 'rejected_odom': 0,
                         'rejected_paths': 0, 'time_resets': 0, 'stale_periods': 0,
                         'sync_timeouts': 0, 'rejected_status': 0}
        self.commands_sent = 0   # commands published, each followed by its /nmpc/status (seq)

        self.cmd_pub = self.create_publisher(AccelStamped, relative(topics.ACCEL_CMD_TOPIC),
                                             contract.STREAM_QOS)
        self.status_pub = self.create_publisher(
            DiagnosticArray, relative(topics.NMPC_STATUS_TOPIC), contract.STREAM_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS_TOPIC,
                                              contract.STREAM_QOS)
        self.create_subscription(Odometry, relative(topics.ODOM_TOPIC), self._on_odom,
                                 contract.odom_qos(p.odometry.odom_reliability))
        self.create_subscription(Path, relative(topics.PATH_TOPIC), self._on_path,
                                 contract.LATCHED_QOS)
        self.create_subscription(MarkerArray, relative(topics.OBSTACLES_TOPIC), self._on_obstacles,
                                 contract.LATCHED_QOS)
        self.create_subscription(DiagnosticArray, relative(topics.MISSION_STATUS_TOPIC),
                                 self._on_mission_status, contract.LATCHED_QOS)
        self.work = WorkTrigger(self, self._control_step)
        self.cmd_awaited = awaited(self, topics.ACCEL_CMD_TOPIC, p.await_consumers,
                                   p.await_nodes)
        self.status_awaited = awaited(self, topics.NMPC_STATUS_TOPIC, p.await_consumers,
                                      p.await_nodes)
        self.sync_timer = self.create_timer(self.config.dt, self._sync_watchdog,
                                            clock=self.wall)
        self.stale_timer = self.create_timer(self.config.dt, self._stale_watchdog)
        self.diag_timer = self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics,
                                            clock=self.wall)
        self.get_logger().info(
            f'NMPC {self.config.solver}, N = {self.config.horizon}, dt = {self.config.dt} s, '
            f'|a_i| <= {self.config.a_max} m/s^2, K = {self.config.max_obstacles} obstacles')

    def _apply_params(self, params: ControllerParams) -> None:
        """A run-time change of the live parameters: used from the next control step on."""
        self.params = params
        self.controller.set_time_law(params.v_cruise_mps, params.a_ref_mps2, params.trajectory)
        self.controller.set_delay_compensation(params.delay_compensation_max_s)
        self.get_logger().info(f'parameters changed: v_cruise_mps {params.v_cruise_mps}, '
                               f'a_ref_mps2 {params.a_ref_mps2}')

    @property
    def path(self) -> tuple[int, np.ndarray] | None:
        """The leg being tracked: (stamp ns, points (k, dim) m), or None."""
        return self.controller.path

    @property
    def radii(self) -> np.ndarray:
        """Radii of the keep-out spheres in use, m."""
        return self.controller.radii

    @property
    def stale_state(self) -> np.ndarray | None:
        """The dead-reckoned state while the odometry is stale, else None."""
        return self.controller.stale_state

    # -- subscriptions: convert and store ------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        wall = time.perf_counter()
        try:
            x = self.params.odometry.check(convert.state_from_odom(msg, self.dim), self.dim)
        except ValueError as exc:
            self.counters['rejected_odom'] += 1
            self.get_logger().warn(f'rejected odometry: {exc}', throttle_duration_sec=1.0)
            return
        stamp_ns = convert.time_ns(msg.header.stamp)
        if self.odom is not None and stamp_ns < self.odom[0]:
            self.counters['time_resets'] += 1
            self.get_logger().warn(f'odometry time went backwards ({self.odom[0] * 1e-9:.3f} s '
                                   f'-> {stamp_ns * 1e-9:.3f} s): controller state reset')
            self.controller.reset()
        if self.controller.stale_state is not None:
            self.get_logger().info('fresh odometry: NMPC resumes')
            self.controller.end_dead_reckoning()
        self.odom = (stamp_ns, x, wall)
        self.odom_received_ns = self.get_clock().now().nanoseconds
        self.pending = True
        self.wait_started = None
        self.work.trigger()

    def _on_path(self, msg: Path) -> None:
        try:
            points = convert.points_from_path(msg, self.dim)
        except ValueError as exc:
            self.counters['rejected_paths'] += 1
            self.get_logger().error(f'rejected path: {exc}')
            return
        self.path_candidate = (convert.time_ns(msg.header.stamp), points)
        self.work.trigger()  # checked against the obstacles in the work step

    def _on_obstacles(self, msg: MarkerArray) -> None:
        try:
            self.controller.set_obstacles(*convert.obstacles_from_markers(msg, self.dim))
        except ValueError as exc:
            self.get_logger().error(f'rejected obstacles: {exc}')
            return
        self.obstacles_received = True
        self.work.trigger()

    def _on_mission_status(self, msg: DiagnosticArray) -> None:
        values = convert.diagnostic_values(msg, topics.MISSION_STATUS_NAME)
        if values is None:
            return
        try:
            self.status = MissionStatus.from_values(values)
        except ValueError as exc:
            self.counters['rejected_status'] += 1
            self.get_logger().warn(f'rejected {topics.MISSION_STATUS_TOPIC}: {exc}',
                                   throttle_duration_sec=1.0)
            return
        self.work.trigger()

    # -- work ------------------------------------------------------------------------------
    def _adopt_path(self) -> None:
        """Take the received path once it can be checked against the obstacles."""
        if self.path_candidate is None or not self.obstacles_received:
            return  # a path that arrives before the obstacles waits for them
        stamp_ns, points = self.path_candidate
        self.path_candidate = None
        try:
            self.controller.adopt_path(stamp_ns, points)
        except PathRejected as exc:
            self.counters['rejected_paths'] += 1
            self.get_logger().error(f'rejected path: {exc}; keeping the previous leg')
            return
        self.get_logger().info(f'tracking the leg planned at t = {stamp_ns * 1e-9:.3f} s: '
                               f'{len(points)} points, {self.controller.path_length_m:.2f} m')

    def _control_step(self) -> None:
        self._adopt_path()
        if self.odom is None or not self.pending:
            return
        stamp_ns, x, wall_in = self.odom
        if not self.controller.due(stamp_ns):
            self.pending = False
            return  # already answered this control period (faster odometry than control)
        if not self._inputs_ready(stamp_ns):
            return
        sync_wait_ms = (time.perf_counter() - wall_in) * 1e3  # waiting for the planner
        if self.controller.path is None:
            self.pending = False
            held = 'a path waits for /debris/obstacles' if self.path_candidate else 'no path'
            self.get_logger().info(f'odometry at t = {stamp_ns * 1e-9:.3f} s, no leg to track '
                                   f'yet ({held})', throttle_duration_sec=2.0)
            return  # no leg yet: nothing to track, the simulator waits for the first command
        if not self._consumers_ready():
            return  # the consumers (plant, recorder) are not matched yet: nothing gets lost
        self.pending = False
        step = self.controller.step(stamp_ns, x, now_ns=self.get_clock().now().nanoseconds)
        self.cmd_pub.publish(convert.accel_msg(step.u, convert.time_msg_ns(stamp_ns),
                                               self.params.frame_id))
        latency_ms = (time.perf_counter() - wall_in) * 1e3
        self._count(step)
        self.commands_sent += 1
        status = step.status(latency_ms, sync_wait_ms, self.commands_sent)
        level = DiagnosticStatus.WARN if status.fallback else DiagnosticStatus.OK
        self.status_pub.publish(convert.diagnostic_msg(
            topics.NMPC_STATUS_NAME, level, status.fallback or 'ok', status.to_values(),
            convert.time_msg_ns(stamp_ns)))

    def _consumers_ready(self) -> bool:
        """Before the first command: are the command and status consumers there?"""
        if self.controller.last_cmd_stamp_ns is not None:
            return True
        missing = (missing_subscribers(self, self.cmd_pub, self.cmd_awaited)
                   + missing_subscribers(self, self.status_pub, self.status_awaited))
        if not missing:
            return True
        self.get_logger().info(f'waiting for the command consumers: '
                               f'{", ".join(sorted(set(missing)))} on '
                               f'{self.cmd_pub.topic_name} / {self.status_pub.topic_name}',
                               throttle_duration_sec=2.0)
        return False

    def _count(self, step: ControlStep) -> None:
        """Count the step, its overrun and its fallback (logged, throttled)."""
        result = step.result
        self.counters['steps'] += 1
        if result.solve_time_s > self.config.dt:
            self.counters['overruns'] += 1
            self.get_logger().warn(f'overrun: solve took {result.solve_time_s * 1e3:.1f} ms, '
                                   f'control period {self.config.dt * 1e3:.0f} ms '
                                   f'({self.counters["overruns"]} overruns)',
                                   throttle_duration_sec=1.0)
        if result.fallback:
            self.counters['fallbacks'] += 1
            self.get_logger().warn(f'solver {result.status}: fallback {result.fallback} '
                                   f'({self.counters["fallbacks"]} of '
                                   f'{self.counters["steps"]} steps)',
                                   throttle_duration_sec=1.0)

    def _inputs_ready(self, stamp_ns: int) -> bool:
        """In lockstep, wait for the planner's answer to this odometry sample and its path."""
        if not self.params.sync_with_planner:
            return True
        st = self.status
        if st is not None and st.odom_stamp >= stamp_ns:
            if st.state in topics.TERMINAL_STATES:
                return True
            if st.path_stamp == NO_PATH or self.controller.path_stamp_ns == st.path_stamp:
                return True
        now = time.monotonic()
        if self.wait_started is None:
            self.wait_started = now
            return False
        if now - self.wait_started > self.params.sync_timeout_s:
            self.counters['sync_timeouts'] += 1
            self.get_logger().warn(f'no planner status for t = {stamp_ns * 1e-9:.3f} s within '
                                   f'{self.params.sync_timeout_s} s: using the latest path',
                                   throttle_duration_sec=2.0)
            return True
        return False

    def _sync_watchdog(self) -> None:
        """Wall clock: while waiting for the planner, re-evaluate the sync time-out."""
        if self.pending:
            self.work.trigger()

    def _stale_watchdog(self) -> None:
        """Node clock: brake on dead reckoning when odometry stopped coming."""
        if self.odom is None or self.pending:
            return
        now_ns = self.get_clock().now().nanoseconds
        if now_ns - self.odom_received_ns < self.params.odom_timeout_s * NS_PER_S:
            return
        if not self._consumers_ready():
            return  # the same start gate as the control step: no brake command gets lost
        if self.controller.stale_state is None:
            self.get_logger().error(f'odometry stale for more than {self.params.odom_timeout_s} '
                                    f's: braking on dead reckoning')
            self.controller.begin_dead_reckoning(self.odom[1], self.odom_received_ns)
        self.counters['stale_periods'] += 1
        u = self.controller.dead_reckoning_command(now_ns)
        stamp = self.get_clock().now().to_msg()
        self.cmd_pub.publish(convert.accel_msg(u, stamp, self.params.frame_id))
        self.commands_sent += 1
        self.status_pub.publish(convert.diagnostic_msg(
            topics.NMPC_STATUS_NAME, DiagnosticStatus.ERROR, 'odometry stale',
            dataclasses.replace(STALE_STATUS, seq=self.commands_sent).to_values(), stamp))

    def _publish_diagnostics(self) -> None:
        stale = self.controller.stale_state is not None
        level = DiagnosticStatus.ERROR if stale else (
            DiagnosticStatus.WARN if self.counters['fallbacks'] or self.counters['overruns']
            else DiagnosticStatus.OK)
        message = 'odometry stale: braking' if stale else (
            'waiting for a path' if self.controller.path is None else 'tracking')
        self.diag_pub.publish(convert.diagnostic_msg(
            topics.NMPC_DIAGNOSTIC_NAME, level, message,
            {**self.counters, **self.controller.counters},
            self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> int:
    """Run the NMPC node."""
    return run_node(NmpcNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
