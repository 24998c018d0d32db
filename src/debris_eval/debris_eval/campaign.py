"""Monte Carlo campaigns: one generated world's record (:func:`campaign_world`) and the aggregates.

:func:`campaign_world` evaluates every method of :mod:`debris_eval.methods` and every
ordering of ``debris_queue.ordering`` (:data:`ORDERING_METHODS`) on one world of
``debris_core.generator.generate_world``; its JSON-ready record depends on nothing but the
:class:`CampaignTask`, so any executor (a process pool, a Dask cluster) gives the same
records. :func:`aggregate` turns the records into the ``campaign.json`` blocks (rates,
statistics, the success criterion), :func:`tour_length_study` compares the polygon tour with
the tsp one on random point sets, and :func:`format_tables` prints the result as Markdown.
The bench script (``bench/campaign_bench.py``) parses the arguments, runs the executors,
times the campaign and writes the files.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import time
from typing import Iterable

import numpy as np

from debris_core.generator import GeneratorConfig, generate_world
from debris_eval.grid_astar import GridAstar, GridConfig
from debris_eval.headless import MissionParams, STATE_FAILED, STATE_TIMEOUT
from debris_eval.methods import BASELINE_METHODS, method_metrics, METHODS, paper_configuration
from debris_eval.optimum import flights_optimum
from debris_eval.paper_apf import paper_apf_plan
from debris_queue.ordering import (mission_sequence, obstacle_cost_matrix, ORDERING_METHODS,
                                   polygon_order, tour_cost, tour_length, tsp_order)
from nmpc_controller.solver import NmpcSolver

REASON_CHARS = 160  # failure reasons are cut to this length in campaign records
SUCCESS_TARGET = 0.99  # issue 5: apf_mpc succeeds in >= 99 % of the worlds A* can solve
TOUR_STUDY_SIZES = (10, 20, 50)  # points per random set of the tour-length study
TOUR_STUDY_BUDGET_S = 0.25  # s, fast-tsp local-search budget per set above 20 points
# flown by default (apf_mpc_paper: bench-paper, or --methods): the cost of a world
CAMPAIGN_METHODS = ('apf', 'astar', 'astar_fuel', 'apf_mpc')
METHOD_LABELS = {'apf': 'paper APF + PD', 'astar': 'grid A* + NMPC (paper configuration)',
                 'apf_mpc_paper': 'APF-MPC (paper configuration)',
                 'astar_fuel': 'grid A* + fuel-optimal NMPC',
                 'apf_mpc': 'APF-MPC (graph: fuel-optimal NMPC)'}


@dataclass(frozen=True)
class CampaignTask:
    """One world of a Monte Carlo campaign (picklable: sent to worker processes)."""

    seed: int
    """Campaign seed."""
    index: int
    """World index: the world is ``generate_world(seed, index, generator)``."""
    generator: GeneratorConfig
    """How the world is drawn."""
    params: MissionParams
    """Mission parameters (config/mission.yaml)."""
    baseline: MissionParams | None = None
    """Parameters of the paper-configuration methods (config/paper.yaml; None:
    ``paper_configuration(params)``)."""
    grid: GridConfig = field(default_factory=GridConfig)
    """A* grid tuning."""
    fly_orderings: bool = True
    """Also fly the apf_mpc mission in the tsp and tsp_obstacle orders (when they differ)."""
    optimum: bool = False
    """Also compute the minimum-fuel optimum (rest-to-rest legs) at apf_mpc's mission time."""
    methods: tuple[str, ...] = CAMPAIGN_METHODS
    """The methods flown (apf_mpc always, and astar for the paired comparison)."""

    def __post_init__(self) -> None:
        """Known methods, apf_mpc and astar among them."""
        unknown = sorted(set(self.methods) - set(METHODS))
        if unknown or not {'apf_mpc', 'astar'} <= set(self.methods):
            raise ValueError(f'CampaignTask.methods: {list(self.methods)} must be methods of '
                             f'{list(METHODS)} including apf_mpc and astar')


