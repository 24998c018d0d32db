"""Recorder load benchmark: published vs recorded messages and the recorder's memory.

Run as ``python bench/recorder_bench.py [--duration 60]`` (``make bench-recorder``); this is a
measurement, not a test. The real recorder (``python -m debris_bag.recorder_node``, the
mission's settings: zstd chunks of 768 KiB, fsync after each chunk, the graph's topic list)
runs as its own process; this process publishes into it, on a ROS domain of its own:

* ``/chaser/odom`` (nav_msgs/Odometry) at the run's rate (1 kHz for ``--duration`` s first),
  reliable, volatile, depth 10: the simulator's profile;
* the rest of the graph at its rates in the default mission (control period 0.1 s):
  ``/chaser/accel_cmd``, ``/nmpc/status`` (the NMPC's 6 key-values), ``/mission/status``
  and ``/clock`` at 10 Hz, a 263-pose ``/planner/path`` every 10 s (latched), and the latched
  ``/debris/targets`` (8 poses) and ``/debris/obstacles`` (9 spheres) once.

Every message is serialized once and published as raw CDR bytes with a fresh stamp. After a
run every publisher waits until the recorder acknowledged its messages, the recorder is
stopped with SIGINT (it drains and finalizes the bag) and the counts are read from the bag's
``metadata.yaml``. The recorder's RSS (``/proc/<pid>/status``) is sampled every 0.5 s.
Then the odometry rate is stepped up (``--rates``, ``--step-duration`` s each) until a run
loses a message or the publisher cannot reach the rate, and ``--refine`` more runs bisect
between the last rate without and the first with loss; ``max_sustained_hz`` is the highest
odometry rate achieved without loss. Writes ``bench/results/recorder.json`` and prints a
markdown table.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
from pathlib import Path
import platform
import shutil
import signal
import struct
import sys
import tempfile
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, Pose, PoseArray, PoseStamped
from nav_msgs.msg import Odometry, Path as PathMsg
import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import Marker, MarkerArray

from debris_core import topics
from debris_core.ros import contract
from debris_bag.metadata import read_metadata
from debris_core.units import NS_PER_S
from debris_testing.processes import start_recorder

RESULT_PATH = Path(__file__).resolve().parent / 'results' / 'recorder.json'
BASE_RATE_HZ = 1000.0          # Hz, the odometry rate the issue asks for
DEFAULT_DURATION_S = 60.0      # s, the 1 kHz run
DEFAULT_STEP_DURATION_S = 20.0  # s, each stepped-up run
DEFAULT_RATES_HZ = (2000.0, 4000.0, 8000.0, 16000.0, 32000.0)
DEFAULT_REFINEMENTS = 2        # bisection runs between the last clean and the first lossy rate
GRAPH_RATE_HZ = 10.0           # Hz, commands, statuses and clock (control period 0.1 s)
PATH_PERIOD_S = 10.0           # s, one planned leg this often
PATH_POSES = 263               # poses of a leg (the default mission's first leg)
N_TARGETS = 8                  # poses of /debris/targets (dock, 6 targets, dock)
N_OBSTACLES = 9                # spheres of the default world
RSS_PERIOD_S = 0.5             # s, wall, RSS sampling period
RSS_SERIES_PERIOD_S = 5.0      # s, wall, RSS samples kept in the JSON
SETTLE_S = 2.0                 # s, wall: after matching, for the recorder's QoS adaptation
ACK_TIMEOUT_S = 60.0           # s, wall: publishers wait this long for acknowledgements
STOP_TIMEOUT_S = 60.0          # s, wall: the recorder's drain and close
MATCH_TIMEOUT_S = 30.0         # s, wall
REACHED_FRACTION = 0.95        # a run below this fraction of its rate is publisher-limited
MAX_BURST = 200                # messages published at most in one catch-up burst
STAMP_OFFSET = 4               # bytes: CDR encapsulation header, then header.stamp
ODOM = topics.ODOM_TOPIC
ODOM_DEPTH = contract.STREAM_QOS.depth   # the simulator's odometry publisher history


def stamp_bytes(template: bytes, t_ns: int) -> bytes:
    """Return ``template`` (a message whose first field is a Time) stamped at ``t_ns``."""
    data = bytearray(template)
    struct.pack_into('<iI', data, STAMP_OFFSET, t_ns // NS_PER_S, t_ns % NS_PER_S)
    return bytes(data)


def templates(odom_depth: int = ODOM_DEPTH) -> dict:
    """Serialized messages of the graph with realistic sizes (content fixed, stamps patched).

    ``odom_depth`` is the history depth of the odometry publisher (reliable, volatile).
    """
    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = 'map', 'chaser'
    odom.pose.pose.position.x, odom.twist.twist.linear.x = 1.5, 0.3
    cmd = AccelStamped()
    cmd.header.frame_id = 'map'
    cmd.accel.linear.x = 0.1
    nmpc = DiagnosticArray()
    nmpc.status.append(DiagnosticStatus(name='nmpc', message='ok', values=[
        KeyValue(key=k, value=v) for k, v in (
            ('solve_ms', '0.7731'), ('latency_ms', '6.0211'), ('iterations', '1'),
            ('solver_status', 'RTI step: QP solved'), ('fallback', ''),
            ('max_slack_m', '0.0'))]))
    mission = DiagnosticArray()
    mission.status.append(DiagnosticStatus(name='mission', message='leg 1', values=[
        KeyValue(key=k, value=v) for k, v in (
            ('state', 'EXECUTING'), ('leg', '1'), ('legs_total', '7'),
            ('targets_visited', '0'), ('targets_total', '6'), ('goal', '1.5 6.0'),
            ('capture_radius_m', '0.1'), ('odom_stamp', '1000000000'),
            ('path_stamp', '0'))]))
    path = PathMsg()
    path.header.frame_id = 'map'
    for k in range(PATH_POSES):
        ps = PoseStamped()
        ps.header.frame_id = 'map'
        ps.pose.position.x = 0.01 * k
        path.poses.append(ps)
    targets = PoseArray()
    targets.header.frame_id = 'map'
    targets.poses = [Pose() for _ in range(N_TARGETS)]
    obstacles = MarkerArray(markers=[Marker(ns='obstacles', id=k, type=Marker.SPHERE)
                                     for k in range(N_OBSTACLES)])
    return {
        ODOM: (Odometry, QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=odom_depth,
                                    reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.VOLATILE),
               serialize_message(odom)),
        topics.ACCEL_CMD_TOPIC: (AccelStamped, contract.STREAM_QOS, serialize_message(cmd)),
        topics.NMPC_STATUS_TOPIC: (DiagnosticArray, contract.STREAM_QOS,
                                   serialize_message(nmpc)),
        topics.MISSION_STATUS_TOPIC: (DiagnosticArray, contract.LATCHED_QOS,
                                      serialize_message(mission)),
        topics.CLOCK_TOPIC: (Clock, contract.CLOCK_QOS, serialize_message(Clock())),
        topics.PATH_TOPIC: (PathMsg, contract.LATCHED_QOS, serialize_message(path)),
        topics.TARGETS_TOPIC: (PoseArray, contract.LATCHED_QOS, serialize_message(targets)),
        topics.OBSTACLES_TOPIC: (MarkerArray, contract.LATCHED_QOS,
                                 serialize_message(obstacles)),
    }


def rss_mb(pid: int) -> float | None:
    """Resident set size of a process, MiB (None once it is gone)."""
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


class RssSampler(threading.Thread):
    """Samples a process's RSS every RSS_PERIOD_S until stopped."""

    def __init__(self, pid: int) -> None:
        super().__init__(daemon=True)
        self.pid = pid
        self.samples: list[tuple[float, float]] = []   # (s since start, MiB)
        self._stop_event = threading.Event()

    def run(self) -> None:
        t0 = time.monotonic()
        while not self._stop_event.is_set():
            value = rss_mb(self.pid)
            if value is not None:
                self.samples.append((time.monotonic() - t0, value))
            self._stop_event.wait(RSS_PERIOD_S)

    def stop(self) -> None:
        self._stop_event.set()
        self.join()


