"""Regress: open-loop regression of a controller change against an old flight.

``regress OLD_BAG OUT_BAG [replay options]`` runs
``replay OLD_BAG --odom-only OUT_BAG [replay options]`` (:mod:`debris_bag.replay_node`,
as a separate process: this package imports no rclpy), which replays the old flight's
odometry and its latched world and plan into the live NMPC node and records the node's
answers into the new bag ``OUT_BAG``; then compares the new commands with the recorded ones
at equal odometry stamps and prints one line::

    commands: N new, M recorded, K at equal stamps: |a_new - a_old| max X, rms Y m/s^2

Exit status: the replay's when it fails (1: the controller published nothing, 2: a bad
argument or bag), else 0 (also when the commands cannot be compared: the reason is printed).
SIGINT and SIGTERM are passed on to the replay (it finalizes the new bag); nothing is compared
then.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading

import numpy as np

from debris_analysis.recording import load_recording, TopicNames
from debris_core.units import NS_PER_S
from debris_bag.metadata import read_metadata

PROG = 'regress'
EXIT_OK = 0
EXIT_ERROR = 2
REPLAY_MODULE = 'debris_bag.replay_node'   # run as `python -m`, with this interpreter
ODOM_ONLY_OPTION = '--odom-only'
POLL_S = 0.1                               # s, wall: how often the replay is looked at
FORWARDED_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def command_differences(old_bag: str | os.PathLike, new_bag: str | os.PathLike) -> dict:
    """Compare the commands of two bags at equal stamps (|a_new - a_old|, m/s^2)."""
    old, new = load_recording(old_bag), load_recording(new_bag)
    common, i_old, i_new = np.intersect1d(np.round(old.cmd_t * NS_PER_S).astype(np.int64),
                                          np.round(new.cmd_t * NS_PER_S).astype(np.int64),
                                          return_indices=True)
    diff = np.linalg.norm(new.cmd_a[i_new] - old.cmd_a[i_old], axis=1) if len(common) else \
        np.zeros(0)
    return {'recorded_commands': int(len(old.cmd_t)), 'new_commands': int(len(new.cmd_t)),
            'matched': int(len(common)),
            'max_diff_mps2': float(np.max(diff)) if len(diff) else None,
            'rms_diff_mps2': float(np.sqrt(np.mean(diff ** 2))) if len(diff) else None}


def format_differences(d: dict) -> str:
    """Return the one-line summary of :func:`command_differences`."""
    def fmt(v: float | None) -> str:
        return '-' if v is None else f'{v:.6g}'
    return (f'commands: {d["new_commands"]} new, {d["recorded_commands"]} recorded, '
            f'{d["matched"]} at equal stamps: |a_new - a_old| max '
            f'{fmt(d["max_diff_mps2"])}, rms {fmt(d["rms_diff_mps2"])} m/s^2')


def replay_command(old_bag: str, out_bag: str, replay_args: list[str]) -> list[str]:
    """Return the command line of the replay that records the new commands."""
    return [sys.executable, '-m', REPLAY_MODULE, old_bag, ODOM_ONLY_OPTION, out_bag,
            *replay_args]


def run_replay(command: list[str]) -> tuple[int, bool]:
    """Run the replay; return its exit status and whether it was stopped by a signal.

    The replay runs in a session of its own; a SIGINT (the terminal's Ctrl-C) or SIGTERM sent
    to this process is passed on to it once, it finalizes its bag and is waited for.
    """
    proc = subprocess.Popen(command, stdin=subprocess.DEVNULL, start_new_session=True)
    stopped = False

    def forward(signum: int, frame: object) -> None:
        nonlocal stopped
        if not stopped:
            stopped = True
            proc.send_signal(signum)

    in_main = threading.current_thread() is threading.main_thread()  # handlers: main only
    previous = ({sig: signal.signal(sig, forward) for sig in FORWARDED_SIGNALS}
                if in_main else {})
    try:
        while True:
            try:   # with a timeout: the handlers run even if a BLAS thread took the signal
                return proc.wait(timeout=POLL_S), stopped
            except subprocess.TimeoutExpired:
                continue
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def sets_odom_only(replay_args: list[str]) -> bool:
    """Whether the replay options give --odom-only (also abbreviated, as argparse allows)."""
    options = replay_args[:replay_args.index('--ros-args')] if '--ros-args' in replay_args \
        else replay_args
    names = (arg.split('=', 1)[0] for arg in options if arg.startswith('--'))
    return any(len(name) > 2 and ODOM_ONLY_OPTION.startswith(name) for name in names)


def recorded_topics(bag: str) -> set[str]:
    """Return the topics listed in a bag's metadata.yaml; ValueError if unreadable."""
    entries = read_metadata(bag).get('topics_with_message_count') or []
    try:
        return {entry['topic_metadata']['name'] for entry in entries}
    except (KeyError, TypeError):
        raise ValueError(f'{bag}: topics_with_message_count is malformed') from None


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument('old_bag', help='bag of the old flight (folder or .mcap)')
    parser.add_argument('out_bag', help='bag folder to record the new answers to (must not '
                        'exist or be empty)')
    parser.add_argument('replay_args', nargs=argparse.REMAINDER, metavar='...',
                        help='further replay options (--rate, --settle, --record-topics, '
                             '--ros-args ...)')
    args = parser.parse_args(argv)
    if sets_odom_only(args.replay_args):
        print(f'{PROG}: error: {ODOM_ONLY_OPTION} is set by {PROG} (OUT_BAG)',
              file=sys.stderr, flush=True)
        return EXIT_ERROR
    code, stopped = run_replay(replay_command(args.old_bag, args.out_bag, args.replay_args))
    if code != EXIT_OK or stopped:
        return code
    cmd_topic = TopicNames().accel_cmd
    try:
        if cmd_topic not in recorded_topics(args.out_bag):
            raise ValueError(f'{args.out_bag} records no {cmd_topic} (see --record-topics)')
        d = command_differences(args.old_bag, args.out_bag)
    except ValueError as exc:
        print(f'{PROG}: cannot compare the commands: {exc}', flush=True)
        return EXIT_OK
    print(format_differences(d), flush=True)
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