def campaign_world(task: CampaignTask) -> dict:
    """Evaluate every method and ordering on one generated world; a JSON-ready record.

    Planner rates use the legs of the polygon tour from waypoint to waypoint: the paper's
    ``plan_paper``, ``plan_leg``'s goal-scaled descent alone (``reached`` without the escape)
    and ``plan_leg`` complete, and grid A* (``astar_feasible``: every leg found). Flights:
    every method of :data:`METHODS` in the polygon order, and ``apf_mpc`` in the ``tsp`` and
    ``tsp_obstacle`` orders (an order equal to an already flown one reuses that flight: the
    loop is deterministic). One NMPC solver is built per world and controller configuration:
    the first flight of each (``apf_mpc``, ``apf_mpc_paper``) uses it fresh, so it is
    bit-identical to a graph run; the later flights reuse it after ``reset()`` (round-off
    differences only, see :func:`debris_eval.methods.fly_apf_mpc`). A world's record depends
    on nothing but the task, whichever process or machine evaluates it.
    """
    cpu0 = time.process_time()
    params = task.params
    if task.generator.dim != 2:
        raise ValueError('campaign worlds must be 2D: the paper\'s polygon ordering, the '
                         'baseline every method flies, is defined in 2D only')
    world = generate_world(task.seed, task.index, task.generator)
    centers, radii = world.obstacle_centers, world.obstacle_radii
    points = np.vstack([world.dock[None], world.targets])
    orders = {'polygon': mission_sequence(world.dock, world.targets, 'polygon')}
    poly = orders['polygon']
    cycle = [0] + [i + 1 for i in poly]
    tour_pairs = list(zip(cycle, cycle[1:] + [0]))

    plans: dict = {}
    wall0 = time.perf_counter()
    cost = obstacle_cost_matrix(points, centers, radii, params.planner.apf, directed=tour_pairs,
                                results=plans)
    matrix_s = time.perf_counter() - wall0
    leg_results = [plans[pair] for pair in tour_pairs]
    paper = paper_apf_plan(world, params, poly)
    grid = GridAstar(world, task.grid)
    astar_ok = [grid(points[i], points[j], centers, radii).path is not None
                for i, j in tour_pairs]
    planners = {
        'paper_apf': _rate(paper.reached),
        'plan_leg_descent_only': _rate([r.reached and not r.used_escape
                                        for r in leg_results]),
        'plan_leg': _rate([r.reached for r in leg_results]),
        'astar_grid': _rate(astar_ok),
    }
    orders['tsp'] = mission_sequence(world.dock, world.targets, 'tsp')
    orders['tsp_obstacle'] = mission_sequence(world.dock, world.targets, 'tsp_obstacle',
                                              cost=cost)

    baseline = task.baseline if task.baseline is not None else paper_configuration(params)
    solver = NmpcSolver(params.controller.nmpc, world.dim)
    baseline_solver = NmpcSolver(baseline.controller.nmpc, world.dim)
    methods = {}
    flights: dict[tuple[int, ...], dict] = {}
    base = orders[params.queue.ordering] if params.queue.ordering in orders else poly
    # each solver's first flight is its fresh one (apf_mpc, apf_mpc_paper)
    flown = {}
    for method in (m for m in ('apf_mpc', 'astar_fuel', 'apf_mpc_paper', 'astar', 'apf')
                   if m in task.methods):
        metrics, flown[method] = method_metrics(
            method, world, params, base, grid, paper if base == poly else None,
            baseline_solver if method in BASELINE_METHODS else solver, baseline=baseline)
        methods[method] = _summary(metrics)
        if method == 'apf_mpc':
            flights[tuple(base)] = methods[method]
    optimum = None
    if task.optimum and methods['apf_mpc']['success']:
        guesses = [flown[m] for m in ('apf_mpc', 'astar_fuel') if m in methods
                   and methods[m]['success']]
        wall0 = time.perf_counter()
        try:
            opt = flights_optimum(world, guesses, methods['apf_mpc']['mission_time_s'],
                                  params.sim.a_max, detours=False)
            optimum = {'rest_mps': opt.delta_v_mps, 'solved': opt.solved,
                       'starts': opt.starts, 'compute_s': time.perf_counter() - wall0}
        except ValueError as exc:
            optimum = {'rest_mps': None, 'reason': str(exc)[:REASON_CHARS]}
    ordering = {}
    for name in ORDERING_METHODS:
        order = orders[name]
        cyc = [0] + [i + 1 for i in order]
        entry = {'order': [int(i) for i in order],
                 'tour_length_m': tour_length(points[cyc]),
                 'planned_tour_length_m': tour_cost(cyc, cost)}
        key = tuple(order)
        if key not in flights and task.fly_orderings:
            metrics, _ = method_metrics('apf_mpc', world, params, order,
                                        solver=solver)
            flights[key] = _summary(metrics)
        if key in flights:
            entry['flight'] = flights[key]
        ordering[name] = entry
    return {
        'seed': task.seed, 'index': task.index,
        'n_targets': len(world.targets), 'n_obstacles': len(radii),
        'astar_feasible': all(astar_ok),
        'planners': planners,
        'methods': methods,
        'orderings': ordering,
        'optimum': optimum,
        'obstacle_matrix_s': matrix_s,
        'cpu_s': time.process_time() - cpu0,
    }


