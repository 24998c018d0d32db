"""Replay command: plays a bag (rosbag2 folder or ``.mcap``) into the live graph.

``ros2 run debris_bag replay BAG [options] [--ros-args ...]`` turns its arguments into
:class:`~debris_bag.player.ReplayOptions` and runs a :class:`~debris_bag.player.Player`,
which publishes the recorded bytes with the recorded timing and QoS. Options:

* ``--rate R``: playback speed (2 = twice as fast); ``--loop``: play again until stopped.
* ``--start S`` / ``--duration D``: play log times in [bag start + S, bag start + S + D]
  (s); the last message before the start of each latched topic is published at the start.
* ``--topics A B ...`` (only these) and ``--exclude C ...`` (never these).
* ``--remap /a:=/b``: publish topic ``/a`` of the bag as ``/b`` (repeatable).
* ``--clock [HZ]``: publish ``/clock`` (rosgraph_msgs/Clock) at HZ (default 40) with the
  playback position in the bag's log time, so nodes with ``use_sim_time`` follow the
  playback (the recorded ``/clock`` topic is then not replayed).
* ``--wait-for-subscribers``: start only when every publisher has a subscriber
  (``--wait-timeout`` s at most); ``--delay S``: wait S s (wall) before the first message;
  ``--wait-for-all-acked S``: at the end, wait up to S s for reliable subscribers to
  acknowledge everything.
* ``--odom-only OUT`` (open-loop regression): replay the odometry and the latched world and
  plan into a live NMPC node and record its answers (``--record-topics``) with the replayed
  inputs into the new bag ``OUT``; ``--settle S``: wall time for the last answers. The
  comparison with the recorded commands is ``regress`` (``debris_analysis``), which runs
  this command.

Signals: the player plays in the main thread while a second thread spins the node (the
``--odom-only`` answers arrive meanwhile), so the common runner
(:func:`debris_core.ros.runner.run_node`, which spins in the main thread until a signal and
always exits 0 after one) does not fit; its :class:`~debris_core.ros.runner.SignalStop` is
used instead: the first SIGINT/SIGTERM ends the playback at the next message or wait while
the context is still valid (the ``--odom-only`` bag is finalized), a second one interrupts.

Exit status: 0 (also after SIGINT/SIGTERM); 1 if ``--odom-only`` played to the end and
recorded nothing on the first ``--record-topics`` topic; 2 on a bad argument or bag.
"""
from __future__ import annotations

import argparse
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from debris_core import topics
from debris_core.ros.runner import SignalStop
from debris_bag.metadata import read_bag_info
from debris_bag.player import (DEFAULT_CLOCK_HZ, ODOM_ONLY_RECORDED, parse_remap,
                               plan_playback, Player, ReplayOptions)

PROG = 'replay'
EXIT_OK = 0
EXIT_NO_COMMANDS = 1
EXIT_ERROR = 2
JOIN_TIMEOUT_S = 2.0             # s, wall: for the spinning thread at exit


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface (ROS arguments follow ``--ros-args``)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('bag', help='bag folder (metadata.yaml + .mcap) or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0, help='playback speed (default 1)')
    parser.add_argument('--start', type=float, default=0.0, dest='start_s',
                        help='start, s after the first message of the bag (default 0)')
    parser.add_argument('--duration', type=float, default=None, dest='duration_s',
                        help='log-time span to play, s (default: to the end)')
    parser.add_argument('--loop', action='store_true', help='play again until stopped')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                        help='play only these topics')
    parser.add_argument('--exclude', nargs='+', default=[], metavar='TOPIC',
                        help='never play these topics')
    parser.add_argument('--remap', action='append', default=[], metavar='/FROM:=/TO',
                        help='publish bag topic /FROM as /TO (repeatable)')
    parser.add_argument('--clock', nargs='?', type=float, const=DEFAULT_CLOCK_HZ, default=0.0,
                        metavar='HZ', dest='clock_hz',
                        help=f'publish /clock from the playback position (default '
                             f'{DEFAULT_CLOCK_HZ:g} Hz)')
    parser.add_argument('--wait-for-subscribers', action='store_true',
                        help='start once every publisher has a subscriber')
    parser.add_argument('--wait-timeout', type=float, default=30.0, dest='wait_timeout_s',
                        help='longest wait for subscribers, s (default 30)')
    parser.add_argument('--delay', type=float, default=0.0, dest='delay_s',
                        help='wall time before the first message, s (default 0)')
    parser.add_argument('--wait-for-all-acked', type=float, default=0.0, metavar='S',
                        dest='ack_timeout_s',
                        help='at the end, wait up to S s for reliable subscribers to '
                             'acknowledge every message (default 0: no wait)')
    parser.add_argument('--odom-only', default=None, metavar='OUT', dest='odom_only_out',
                        help='open-loop regression: replay odometry and the latched world '
                             'and plan into a live controller, record its answers to bag OUT')
    parser.add_argument('--record-topics', nargs='+', default=list(ODOM_ONLY_RECORDED),
                        metavar='TOPIC', help='--odom-only: topics to record (default: '
                        + ' '.join(ODOM_ONLY_RECORDED) + ')')
    parser.add_argument('--settle', type=float, default=2.0, dest='settle_s',
                        help='--odom-only: wall time to wait for the last answers, s')
    return parser


