"""Scaling benchmark: headless missions on generated worlds of growing size, 2D and 3D.

Run as ``python bench/scale_bench.py`` (``make bench-scale``); this is a measurement, not a
test. For every size of ``SERIES`` (2D: 4 targets / 6 spheres up to 50 / 200; a 3D series),
``--worlds`` worlds ``debris_core.generator.generate_world(seed, i, GeneratorConfig(n_targets,
n_obstacles, dim, field_size_m=None))`` (the field as large as the counts need) are flown by
``debris_eval.headless.fly_mission`` with the mission parameters of ``config/mission.yaml``
and the ``tsp`` ordering (the simulator's time limit raised to cover the longer tours):
the graph's planner (``ApfLegPlanner``) and NMPC with its fuel-optimal reference, sample by
sample. Measured per world and per size:

* per-leg planning time (wall time of each planning call: ``plan_leg`` plus the final
  clearance check; median, p95, max) and the share of legs planned;
* NMPC: the solve time of each control step (median, p99) and, per leg, the rest of the
  control steps' time (the fuel-optimal trajectory solves, the reference, the filter);
* success, delta-v, minimum clearance of the flight (``flight_metrics``);
* the old planner against the new on the same legs in the same run: ``plan_leg`` as it was at
  ``OLD_REF`` (before the candidate filters and the lazy escape graph), loaded from git, is run
  on the legs the mission planned (start and goal as flown), interleaved with the new one, and
  the paths are compared bit for bit; within ``--old-budget`` seconds per size, and the old
  escape graph only up to ``OLD_ESCAPE_MAX_SPHERES`` spheres (beyond, one leg costs minutes).

Writes ``bench/results/scale.json`` and ``bench/results/figures/scale.png`` (log-log: cost
against sphere count, with the fitted slopes) and prints the table quoted in the README.
"""
from __future__ import annotations

import os

# one BLAS thread, as the nodes run (the problems are small; threads only add jitter)
for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import datetime  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import types  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402

from apf_planner.apf import ApfConfig, path_is_clear, plan_leg  # noqa: E402
from apf_planner.leg_planner import ApfLegPlanner  # noqa: E402
from debris_core.generator import GeneratorConfig, generate_world  # noqa: E402
from debris_core.supervisor import LegPlan  # noqa: E402
from debris_eval.headless import (flight_metrics, fly_mission, load_mission_params,  # noqa: E402
                                  mission_order)
from debris_queue.ordering import tour_length  # noqa: E402
from machine import cpu_model  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RESULT_PATH = REPO / 'bench' / 'results' / 'scale.json'
FIGURE_PATH = REPO / 'bench' / 'results' / 'figures' / 'scale.png'
SERIES = {2: [(4, 6), (6, 9), (10, 20), (20, 45), (30, 80), (40, 120), (50, 200)],
          3: [(4, 6), (10, 20), (20, 45), (30, 80), (50, 200)]}
OLD_REF = 'ecf6819'  # main before the planner's candidate filters and lazy escape graph
OLD_MODULE = 'src/apf_planner/apf_planner/apf.py'
OLD_ESCAPE_MAX_SPHERES = 80  # the old escape graph (every sphere) costs minutes beyond
OLD_BUDGET_S = 20.0  # s of old-planner time per size (legs in flight order, cheap ones first)
TIME_LIMIT_FACTOR = 3.0  # the simulator's limit: this times the tour at cruise speed ...
TIME_LIMIT_PER_LEG_S = 60.0  # ... plus this per leg (ramps, capture)
DEFAULT_WORLDS = 1
DEFAULT_SEED = 1


class RecordingPlanner:
    """The mission's leg planner, recording every call's start, goal and result."""

    def __init__(self, config: ApfConfig) -> None:
        self.planner = ApfLegPlanner(config)
        self.calls: list[tuple[np.ndarray, np.ndarray, LegPlan]] = []

    def __call__(self, start: np.ndarray, goal: np.ndarray, centers: np.ndarray,
                 radii: np.ndarray) -> LegPlan:
        plan = self.planner(start, goal, centers, radii)
        self.calls.append((np.array(start, dtype=float), np.array(goal, dtype=float), plan))
        return plan


