"""Graph benchmark: lockstep throughput of the default mission, separate processes vs composed.

Run as ``python bench/graph_bench.py`` (``make bench-graph``); this is a measurement, not a
test. The default mission (``config/default_world.yaml``, ``config/mission.yaml``) is flown
``--repeats`` times in each mode, the modes interleaved, each run exactly as ``make mission``
starts it (``python -m debris_bringup.launcher --no-plot``, the recorder included: it is part of
every run):

* ``separate``: one process per node (the default of ``make mission``);
* ``composed``: ``--composed``, the recorder and the nodes in one process on one
  SingleThreadedExecutor (``debris_bringup composed``);

plus any ``--modes`` given as ``name=launcher options`` (e.g. ``'view=--composed --view'``).
Measured from each run's bag (MCAP publish times: the writers' source timestamps,
one clock on this machine), over the flight itself: from the last publication of the initial
odometry (stamp 0; it is re-sent until the graph is up) to the odometry of the COMPLETE
instant (``mission_time_s``):

* steps per second (lockstep steps: odometry samples in the window) and the real-time factor
  (simulated mission time / flight wall time), ms per step;
* per hop, median and p90 over the steps: simulator -> planner (odometry published to the
  planner's ``/mission/status`` for it), planner -> NMPC (that status to the command answering
  the same odometry), NMPC -> simulator (the command to the next odometry); and the NMPC's own
  ``latency_ms`` / ``sync_wait_ms`` (``/nmpc/status``);
* the run's wall time (launcher start to exit, bring-up and metrics included) and the CPU time
  of all its processes (user + sys);
* bit-identity: the bag's odometry positions and commands equal the headless loop's
  (``debris_eval.headless.fly_mission``) up to COMPLETE, as ``test/system/test_graph.py``
  compares them.

Medians over the repetitions, and the ratio of each mode's median real-time factor to the
separate graph's. Writes ``bench/results/graph.json`` and prints the table of the README.
Timings are only meaningful on a quiet machine (the load average is recorded).
"""
from __future__ import annotations

import os

# one BLAS thread, as the nodes run (the launcher sets it for its nodes; the headless loop here)
for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import shlex  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
import numpy as np  # noqa: E402

from debris_analysis.recording import load_recording  # noqa: E402
from debris_bringup.config_files import config_file  # noqa: E402
from debris_core import topics  # noqa: E402
from debris_core.world import load_world  # noqa: E402
from debris_eval.headless import flight_metrics, fly_mission, load_mission_params  # noqa: E402
from machine import cpu_model  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RESULT_PATH = REPO / 'bench' / 'results' / 'graph.json'
MODES = {'separate': [], 'separate, single_threaded': ['--executor', 'single_threaded'],
         'composed': ['--composed']}
TIMEOUT_S = 600.0  # s, wall: one run's limit (the launcher's --timeout)