def wait_until(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise RuntimeError(f'timed out waiting for {what}')
        time.sleep(0.05)


def run_once(node, rate_hz: float, duration_s: float, domain: int, work: Path,
             index: int, odom_depth: int = ODOM_DEPTH, keep: Path | None = None) -> dict:
    """Publish for ``duration_s`` with odometry at ``rate_hz`` into a fresh recorder.

    The publishers are created for the run (latched ones would otherwise hand their last
    message of the previous run to the new recorder).
    """
    bag_dir = work / f'run{index}_{int(rate_hz)}hz'
    graph = templates(odom_depth)
    msgs = {topic: data for topic, (_, _, data) in graph.items()}
    pubs = {topic: node.create_publisher(msg_type, topic, qos)
            for topic, (msg_type, qos, _) in graph.items()}
    proc, log = start_recorder({'output_dir': str(bag_dir), 'discover_all_topics': False,
                                'compression': 'zstd'}, work, bag_dir.name, domain)
    sampler = RssSampler(proc.pid)
    sampler.start()
    published = {topic: 0 for topic in pubs}
    try:
        for topic, pub in pubs.items():
            wait_until(lambda p=pub: p.get_subscription_count() >= 1 or proc.poll() is not None,
                       MATCH_TIMEOUT_S, f'the recorder to subscribe to {topic}')
            if proc.poll() is not None:
                raise RuntimeError(f'the recorder exited: {log.read_text()[-500:]}')
        time.sleep(SETTLE_S)
        rss_start = rss_mb(proc.pid)

        def publish(topic: str) -> None:
            data = msgs[topic]
            if topic != topics.OBSTACLES_TOPIC:   # every other message starts with a stamp
                data = stamp_bytes(data, time.time_ns())
            pubs[topic].publish(data)
            published[topic] += 1

        for topic in (topics.TARGETS_TOPIC, topics.OBSTACLES_TOPIC):
            publish(topic)
        slow = [topics.ACCEL_CMD_TOPIC, topics.NMPC_STATUS_TOPIC,
                topics.MISSION_STATUS_TOPIC, topics.CLOCK_TOPIC]
        t0 = time.perf_counter()
        end = t0 + duration_s
        next_slow = t0
        next_path = t0
        while True:
            now = time.perf_counter()
            if now >= end:
                break
            owed = int((now - t0) * rate_hz) + 1 - published[ODOM]
            for _ in range(min(owed, MAX_BURST)):
                publish(ODOM)
            if now >= next_slow:
                for topic in slow:
                    publish(topic)
                next_slow += 1.0 / GRAPH_RATE_HZ
            if now >= next_path:
                publish(topics.PATH_TOPIC)
                next_path += PATH_PERIOD_S
            next_odom = t0 + published[ODOM] / rate_hz
            pause = min(next_odom, next_slow, end) - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
        elapsed = time.perf_counter() - t0
        for pub in pubs.values():
            pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        rss_end = rss_mb(proc.pid)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=STOP_TIMEOUT_S)
    finally:
        sampler.stop()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pub in pubs.values():
            node.destroy_publisher(pub)
    meta = read_metadata(bag_dir)
    recorded = {t['topic_metadata']['name']: int(t['message_count'])
                for t in meta['topics_with_message_count']}
    per_topic = {topic: {'published': n, 'recorded': recorded.get(topic, 0)}
                 for topic, n in published.items()}
    total_pub = sum(published.values())
    total_rec = sum(recorded.get(t, 0) for t in published)
    rss = [v for _, v in sampler.samples]
    series, next_t = [], 0.0
    for t, v in sampler.samples:
        if t >= next_t:
            series.append([round(t, 1), round(v, 1)])
            next_t += RSS_SERIES_PERIOD_S
    bag_bytes = sum(p.stat().st_size for p in bag_dir.iterdir())
    if keep is not None and total_pub != total_rec:
        keep.mkdir(parents=True, exist_ok=True)
        shutil.move(str(bag_dir), str(keep / bag_dir.name))
    else:
        shutil.rmtree(bag_dir)   # the bags are large: keep only the numbers
    return {
        'rate_hz': rate_hz,
        'achieved_hz': round(published[ODOM] / elapsed, 1),
        'duration_s': round(elapsed, 2),
        'published': total_pub,
        'recorded': total_rec,
        'lost': total_pub - total_rec,
        'max_rss_mb': round(max(rss), 1) if rss else None,
        'rss_load_start_mb': round(rss_start, 1) if rss_start else None,
        'rss_load_end_mb': round(rss_end, 1) if rss_end else None,
        'rss_series_mb': series,
        'bag_mb': round(bag_bytes / 2 ** 20, 1),
        'per_topic': per_topic,
    }