def load_old_planner(ref: str) -> tuple[types.ModuleType | None, str]:
    """``apf_planner.apf`` as it was at git ``ref`` (a separate module), or why not."""
    try:
        source = subprocess.run(['git', '-C', str(REPO), 'show', f'{ref}:{OLD_MODULE}'],
                                capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        return None, f'git show {ref}:{OLD_MODULE} failed ({exc}): no old-planner ratios'
    name = 'apf_planner_old'
    spec = importlib.util.spec_from_loader(name, loader=None)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    try:
        exec(compile(source, f'{ref}:{OLD_MODULE}', 'exec'), module.__dict__)
    except Exception as exc:  # noqa: BLE001 - the old code may not run on today's tree
        return None, f'the planner of {ref} does not load here ({exc}): no ratios'
    return module, ''


def old_leg_planner(old: types.ModuleType, config: ApfConfig):
    """The old module's equivalent of ApfLegPlanner: plan_leg plus the clearance check."""
    cfg = old.ApfConfig(**{f.name: getattr(config, f.name)
                           for f in dataclasses.fields(old.ApfConfig)})

    def plan(start, goal, centers, radii):
        result = old.plan_leg(start, goal, centers, radii, cfg)
        if result.reached and not old.path_is_clear(result.path, centers, radii, 0.0):
            return None, result
        return (result.path if result.reached else None), result
    return plan


def new_leg_planner(config: ApfConfig):
    """plan_leg plus the clearance check, the new code (re-run next to the old one)."""
    def plan(start, goal, centers, radii):
        result = plan_leg(start, goal, centers, radii, config)
        if result.reached and not path_is_clear(result.path, centers, radii, 0.0):
            return None, result
        return (result.path if result.reached else None), result
    return plan


def compare_old(calls, world, config: ApfConfig, old, budget_s: float) -> dict:
    """Old and new plan_leg on the flown legs, interleaved; times and bit-for-bit identity."""
    centers, radii = world.obstacle_centers, world.obstacle_radii
    n = len(radii)
    old_plan, new_plan = old_leg_planner(old, config), new_leg_planner(config)
    # the descent-only legs first (cheap for the old code), then the escape legs
    order = sorted(range(len(calls)), key=lambda k: bool(calls[k][2].used_escape))
    rows, spent, skipped = [], 0.0, 0
    for k in order:
        start, goal, plan = calls[k]
        if plan.used_escape and n > OLD_ESCAPE_MAX_SPHERES:
            skipped += 1
            continue
        if spent > budget_s:
            skipped += 1
            continue
        t0 = time.perf_counter()
        path_new, res_new = new_plan(start, goal, centers, radii)
        t1 = time.perf_counter()
        path_old, res_old = old_plan(start, goal, centers, radii)
        t2 = time.perf_counter()
        spent += t2 - t1
        same = ((path_new is None) == (path_old is None)
                and np.array_equal(res_new.path, res_old.path)
                and res_new.iterations == res_old.iterations
                and res_new.used_escape == res_old.used_escape
                and res_new.min_clearance_m == res_old.min_clearance_m)
        rows.append({'leg': k, 'escape': bool(res_new.used_escape), 'new_ms': (t1 - t0) * 1e3,
                     'old_ms': (t2 - t1) * 1e3, 'identical': bool(same)})
    return {'legs_compared': len(rows), 'legs_skipped': skipped,
            'escape_legs_compared': sum(r['escape'] for r in rows), 'rows': rows}


def percentiles(values_ms) -> dict:
    """median, p95 and max of a list of milliseconds (None when empty)."""
    v = np.asarray(values_ms, dtype=float)
    if v.size == 0:
        return {'median_ms': None, 'p95_ms': None, 'max_ms': None}
    return {'median_ms': float(np.median(v)), 'p95_ms': float(np.percentile(v, 95)),
            'max_ms': float(v.max())}


def run_world(dim: int, n_targets: int, n_obstacles: int, seed: int, index: int, params,
              old, old_budget_s: float) -> dict:
    """Generate, order, fly and measure one world."""
    gen = GeneratorConfig(n_targets=n_targets, n_obstacles=n_obstacles, dim=dim,
                          field_size_m=None)
    t0 = time.perf_counter()
    world = generate_world(seed, index, gen)
    t_gen = time.perf_counter() - t0
    t0 = time.perf_counter()
    order = mission_order(world, params)
    t_order = time.perf_counter() - t0
    tour = np.vstack([world.dock, world.targets[order], world.dock])
    length = tour_length(tour)
    limit = TIME_LIMIT_FACTOR * length / params.controller.v_cruise_mps \
        + TIME_LIMIT_PER_LEG_S * (len(tour) - 1)
    run_params = dataclasses.replace(params, sim=dataclasses.replace(params.sim,
                                                                     max_sim_time_s=limit))
    recorder = RecordingPlanner(params.planner.apf)
    t0 = time.perf_counter()
    flight = fly_mission(world, run_params, order=order, planner=recorder)
    t_fly = time.perf_counter() - t0
    metrics = flight_metrics(flight, params.planner.capture_radius_m)
    plan_ms = [s * 1e3 for s in flight.leg_plan_s]
    planned = sum(plan.path is not None for _, _, plan in recorder.calls)
    solve_ms = np.array([s.result.solve_time_s * 1e3 if s.result is not None else 0.0
                         for s in flight.ctrl_steps])
    ctrl_ms = np.asarray(flight.ctrl_s) * 1e3
    rest_ms = ctrl_ms - solve_ms  # reference, filter, fuel-optimal trajectory solves
    cmd_idx = np.searchsorted(flight.t, flight.cmd_t - 1e-9)
    bounds = list(flight.plan_idx) + [len(flight.t) + 1]
    per_leg_rest = [float(np.sum(rest_ms[(cmd_idx >= bounds[k]) & (cmd_idx < bounds[k + 1])]))
                    for k in range(len(flight.plan_idx))]
    extent = float(np.max(np.abs(np.vstack([world.targets, world.obstacle_centers]))))
    record = {
        'dim': dim, 'n_targets': n_targets, 'n_obstacles': n_obstacles, 'seed': seed,
        'index': index, 'field_extent_m': extent, 'tour_length_m': length,
        'generate_s': t_gen, 'ordering_s': t_order, 'fly_wall_s': t_fly,
        'state': flight.state, 'reason': flight.reason, 'success': bool(metrics['success']),
        'delta_v_mps': float(metrics['delta_v_mps']),
        'min_clearance_m': float(metrics['min_clearance_m']),
        'mission_time_s': float(flight.t[-1]),
        'legs_planned': planned, 'planning_calls': len(recorder.calls),
        'legs_used_escape': int(sum(flight.leg_used_escape)),
        'plan_ms': plan_ms, 'control_steps': int(len(ctrl_ms)),
        'nmpc_solve_ms': {'median': float(np.median(solve_ms)),
                          'p99': float(np.percentile(solve_ms, 99))},
        'control_step_ms': {'median': float(np.median(ctrl_ms)),
                            'p99': float(np.percentile(ctrl_ms, 99)),
                            'max': float(ctrl_ms.max())},
        'trajectory_per_leg_ms': per_leg_rest,
    }
    if old is not None:
        record['old'] = compare_old(recorder.calls, world, params.planner.apf, old,
                                    old_budget_s)
    return record


def summarize(records: list[dict]) -> dict:
    """One size's aggregate over its worlds."""
    plan = [v for r in records for v in r['plan_ms']]
    calls = sum(r['planning_calls'] for r in records)
    out = {
        'worlds': len(records), 'legs': len(plan),
        'legs_planned_fraction': sum(r['legs_planned'] for r in records) / max(calls, 1),
        'success_fraction': sum(r['success'] for r in records) / len(records),
        'legs_used_escape': sum(r['legs_used_escape'] for r in records),
        'plan': percentiles(plan),
        'nmpc_solve_median_ms': float(np.median([r['nmpc_solve_ms']['median']
                                                 for r in records])),
        'nmpc_solve_p99_ms': float(max(r['nmpc_solve_ms']['p99'] for r in records)),
        'trajectory_per_leg': percentiles([v for r in records
                                           for v in r['trajectory_per_leg_ms']]),
        'delta_v_mps': float(np.mean([r['delta_v_mps'] for r in records])),
        'min_clearance_m': float(min(r['min_clearance_m'] for r in records)),
        'field_extent_m': float(np.mean([r['field_extent_m'] for r in records])),
        'fly_wall_s': float(sum(r['fly_wall_s'] for r in records)),
    }
    rows = [row for r in records if 'old' in r for row in r['old']['rows']]
    if rows:
        new_ms = np.array([row['new_ms'] for row in rows])
        old_ms = np.array([row['old_ms'] for row in rows])
        esc = np.array([row['escape'] for row in rows])
        out['old'] = {
            'legs_compared': len(rows), 'escape_legs_compared': int(esc.sum()),
            'legs_skipped': sum(r['old']['legs_skipped'] for r in records),
            'identical': bool(all(row['identical'] for row in rows)),
            'old': percentiles(old_ms), 'new': percentiles(new_ms),
            'ratio_median': float(np.median(old_ms) / np.median(new_ms)),
            'ratio_total': float(old_ms.sum() / new_ms.sum()),
            'ratio_escape_total': (float(old_ms[esc].sum() / new_ms[esc].sum())
                                   if esc.any() else None),
        }
    return out


def loglog_slope(x, y) -> float | None:
    """Least-squares slope of log y against log x (None with fewer than 2 points)."""
    pts = [(a, b) for a, b in zip(x, y) if a and b and a > 0 and b > 0]
    if len(pts) < 2:
        return None
    lx, ly = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(lx, ly, 1)[0])


