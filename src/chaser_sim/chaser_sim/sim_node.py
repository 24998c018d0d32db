"""Simulator node: acceleration commands in, odometry and /clock out.

Modes:

* ``lockstep`` (default): simulated time advances by one step ``dt`` only when the command
  answering the current odometry (its ``header.stamp`` equals the odometry stamp) has arrived,
  or when ``lockstep_timeout_s`` of wall time passed without it. Runs go as fast as the graph
  computes and are repeatable. The clock does not start before ``min_odom_subscribers``
  subscribers are matched on the odometry topic (``min_clock_subscribers`` on /clock: the
  recorder among them, so nothing is lost) and the first command has arrived; until
  then the initial odometry is re-sent every ``start_resend_period_s`` (wall).
* ``realtime``: one step per ``dt`` of wall time with the latest command.

A command older than ``command_timeout_s`` of simulated time is not applied (thrusters off).
"""
from __future__ import annotations

import time

from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from chaser_sim.simulator import ChaserSimulator, NS_PER_S
from debris_core.dynamics import make_model
from debris_core.ros import contract, convert
from debris_core.ros.params import reject_unknown_parameters
from debris_core.ros.runner import run_node

MODES = ('lockstep', 'realtime')
POLL_PERIOD_S = 0.005  # s, wall: how often the lockstep watchdog looks at the time-out