def machine_info() -> dict:
    """CPU, cores, load, versions, date."""
    import rclpy
    cpu = cpu_model()
    return {'cpu_model': cpu, 'cores': os.cpu_count(), 'python': platform.python_version(),
            'rclpy': getattr(rclpy, '__version__', None) or _version('rclpy'),
            'rmw': os.environ.get('RMW_IMPLEMENTATION', 'default'),
            'platform': platform.platform(), 'load_average': list(os.getloadavg()),
            'date': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')}


def _version(package: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version(package)
    except PackageNotFoundError:
        return None


def stamp_ns(header) -> int:
    """A header stamp in ns."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def read_times(bag_dir: Path) -> dict:
    """Per topic of the lockstep chain: (header stamp ns, publish time ns) of each message;
    the NMPC statuses' latency_ms and sync_wait_ms."""
    mcap_file = next(bag_dir.glob('*.mcap'))
    chain = {topics.ODOM_TOPIC: [], topics.MISSION_STATUS_TOPIC: [],
             topics.ACCEL_CMD_TOPIC: []}
    nmpc = {'latency_ms': [], 'sync_wait_ms': []}
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(
                topics=[*chain, topics.NMPC_STATUS_TOPIC], log_time_order=True):
            if channel.topic == topics.NMPC_STATUS_TOPIC:
                values = {kv.key: kv.value for kv in msg.status[0].values} if msg.status else {}
                for key in nmpc:
                    if key in values:
                        nmpc[key].append(float(values[key]))
            else:
                chain[channel.topic].append((stamp_ns(msg.header), int(message.publish_time)))
    return {'chain': chain, 'nmpc': nmpc}


def flight_timing(bag_dir: Path, t_end_s: float) -> dict:
    """Steps, wall time and hops of the flight in a bag (module doc)."""
    times = read_times(bag_dir)
    chain = times['chain']
    end_ns = round(t_end_s * 1e9)
    odom = {}
    for stamp, pub in chain[topics.ODOM_TOPIC]:
        odom[stamp] = pub  # the last publication of a stamp (the initial one is re-sent)
    first = min(odom)
    status = {s: p for s, p in chain[topics.MISSION_STATUS_TOPIC]}
    cmd = {s: p for s, p in chain[topics.ACCEL_CMD_TOPIC]}
    stamps = sorted(s for s in odom if first <= s <= end_ns)
    steps = len(stamps) - 1
    wall_s = (odom[stamps[-1]] - odom[first]) * 1e-9
    hops = {'sim_to_planner': [], 'planner_to_nmpc': [], 'nmpc_to_sim': []}
    for now, after in zip(stamps[1:-1], stamps[2:]):  # not the start (re-sent, awaited)
        if now in status and now in cmd:
            hops['sim_to_planner'].append((status[now] - odom[now]) * 1e-6)
            hops['planner_to_nmpc'].append((cmd[now] - status[now]) * 1e-6)
            hops['nmpc_to_sim'].append((odom[after] - cmd[now]) * 1e-6)
    sim_s = (stamps[-1] - first) * 1e-9
    out = {'steps': steps, 'flight_wall_s': wall_s, 'sim_time_s': sim_s,
           'steps_per_s': steps / wall_s, 'real_time_factor': sim_s / wall_s,
           'ms_per_step': wall_s / steps * 1e3}
    for name, values in [*hops.items(), *(('nmpc_' + k, v) for k, v in times['nmpc'].items())]:
        out[name + '_median_ms'] = float(np.median(values)) if values else None
        out[name + '_p90_ms'] = float(np.percentile(values, 90)) if values else None
    return out


def bit_identical(bag_dir: Path, flight) -> bool:
    """The bag's odometry positions and commands up to COMPLETE equal the headless loop's."""
    rec = load_recording(bag_dir)
    n = len(flight.t)
    return (len(rec.odom_p) >= n and len(rec.cmd_a) >= n - 1
            and np.array_equal(rec.odom_p[:n, :2], flight.x[:, :2])
            and np.array_equal(rec.cmd_a[:n - 1, :2], flight.cmd_u))


def fly(run_dir: Path, options: list[str]) -> dict:
    """One mission through the launcher (a child process); its wall and CPU time."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, '-m', 'debris_bringup.launcher', '--run-dir',
                           str(run_dir), '--no-plot', '--timeout', str(TIMEOUT_S), *options],
                          stdin=subprocess.DEVNULL, capture_output=True, text=True)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        raise SystemExit(f'graph_bench: the run {shlex.join(options) or "(separate)"} failed '
                         f'(exit {proc.returncode}): {proc.stderr.strip()[-500:]}')
    return {'run_wall_s': wall, 'run_cpu_s': cpu}


def median(runs: list[dict], key: str) -> float | None:
    values = [r[key] for r in runs if r.get(key) is not None]
    return float(np.median(values)) if values else None


def table(result: dict) -> str:
    """The markdown table of the README."""
    lines = ['| mode | real-time factor | steps/s | ms/step | hops sim->planner / planner->'
             'NMPC / NMPC->sim, median ms | NMPC latency / sync wait, median ms | run wall / '
             'CPU s | vs separate | bit-identical to headless |',
             '|---|---|---|---|---|---|---|---|---|']
    for name, mode in result['modes'].items():
        m = mode['median']
        lines.append(
            f'| {name} | {m["real_time_factor"]:.1f}x | {m["steps_per_s"]:.0f} | '
            f'{m["ms_per_step"]:.2f} | {m["sim_to_planner_median_ms"]:.2f} / '
            f'{m["planner_to_nmpc_median_ms"]:.2f} / {m["nmpc_to_sim_median_ms"]:.2f} | '
            f'{m["nmpc_latency_ms_median_ms"]:.2f} / {m["nmpc_sync_wait_ms_median_ms"]:.2f} | '
            f'{m["run_wall_s"]:.1f} / {m["run_cpu_s"]:.1f} | {mode["ratio_to_separate"]:.2f} | '
            f'{mode["bit_identical_runs"]}/{len(mode["runs"])} |')
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Fly the modes, write the result file, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3, help='runs per mode (default 3)')
    parser.add_argument('--modes', nargs='*', default=[], metavar='NAME=OPTIONS',
                        help='more modes: a name and the launcher options, e.g. '
                             '"view=--composed --view"')
    parser.add_argument('--out', type=Path, default=RESULT_PATH)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error('--repeats must be >= 1')
    modes = dict(MODES)
    for spec in args.modes:
        name, sep, options = spec.partition('=')
        if not sep or not name:
            parser.error(f'--modes {spec!r}: must be NAME=OPTIONS')
        modes[name] = shlex.split(options)
    info = machine_info()
    world = load_world(config_file('default_world.yaml'))
    params = load_mission_params(config_file('mission.yaml'))
    flight = fly_mission(world, params)
    headless = flight_metrics(flight, params.planner.capture_radius_m)
    t_end = headless['mission_time_s']
    runs: dict[str, list[dict]] = {name: [] for name in modes}
    with tempfile.TemporaryDirectory(prefix='graph_bench_') as tmp:
        for i in range(args.repeats):
            for name, options in modes.items():  # interleaved: the load drifts alike
                run_dir = Path(tmp) / f'{name}_{i}'
                timing = fly(run_dir, options)
                metrics = json.loads((run_dir / 'metrics.json').read_text())
                timing.update(flight_timing(run_dir / 'bag', metrics['mission_time_s']))
                timing['bit_identical'] = bool(
                    metrics['success'] and metrics['mission_time_s'] == t_end
                    and bit_identical(run_dir / 'bag', flight))
                timing['load_average_1m'] = os.getloadavg()[0]
                runs[name].append(timing)
                print(f'{name} {i + 1}/{args.repeats}: {timing["real_time_factor"]:.1f}x real '
                      f'time, {timing["ms_per_step"]:.2f} ms/step, bit-identical '
                      f'{timing["bit_identical"]}', flush=True)
    keys = [k for k in runs['separate'][0] if isinstance(runs['separate'][0][k], float)]
    result = {'machine': info, 'load_average_end': list(os.getloadavg()),
              'mission': {'world': 'config/default_world.yaml', 'params': 'config/mission.yaml',
                          'mission_time_s': t_end, 'recorder': 'included (every run records)'},
              'repeats': args.repeats, 'modes': {}}
    for name, options in modes.items():
        result['modes'][name] = {'options': options, 'runs': runs[name],
                                 'median': {k: median(runs[name], k) for k in keys},
                                 'bit_identical_runs': sum(r['bit_identical']
                                                           for r in runs[name])}
    base = result['modes']['separate']['median']['real_time_factor']
    for mode in result['modes'].values():
        mode['ratio_to_separate'] = mode['median']['real_time_factor'] / base
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1, allow_nan=False) + '\n', encoding='utf-8')
    print(table(result))
    print(f'load average {info["load_average"]} -> {result["load_average_end"]}; wrote '
          f'{args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