def machine_info() -> dict:
    """CPU, cores, load, versions, date."""
    cpu = cpu_model()
    return {'cpu_model': cpu, 'cores': os.cpu_count(), 'python': platform.python_version(),
            'numpy_version': np.__version__, 'scipy_version': scipy.__version__,
            'platform': platform.platform(),
            'load_average_1m': os.getloadavg()[0] if hasattr(os, 'getloadavg') else None,
            'date': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')}


def fmt(value, digits: int = 1) -> str:
    """A number for the table ('-' for None)."""
    return '-' if value is None else f'{value:.{digits}f}'


def table(result: dict) -> str:
    """The markdown table of the README."""
    lines = ['| dim | targets / spheres | field m | legs (escape) | planned | plan median / '
             'p95 / max ms | old median / max ms (legs, escape) | old / new | NMPC solve '
             'median / p99 ms | trajectory per leg median / max ms | success | delta-v m/s |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for series in result['series']:
        for size in series['sizes']:
            s = size['summary']
            p, tr = s['plan'], s['trajectory_per_leg']
            old = s.get('old')
            if old:
                old_txt = (f"{fmt(old['old']['median_ms'])} / {fmt(old['old']['max_ms'], 0)} "
                           f"({old['legs_compared']}, {old['escape_legs_compared']})")
                ratio = f"{old['ratio_median']:.1f}x / {old['ratio_total']:.1f}x"
                if not old['identical']:
                    ratio += ' (paths differ!)'
            else:
                old_txt, ratio = '-', '-'
            lines.append(
                f"| {series['dim']}D | {size['n_targets']} / {size['n_obstacles']} | "
                f"{s['field_extent_m']:.0f} | {s['legs']} ({s['legs_used_escape']}) | "
                f"{100 * s['legs_planned_fraction']:.0f} % | {fmt(p['median_ms'])} / "
                f"{fmt(p['p95_ms'])} / {fmt(p['max_ms'])} | {old_txt} | {ratio} | "
                f"{s['nmpc_solve_median_ms']:.2f} / {s['nmpc_solve_p99_ms']:.2f} | "
                f"{fmt(tr['median_ms'], 0)} / {fmt(tr['max_ms'], 0)} | "
                f"{100 * s['success_fraction']:.0f} % | {s['delta_v_mps']:.2f} |")
    return '\n'.join(lines)


def plot(result: dict, path: Path) -> None:
    """Log-log: per-leg planning (median, max; old median), NMPC solve, trajectory per leg."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(result['series']), figsize=(6.0 * len(result['series']),
                                                                4.6), squeeze=False)
    for ax, series in zip(axes[0], result['series']):
        n = [size['n_obstacles'] for size in series['sizes']]
        s = [size['summary'] for size in series['sizes']]
        curves = [('planning per leg, median', [x['plan']['median_ms'] for x in s], 'o-'),
                  ('planning per leg, max', [x['plan']['max_ms'] for x in s], 'v--'),
                  ('old planner, median (same legs)',
                   [x['old']['old']['median_ms'] if 'old' in x else None for x in s], 's:'),
                  ('old planner, max (sizes with every leg compared)',
                   [x['old']['old']['max_ms'] if 'old' in x and not x['old']['legs_skipped']
                    else None for x in s], 'x:'),
                  ('NMPC solve per step, median', [x['nmpc_solve_median_ms'] for x in s], 'd-'),
                  ('trajectory solves per leg, median',
                   [x['trajectory_per_leg']['median_ms'] for x in s], '^-')]
        for label, y, style in curves:
            pts = [(a, b) for a, b in zip(n, y) if b is not None]
            if not pts:
                continue
            slope = loglog_slope(*zip(*pts))
            ax.plot(*zip(*pts), style,
                    label=f'{label} (slope {slope:.2f})' if slope is not None else label)
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel('spheres in the world')
        ax.set_ylabel('ms')
        ax.set_title(f"{series['dim']}D (tsp order, field grown with the counts)")
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"bench-scale: {result['machine']['cpu_model']}, "
                 f"{result['machine']['cores']} cores")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Run the series, print the table, write the JSON and the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--worlds', type=int, default=DEFAULT_WORLDS,
                        help='worlds per size (default %(default)s)')
    parser.add_argument('--seed', type=int, default=DEFAULT_SEED, help='campaign seed')
    parser.add_argument('--dims', default='2,3', help='series to run: 2, 3 or 2,3')
    parser.add_argument('--max-spheres', type=int, default=None,
                        help='skip sizes with more spheres (a quick run)')
    parser.add_argument('--old-budget', type=float, default=OLD_BUDGET_S,
                        help='s of old-planner time per size; 0: no old planner')
    parser.add_argument('--out', type=Path, default=RESULT_PATH)
    parser.add_argument('--figure', type=Path, default=FIGURE_PATH)
    args = parser.parse_args(argv)
    try:
        dims = [int(d) for d in args.dims.split(',')]
    except ValueError:
        dims = []
    if not dims or any(d not in SERIES for d in dims) or args.worlds < 1 \
            or args.old_budget < 0.0:
        print(f'scale_bench: --dims must list 2 and/or 3 (got {args.dims!r}), --worlds >= 1, '
              f'--old-budget >= 0', file=sys.stderr)
        return 2
    old, note = (None, 'old planner not measured (--old-budget 0)') if args.old_budget == 0 \
        else load_old_planner(OLD_REF)
    if note:
        print(note)
    params = load_mission_params()
    params = dataclasses.replace(params, queue=dataclasses.replace(params.queue,
                                                                   ordering='tsp'))
    machine_before = machine_info()
    wall0 = time.perf_counter()
    series_out = []
    for dim in dims:
        sizes_out = []
        for n_targets, n_obstacles in SERIES[dim]:
            if args.max_spheres is not None and n_obstacles > args.max_spheres:
                continue
            records = []
            for index in range(args.worlds):
                rec = run_world(dim, n_targets, n_obstacles, args.seed, index, params, old,
                                args.old_budget)
                records.append(rec)
                p = percentiles(rec['plan_ms'])
                print(f"{dim}D {n_targets:2d}/{n_obstacles:3d} world {index}: {rec['state']}, "
                      f"{rec['legs_planned']}/{rec['planning_calls']} legs planned "
                      f"({rec['legs_used_escape']} escape), plan median {p['median_ms']:.1f} "
                      f"max {p['max_ms']:.1f} ms, flight {rec['fly_wall_s']:.1f} s wall",
                      flush=True)
            sizes_out.append({'n_targets': n_targets, 'n_obstacles': n_obstacles,
                              'summary': summarize(records), 'worlds': records})
        series_out.append({'dim': dim, 'sizes': sizes_out})
    for series in series_out:
        n = [size['n_obstacles'] for size in series['sizes']]
        s = [size['summary'] for size in series['sizes']]
        series['slopes'] = {
            'plan_median': loglog_slope(n, [x['plan']['median_ms'] for x in s]),
            'plan_max': loglog_slope(n, [x['plan']['max_ms'] for x in s]),
            'old_plan_median': loglog_slope(
                [a for a, x in zip(n, s) if 'old' in x],
                [x['old']['old']['median_ms'] for x in s if 'old' in x]),
            'nmpc_solve_median': loglog_slope(n, [x['nmpc_solve_median_ms'] for x in s]),
            'trajectory_per_leg_median': loglog_slope(
                n, [x['trajectory_per_leg']['median_ms'] for x in s]),
        }
    result = {'series': series_out, 'seed': args.seed, 'worlds_per_size': args.worlds,
              'old_ref': OLD_REF if old is not None else None, 'old_note': note,
              'old_escape_max_spheres': OLD_ESCAPE_MAX_SPHERES, 'old_budget_s': args.old_budget,
              'wall_time_s': time.perf_counter() - wall0,
              'machine': dict(machine_info(),
                              load_average_1m_start=machine_before['load_average_1m'])}
    print()
    print(table(result))
    for series in series_out:
        slopes = ', '.join(f'{k} {fmt(v, 2)}' for k, v in series['slopes'].items())
        print(f"{series['dim']}D log-log slopes against the sphere count: {slopes}")
    m = result['machine']
    print(f"\nMachine: {m['cpu_model']}, {m['cores']} cores, Python {m['python']}, load "
          f"average {fmt(m['load_average_1m_start'], 2)} -> {fmt(m['load_average_1m'], 2)}, "
          f"wall {result['wall_time_s']:.0f} s, {m['date']}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1, allow_nan=False) + '\n', encoding='utf-8')
    print(f'wrote {args.out}')
    plot(result, args.figure)
    print(f'wrote {args.figure}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