class SimNode(Node):
    """Integrates the shared dynamics exactly and publishes odometry and /clock."""

    def __init__(self, **kwargs) -> None:
        super().__init__('chaser_sim', **kwargs)
        self.dim = self.declare_parameter('dim', 2).value
        self.model_name = self.declare_parameter('model', 'double_integrator').value
        # rad/s, mean motion of the reference orbit (clohessy_wiltshire; 0 = not used)
        self.mean_motion = self.declare_parameter('mean_motion_radps', 0.0).value
        self.dt = self.declare_parameter('dt', 0.1).value
        self.a_max = self.declare_parameter('a_max', 0.2).value
        self.mode = self.declare_parameter('mode', 'lockstep').value
        self.initial_position = self.declare_parameter('initial_position', [0.0, 0.0]).value
        self.initial_velocity = self.declare_parameter('initial_velocity', [0.0, 0.0]).value
        self.lockstep_timeout = self.declare_parameter('lockstep_timeout_s', 2.0).value
        self.command_timeout = self.declare_parameter('command_timeout_s', 0.5).value
        self.min_subscribers = self.declare_parameter('min_odom_subscribers', 1).value
        self.min_clock_subscribers = self.declare_parameter('min_clock_subscribers', 0).value
        self.resend_period = self.declare_parameter('start_resend_period_s', 0.5).value
        self.max_sim_time = self.declare_parameter('max_sim_time_s', 0.0).value
        self.frame_id = self.declare_parameter('frame_id', 'map').value
        self.child_frame_id = self.declare_parameter('child_frame_id', 'chaser').value
        reject_unknown_parameters(self)
        self._validate()
        x0 = np.concatenate([np.asarray(self.initial_position, dtype=float),
                             np.asarray(self.initial_velocity, dtype=float)])
        try:
            model = make_model(self.model_name, self.dim, self.mean_motion)
        except ValueError as exc:
            raise ValueError(f'parameters model, mean_motion_radps: {exc}') from None
        self.sim = ChaserSimulator(model, self.dt, self.a_max, x0)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)

        self.cmd: np.ndarray | None = None   # m/s^2, map frame, latest valid command
        self.cmd_stamp_ns = -1               # odometry stamp the latest command answers
        self.started = False
        self.timeouts = 0
        self.rejected = 0
        self.last_publish_wall = 0.0

        self.odom_pub = self.create_publisher(Odometry, contract.ODOM_TOPIC, contract.STREAM_QOS)
        self.clock_pub = self.create_publisher(ClockMsg, contract.CLOCK_TOPIC, contract.CLOCK_QOS)
        self.cmd_sub = self.create_subscription(AccelStamped, contract.ACCEL_CMD_TOPIC,
                                                self._on_command, contract.STREAM_QOS)
        self.step_gc = self.create_guard_condition(self._on_step_ready)

        if self.mode == 'lockstep':
            self.timer = self.create_timer(POLL_PERIOD_S, self._lockstep_watchdog,
                                           clock=self.wall)
        else:
            self.timer = self.create_timer(self.dt, self._realtime_tick, clock=self.wall)
        self.get_logger().info(
            f'{self.mode} simulation of {self.model_name} ({self.dim}D), dt {self.dt} s, '
            f'|a_i| <= {self.a_max} m/s^2, start at {list(self.initial_position)}')

    def _validate(self) -> None:
        if self.dim not in (2, 3):
            raise ValueError(f'parameter dim: must be 2 or 3, got {self.dim}')
        if self.mode not in MODES:
            raise ValueError(f'parameter mode: must be one of {list(MODES)}, got {self.mode!r}')
        for name in ('dt', 'a_max', 'lockstep_timeout', 'command_timeout', 'resend_period'):
            value = getattr(self, name)
            if not (isinstance(value, float) and np.isfinite(value) and value > 0.0):
                raise ValueError(f'parameter {name}: must be a finite number > 0, got {value!r}')
        for name in ('initial_position', 'initial_velocity'):
            value = list(getattr(self, name))
            if len(value) != self.dim or not np.all(np.isfinite(value)):
                raise ValueError(f'parameter {name}: must be {self.dim} finite numbers, '
                                 f'got {value}')
        if self.min_subscribers < 0 or self.min_clock_subscribers < 0:
            raise ValueError('parameters min_odom_subscribers, min_clock_subscribers: '
                             'must be >= 0')
        if not self.max_sim_time >= 0.0:
            raise ValueError('parameter max_sim_time_s: must be >= 0 (0 = no limit)')

    # -- subscription: convert and store -------------------------------------------------
    def _on_command(self, msg: AccelStamped) -> None:
        try:
            u = convert.accel_from_msg(msg, self.dim)
        except ValueError as exc:
            self.rejected += 1
            self.get_logger().warn(f'rejected command: {exc}', throttle_duration_sec=1.0)
            return
        self.cmd = u
        self.cmd_stamp_ns = convert.time_ns(msg.header.stamp)
        if self.mode == 'lockstep' and self.cmd_stamp_ns == self.sim.t_ns:
            self.step_gc.trigger()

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
            if (self.odom_pub.get_subscription_count() < self.min_subscribers
                    or self.clock_pub.get_subscription_count() < self.min_clock_subscribers):
                return
            if now - self.last_publish_wall >= self.resend_period:
                self._publish()
            return
        if now - self.last_publish_wall >= self.lockstep_timeout:
            self.timeouts += 1
            self.get_logger().warn(
                f'no command for t = {self.sim.t:.3f} s within {self.lockstep_timeout} s '
                f'(wall): stepping with the held command ({self.timeouts} time-outs)',
                throttle_duration_sec=2.0)
            self._advance(self._held_command())

    def _realtime_tick(self) -> None:
        self._advance(self._held_command())

    def _held_command(self) -> np.ndarray:
        age_s = (self.sim.t_ns - self.cmd_stamp_ns) / NS_PER_S
        if self.cmd is None or age_s > self.command_timeout:
            return np.zeros(self.dim)
        return self.cmd

    def _advance(self, u: np.ndarray) -> None:
        if self.max_sim_time > 0.0 and self.sim.t >= self.max_sim_time:
            if self.timer is not None:
                self.get_logger().warn(f'max_sim_time_s {self.max_sim_time} reached: '
                                       f'simulation stopped')
                self.timer.cancel()
                self.timer = None
            return
        self.sim.step(u)
        self._publish()

    def _publish(self) -> None:
        stamp = convert.time_msg(self.sim.t)
        self.clock_pub.publish(ClockMsg(clock=stamp))
        self.odom_pub.publish(convert.odom_msg(self.sim.x, self.dim, stamp, self.frame_id,
                                               self.child_frame_id))
        self.last_publish_wall = time.monotonic()


def main(args: list[str] | None = None) -> int:
    """Run the simulator node."""
    return run_node(SimNode, 'chaser_sim', args)


if __name__ == '__main__':
    raise SystemExit(main())