def _rate(flags: list[bool]) -> dict:
    return {'legs': len(flags), 'legs_ok': int(sum(flags)), 'all_ok': bool(all(flags))}


def _summary(metrics: dict) -> dict:
    """The per-world numbers a campaign aggregates (a small subset of the metrics dict)."""
    head = metrics.get('headless', {})
    bound = metrics.get('flown_path_bound', {})
    return {
        'success': bool(metrics['success']),
        'state': head.get('state'),
        'reason': str(head.get('reason', ''))[:REASON_CHARS],
        'targets_visited': metrics['targets_visited'],
        'targets_total': metrics['targets_total'],
        'collisions': metrics['collisions'],
        'min_clearance_m': metrics['min_clearance_m'],
        'delta_v_mps': metrics['delta_v_mps'],
        'path_length_m': metrics['path_length_m'],
        'mission_time_s': metrics['mission_time_s'],
        'compute_time_s': head.get('compute_time_mission_s'),
        'compute_time_per_leg_max_s': max(head.get('compute_time_per_leg_s') or [0.0]),
        'legs_used_escape': head.get('legs_used_escape', 0),
        'rest_to_rest_mps': bound.get('rest_to_rest_mps'),
    }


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
    for m in (m for m in METHODS if records and m in records[0]['methods']):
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
            'delta_v_over_flown_path_bound': stats(
                s['delta_v_mps'] / s['rest_to_rest_mps'] for s in ok
                if s['rest_to_rest_mps']),
        }
    both = [r for r in records if r['methods']['apf_mpc']['success']
            and r['methods']['astar']['success']]
    paired = {'worlds': len(both),
              'apf_mpc_lower_delta_v_rate': (sum(
                  r['methods']['apf_mpc']['delta_v_mps'] < r['methods']['astar']['delta_v_mps']
                  for r in both) / len(both)) if both else None}
    for m in ('apf_mpc', 'astar'):
        paired[m] = {'delta_v_mps': stats(r['methods'][m]['delta_v_mps'] for r in both),
                     'mission_time_s': stats(r['methods'][m]['mission_time_s'] for r in both)}
    with_opt = [r for r in records if (r.get('optimum') or {}).get('rest_mps')]
    optimum = {'worlds': len(with_opt),
               'apf_mpc_delta_v_over_optimum': stats(
                   r['methods']['apf_mpc']['delta_v_mps'] / r['optimum']['rest_mps']
                   for r in with_opt),
               'optimum_rest_mps': stats(r['optimum']['rest_mps'] for r in with_opt),
               'note': 'the minimum-fuel trajectory with rest-to-rest legs at apf_mpc\'s '
                       'mission time (debris_eval.optimum, a local optimum)'}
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
             if all(r['orderings'][o].get('flight', {}).get('success') for o in ORDERING_METHODS)]
    for o in ORDERING_METHODS:
        entries = [r['orderings'][o] for r in records]
        best = [min(r['orderings'][p]['tour_length_m'] for p in ORDERING_METHODS) for r in records]
        orderings[o] = {
            'tour_length_m': stats(e['tour_length_m'] for e in entries),
            'planned_tour_length_m': stats(e['planned_tour_length_m'] for e in entries),
            'tour_length_over_tsp': stats(
                e['tour_length_m'] / r['orderings']['tsp']['tour_length_m']
                for e, r in zip(entries, records)),
            'differs_from_polygon_rate': sum(
                e['order'] != r['orderings']['polygon']['order']
                for e, r in zip(entries, records)) / n if n else None,
            # a world whose order equals one already flown was flown; --no-orderings leaves
            # the differing ones unflown: they are counted as not flown, not as failures
            'flown': sum('flight' in e for e in entries),
            'not_flown': sum('flight' not in e for e in entries),
            'success_rate': (sum(bool(e['flight']['success']) for e in entries
                                 if 'flight' in e) / sum('flight' in e for e in entries))
            if any('flight' in e for e in entries) else None,
            'delta_v_mps_all_orderings_succeeded': stats(
                r['orderings'][o]['flight']['delta_v_mps'] for r in flown),
            'mission_time_s_all_orderings_succeeded': stats(
                r['orderings'][o]['flight']['mission_time_s'] for r in flown),
            'shortest_of_the_three_rate': sum(
                e['tour_length_m'] <= b + 1e-9 for e, b in zip(entries, best)) / n if n else None,
        }
    orderings['worlds_all_orderings_succeeded'] = len(flown)
    return {'methods': methods, 'paired_apf_mpc_astar': paired, 'criterion': criterion,
            'optimum': optimum, 'planners': planners, 'orderings': orderings}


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


