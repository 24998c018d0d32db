"""NMPC node: tracks the current leg under thruster saturation and keep-out constraints.

Inputs: ``/planner/path`` (one leg), ``/chaser/odom``, ``/debris/obstacles`` and, in lockstep
runs, ``/mission/status`` (the planner's answer to each odometry sample). Outputs:
``/chaser/accel_cmd`` (one command per control period, stamped with the odometry it answers)
and ``/nmpc/status`` (solve time, latency odometry-in to command-out, solver status, fallback).

The control step runs when odometry arrives (a guard condition triggered by the subscription,
so the odometry-to-command latency is the solve time, not a timer phase), at most once per
``control_period_s`` of odometry time. With ``sync_with_planner`` the step for an odometry
sample waits until the planner's status for that same sample (and the path it names) has
arrived, which makes lockstep runs repeatable; ``sync_timeout_s`` (wall) bounds the wait.

Faults it survives (each counted, logged and reported on ``/nmpc/status`` and ``/diagnostics``):

* odometry older than ``odom_timeout_s`` of node time (ROS time: sim time when a clock is
  published, else wall time; in lockstep the clock stops with the odometry, so nothing is
  ever injected there): brake within the bounds on the state dead reckoned from the last
  sample (the prediction model over the elapsed node time), then hold zero thrust; the NMPC
  resumes on the first fresh sample;
* NaN/Inf or absurd odometry (``max_position_m``, ``max_speed_mps``): rejected, last good
  state kept; no command is ever computed from it and no NaN is ever published;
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

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from debris_core.checks import is_positive_real
from debris_core.geometry import path_clearance, path_length
from debris_core.ros import contract, convert
from debris_core.ros.params import declare_config, reject_unknown_parameters
from debris_core.ros.runner import run_node
from rclpy.clock import Clock, ClockType
from nmpc_controller.nmpc import NmpcConfig, NmpcSolver
from nmpc_controller.reference import PathReference

STATUS_NAME = 'nmpc'
DIAGNOSTIC_NAME = 'nmpc_controller: control'
DIAGNOSTICS_PERIOD_S = 1.0  # s, wall
STOPPED_SPEED_MPS = 1e-3    # m/s, dead-reckoned speed below which braking ends
TERMINAL_STATES = (contract.STATE_COMPLETE, contract.STATE_FAILED)


class NmpcNode(Node):
    """Runs the NMPC once per control period on the newest odometry."""

    def __init__(self, **kwargs) -> None:
        super().__init__('nmpc_controller', **kwargs)
        self.dim = self.declare_parameter('dim', 2).value
        self.frame_id = self.declare_parameter('frame_id', 'map').value
        self.v_cruise = self.declare_parameter('v_cruise_mps', 0.4).value
        self.a_ref = self.declare_parameter('a_ref_mps2', 0.08).value
        self.sync_with_planner = self.declare_parameter('sync_with_planner', True).value
        self.sync_timeout = self.declare_parameter('sync_timeout_s', 1.0).value
        self.odom_reliability = self.declare_parameter('odom_reliability', 'reliable').value
        self.odom_timeout = self.declare_parameter('odom_timeout_s', 0.5).value
        self.min_cmd_subscribers = self.declare_parameter('min_cmd_subscribers', 0).value
        self.min_status_subscribers = self.declare_parameter('min_status_subscribers', 0).value
        self.max_position = self.declare_parameter('max_position_m', 1.0e5).value
        self.max_speed = self.declare_parameter('max_speed_mps', 100.0).value
        self.config = declare_config(self, 'nmpc', NmpcConfig)
        reject_unknown_parameters(self)
        self._validate()
        self.solver = NmpcSolver(self.config, self.dim)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)

        self.odom: tuple[int, np.ndarray, float] | None = None  # stamp ns, state, wall s
        self.odom_received_ns = 0                               # node time of the last sample
        self.stale_since_ns = 0                                 # node time dead reckoned to
        self.path: tuple[int, np.ndarray] | None = None         # stamp ns, points (m, map)
        self.path_candidate: tuple[int, np.ndarray] | None = None  # received, not yet checked
        self.obstacles_received = False
        self.status: dict[str, str] | None = None               # latest planner status
        self.centers = np.zeros((0, self.dim))                  # m, map frame
        self.radii = np.zeros(0)                                # m
        self.reference: PathReference | None = None
        self.reference_stamp = -1
        self.last_cmd_stamp = None
        self.u_prev = np.zeros(self.dim)                        # m/s^2
        self.wait_started: float | None = None
        self.pending = False                                    # odometry not yet handled
        self.stale_state: np.ndarray | None = None              # dead-reckoned while stale
        self.counters = {'steps': 0, 'fallbacks': 0, 'overruns': 0, 'rejected_odom': 0,
                         'rejected_paths': 0, 'time_resets': 0, 'stale_periods': 0,
                         'sync_timeouts': 0}

        self.cmd_pub = self.create_publisher(AccelStamped, contract.ACCEL_CMD_TOPIC,
                                             contract.STREAM_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, contract.NMPC_STATUS_TOPIC,
                                                contract.STREAM_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                              contract.STREAM_QOS)
        odom_qos = (contract.STREAM_QOS if self.odom_reliability == 'reliable'
                    else contract.SENSOR_QOS)
        self.create_subscription(Odometry, contract.ODOM_TOPIC, self._on_odom, odom_qos)
        self.create_subscription(Path, contract.PATH_TOPIC, self._on_path, contract.LATCHED_QOS)
        self.create_subscription(MarkerArray, contract.OBSTACLES_TOPIC, self._on_obstacles,
                                 contract.LATCHED_QOS)
        self.create_subscription(DiagnosticArray, contract.MISSION_STATUS_TOPIC,
                                 self._on_mission_status, contract.LATCHED_QOS)
        self.work_gc = self.create_guard_condition(self._control_step)
        self.sync_timer = self.create_timer(self.config.dt, self._sync_watchdog,
                                            clock=self.wall)
        self.stale_timer = self.create_timer(self.config.dt, self._stale_watchdog)
        self.diag_timer = self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics,
                                            clock=self.wall)
        self.get_logger().info(
            f'NMPC {self.config.solver}, N = {self.config.horizon}, dt = {self.config.dt} s, '
            f'|a_i| <= {self.config.a_max} m/s^2, K = {self.config.max_obstacles} obstacles')

    def _validate(self) -> None:
        if self.dim not in (2, 3):
            raise ValueError(f'parameter dim: must be 2 or 3, got {self.dim}')
        for name, value in (('v_cruise_mps', self.v_cruise), ('a_ref_mps2', self.a_ref),
                            ('sync_timeout_s', self.sync_timeout),
                            ('odom_timeout_s', self.odom_timeout),
                            ('max_position_m', self.max_position),
                            ('max_speed_mps', self.max_speed)):
            if not is_positive_real(value):
                raise ValueError(f'parameter {name}: must be a finite number > 0, got {value!r}')
        if self.odom_timeout <= self.config.dt:
            raise ValueError(f'parameter odom_timeout_s: must exceed the control period '
                             f'nmpc.dt = {self.config.dt} s (odometry arrives once per period), '
                             f'got {self.odom_timeout}')
        if self.min_cmd_subscribers < 0 or self.min_status_subscribers < 0:
            raise ValueError('parameters min_cmd_subscribers, min_status_subscribers: '
                             'must be >= 0')
        if self.odom_reliability not in ('reliable', 'best_effort'):
            raise ValueError("parameter odom_reliability: must be 'reliable' or 'best_effort'")

    # -- subscriptions: convert and store ------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        wall = time.perf_counter()
        try:
            x = convert.check_state_limits(convert.state_from_odom(msg, self.dim), self.dim,
                                           self.max_position, self.max_speed)
        except ValueError as exc:
            self.counters['rejected_odom'] += 1
            self.get_logger().warn(f'rejected odometry: {exc}', throttle_duration_sec=1.0)
            return
        stamp_ns = convert.time_ns(msg.header.stamp)
        if self.odom is not None and stamp_ns < self.odom[0]:
            self.counters['time_resets'] += 1
            self.get_logger().warn(f'odometry time went backwards ({self.odom[0] * 1e-9:.3f} s '
                                   f'-> {stamp_ns * 1e-9:.3f} s): controller state reset')
            self.solver.reset()
            self.last_cmd_stamp = None
            self.u_prev = np.zeros(self.dim)
            self.reference_stamp = -1
        if self.stale_state is not None:
            self.get_logger().info('fresh odometry: NMPC resumes')
            self.stale_state = None
        self.odom = (stamp_ns, x, wall)
        self.odom_received_ns = self.get_clock().now().nanoseconds
        self.pending = True
        self.wait_started = None
        self.work_gc.trigger()

    def _on_path(self, msg: Path) -> None:
        try:
            points = convert.points_from_path(msg, self.dim)
            if len(points) == 0:
                raise ValueError('no poses')
        except ValueError as exc:
            self.counters['rejected_paths'] += 1
            self.get_logger().error(f'rejected path: {exc}')
            return
        self.path_candidate = (convert.time_ns(msg.header.stamp), points)
        self.work_gc.trigger()  # checked against the obstacles in the work step

    def _on_obstacles(self, msg: MarkerArray) -> None:
        try:
            self.centers, self.radii = convert.obstacles_from_markers(msg, self.dim)
        except ValueError as exc:
            self.get_logger().error(f'rejected obstacles: {exc}')
            return
        self.obstacles_received = True
        self.work_gc.trigger()

    def _adopt_path(self) -> None:
        """Take the received path once it can be checked against the obstacles."""
        if self.path_candidate is None or not self.obstacles_received:
            return  # a path that arrives before the obstacles waits for them
        stamp_ns, points = self.path_candidate
        self.path_candidate = None
        clearance = path_clearance(points, self.centers, self.radii)
        if clearance < 0.0:
            self.counters['rejected_paths'] += 1
            self.get_logger().error(f'rejected path: it enters an obstacle (clearance '
                                    f'{clearance:.3f} m); keeping the previous leg')
            return
        self.path = (stamp_ns, points)
        length = path_length(points)
        self.get_logger().info(f'tracking the leg planned at t = {stamp_ns * 1e-9:.3f} s: '
                               f'{len(points)} points, {length:.2f} m')

    def _on_mission_status(self, msg: DiagnosticArray) -> None:
        values = convert.diagnostic_values(msg, 'mission')
        if values is not None:
            self.status = values
            self.work_gc.trigger()

    # -- work ------------------------------------------------------------------------------
    def _control_step(self) -> None:
        self._adopt_path()
        if self.odom is None or not self.pending:
            return
        stamp_ns, x, wall_in = self.odom
        if self.last_cmd_stamp is not None:
            due_ns = self.last_cmd_stamp + int(0.999 * self.config.dt * 1e9)
            if stamp_ns < due_ns:
                self.pending = False
                return  # already answered this control period (faster odometry than control)
        if not self._inputs_ready(stamp_ns):
            return
        sync_wait_ms = (time.perf_counter() - wall_in) * 1e3  # waiting for the planner
        if self.path is None:
            self.pending = False
            held = 'a path waits for /debris/obstacles' if self.path_candidate else 'no path'
            self.get_logger().info(f'odometry at t = {stamp_ns * 1e-9:.3f} s, no leg to track '
                                   f'yet ({held})', throttle_duration_sec=2.0)
            return  # no leg yet: nothing to track, the simulator waits for the first command
        if self.last_cmd_stamp is None and (
                self.cmd_pub.get_subscription_count() < self.min_cmd_subscribers
                or self.status_pub.get_subscription_count() < self.min_status_subscribers):
            self.get_logger().info(
                f'waiting for the command consumers: {self.cmd_pub.get_subscription_count()} '
                f'of {self.min_cmd_subscribers} matched on {self.cmd_pub.topic_name}, '
                f'{self.status_pub.get_subscription_count()} of '
                f'{self.min_status_subscribers} on {self.status_pub.topic_name}',
                throttle_duration_sec=2.0)
            return  # the consumers (plant, recorder) are not matched yet: nothing gets lost
        self.pending = False
        if self.path[0] != self.reference_stamp:
            self.reference = PathReference(self.path[1], self.v_cruise, self.a_ref)
            self.reference_stamp = self.path[0]
        ref_pos, ref_vel = self.reference.horizon(x[:self.dim], self.config.horizon,
                                                  self.config.dt, velocity=x[self.dim:])
        result = self.solver.solve(x, self.u_prev, ref_pos, ref_vel, self.centers, self.radii)
        self.u_prev = result.u
        self.cmd_pub.publish(convert.accel_msg(result.u, convert.time_msg_ns(stamp_ns),
                                               self.frame_id))
        latency_ms = (time.perf_counter() - wall_in) * 1e3
        self.last_cmd_stamp = stamp_ns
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
        level = DiagnosticStatus.WARN if result.fallback else DiagnosticStatus.OK
        values = {
            'solve_ms': result.solve_time_s * 1e3,
            'latency_ms': latency_ms,
            'sync_wait_ms': sync_wait_ms,
            'iterations': result.iterations,
            'solver_status': result.status,
            'fallback': result.fallback,
            'max_slack_m': float(result.max_slack_m),
        }
        self.status_pub.publish(convert.diagnostic_msg(
            STATUS_NAME, level, result.fallback or 'ok', values,
            convert.time_msg_ns(stamp_ns)))

    def _inputs_ready(self, stamp_ns: int) -> bool:
        """In lockstep, wait for the planner's answer to this odometry sample and its path."""
        if not self.sync_with_planner:
            return True
        st = self.status
        if st is not None and int(st.get('odom_stamp', -1)) >= stamp_ns:
            if st.get('state') in TERMINAL_STATES:
                return True
            path_stamp = int(st.get('path_stamp', -1))
            if path_stamp < 0 or (self.path is not None and self.path[0] == path_stamp):
                return True
        now = time.monotonic()
        if self.wait_started is None:
            self.wait_started = now
            return False
        if now - self.wait_started > self.sync_timeout:
            self.counters['sync_timeouts'] += 1
            self.get_logger().warn(f'no planner status for t = {stamp_ns * 1e-9:.3f} s within '
                                   f'{self.sync_timeout} s: using the latest path',
                                   throttle_duration_sec=2.0)
            return True
        return False

    def _sync_watchdog(self) -> None:
        """Wall clock: while waiting for the planner, re-evaluate the sync time-out."""
        if self.pending:
            self.work_gc.trigger()

    def _stale_watchdog(self) -> None:
        """Node clock: brake on dead reckoning when odometry stopped coming."""
        if self.odom is None or self.pending:
            return
        now_ns = self.get_clock().now().nanoseconds
        if now_ns - self.odom_received_ns < self.odom_timeout * 1e9:
            return
        if self.stale_state is None:
            self.get_logger().error(f'odometry stale for more than {self.odom_timeout} s: '
                                    f'braking on dead reckoning')
            self.stale_state = self.odom[1].copy()
            self.stale_since_ns = self.odom_received_ns
        self.counters['stale_periods'] += 1
        # dead reckon over the node time elapsed since the last propagation, last command held
        elapsed = (now_ns - self.stale_since_ns) * 1e-9
        if elapsed > 0.0:
            a_d, b_d = self.solver.model.discretize(elapsed)  # prediction model (CW in orbit)
            self.stale_state = a_d @ self.stale_state + b_d @ self.u_prev
            self.stale_since_ns = now_ns
        v = self.stale_state[self.dim:]
        if np.linalg.norm(v) > STOPPED_SPEED_MPS:
            u = self.solver.brake_command(v)
        else:
            u = np.zeros(self.dim)
        self.u_prev = u
        stamp = self.get_clock().now().to_msg()
        self.cmd_pub.publish(convert.accel_msg(u, stamp, self.frame_id))
        values = {'solve_ms': 0.0, 'latency_ms': 0.0, 'sync_wait_ms': 0.0, 'iterations': 0,
                  'solver_status': 'odom_stale', 'fallback': 'odom_stale', 'max_slack_m': 0.0}
        self.status_pub.publish(convert.diagnostic_msg(STATUS_NAME, DiagnosticStatus.ERROR,
                                                       'odometry stale', values, stamp))

    def _publish_diagnostics(self) -> None:
        stale = self.stale_state is not None
        level = DiagnosticStatus.ERROR if stale else (
            DiagnosticStatus.WARN if self.counters['fallbacks'] or self.counters['overruns']
            else DiagnosticStatus.OK)
        message = 'odometry stale: braking' if stale else (
            'waiting for a path' if self.path is None else 'tracking')
        self.diag_pub.publish(convert.diagnostic_msg(
            DIAGNOSTIC_NAME, level, message, dict(self.counters),
            self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> int:
    """Run the NMPC node."""
    return run_node(NmpcNode, 'nmpc_controller', args)


if __name__ == '__main__':
    raise SystemExit(main())