def start_bench_node(name: str):
    """rclpy on a ROS domain of the benchmarks' own (81-101, within ROS's safe 0-101 and apart
    from the tests' 1-80), this machine only; returns (node, domain, :func:`machine`)."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    domain = 81 + os.getpid() % 21
    info = machine()
    rclpy.init(domain_id=domain)
    return rclpy.create_node(name), domain, info


def machine() -> dict:
    """Where the numbers come from."""
    cpu = platform.processor() or ''
    try:
        with open('/proc/cpuinfo', encoding='ascii', errors='replace') as f:
            cpu = next((line.split(':', 1)[1].strip() for line in f
                        if line.startswith('model name')), cpu)
    except OSError:
        pass
    return {
        'cpu': cpu,
        'cores': os.cpu_count(),
        'load_average_at_start': [round(v, 2) for v in os.getloadavg()],
        'platform': platform.platform(),
        'python': platform.python_version(),
        'rmw': rclpy.get_rmw_implementation_identifier(),
        'date': datetime.datetime.now().isoformat(timespec='seconds'),
    }


def print_table(result: dict) -> None:
    print('| odom rate [Hz] | achieved [Hz] | duration [s] | published | recorded | lost '
          '| max RSS [MiB] | RSS load start / end [MiB] |')
    print('|---:|---:|---:|---:|---:|---:|---:|---:|')
    for r in result['runs']:
        print(f"| {r['rate_hz']:.0f} | {r['achieved_hz']:.0f} | {r['duration_s']:.1f} "
              f"| {r['published']} | {r['recorded']} | {r['lost']} | {r['max_rss_mb']} "
              f"| {r['rss_load_start_mb']} / {r['rss_load_end_mb']} |")
    print(f"\nmax sustained odometry rate without loss: {result['max_sustained_hz']} Hz"
          + (f" ({result['limited_by']})" if result.get('limited_by') else ''))


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=DEFAULT_DURATION_S,
                        help=f'seconds of the 1 kHz run (default {DEFAULT_DURATION_S:g})')
    parser.add_argument('--step-duration', type=float, default=DEFAULT_STEP_DURATION_S,
                        help='seconds of each stepped-up run (default '
                             f'{DEFAULT_STEP_DURATION_S:g})')
    parser.add_argument('--rates', type=float, nargs='*', default=list(DEFAULT_RATES_HZ),
                        help='odometry rates to step up through, Hz')
    parser.add_argument('--refine', type=int, default=DEFAULT_REFINEMENTS,
                        help='runs bisecting between the last rate without and the first '
                             f'with loss (default {DEFAULT_REFINEMENTS})')
    parser.add_argument('--odom-depth', type=int, default=ODOM_DEPTH,
                        help='history depth of the odometry publisher (default '
                             f'{ODOM_DEPTH}, the simulator\'s)')
    parser.add_argument('--keep-bags', type=Path, default=None, metavar='DIR',
                        help='move the bags of runs that lost messages here')
    parser.add_argument('--out', type=Path, default=RESULT_PATH, help='result JSON')
    args = parser.parse_args(argv)
    if not (args.duration > 0 and args.step_duration > 0 and all(r > 0 for r in args.rates)
            and args.refine >= 0 and args.odom_depth >= 1):
        print('recorder_bench: error: durations and rates must be > 0, --refine >= 0',
              file=sys.stderr)
        return 2
    node, domain, info = start_bench_node('recorder_bench')
    runs, limited_by = [], None
    try:
        with tempfile.TemporaryDirectory(prefix='recorder_bench_') as tmp:
            work = Path(tmp)
            steps = [(r, args.step_duration) for r in args.rates]
            schedule = [(BASE_RATE_HZ, args.duration)] + steps
            index, refinements = 0, 0
            ok_hz = fail_hz = None   # Hz: highest rate without loss, lowest rate with loss
            while schedule:
                rate, duration = schedule.pop(0)
                print(f'run {index}: odometry at {rate:.0f} Hz for {duration:g} s ...',
                      flush=True)
                run = run_once(node, rate, duration, domain, work, index, args.odom_depth,
                               args.keep_bags)
                index += 1
                runs.append(run)
                print(f"  achieved {run['achieved_hz']:.0f} Hz, published {run['published']},"
                      f" recorded {run['recorded']}, lost {run['lost']}, max RSS "
                      f"{run['max_rss_mb']} MiB", flush=True)
                if run['achieved_hz'] < REACHED_FRACTION * rate:
                    limited_by = (f'the publisher reached only {run["achieved_hz"]:.0f} of '
                                  f'{rate:.0f} Hz: the recorder limit is higher')
                    break
                if run['lost'] == 0:
                    ok_hz = rate if ok_hz is None else max(ok_hz, rate)
                else:
                    fail_hz = rate if fail_hz is None else min(fail_hz, rate)
                    limited_by = f'the recorder lost messages at {fail_hz:.0f} Hz'
                    schedule = []   # no further step up
                if (fail_hz is not None and ok_hz is not None and not schedule
                        and refinements < args.refine):
                    refinements += 1   # bisect geometrically between the two
                    schedule = [(round((ok_hz * fail_hz) ** 0.5, -1), args.step_duration)]
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    clean = [r['achieved_hz'] for r in runs if r['lost'] == 0]
    result = {'machine': info,
              'settings': {'compression': 'zstd', 'chunk_size_bytes': 768 * 1024,
                           'fsync_chunks': True, 'graph_topics_hz': GRAPH_RATE_HZ,
                           'odom_qos': f'reliable, volatile, keep_last {args.odom_depth}'},
              'runs': runs,
              'max_sustained_hz': round(max(clean)) if clean else None,
              'limited_by': limited_by}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + '\n', encoding='utf-8')
    print()
    print_table(result)
    print(f'\nwrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
