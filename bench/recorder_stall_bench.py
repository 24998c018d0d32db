"""Recorder stall benchmark: best-effort samples lost while the recorder's threads do not run.

Run as ``python bench/recorder_stall_bench.py [--trials 8] [--stall 2.5] [--busy 0]``
(``make bench-stall``). The recorder runs as its own process on a ROS domain of its own; this
process publishes ``nav_msgs/Odometry`` best effort (depth 10, a flight computer's odometry)
at 50 Hz for 6 s, on a wall-clock schedule, and stops the recorder (SIGSTOP) for ``--stall``
seconds from 2 s on, then lets it finish and counts the samples missing from its bag. Each
trial runs both transports side by side, in turn: Fast DDS's defaults (what the recorder runs
with) and the profile ``bench/recorder_transport_profile.xml`` (a larger shared-memory port, a
longer health check; measured, not kept). ``--busy`` spinning processes load the host
meanwhile. Prints the table and writes ``bench/results/recorder_stall.json``.

A measurement, not a test: the loss under a stall is a property of the middleware and the
load, not an all-or-nothing guarantee.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import statistics
import sys
import tempfile
import time

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
import rclpy
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores

from debris_core import topics
from debris_core.ros import contract, convert
from debris_testing.processes import start_recorder
from recorder_bench import start_bench_node, wait_until
from stress import start_busy, stop_busy

RESULT_PATH = Path(__file__).resolve().parent / 'results' / 'recorder_stall.json'
TOPIC = '/bench/best_effort_odom'
RATE_HZ = 50.0         # Hz, wall
STREAM_S = 6.0         # s, wall
STALL_START_S = 2.0    # s, wall, after the first sample
DEADLINE_S = 60.0      # s, wall, for each wait
SETTLE_S = 5.0         # s, wall: at most this long for the recorder to write the last sample
PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'  # Fast DDS 2.x: the XML profile file to load
PROFILE_FILE = Path(__file__).resolve().with_name('recorder_transport_profile.xml')
_OWN = {k: v for k, v in os.environ.items()
        if k not in (PROFILE_ENV, 'FASTDDS_BUILTIN_TRANSPORTS')}  # no transport choice but ours
MODES = {  # name -> environment of the recorder process
    'fast_dds_defaults': _OWN,
    'recorder_profile': dict(_OWN, **{PROFILE_ENV: str(PROFILE_FILE)}),
}


def spin_until(node, predicate, timeout_s: float) -> bool:
    """Spin ``node`` until ``predicate()`` or ``timeout_s`` (s, wall); return the predicate."""
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    return predicate()


def stall_trial(node, pub, held: dict, domain: int, work: Path, env: dict,
                stall_s: float) -> dict:
    """One recorder, one stream with a stall; the samples missing from the bag.

    ``held`` is the recorder's /recorder/status (topic -> newest publish time it wrote, ns),
    updated when ``node`` spins.
    """
    bag_dir = work / 'bag'
    proc, log = start_recorder({'output_dir': str(bag_dir), 'discover_all_topics': False,
                                'topics': [f'{TOPIC}:nav_msgs/msg/Odometry'],
                                'best_effort_topics': [TOPIC]}, work, 'recorder', domain,
                               env=env)
    held.clear()
    try:
        def warm_up() -> bool:  # stamp 0 until the recorder holds one: both sides matched
            pub.publish(Odometry())
            rclpy.spin_once(node, timeout_sec=0.05)
            return TOPIC in held or proc.poll() is not None
        wait_until(warm_up, DEADLINE_S, 'the recorder to record the topic')
        signals = [(STALL_START_S, signal.SIGSTOP), (STALL_START_S + stall_s, signal.SIGCONT)]
        published = 0
        start = time.monotonic()
        try:
            while (elapsed := time.monotonic() - start) < STREAM_S:
                while signals and elapsed >= signals[0][0]:
                    proc.send_signal(signals.pop(0)[1])
                msg = Odometry()
                msg.header.stamp.sec = 1 + published
                last_ns = time.time_ns()  # before the source timestamp of the last sample
                pub.publish(msg)
                published += 1
                time.sleep(max(0.0, start + published / RATE_HZ - time.monotonic()))
        finally:
            proc.send_signal(signal.SIGCONT)
        # the last sample written (it may be lost: then give up after a while, not an error)
        spin_until(node, lambda: int(held.get(TOPIC, 0)) >= last_ns, SETTLE_S)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if code != 0:
        raise RuntimeError(f'recorder exited {code}: {log.read_text()[-2000:]}')
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag_dir) as reader:
        got = {store.deserialize_cdr(raw, conn.msgtype).header.stamp.sec
               for conn, _, raw in reader.messages()}
    stall_samples = int(round(stall_s * RATE_HZ))
    lost = published - len(got & set(range(1, published + 1)))
    return {'published': published, 'lost': lost, 'stall_samples': stall_samples}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trials', type=int, default=8, help='trials per transport')
    parser.add_argument('--stall', type=float, default=2.5, help='stall, s wall (default 2.5)')
    parser.add_argument('--busy', type=int, default=0, help='busy CPU loops beside it')
    parser.add_argument('--out', type=Path, default=RESULT_PATH, help='result JSON')
    args = parser.parse_args(argv)
    if not (args.trials >= 1 and 0 < args.stall < STREAM_S - STALL_START_S and args.busy >= 0):
        print('recorder_stall_bench: error: --trials >= 1, 0 < --stall < '
              f'{STREAM_S - STALL_START_S:g}, --busy >= 0', file=sys.stderr)
        return 2
    node, domain, info = start_bench_node('recorder_stall_bench')
    pub = node.create_publisher(Odometry, TOPIC, contract.SENSOR_QOS)
    held: dict[str, str] = {}
    node.create_subscription(
        DiagnosticArray, topics.RECORDER_STATUS_TOPIC,
        lambda m: held.update(convert.diagnostic_values(m, topics.RECORDER_STATUS_NAME) or {}),
        contract.LATCHED_QOS)
    busy = start_busy(args.busy)
    trials = {mode: [] for mode in MODES}
    try:
        with tempfile.TemporaryDirectory(prefix='recorder_stall_') as tmp:
            for index in range(args.trials):
                for mode, env in MODES.items():  # side by side, in turn
                    work = Path(tmp) / f'{index}_{mode}'
                    work.mkdir()
                    row = stall_trial(node, pub, held, domain, work, env, args.stall)
                    trials[mode].append(row)
                    print(f'trial {index + 1} {mode}: lost {trials[mode][-1]["lost"]}',
                          flush=True)
    finally:
        stop_busy(busy)
        node.destroy_node()
        rclpy.try_shutdown()
    summary = {}
    for mode, rows in trials.items():
        lost = [r['lost'] for r in rows]
        summary[mode] = {'trials': len(rows), 'trials_with_loss': sum(1 for v in lost if v),
                         'lost_median': statistics.median(lost), 'lost_max': max(lost),
                         'stall_samples': rows[0]['stall_samples']}
    result = {'machine': info, 'stall_s': args.stall, 'rate_hz': RATE_HZ, 'busy_loops': args.busy,
              'summary': summary, 'trials': trials}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + '\n')
    samples = summary['recorder_profile']['stall_samples']
    print(f'\nstall {args.stall:g} s at {RATE_HZ:g} Hz ({samples} samples), {args.busy} busy '
          f'loops, {args.trials} trials each:')
    print('| transport | trials with loss | samples lost, median | max |')
    print('|---|---|---|---|')
    for mode, s in summary.items():
        print(f'| {mode} | {s["trials_with_loss"]}/{s["trials"]} | {s["lost_median"]:g} | '
              f'{s["lost_max"]} |')
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
