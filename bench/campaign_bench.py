"""Monte Carlo campaign: every method and ordering over K seeded random worlds, in parallel.

Run as ``python bench/campaign_bench.py --worlds 500 --seed 1`` (``make bench-campaign``); this
is a measurement, not a test. World ``i`` is ``debris_core.generator.generate_world(seed, i)``
(targets uniform in the 10 m x 10 m field, spheres between them, no overlap). Each world is
evaluated by ``debris_eval.campaign.campaign_world`` in the headless mission loop (the
graph's cores without DDS): the integrated APF-MPC of the mission graph, grid A* flown by the
same NMPC and the paper's APF flown by a PD tracker, all in the polygon order; the waypoint-
to-waypoint planner rates (paper APF, plan_leg's descent alone, plan_leg complete, grid A*);
and the apf_mpc mission flown in the tsp and tsp_obstacle orders.

Executors (``--executor``): ``process`` (default), a ``concurrent.futures`` process pool over
the machine's cores; ``dask``, a ``dask.distributed`` client, on a ``LocalCluster`` of
``--workers`` single-threaded processes or on an existing scheduler (``--dask-address``),
which is how a campaign of 10^5 worlds goes to many machines. Both run the same picklable
task per world and give identical records (a world's result depends only on its seed and
index). Writes ``bench/results/campaign.json`` (aggregates) and
``bench/results/campaign_worlds.json`` (one record per world) and prints the tables.
"""
from __future__ import annotations

import os

# one thread per worker process: the problems are tiny, threads only contend for the cores
for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import concurrent.futures  # noqa: E402
import dataclasses  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import multiprocessing  # noqa: E402
from pathlib import Path  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from typing import Callable, Iterator  # noqa: E402

from tqdm import tqdm  # noqa: E402

from debris_core.config import ConfigError  # noqa: E402
from debris_core.generator import GeneratorConfig  # noqa: E402
from debris_eval.campaign import (aggregate, CAMPAIGN_METHODS, CampaignTask,  # noqa: E402
                                  campaign_world, format_tables, stats, tour_length_study)
from debris_eval.methods import METHODS  # noqa: E402
from debris_eval.headless import load_mission_params  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RESULT_PATH = REPO / 'bench' / 'results' / 'campaign.json'
DETAILS_PATH = REPO / 'bench' / 'results' / 'campaign_worlds.json'
DEFAULT_WORLDS = 500
DEFAULT_SEED = 1
# Targets and spheres per world: 4 and 6, not the default world's 6 and 9. Measured on this
# 2-core machine (the first 8 worlds of seed 1, one worker): one world (3 to 5 NMPC flights +
# planner rates) costs 2.5 s CPU with 4/6 and 3.6 s with 6/9, so 500 worlds take ~11 min vs
# ~16 min on 2 cores (see the README).
DEFAULT_TARGETS = 4
DEFAULT_OBSTACLES = 6


# ---------------------------------------------------------------- executors

def run_process(tasks: list[CampaignTask], workers: int) -> Iterator[dict]:
    """Evaluate the tasks on a process pool of ``workers``; yield records as they finish."""
    ctx = multiprocessing.get_context('spawn')  # no forked CasADi/BLAS state in the workers
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(campaign_world, task) for task in tasks]
        for future in concurrent.futures.as_completed(futures):
            yield future.result()


def run_dask(tasks: list[CampaignTask], workers: int,
             address: str | None = None) -> Iterator[dict]:
    """Evaluate the tasks with dask.distributed (LocalCluster unless ``address`` is given)."""
    from dask.distributed import as_completed, Client, LocalCluster

    cluster = None
    if address is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        futures = client.map(campaign_world, tasks, pure=False)
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


EXECUTORS: dict[str, Callable[..., Iterator[dict]]] = {'process': run_process,
                                                       'dask': run_dask}


def run_campaign(tasks: list[CampaignTask], executor: str = 'process', workers: int = 2,
                 address: str | None = None, progress: bool = True) -> list[dict]:
    """Evaluate every task with the named executor; records sorted by world index."""
    if executor not in EXECUTORS:
        raise ValueError(f'unknown executor {executor!r}; known: {sorted(EXECUTORS)}')
    if workers < 1:
        raise ValueError(f'workers must be >= 1, got {workers}')
    if executor == 'dask':
        stream = run_dask(tasks, workers, address)
    else:
        stream = run_process(tasks, workers)
    records = []
    ok = 0  # apf_mpc successes so far
    bar = tqdm(total=len(tasks), unit='world', disable=not progress, dynamic_ncols=True)
    try:
        for record in stream:
            records.append(record)
            ok += bool(record['methods']['apf_mpc']['success'])
            bar.update(1)
            bar.set_postfix_str(f'apf_mpc ok {ok}/{len(records)}')
    finally:
        bar.close()
    return sorted(records, key=lambda r: r['index'])


# ---------------------------------------------------------------- machine state

