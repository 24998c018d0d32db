"""Stand-in flight computer: its own plant, navigation output and thruster manager, for tests.

A separate process that plays the vehicle side of a flight computer, so the guidance graph
can be flown with no ``chaser_sim`` at all::

    ros2 run debris_testing fc_standin --ros-args -p time_scale:=4.0 \
        -p initial_position:="[0.0, 0.0]" -p dropout_start_s:=40.0 -p dropout_duration_s:=1.0

Its own topic names (the graph is remapped onto them, see the README section "Flying with a
flight computer"):

* ``/fc/nav/odom`` (nav_msgs/Odometry, BEST_EFFORT, volatile, depth 10): the navigation
  solution at ``odom_rate_hz``, the true state plus seeded Gaussian noise, ``frame_id`` /
  ``child_frame_id`` by parameter; none during the scheduled dropout.
* ``/fc/thrusters/accel_cmd`` (geometry_msgs/AccelStamped, subscribed BEST_EFFORT, so it hears
  reliable and best-effort publishers): the thruster manager applies the newest command from
  the moment it arrives, clipped per axis to ``a_max``; a command older than
  ``command_timeout_s`` is dropped (thrusters off). Commands in another frame than
  ``frame_id`` or with NaN/Inf are rejected.
* ``/fc/truth/odom`` (nav_msgs/Odometry, reliable; only with ``publish_truth``): the noise-free
  state at the same instants, published also during the dropout (for tests and plots).
* ``/clock`` (only with ``time_scale`` > 0).

Time: with ``time_scale`` = 0 the stand-in runs on wall time: stamps come from the system
clock and no ``/clock`` is published (graph nodes then need ``use_sim_time`` false). With
``time_scale`` > 0 it owns a clock that starts at 0 and runs at ``time_scale`` times the
steady wall clock, published on ``/clock`` at ``clock_rate_hz`` (graph nodes need
``use_sim_time`` true). Either way it is free running: the plant never waits for the graph.

The plant is the double integrator ``p' = v, v' = a`` integrated here with classical RK4 in
sub-steps of at most ``physics_dt_s``, lazily: the state is advanced to "now" whenever a
command arrives, an odometry sample is due or the clock ticks, the input being piecewise
constant between command arrivals.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import time

from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from debris_core import topics
from debris_core.ros import contract, convert
from debris_core.ros.params import declare_config, reject_unknown_parameters
from debris_core.ros.runner import run_node
from debris_core.units import NS_PER_S

NODE_NAME = 'fc_standin'
FC_ODOM_TOPIC = '/fc/nav/odom'                 # nav_msgs/Odometry, best effort
FC_ACCEL_CMD_TOPIC = '/fc/thrusters/accel_cmd'  # geometry_msgs/AccelStamped, m/s^2
FC_TRUTH_TOPIC = '/fc/truth/odom'              # nav_msgs/Odometry, noise-free, reliable
STATUS_LOG_PERIOD_S = 10.0  # s on the stand-in clock between progress lines in the log


@dataclass
class StandinConfig:
    """Parameters of the stand-in flight computer (one ROS parameter per field)."""

    dim: int = 2
    """Number of spatial axes, 2 or 3."""
    initial_position: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """Initial position, m, ``frame_id`` frame, ``dim`` entries (the flight computer owns
    the state: put the world's dock here)."""
    initial_velocity: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """Initial velocity, m/s, ``dim`` entries."""
    a_max: float = 0.2
    """Thruster saturation per axis, m/s^2 (commands are clipped to ``|a_i| <= a_max``)."""
    physics_dt_s: float = 0.01
    """Largest RK4 sub-step, s of stand-in time, > 0."""
    odom_rate_hz: float = 20.0
    """Navigation output rate, Hz of stand-in time, > 0."""
    clock_rate_hz: float = 50.0
    """``/clock`` rate when ``time_scale`` > 0, Hz of stand-in time, > 0."""
    time_scale: float = 0.0
    """0: wall time (system clock stamps, no /clock); > 0: own clock from 0 published on
    /clock, running at this multiple of wall time."""
    position_noise_m: float = 0.005
    """Standard deviation of the Gaussian noise on each published position axis, m, >= 0."""
    velocity_noise_mps: float = 0.002
    """Standard deviation of the Gaussian noise on each published velocity axis, m/s, >= 0."""
    seed: int = 0
    """Seed of the noise generator (numpy default_rng), >= 0."""
    dropout_start_s: float = 0.0
    """Start of the scheduled odometry dropout, s of stand-in time after the first command
    it accepted (the mission's start, however long the graph took to come up), >= 0."""
    dropout_duration_s: float = 0.0
    """Length of the dropout, s of stand-in time (0: no dropout), >= 0."""
    command_timeout_s: float = 0.5
    """A command older than this (s of stand-in time since it arrived) is dropped, > 0."""
    frame_id: str = 'map'
    """Frame of the published odometry and of the accepted commands."""
    child_frame_id: str = 'chaser'
    """Body frame named in the odometry."""
    publish_truth: bool = True
    """Also publish the noise-free state on /fc/truth/odom."""

    def __post_init__(self) -> None:
        """Check every field; ValueError names the field and the rule."""
        if self.dim not in (2, 3):
            raise ValueError(f'dim: must be 2 or 3, got {self.dim!r}')
        for name in ('initial_position', 'initial_velocity'):
            value = list(getattr(self, name))
            if len(value) != self.dim or not all(math.isfinite(float(v)) for v in value):
                raise ValueError(f'{name}: must be {self.dim} finite numbers, got {value}')
        for name in ('a_max', 'physics_dt_s', 'odom_rate_hz', 'clock_rate_hz',
                     'command_timeout_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name}: must be a finite number > 0, got {value!r}')
        for name in ('time_scale', 'position_noise_m', 'velocity_noise_mps',
                     'dropout_start_s', 'dropout_duration_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name}: must be a finite number >= 0, got {value!r}')
        if self.seed < 0:
            raise ValueError(f'seed: must be >= 0, got {self.seed}')
        if not self.frame_id or not self.child_frame_id:
            raise ValueError('frame_id, child_frame_id: must not be empty')


def double_integrator_rhs(x: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Return ``x' = [v, a]`` of the state ``x = [p, v]`` (m, m/s) under acceleration ``a``."""
    dim = a.shape[0]
    return np.concatenate([x[dim:], a])


def rk4_step(x: np.ndarray, a: np.ndarray, h: float) -> np.ndarray:
    """Advance ``x`` by ``h`` s with the classical Runge-Kutta scheme, ``a`` held constant."""
    k1 = double_integrator_rhs(x, a)
    k2 = double_integrator_rhs(x + 0.5 * h * k1, a)
    k3 = double_integrator_rhs(x + 0.5 * h * k2, a)
    k4 = double_integrator_rhs(x + h * k3, a)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def propagate(x: np.ndarray, a: np.ndarray, duration: float, max_step: float) -> np.ndarray:
    """Advance ``x`` by ``duration`` s in equal RK4 sub-steps no longer than ``max_step``."""
    if duration <= 0.0:
        return x
    n = max(1, math.ceil(duration / max_step - 1e-9))
    h = duration / n
    for _ in range(n):
        x = rk4_step(x, a, h)
    return x


class FcStandinNode(Node):
    """Free-running plant, noisy navigation output and thruster manager in one node."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.cfg = declare_config(self, '', StandinConfig)
        reject_unknown_parameters(self)
        c = self.cfg
        self.x = np.array(list(c.initial_position) + list(c.initial_velocity), dtype=float)
        self.t = 0.0                          # s, stand-in time of self.x
        self.cmd = np.zeros(c.dim)            # m/s^2, frame_id, after saturation
        self.cmd_t = -math.inf                # s, stand-in time the command arrived
        self.rng = np.random.default_rng(c.seed)
        self.counts = {'commands': 0, 'rejected': 0, 'saturated': 0, 'odom': 0, 'dropped': 0}
        self.in_dropout = False
        self.first_cmd_t: float | None = None   # s, stand-in time of the first command
        self.next_status_t = STATUS_LOG_PERIOD_S
        self._mono0 = time.monotonic()
        self._system0_ns = time.time_ns()

        self.odom_pub = self.create_publisher(Odometry, FC_ODOM_TOPIC, contract.SENSOR_QOS)
        self.truth_pub = (self.create_publisher(Odometry, FC_TRUTH_TOPIC, contract.STREAM_QOS)
                          if c.publish_truth else None)
        self.create_subscription(AccelStamped, FC_ACCEL_CMD_TOPIC, self._on_command,
                                 contract.SENSOR_QOS)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        speed = c.time_scale if c.time_scale > 0.0 else 1.0
        self.create_timer(1.0 / (c.odom_rate_hz * speed), self._on_odom_tick, clock=wall)
        self.clock_pub = None
        if c.time_scale > 0.0:
            self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK_TOPIC,
                                                   contract.CLOCK_QOS)
            self.create_timer(1.0 / (c.clock_rate_hz * speed), self._on_clock_tick,
                              clock=wall)
            self._on_clock_tick()
        clock = f'own clock at {c.time_scale} x wall time on /clock' if c.time_scale > 0.0 \
            else 'wall time'
        dropout = (f', odometry dropout {c.dropout_start_s} s + {c.dropout_duration_s} s'
                   if c.dropout_duration_s > 0.0 else '')
        self.get_logger().info(
            f'flight computer stand-in ({c.dim}D double integrator, RK4 <= {c.physics_dt_s} s): '
            f'{clock}, odometry {c.odom_rate_hz} Hz best effort on {FC_ODOM_TOPIC} '
            f'(noise {c.position_noise_m} m, {c.velocity_noise_mps} m/s, seed {c.seed}), '
            f'commands on {FC_ACCEL_CMD_TOPIC}, |a_i| <= {c.a_max} m/s^2, start at '
            f'{list(c.initial_position)}{dropout}')

    # -- time ------------------------------------------------------------------------------
    def now_s(self) -> float:
        """Return the stand-in time, s since start (scaled wall time when time_scale > 0)."""
        elapsed = time.monotonic() - self._mono0
        return elapsed * self.cfg.time_scale if self.cfg.time_scale > 0.0 else elapsed

    def stamp(self, t: float) -> Time:
        """Return the message stamp of stand-in time ``t`` (own clock, or system time)."""
        if self.cfg.time_scale > 0.0:
            return convert.time_msg(t)
        return convert.time_msg_ns(self._system0_ns + int(round(t * NS_PER_S)))

    def advance_to(self, t: float) -> None:
        """Integrate the plant to stand-in time ``t`` under the held (or timed-out) command."""
        if t <= self.t:
            return
        off_at = self.cmd_t + self.cfg.command_timeout_s  # thrusters off from here
        if self.t < off_at < t:
            self.x = propagate(self.x, self.cmd, off_at - self.t, self.cfg.physics_dt_s)
            self.t = off_at
        a = self.cmd if self.t < off_at else np.zeros(self.cfg.dim)
        self.x = propagate(self.x, a, t - self.t, self.cfg.physics_dt_s)
        self.t = t

    # -- callbacks -------------------------------------------------------------------------
    def _on_command(self, msg: AccelStamped) -> None:
        t = self.now_s()
        self.advance_to(t)
        try:
            u = convert.accel_from_msg(msg, self.cfg.dim)
            if msg.header.frame_id != self.cfg.frame_id:
                raise ValueError(f'frame {msg.header.frame_id!r}, expected '
                                 f'{self.cfg.frame_id!r}')
        except ValueError as exc:
            self.counts['rejected'] += 1
            self.get_logger().warn(f'rejected command: {exc}', throttle_duration_sec=1.0)
            return
        clipped = np.clip(u, -self.cfg.a_max, self.cfg.a_max)
        if np.any(clipped != u):
            self.counts['saturated'] += 1
        self.cmd, self.cmd_t = clipped, t
        self.counts['commands'] += 1
        if self.first_cmd_t is None:
            self.first_cmd_t = t
            self.get_logger().info(f'first command at t = {t:.3f} s')

    def _on_clock_tick(self) -> None:
        t = self.now_s()
        self.advance_to(t)
        self.clock_pub.publish(ClockMsg(clock=self.stamp(t)))

    def _on_odom_tick(self) -> None:
        c = self.cfg
        t = self.now_s()
        self.advance_to(t)
        stamp = self.stamp(t)
        if self.truth_pub is not None:
            self.truth_pub.publish(convert.odom_msg(self.x, c.dim, stamp, c.frame_id,
                                                    c.child_frame_id))
        start = None if self.first_cmd_t is None else self.first_cmd_t + c.dropout_start_s
        dropout = start is not None and start <= t < start + c.dropout_duration_s
        if dropout != self.in_dropout:
            self.in_dropout = dropout
            self.get_logger().warn(f'odometry dropout {"starts" if dropout else "ends"} at '
                                   f't = {t:.2f} s')
        if dropout:
            self.counts['dropped'] += 1
        else:
            sigma = np.array([c.position_noise_m] * c.dim + [c.velocity_noise_mps] * c.dim)
            measured = self.x + sigma * self.rng.standard_normal(2 * c.dim)
            self.odom_pub.publish(convert.odom_msg(measured, c.dim, stamp, c.frame_id,
                                                   c.child_frame_id))
            self.counts['odom'] += 1
        if t >= self.next_status_t:
            self.next_status_t += STATUS_LOG_PERIOD_S
            self.get_logger().info(self.state_text())

    def state_text(self) -> str:
        """Return one log line: stand-in time, true state and counters."""
        dim = self.cfg.dim
        p, v = self.x[:dim], self.x[dim:]
        counts = ', '.join(f'{k} {n}' for k, n in self.counts.items())
        return (f't = {self.t:.1f} s: p = {np.round(p, 3).tolist()} m, '
                f'|v| = {np.linalg.norm(v):.3f} m/s, {counts}')


def main(args: list[str] | None = None) -> int:
    """Run the stand-in flight computer until SIGINT/SIGTERM."""
    return run_node(FcStandinNode, NODE_NAME, args,
                    on_exit=lambda node: node.get_logger().info(f'stopped: {node.state_text()}'))


if __name__ == '__main__':
    raise SystemExit(main())