def parse_options(argv: list[str]) -> ReplayOptions:
    """Parse the command line (without ROS arguments) into validated options."""
    args = build_parser().parse_args(argv)
    remap = tuple(parse_remap(spec) for spec in args.remap)
    return ReplayOptions(
        bag=args.bag, rate=args.rate, start_s=args.start_s, duration_s=args.duration_s,
        loop=args.loop, topics=tuple(args.topics), exclude=tuple(args.exclude), remap=remap,
        clock_hz=args.clock_hz, wait_for_subscribers=args.wait_for_subscribers,
        wait_timeout_s=args.wait_timeout_s, delay_s=args.delay_s,
        odom_only_out=args.odom_only_out, record_topics=tuple(args.record_topics),
        settle_s=args.settle_s, ack_timeout_s=args.ack_timeout_s)


def report_recording(player: Player) -> int:
    """After an --odom-only run: print what was recorded; return the exit status."""
    options = player.options
    if options.odom_only_out is None:
        return EXIT_OK
    out = player.close_recording()
    counts = ', '.join(f'{t}: {n}' for t, n in sorted(player.recorded_counts.items()))
    print(f'recorded to {out}: {counts}', flush=True)
    if player.stop_requested:
        return EXIT_OK   # stopped by a signal: a normal shutdown, whatever was recorded
    if not player.recorded_counts.get(options.record_topics[0]):
        print(f'{PROG}: error: the controller published nothing on '
              f'{options.record_topics[0]}', file=sys.stderr, flush=True)
        return EXIT_NO_COMMANDS
    if topics.ACCEL_CMD_TOPIC in options.record_topics:
        print(f'{PROG}: the commands are not compared here; `ros2 run debris_analysis regress '
              f'BAG OUT [replay options]` replays and compares them', flush=True)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point: argparse for the options, then rclpy and the player."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = []
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        argv, ros_args = argv[:i], argv[i:]
    try:   # every check that needs no middleware, before rclpy starts
        options = parse_options(argv)
        info = read_bag_info(options.bag)
        plan_playback(options, info)
    except ValueError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr, flush=True)
        return EXIT_ERROR
    stop = SignalStop()
    stop.install()  # before rclpy.init, so the middleware's threads inherit the signal mask
    rclpy.init(args=[PROG] + ros_args, signal_handler_options=SignalHandlerOptions.NO)
    player = None
    executor = SingleThreadedExecutor()
    spinner = None
    code = EXIT_OK
    try:
        player = Player(options, info)  # a ValueError: the one-line error below
        executor.add_node(player)
        spinner = threading.Thread(target=_spin, args=(executor,), daemon=True)
        spinner.start()
        if stop.attach(player.request_stop):
            player.run()
            code = report_recording(player)
    except ValueError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr, flush=True)
        code = EXIT_ERROR
    except (KeyboardInterrupt, ExternalShutdownException):
        code = EXIT_OK
    finally:
        if player is not None:
            player.close_recording()
        rclpy.try_shutdown()
        if spinner is not None:
            spinner.join(timeout=JOIN_TIMEOUT_S)
        if player is not None:
            player.destroy_node()
    return code


def _spin(executor: SingleThreadedExecutor) -> None:
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == '__main__':
    sys.exit(main())