def _pct(value) -> str:
    return '-' if value is None else f'{100 * value:.1f} %'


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
             'delta-v / rest-to-rest on own path | mission time median / p95 (s) | '
             'compute per mission median / p95 (s) |',
             '|---|---|---|---|---|---|---|']
    for m, v in result['methods'].items():
        lines.append(
            f'| {v["label"]} | {100 * v["success_rate"]:.1f} % | '
            f'{100 * v["collision_rate"]:.1f} % | {_f(v["delta_v_mps"]["median"])} / '
            f'{_f(v["delta_v_mps"]["p95"])} | '
            f'{_f(v["delta_v_over_flown_path_bound"]["median"], 2)} | '
            f'{_f(v["mission_time_s"]["median"], 1)} / {_f(v["mission_time_s"]["p95"], 1)} | '
            f'{_f(v["compute_time_s"]["median"], 2)} / {_f(v["compute_time_s"]["p95"], 2)} |')
    c, pair = result['criterion'], result['paired_apf_mpc_astar']
    lines += ['', f'Paired worlds (both succeeded): {pair["worlds"]}; APF-MPC uses less '
              f'delta-v than A* + NMPC in {_pct(pair["apf_mpc_lower_delta_v_rate"])} of them.']
    opt = result.get('optimum') or {}
    if opt.get('worlds'):
        ratio = opt['apf_mpc_delta_v_over_optimum']
        lines += ['', f'APF-MPC delta-v / minimum-fuel optimum (rest-to-rest legs, same '
                  f'mission time) on {opt["worlds"]} worlds: median {_f(ratio["median"])}, '
                  f'p95 {_f(ratio["p95"])}, max {_f(ratio["max"])}.']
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
              'differs from polygon | success of the flown | not flown | '
              'delta-v median (m/s) |',
              '|---|---|---|---|---|---|---|---|']
    for name in ORDERING_METHODS:
        v = o[name]
        lines.append(
            f'| {name} | {_f(v["tour_length_m"]["median"], 2)} | '
            f'{_f(v["tour_length_over_tsp"]["mean"])} | '
            f'{_f(v["planned_tour_length_m"]["median"], 2)} | '
            f'{100 * v["differs_from_polygon_rate"]:.1f} % | '
            f'{_pct(v["success_rate"])} | {v["not_flown"]} | '
            f'{_f(v["delta_v_mps_all_orderings_succeeded"]["median"])} |')
    study = result.get('tour_length_study') or {}
    if study:
        lines += ['', '| points | polygon / tsp tour length, mean (p95) |', '|---|---|']
        for n, v in study.items():
            lines.append(f'| {n} | {_f(v["polygon_over_tsp"]["mean"])} '
                         f'({_f(v["polygon_over_tsp"]["p95"])}) |')
    return '\n'.join(lines)


__all__ = ['CampaignTask', 'campaign_world', 'stats', 'failure_kinds', 'aggregate',
           'tour_length_study', 'format_tables']