def cpu_ticks() -> list[int] | None:
    """The aggregate CPU tick counters of ``/proc/stat`` (Linux); None where there are none."""
    try:
        with open('/proc/stat', encoding='ascii') as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != 'cpu' or len(fields) < 9:
        return None
    return [int(v) for v in fields[1:9]]  # user nice system idle iowait irq softirq steal


def steal_fraction(before: list[int] | None, after: list[int] | None) -> float | None:
    """Share of the CPU time the hypervisor gave to other guests between two readings."""
    if before is None or after is None:
        return None
    total = sum(after) - sum(before)
    return (after[7] - before[7]) / total if total > 0 else None


# ---------------------------------------------------------------- command line

def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--worlds', type=int, default=DEFAULT_WORLDS,
                        help=f'worlds per method (default {DEFAULT_WORLDS})')
    parser.add_argument('--seed', type=int, default=DEFAULT_SEED, help='campaign seed')
    parser.add_argument('--executor', choices=sorted(EXECUTORS), default='process')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                        help='worker processes (default: the machine\'s cores)')
    parser.add_argument('--dask-address', default=None,
                        help='scheduler address of an existing Dask cluster (dask executor)')
    parser.add_argument('--targets', type=int, default=DEFAULT_TARGETS)
    parser.add_argument('--obstacles', type=int, default=DEFAULT_OBSTACLES)
    parser.add_argument('--no-orderings', action='store_true',
                        help='do not fly the tsp and tsp_obstacle orders')
    parser.add_argument('--tour-sets', type=int, default=30,
                        help='random sets per size in the tour-length study (0: skip)')
    parser.add_argument('--params', default=str(REPO / 'config' / 'mission.yaml'))
    parser.add_argument('--baseline-params', default=str(REPO / 'config' / 'paper.yaml'),
                        help='parameters of the paper-configuration methods (astar, '
                             'apf_mpc_paper)')
    parser.add_argument('--out', default=str(RESULT_PATH))
    parser.add_argument('--details', default=str(DETAILS_PATH),
                        help="per-world records (compact JSON); '' to skip")
    parser.add_argument('--no-progress', action='store_true')
    parser.add_argument('--methods', nargs='+', default=list(CAMPAIGN_METHODS),
                        choices=list(METHODS), help='methods flown per world')
    parser.add_argument('--optimum-worlds', type=int, default=100,
                        help='worlds (spread over the campaign) that also get the '
                             'minimum-fuel optimum (0: none)')
    args = parser.parse_args(argv)
    if args.worlds < 1:
        parser.error('--worlds must be >= 1')
    if args.seed < 0:
        parser.error('--seed must be >= 0')
    try:
        params = load_mission_params(args.params)
        baseline = load_mission_params(args.baseline_params)
    except ConfigError as exc:  # a user's file: one line, exit 2
        print(f'campaign_bench: error: {exc}', file=sys.stderr)
        return 2
    gen = GeneratorConfig(n_targets=args.targets, n_obstacles=args.obstacles)
    every = max(1, args.worlds // args.optimum_worlds) if args.optimum_worlds > 0 else 0
    tasks = [CampaignTask(args.seed, i, gen, params, baseline=baseline,
                          fly_orderings=not args.no_orderings, methods=tuple(args.methods),
                          optimum=bool(every) and i % every == 0
                          and i // every < args.optimum_worlds)
             for i in range(args.worlds)]
    wall0, cpu0, ticks0 = time.perf_counter(), time.process_time(), cpu_ticks()
    records = run_campaign(tasks, args.executor, args.workers, args.dask_address,
                           progress=not args.no_progress)
    wall = time.perf_counter() - wall0
    steal = steal_fraction(ticks0, cpu_ticks())
    study = tour_length_study(args.seed, args.tour_sets) if args.tour_sets > 0 else {}
    result = {
        'worlds': args.worlds,
        'seed': args.seed,
        'generator': dataclasses.asdict(gen),
        'executor': args.executor,
        'workers': args.workers,
        'wall_time_s': wall,
        'worker_cpu_time_s': float(sum(r['cpu_s'] for r in records)),
        'worker_cpu_time_per_world_s': stats(r['cpu_s'] for r in records),
        'main_cpu_time_s': time.process_time() - cpu0,
        **aggregate(records),
        'tour_length_study': study,
        'machine': {'python': sys.version.split()[0], 'platform': platform.platform(),
                    'cpus': os.cpu_count(),
                    'cpu_steal_fraction': steal},  # of the campaign's wall time, VM hosts
        'date': datetime.datetime.now().isoformat(timespec='seconds'),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + '\n')
    print(format_tables(result))
    print(f'\nwrote {out}')
    if args.details:
        details = Path(args.details)
        details.parent.mkdir(parents=True, exist_ok=True)
        details.write_text(json.dumps({'worlds': args.worlds, 'seed': args.seed,
                                       'records': records}, separators=(',', ':')) + '\n')
        print(f'wrote {details}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
