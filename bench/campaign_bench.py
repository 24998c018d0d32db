"""Monte Carlo campaign: every method and ordering over K seeded random worlds, in parallel.

Run as ``python bench/campaign_bench.py --worlds 500 --seed 1`` (``make bench-campaign``); this
is a measurement, not a test. World ``i`` is ``debris_core.generator.generate_world(seed, i)``
(targets uniform in the 10 m x 10 m field, spheres between them, no overlap). Each world is
evaluated by ``debris_eval.baselines.campaign_world`` in the headless mission loop (the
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
from typing import Callable, Iterable, Iterator  # noqa: E402

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from debris_core.generator import GeneratorConfig  # noqa: E402
from debris_eval.baselines import (CampaignTask, campaign_world, METHODS,  # noqa: E402
                                   ORDERINGS)
from debris_eval.headless import (load_mission_params, STATE_FAILED,  # noqa: E402
                                  STATE_TIMEOUT)
from debris_queue.ordering import polygon_order, tour_length, tsp_order  # noqa: E402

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
SUCCESS_TARGET = 0.99  # issue 5: apf_mpc succeeds in >= 99 % of the worlds A* can solve
TOUR_STUDY_SIZES = (10, 20, 50)  # points per random set of the tour-length study
TOUR_STUDY_BUDGET_S = 0.25  # s, fast-tsp local-search budget per set above 20 points
METHOD_LABELS = {'apf': 'paper APF + PD', 'astar': 'grid A* + NMPC',
                 'apf_mpc': 'APF-MPC (graph)'}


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


# ---------------------------------------------------------------- aggregation

def stats(values: Iterable[float]) -> dict:
    """median, p95, mean, min, max and count of finite values (None when empty)."""
    a = np.array([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    if a.size == 0:
        return {'count': 0, 'median': None, 'p95': None, 'mean': None, 'min': None,
                'max': None}
    return {'count': int(a.size), 'median': float(np.median(a)),
            'p95': float(np.percentile(a, 95.0)), 'mean': float(np.mean(a)),
            'min': float(np.min(a)), 'max': float(np.max(a))}


def failure_kinds(summaries: list[dict]) -> dict:
    """Counts of failed missions by kind (collision, planner failure, timeout, other)."""
    kinds: dict[str, int] = {}
    for s in summaries:
        if s['success']:
            continue
        if s['collisions']:
            kind = 'collision'
        elif s['state'] == STATE_FAILED:
            kind = 'planning failed'
        elif s['state'] == STATE_TIMEOUT:
            kind = 'timeout'
        else:
            kind = 'other'
        kinds[kind] = kinds.get(kind, 0) + 1
    return kinds


def aggregate(records: list[dict]) -> dict:
    """The campaign.json ``methods``, ``planners``, ``orderings`` and criterion blocks."""
    n = len(records)
    methods = {}
    for m in METHODS:
        runs = [r['methods'][m] for r in records]
        ok = [s for s in runs if s['success']]
        methods[m] = {
            'label': METHOD_LABELS[m],
            'success_rate': len(ok) / n if n else None,
            'successes': len(ok),
            'collision_rate': sum(1 for s in runs if s['collisions']) / n if n else None,
            'failures': failure_kinds(runs),
            'delta_v_mps': stats(s['delta_v_mps'] for s in ok),
            'mission_time_s': stats(s['mission_time_s'] for s in ok),
            'path_length_m': stats(s['path_length_m'] for s in ok),
            'min_clearance_m': stats(s['min_clearance_m'] for s in runs),
            'compute_time_s': stats(s['compute_time_s'] for s in runs),
            'compute_time_per_leg_max_s': stats(s['compute_time_per_leg_max_s'] for s in runs),
            'delta_v_over_lower_bound': stats(
                s['delta_v_mps'] / s['delta_v_lower_bound_mps'] for s in ok
                if s['delta_v_lower_bound_mps']),
        }
    both = [r for r in records if r['methods']['apf_mpc']['success']
            and r['methods']['astar']['success']]
    paired = {'worlds': len(both)}
    for m in ('apf_mpc', 'astar'):
        paired[m] = {'delta_v_mps': stats(r['methods'][m]['delta_v_mps'] for r in both),
                     'mission_time_s': stats(r['methods'][m]['mission_time_s'] for r in both)}
    feasible = [r for r in records if r['astar_feasible']]
    met = sum(r['methods']['apf_mpc']['success'] for r in feasible)
    criterion = {
        'astar_feasible_worlds': len(feasible),
        'apf_mpc_successes_there': int(met),
        'apf_mpc_success_rate_there': met / len(feasible) if feasible else None,
        'target': SUCCESS_TARGET,
        'met': bool(feasible) and met / len(feasible) >= SUCCESS_TARGET,
        'apf_mpc_success_where_astar_infeasible': stats(
            float(r['methods']['apf_mpc']['success']) for r in records
            if not r['astar_feasible'])['mean'],
    }
    planners = {}
    for name in records[0]['planners'] if records else ():
        rates = [r['planners'][name] for r in records]
        legs = sum(x['legs'] for x in rates)
        planners[name] = {
            'leg_failure_rate': 1.0 - sum(x['legs_ok'] for x in rates) / legs if legs else None,
            'mission_failure_rate': 1.0 - sum(x['all_ok'] for x in rates) / n if n else None,
            'legs': legs,
        }
    orderings = {}
    flown = [r for r in records
             if all(r['orderings'][o].get('flight', {}).get('success') for o in ORDERINGS)]
    for o in ORDERINGS:
        entries = [r['orderings'][o] for r in records]
        best = [min(r['orderings'][p]['tour_length_m'] for p in ORDERINGS) for r in records]
        orderings[o] = {
            'tour_length_m': stats(e['tour_length_m'] for e in entries),
            'planned_tour_length_m': stats(e['planned_tour_length_m'] for e in entries),
            'tour_length_over_tsp': stats(
                e['tour_length_m'] / r['orderings']['tsp']['tour_length_m']
                for e, r in zip(entries, records)),
            'differs_from_polygon_rate': sum(
                e['order'] != r['orderings']['polygon']['order']
                for e, r in zip(entries, records)) / n if n else None,
            'success_rate': sum(bool(e.get('flight', {}).get('success')) for e in entries) / n
            if n else None,
            'delta_v_mps_all_orderings_succeeded': stats(
                r['orderings'][o]['flight']['delta_v_mps'] for r in flown),
            'mission_time_s_all_orderings_succeeded': stats(
                r['orderings'][o]['flight']['mission_time_s'] for r in flown),
            'shortest_of_the_three_rate': sum(
                e['tour_length_m'] <= b + 1e-9 for e, b in zip(entries, best)) / n if n else None,
        }
    orderings['worlds_all_orderings_succeeded'] = len(flown)
    return {'methods': methods, 'paired_apf_mpc_astar': paired, 'criterion': criterion,
            'planners': planners, 'orderings': orderings}


def tour_length_study(seed: int, sets: int) -> dict:
    """Polygon tour length over the (near-)optimal tsp tour on random sets of 10/20/50 points."""
    out = {}
    for n in TOUR_STUDY_SIZES:
        rng = np.random.default_rng([seed, n])
        ratios = []
        for _ in range(sets):
            pts = 10.0 * rng.random((n, 2))
            ratios.append(tour_length(pts[polygon_order(pts)])
                          / tour_length(pts[tsp_order(pts, time_budget_s=TOUR_STUDY_BUDGET_S)]))
        out[str(n)] = {'sets': sets, 'polygon_over_tsp': stats(ratios),
                       'tsp_exact': n <= 20}
    return out


# ---------------------------------------------------------------- report

def _f(value, digits: int = 3) -> str:
    if value is None:
        return '-'
    if isinstance(value, float):
        return f'{value:.{digits}f}'
    return str(value)


def _steal_note(steal: float | None) -> str:
    return '' if steal is None else f' ({100 * steal:.0f} % of the CPU time stolen by the host)'


def format_tables(result: dict) -> str:
    """Markdown tables of the campaign (methods, criterion, planners, orderings)."""
    lines = [f'Campaign: {result["worlds"]} worlds, seed {result["seed"]}, '
             f'{result["generator"]["n_targets"]} targets + '
             f'{result["generator"]["n_obstacles"]} spheres per world, '
             f'{result["executor"]} executor x {result["workers"]}, '
             f'{result["wall_time_s"]:.0f} s wall'
             + _steal_note(result['machine'].get('cpu_steal_fraction')), '',
             '| method | success | collisions | delta-v median / p95 (m/s) | '
             'delta-v / bound (median) | mission time median / p95 (s) | '
             'compute per mission median / p95 (s) |',
             '|---|---|---|---|---|---|---|']
    for m, v in result['methods'].items():
        lines.append(
            f'| {v["label"]} | {100 * v["success_rate"]:.1f} % | '
            f'{100 * v["collision_rate"]:.1f} % | {_f(v["delta_v_mps"]["median"])} / '
            f'{_f(v["delta_v_mps"]["p95"])} | {_f(v["delta_v_over_lower_bound"]["median"], 2)} | '
            f'{_f(v["mission_time_s"]["median"], 1)} / {_f(v["mission_time_s"]["p95"], 1)} | '
            f'{_f(v["compute_time_s"]["median"], 2)} / {_f(v["compute_time_s"]["p95"], 2)} |')
    c = result['criterion']
    lines += ['', f'APF-MPC success where grid A* finds every leg: '
              f'{c["apf_mpc_successes_there"]}/{c["astar_feasible_worlds"]} = '
              f'{100 * (c["apf_mpc_success_rate_there"] or 0):.1f} % '
              f'(target {100 * c["target"]:.0f} %: {"met" if c["met"] else "NOT met"})', '',
              '| planner (waypoint to waypoint) | leg failure rate | mission failure rate |',
              '|---|---|---|']
    for name, v in result['planners'].items():
        lines.append(f'| {name} | {100 * v["leg_failure_rate"]:.1f} % | '
                     f'{100 * v["mission_failure_rate"]:.1f} % |')
    o = result['orderings']
    lines += ['', f'Orderings (apf_mpc flown; delta-v over the '
              f'{o["worlds_all_orderings_succeeded"]} worlds where all three succeeded):', '',
              '| ordering | tour length median (m) | / tsp (mean) | planned length median (m) | '
              'differs from polygon | success | delta-v median (m/s) |',
              '|---|---|---|---|---|---|---|']
    for name in ORDERINGS:
        v = o[name]
        lines.append(
            f'| {name} | {_f(v["tour_length_m"]["median"], 2)} | '
            f'{_f(v["tour_length_over_tsp"]["mean"])} | '
            f'{_f(v["planned_tour_length_m"]["median"], 2)} | '
            f'{100 * v["differs_from_polygon_rate"]:.1f} % | {100 * v["success_rate"]:.1f} % | '
            f'{_f(v["delta_v_mps_all_orderings_succeeded"]["median"])} |')
    study = result.get('tour_length_study') or {}
    if study:
        lines += ['', '| points | polygon / tsp tour length, mean (p95) |', '|---|---|']
        for n, v in study.items():
            lines.append(f'| {n} | {_f(v["polygon_over_tsp"]["mean"])} '
                         f'({_f(v["polygon_over_tsp"]["p95"])}) |')
    return '\n'.join(lines)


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
    parser.add_argument('--out', default=str(RESULT_PATH))
    parser.add_argument('--details', default=str(DETAILS_PATH),
                        help="per-world records (compact JSON); '' to skip")
    parser.add_argument('--no-progress', action='store_true')
    args = parser.parse_args(argv)
    if args.worlds < 1:
        parser.error('--worlds must be >= 1')
    if args.seed < 0:
        parser.error('--seed must be >= 0')
    params = load_mission_params(args.params)
    gen = GeneratorConfig(n_targets=args.targets, n_obstacles=args.obstacles)
    tasks = [CampaignTask(args.seed, i, gen, params, fly_orderings=not args.no_orderings)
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
