"""Table I of the paper reproduced on the default world, against the minimum-fuel optimum.

Run as ``python bench/paper_bench.py`` (``make bench-paper``); this is a measurement, not a
test. The methods of ``debris_eval.methods`` fly ``config/default_world.yaml`` in the
headless mission loop (the graph's cores, no DDS) in the paper's polygon order, with the
parameters of ``config/mission.yaml`` (the paper-configuration ones with
``config/paper.yaml``):

* ``apf``: the paper's potential planner alone, measured as the paper measures it (the path's
  points read as a trajectory sampled every 0.1 s) and flown by a saturated PD tracker;
* ``astar``: grid A* (20 x 20 cells, string-pulled) flown by the NMPC in the paper's
  configuration (path following, eq. 8 weights);
* ``apf_mpc_paper``: the integrated APF-MPC in the paper's configuration;
* ``astar_fuel``: A* legs flown by the project's NMPC (fuel-optimal reference);
* ``apf_mpc``: the integrated APF-MPC of the mission graph (bit-identical to a graph run).

Each flight is compared with the physical limit at its own mission time
(``debris_eval.optimum``: the minimum-fuel trajectory, legs at rest on their targets and,
as the capture rule allows, anywhere in the capture ball). Then the trade-off: every method
and the optimum over a sweep of the cruise speed (delta-v against mission time, figure 9),
and the default controller under navigation noise (headless, odometry = truth + Gaussian
noise; with the Kalman input stage and without).

Then the orbital scenarios (issue 7) on ``config/leo_world.yaml`` (3D, LVLH frame) with the
parameters of ``config/leo_mission.yaml`` (Clohessy-Wiltshire plant, n for 450 km, dt 2 s,
tsp ordering), all in the same shortest-tour order:

* ``leo_3d_cw``: APF-MPC, the NMPC predicting with the CW model (as the plant);
* ``leo_3d_di_on_cw``: APF-MPC, the NMPC predicting with the double integrator on the CW
  plant (model mismatch, a user choice);
* ``leo_3d_astar_cw``: grid A* in 3D (20^3 cells, 26 neighbours) flown by the CW NMPC.

Writes ``bench/results/paper_table.json`` (``{"world", "methods": {"apf", "astar",
"apf_mpc"}, "delta_v_lower_bound_mps", "scenarios": {name: {..., "metrics"}}}``, metric
names as in ``metrics.json``), prints both tables, and draws the counterparts of the paper's
figures 1-8 (default world) into ``bench/results/figures``.
"""
from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402

from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402
import numpy as np  # noqa: E402

from apf_planner.apf import path_is_clear, plan_leg  # noqa: E402
from debris_core.config import ConfigError  # noqa: E402
from debris_core.world import load_world, World  # noqa: E402
from debris_eval.grid_astar import GridAstar, GridConfig  # noqa: E402
from debris_eval.headless import (flight_metrics, fly_mission,  # noqa: E402
                                  load_mission_params, mission_order, MissionParams,
                                  NavigationNoise)
from debris_eval.methods import method_metrics  # noqa: E402
from debris_eval.optimum import (flights_optimum, OptimumConfig, optimum_summary,  # noqa: E402
                                 VARIANTS)
from debris_eval.paper_apf import paper_apf_measure, paper_apf_plan  # noqa: E402
from debris_queue.ordering import mission_sequence, tour_length  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RESULT_PATH = REPO / 'bench' / 'results' / 'paper_table.json'
FIGURE_DIR = REPO / 'bench' / 'results' / 'figures'
DPI = 130
FIELD_IN = (7.0, 6.6)  # inches, one field plot
OBSTACLE = {'facecolor': '0.6', 'edgecolor': '0.3', 'alpha': 0.5, 'linewidth': 1.0}
INFLUENCE = {'fill': False, 'edgecolor': '0.6', 'linestyle': ':', 'linewidth': 0.8}
DOCK = {'marker': 's', 's': 110, 'color': 'hotpink', 'edgecolor': 'k', 'zorder': 6}
TARGET = {'marker': 'o', 's': 45, 'color': 'tab:blue', 'zorder': 5}
COLUMNS = (('apf_paper', 'paper APF (paper measure)'), ('apf', 'paper APF + PD (flown)'),
           ('astar', 'A* + NMPC (paper config.)'), ('apf_mpc_paper', 'APF-MPC (paper config.)'),
           ('astar_fuel', 'A* + fuel-optimal NMPC'), ('apf_mpc', 'APF-MPC (graph)'))
FLOWN = ('apf', 'astar', 'apf_mpc_paper', 'astar_fuel', 'apf_mpc')
BASELINE_PARAMS = REPO / 'config' / 'paper.yaml'
SWEEP_CRUISE_MPS = (0.2, 0.3, 0.4, 0.5, 0.6)    # m/s, the Pareto sweep of figure 9
SWEEP_METHODS = ('astar', 'apf_mpc_paper', 'astar_fuel', 'apf_mpc')
NOISE_LEVELS = ((0.0, 0.0), (0.001, 0.0), (0.005, 0.0), (0.0, 0.001), (0.001, 0.001),
                (0.005, 0.001))                 # (m, m/s) per axis
NOISE_SEEDS = (1, 2, 3)
LEO_WORLD = REPO / 'config' / 'leo_world.yaml'
LEO_PARAMS = REPO / 'config' / 'leo_mission.yaml'
SCENARIOS = (  # (key, method, NMPC prediction model or None = the params file's, label)
    ('leo_3d_cw', 'apf_mpc', None, 'APF-MPC, CW NMPC'),
    ('leo_3d_di_on_cw', 'apf_mpc', 'double_integrator', 'APF-MPC, DI NMPC (mismatch)'),
    ('leo_3d_cw_paper', 'apf_mpc_paper', None, 'APF-MPC, CW NMPC, path following'),
    ('leo_3d_astar_cw', 'astar', None, 'grid A* 3D + CW NMPC, path following'),
)
ROWS = (  # (label, getter on a method's dict, format)
    ('success', lambda m: m['success'], '{}'),
    ('final state', lambda m: m['headless']['state'], '{}'),
    ('targets visited', lambda m: f'{m["targets_visited"]}/{m["targets_total"]}', '{}'),
    ('collisions (samples inside)', lambda m: m['collisions'], '{}'),
    ('min clearance (m)', lambda m: m['min_clearance_m'], '{:.3f}'),
    ('delta-v (m/s)', lambda m: m['delta_v_mps'], '{:.3f}'),
    ('optimum, rest-to-rest legs, same time (m/s)',
     lambda m: m['optimum']['rest']['delta_v_mps'], '{:.3f}'),
    ('delta-v / optimum (rest-to-rest)', lambda m: m['delta_v_mps'] /
     m['optimum']['rest']['delta_v_mps'], '{:.2f}'),
    ('optimum, capture-ball legs, same time (m/s)',
     lambda m: m['optimum']['capture']['delta_v_mps'], '{:.3f}'),
    ('delta-v / optimum (capture ball)', lambda m: m['delta_v_mps'] /
     m['optimum']['capture']['delta_v_mps'], '{:.2f}'),
    ('rest-to-rest on the flown path (m/s)', lambda m: m.get('flown_path_bound', {}).get(
        'rest_to_rest_mps'), '{:.3f}'),
    ('path length (m)', lambda m: m['paper']['path_length_m'], '{:.2f}'),
    ('fuel = delta-v (m/s)', lambda m: m['paper']['fuel'], '{:.3f}'),
    ('smoothness (m^2/s^4)', lambda m: m['paper']['smoothness'], '{:.4g}'),
    ('total time (s)', lambda m: m['paper']['total_time_s'], '{:.1f}'),
    ('max acceleration (m/s^2)', lambda m: m['paper']['max_acceleration_mps2'], '{:.4g}'),
    ('max deceleration (m/s^2)', lambda m: m['paper']['max_deceleration_mps2'], '{:.4g}'),
    ('waypoints', lambda m: m['paper']['waypoints'], '{}'),
    ('total curvature (rad)', lambda m: m['paper']['total_curvature_rad'], '{:.2f}'),
    ('compute per leg, median (s)', lambda m: _median(m['compute_time_per_leg_s']), '{:.3f}'),
    ('compute per leg, max (s)', lambda m: max(m['compute_time_per_leg_s'] or [0.0]),
     '{:.3f}'),
    ('compute, whole mission (s)', lambda m: m['compute_time_mission_s'], '{:.2f}'),
)


def _median(values: list[float]):
    return float(np.median(values)) if values else None


def format_table(methods: dict, columns: tuple = COLUMNS) -> str:
    """Markdown table: one column per ``(key, label)`` of ``columns``, the rows of ROWS."""
    head = '| metric | ' + ' | '.join(label for _, label in columns) + ' |'
    lines = [head, '|---' * (len(columns) + 1) + '|']
    for label, get, fmt in ROWS:
        cells = []
        for key, _ in columns:
            try:
                value = get(methods[key])
            except (KeyError, TypeError):
                value = None
            cells.append('-' if value is None else fmt.format(value))
        lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


# ---------------------------------------------------------------- orbital scenarios

def _rel(path: str | Path) -> str:
    resolved = Path(path).resolve()
    return str(resolved.relative_to(REPO)) if resolved.is_relative_to(REPO) else str(path)


def scenario_params(params: MissionParams, nmpc_model: str | None) -> MissionParams:
    """``params`` with the NMPC predicting with ``nmpc_model`` (None: unchanged).

    The double integrator takes no mean motion (0); an orbital model keeps the file's.
    """
    if nmpc_model is None or nmpc_model == params.controller.nmpc.model:
        return params
    mean_motion = (params.controller.nmpc.mean_motion if nmpc_model == 'clohessy_wiltshire'
                   else 0.0)
    nmpc = dataclasses.replace(params.controller.nmpc, model=nmpc_model, mean_motion=mean_motion)
    controller = dataclasses.replace(params.controller, nmpc=nmpc)
    return dataclasses.replace(params, controller=controller)


def run_scenarios(world_path: str | Path, params_path: str | Path) -> dict:
    """Fly every :data:`SCENARIOS` entry on one world; return ``{key: record}``.

    A record holds the world, parameter file, method, plant and NMPC models, the order and
    ``metrics`` (the keys of the ``methods`` entries, compute times included).
    """
    world = load_world(world_path)
    base = load_mission_params(params_path)
    order = mission_order(world, base)
    out = {}
    for key, method, nmpc_model, label in SCENARIOS:
        params = scenario_params(base, nmpc_model)
        metrics, _ = method_metrics(method, world, params, order)
        record = {
            'label': label, 'world': _rel(world_path), 'params': _rel(params_path),
            'dim': world.dim, 'method': method,
            'plant': {'model': params.sim.model,
                      'mean_motion_radps': params.sim.mean_motion_radps,
                      'dt_s': params.sim.dt, 'a_max_mps2': params.sim.a_max},
            'nmpc': {'model': params.controller.nmpc.model,
                     'mean_motion': params.controller.nmpc.mean_motion},
            'ordering': params.queue.ordering,
            'order': [world.target_names[i] for i in order],
            'metrics': metrics,
        }
        if method == 'astar':
            record['grid'] = {'cells': GridConfig().cells, 'dim': world.dim,
                              'note': f'grid A* in {world.dim}D: {GridConfig().cells}^'
                                      f'{world.dim} cells, {3 ** world.dim - 1} neighbours; '
                                      f'GridConfig margins are the default-world metres'}
        out[key] = record
    return out


# ---------------------------------------------------------------- fuel: optimum, sweep, noise

def with_optimum(world: World, methods: dict, flights: dict, a_max: float) -> None:
    """Add ``optimum`` (rest and capture variants at the flight's own mission time)."""
    for name in FLOWN:
        m, f = methods[name], flights[name]
        if not m['success']:
            continue
        guesses = [f] + [flights[k] for k in ('apf_mpc', 'astar') if k != name
                         and methods[k]['success']]
        m['optimum'] = {variant: optimum_summary(flights_optimum(
            world, guesses, m['mission_time_s'], a_max, OptimumConfig(variant=variant),
            detours=name == 'apf_mpc')) for variant in VARIANTS}


def cruise_sweep(world: World, params: MissionParams, baseline: MissionParams,
                 order: list[int]) -> dict:
    """Delta-v and mission time of each method and of the optimum over the cruise speeds."""
    out = {name: [] for name in SWEEP_METHODS + ('optimum_rest', 'optimum_capture')}
    for v in SWEEP_CRUISE_MPS:
        flown = {}
        for name in SWEEP_METHODS:
            m, f = method_metrics(name, world, _cruise(params, v), order,
                                  baseline=_cruise(baseline, v))
            flown[name] = (m, f)
            out[name].append({'v_cruise_mps': v, 'success': m['success'],
                              'delta_v_mps': m['delta_v_mps'],
                              'mission_time_s': m['mission_time_s']})
        m, f = flown['apf_mpc']
        if not m['success']:
            continue
        others = [flown[k][1] for k in ('astar_fuel',) if flown[k][0]['success']]
        for variant in VARIANTS:
            opt = flights_optimum(world, [f] + others, m['mission_time_s'], params.sim.a_max,
                                  OptimumConfig(variant=variant), detours=False)
            out[f'optimum_{variant}'].append({'v_cruise_mps': v, 'success': True,
                                              'delta_v_mps': opt.delta_v_mps,
                                              'mission_time_s': opt.total_time_s})
    return out


def _cruise(params: MissionParams, v: float) -> MissionParams:
    controller = dataclasses.replace(params.controller, v_cruise_mps=v)
    return dataclasses.replace(params, controller=controller)


def noise_table(world: World, params: MissionParams, order: list[int]) -> list[dict]:
    """The default controller under navigation noise, with and without its Kalman stage."""
    rows = []
    for estimator in ('kalman', 'none'):
        controller = dataclasses.replace(params.controller, estimator=estimator)
        p = dataclasses.replace(params, controller=controller)
        for pos_sigma, vel_sigma in NOISE_LEVELS:
            runs = []
            for seed in NOISE_SEEDS if (pos_sigma or vel_sigma) else NOISE_SEEDS[:1]:
                flight = fly_mission(world, p, order=order,
                                     noise=NavigationNoise(pos_sigma, vel_sigma, seed))
                runs.append(flight_metrics(flight, p.planner.capture_radius_m))
            rows.append({'estimator': estimator, 'position_sigma_m': pos_sigma,
                         'velocity_sigma_mps': vel_sigma, 'runs': len(runs),
                         'successes': sum(r['success'] for r in runs),
                         'delta_v_mps_mean': float(np.mean([r['delta_v_mps'] for r in runs])),
                         'mission_time_s_mean': float(np.mean([r['mission_time_s']
                                                               for r in runs])),
                         'min_clearance_m': float(min(r['min_clearance_m'] for r in runs))})
    for row in rows:
        ref = next(r for r in rows if r['estimator'] == row['estimator']
                   and r['position_sigma_m'] == 0.0 and r['velocity_sigma_mps'] == 0.0)
        row['delta_v_increase'] = row['delta_v_mps_mean'] / ref['delta_v_mps_mean'] - 1.0
    return rows


def format_noise(rows: list[dict]) -> str:
    """Markdown table of :func:`noise_table`."""
    lines = ['| estimator | position noise (mm) | velocity noise (mm/s) | success | '
             'delta-v mean (m/s) | increase | mission time (s) | min clearance (m) |',
             '|---|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append(f'| {r["estimator"]} | {1e3 * r["position_sigma_m"]:g} | '
                     f'{1e3 * r["velocity_sigma_mps"]:g} | {r["successes"]}/{r["runs"]} | '
                     f'{r["delta_v_mps_mean"]:.3f} | {100 * r["delta_v_increase"]:+.1f} % | '
                     f'{r["mission_time_s_mean"]:.1f} | {r["min_clearance_m"]:.3f} |')
    return '\n'.join(lines)


def draw_pareto(sweep: dict, out_dir: Path) -> Path:
    """Figure 9: delta-v against mission time for each method and the optimum."""
    fig, ax = _new((8.0, 5.5))
    styles = {'astar': ('s--', 'A* + NMPC (paper config.)'),
              'apf_mpc_paper': ('^--', 'APF-MPC (paper config.)'),
              'astar_fuel': ('D-', 'A* + fuel-optimal NMPC'),
              'apf_mpc': ('o-', 'APF-MPC (graph)'),
              'optimum_rest': ('k-', 'optimum, rest-to-rest legs'),
              'optimum_capture': ('k:', 'optimum, capture-ball legs')}
    for name, (style, label) in styles.items():
        pts = [(r['mission_time_s'], r['delta_v_mps']) for r in sweep[name] if r['success']]
        if pts:
            x, y = zip(*pts)
            ax.plot(x, y, style, lw=1.4, ms=5, label=label)
    ax.set_xlabel('mission time [s]')
    ax.set_ylabel('delta-v [m/s]')
    ax.set_title('Fig. 9: fuel against time (cruise speeds '
                 + ', '.join(f'{v:g}' for v in SWEEP_CRUISE_MPS) + ' m/s)')
    ax.grid(True, alpha=0.5)
    ax.legend(fontsize=8)
    return _save(fig, 'fig9_pareto.png', out_dir)


SCENARIO_NOTE = ('flown_path_bound is the double-integrator rest-to-rest delta-v of the '
                 'flown legs; on the CW plant the orbital terms can do part of the work, so '
                 'there it is only a reference (the optimum is computed for the double '
                 'integrator only)')


# ---------------------------------------------------------------- figures

def _field(ax, world: World, obstacles: bool = True, influence: float | None = None,
           labels: list[int] | None = None) -> None:
    if obstacles:
        for k, (c, r) in enumerate(zip(world.obstacle_centers, world.obstacle_radii)):
            ax.add_patch(Circle(c[:2], r, label='obstacles' if k == 0 else None, **OBSTACLE))
            if influence:
                ax.add_patch(Circle(c[:2], r + influence,
                                    label=f'influence d0 = {influence:g} m' if k == 0
                                    else None, **INFLUENCE))
    ax.scatter(world.targets[:, 0], world.targets[:, 1], label='targets', **TARGET)
    ax.scatter([world.dock[0]], [world.dock[1]], label='dock', **DOCK)
    if labels is not None:
        for n, i in enumerate(labels, start=1):
            p = world.targets[i]
            ax.annotate(str(n), p[:2], textcoords='offset points', xytext=(6, 5),
                        fontsize=11, fontweight='bold', color='tab:blue', zorder=7)
    ax.set_xlim(-0.8, 10.0)
    ax.set_ylim(-0.8, 10.0)
    ax.set_aspect('equal', adjustable='box')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.grid(True, linewidth=0.4, alpha=0.5)


def _label(i: int, n_points: int) -> str:
    return 'dock' if i in (0, n_points - 1) else f'target {i}'


def _save(fig: Figure, name: str, out_dir: Path) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / name
    fig.tight_layout()
    fig.savefig(path, format='png', dpi=DPI)
    return path


def _new(size=FIELD_IN) -> tuple[Figure, object]:
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot(1, 1, 1)


def _legs_and_flight(world: World, order: list[int], flight, obstacles: bool, legs_label: str,
                     flown_label: str, title: str, name: str, out_dir: Path) -> Path:
    """One figure: a flight's planned legs (dashed) and its flown trajectory."""
    fig, ax = _new()
    _field(ax, world, obstacles=obstacles, labels=order)
    for j, leg in enumerate(flight.legs):
        ax.plot(leg[:, 0], leg[:, 1], '--', color='tab:orange', lw=1.0,
                label=legs_label if j == 0 else None)
    ax.plot(flight.x[:, 0], flight.x[:, 1], '-', color='tab:red', lw=1.8, label=flown_label)
    ax.set_title(title)
    ax.legend(loc='upper right', fontsize=8)
    return _save(fig, name, out_dir)


def draw_figures(world: World, params, order: list[int], flights: dict, measure,
                 plan, grid: GridAstar, out_dir: Path) -> list[Path]:
    """The counterparts of the paper's figures 1-8 (see the README for the captions)."""
    paths = []
    tour = np.vstack([world.dock, world.targets[order], world.dock])
    tsp = mission_sequence(world.dock, world.targets, 'tsp')
    tsp_tour = np.vstack([world.dock, world.targets[tsp], world.dock])

    # Fig. 1: polygon ordering (Algorithm 1), with the shortest tour for comparison
    fig, ax = _new()
    _field(ax, world, obstacles=False, labels=order)
    ax.plot(tour[:, 0], tour[:, 1], '-', color='tab:purple', lw=2.0,
            label=f'polygon order (paper), {tour_length(tour[:-1]):.2f} m')
    ax.plot(tsp_tour[:, 0], tsp_tour[:, 1], '--', color='tab:green', lw=1.4,
            label=f'shortest tour (tsp), {tour_length(tsp_tour[:-1]):.2f} m')
    ax.set_title('Fig. 1: target queue ordering (numbers: polygon visiting order)')
    ax.legend(loc='upper right', fontsize=8)
    paths.append(_save(fig, 'fig1_polygon_order.png', out_dir))

    # Fig. 2: one segment of the paper's APF (the first leg an obstacle blocks), with plan_leg
    k = next((j for j in range(len(tour) - 1) if not path_is_clear(
        tour[j:j + 2], world.obstacle_centers, world.obstacle_radii, 0.0)), 1)
    fig, ax = _new()
    _field(ax, world, influence=params.planner.apf.influence_distance)
    seg = plan.paths[k]
    ax.plot(seg[:, 0], seg[:, 1], '-', color='tab:red', lw=2.0,
            label='paper APF (plan_paper)' + ('' if plan.reached[k] else ': FAILED'))
    own = plan_leg(tour[k], tour[k + 1], world.obstacle_centers, world.obstacle_radii,
                   params.planner.apf)
    if own.reached:
        ax.plot(own.path[:, 0], own.path[:, 1], '--', color='tab:orange', lw=1.5,
                label='project planner (plan_leg)')
    ax.scatter(*tour[k][:2], s=90, color='tab:green', zorder=8, label='segment start')
    ax.scatter(*tour[k + 1][:2], s=90, facecolor='none', edgecolor='tab:red', lw=2,
               zorder=8, label='segment goal')
    ax.set_title(f'Fig. 2: APF segment {k + 1} ({_label(k, len(tour))} to '
                 f'{_label(k + 1, len(tour))})')
    ax.legend(loc='upper right', fontsize=8)
    paths.append(_save(fig, 'fig2_apf_segment.png', out_dir))

    # Fig. 3: the paper's APF over the whole tour (chained from waypoint to waypoint)
    fig, ax = _new()
    _field(ax, world, influence=params.planner.apf.influence_distance, labels=order)
    for j, (p, ok) in enumerate(zip(plan.paths, plan.reached)):
        ax.plot(p[:, 0], p[:, 1], '-', color='tab:red' if ok else 'k', lw=1.8,
                label=('paper APF legs' if j == 0 else None) if ok else
                ('failed leg' if j == plan.legs_reached else None))
        if not ok:
            ax.scatter(*p[-1][:2], marker='x', s=120, color='k', zorder=9)
            why = plan.reasons[j].split(' at ')[0].split(' (')[0]
            ax.annotate(f'leg {j + 1}: {why}', p[-1][:2], textcoords='offset points',
                        xytext=(8, -14), fontsize=8)
    ax.set_title(f'Fig. 3: paper APF, whole tour ({sum(plan.reached)}/{len(plan.reached)} '
                 f'legs reach their goal)')
    ax.legend(loc='upper right', fontsize=8)
    paths.append(_save(fig, 'fig3_apf_full.png', out_dir))

    # Fig. 4: APF-based trajectory alone (the paper removes the obstacles; they are drawn)
    fig, ax = _new()
    _field(ax, world, labels=order)
    mp = measure.path
    ax.plot(mp[:, 0], mp[:, 1], '-', color='tab:blue', lw=1.8,
            label='paper APF path (as measured)')
    fx = flights['apf'].x
    ax.plot(fx[:, 0], fx[:, 1], ':', color='tab:cyan', lw=1.6, label='paper APF + PD (flown)')
    ax.set_title('Fig. 4: APF-based trajectory')
    ax.legend(loc='upper right', fontsize=8)
    paths.append(_save(fig, 'fig4_apf_trajectory.png', out_dir))

    # Fig. 5: APF-MPC trajectory (the paper removes the obstacles; they are drawn here)
    paths.append(_legs_and_flight(world, order, flights['apf_mpc'], True,
                                  'planned legs (plan_leg)', 'APF-MPC (flown)',
                                  'Fig. 5: integrated APF-MPC trajectory',
                                  'fig5_apf_mpc_trajectory.png', out_dir))

    # Fig. 6: APF-MPC in the field, and its speed / acceleration against the thruster bound
    mpc = flights['apf_mpc']
    compared = (('APF-MPC', mpc, '-'), ('A* + NMPC (paper config.)', flights['astar'], '--'),
                ('APF-MPC (paper config.)', flights['apf_mpc_paper'], '-.'),
                ('paper APF + PD', flights['apf'], ':'))
    fig = Figure(figsize=(13.0, 6.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 2, 1)
    _field(ax, world, labels=order)
    ax.plot(mpc.x[:, 0], mpc.x[:, 1], '-', color='tab:red', lw=1.8, label='APF-MPC (flown)')
    ax.legend(loc='upper right', fontsize=8)
    ax.set_title('APF-MPC among the obstacles')
    ax1 = fig.add_subplot(2, 2, 2)
    d = world.dim
    for name, f, style in compared:
        ax1.plot(f.t, np.linalg.norm(f.x[:, d:], axis=1), style, lw=1.3, label=name)
    ax1.axhline(params.controller.v_cruise_mps, color='0.5', lw=0.8, ls='-.', label='v_cruise')
    ax1.set_ylabel('speed [m/s]')
    ax1.grid(True, alpha=0.5)
    ax1.legend(fontsize=8, loc='upper right')
    ax2 = fig.add_subplot(2, 2, 4, sharex=ax1)
    for name, f, style in compared:
        if len(f.cmd_t):
            ax2.plot(f.cmd_t, np.abs(f.cmd_u).max(axis=1), style, lw=1.0, label=name)
    ax2.axhline(params.sim.a_max, color='k', lw=0.8, ls='-.', label='a_max per axis')
    ax2.set_xlabel('t [s]')
    ax2.set_ylabel('max_i |a_i| [m/s^2]')
    ax2.grid(True, alpha=0.5)
    ax2.legend(fontsize=8, loc='upper right')
    fig.suptitle('Fig. 6: APF-MPC trajectory, speed and thruster use')
    paths.append(_save(fig, 'fig6_apf_mpc_profiles.png', out_dir))

    # Fig. 7: A* on the 20 x 20 grid for the same segment (raw cell path and string-pulled)
    fig, ax = _new()
    cell = grid.cell
    for c, free in zip(grid.cell_centers, grid.free):
        if not free:
            ax.add_patch(Rectangle(c[:2] - cell / 2, cell, cell, facecolor='tab:red',
                                   alpha=0.15, edgecolor='none'))
    for i in range(grid.cfg.cells + 1):
        v = grid.origin[0] + i * cell
        ax.axvline(v, color='0.85', lw=0.5)
        ax.axhline(grid.origin[1] + i * cell, color='0.85', lw=0.5)
    _field(ax, world)
    raw = GridAstar(world, GridConfig(smooth=False))(tour[k], tour[k + 1],
                                                     world.obstacle_centers,
                                                     world.obstacle_radii)
    smooth = grid(tour[k], tour[k + 1], world.obstacle_centers, world.obstacle_radii)
    if raw.path is not None:
        ax.plot(raw.path[:, 0], raw.path[:, 1], '.-', color='0.3', lw=1.0, ms=4,
                label='A* cell path')
    if smooth.path is not None:
        ax.plot(smooth.path[:, 0], smooth.path[:, 1], '-', color='tab:red', lw=2.0,
                label='A* string-pulled (flown)')
    ax.scatter(*tour[k][:2], s=90, color='tab:green', zorder=8, label='start')
    ax.scatter(*tour[k + 1][:2], s=90, color='tab:red', zorder=8, label='goal')
    ax.set_title(f'Fig. 7: grid A* ({grid.cfg.cells} x {grid.cfg.cells} cells of '
                 f'{cell:.2f} m; shaded: removed), segment {k + 1}')
    ax.legend(loc='upper right', fontsize=8)
    paths.append(_save(fig, 'fig7_astar_segment.png', out_dir))

    # Fig. 8: A* legs over the whole tour, flown by the NMPC
    paths.append(_legs_and_flight(world, order, flights['astar'], True,
                                  'A* legs (string-pulled)', 'A* + NMPC (flown)',
                                  'Fig. 8: grid A* over the whole tour, flown by the NMPC',
                                  'fig8_astar_full.png', out_dir))

    # Fig. 10: APF-MPC against the optimum (rest-to-rest legs) at its mission time
    opt = flights_optimum(world, [mpc], float(mpc.t[-1]), params.sim.a_max, detours=False)
    fig, ax = _new()
    _field(ax, world, labels=order)
    ax.plot(mpc.x[:, 0], mpc.x[:, 1], '-', color='tab:red', lw=1.8,
            label=f'APF-MPC (flown), {mpc.t[-1]:.1f} s')
    for j, pos in enumerate(opt.positions):
        ax.plot(pos[:, 0], pos[:, 1], '--', color='k', lw=1.2,
                label=f'optimum (rest-to-rest legs), {opt.delta_v_mps:.2f} m/s' if j == 0
                else None)
    ax.set_title('Fig. 10: APF-MPC and the minimum-fuel trajectory in the same time')
    ax.legend(loc='upper right', fontsize=8)
    paths.append(_save(fig, 'fig10_optimum.png', out_dir))
    return paths


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--world', default=str(REPO / 'config' / 'default_world.yaml'))
    parser.add_argument('--params', default=str(REPO / 'config' / 'mission.yaml'))
    parser.add_argument('--baseline-params', default=str(BASELINE_PARAMS),
                        help='parameters of the paper-configuration methods')
    parser.add_argument('--out', default=str(RESULT_PATH))
    parser.add_argument('--figures', default=str(FIGURE_DIR))
    parser.add_argument('--leo-world', default=str(LEO_WORLD))
    parser.add_argument('--leo-params', default=str(LEO_PARAMS))
    args = parser.parse_args(argv)
    try:
        world = load_world(args.world)
        params = load_mission_params(args.params)
        baseline = load_mission_params(args.baseline_params)
    except ConfigError as exc:  # a user's file: one line, exit 2
        print(f'paper_bench: error: {exc}', file=sys.stderr)
        return 2
    order = mission_order(world, params)
    plan = paper_apf_plan(world, params, order)
    measure = paper_apf_measure(world, params, order, plan=plan)
    methods, flights = {}, {}
    for name in FLOWN:
        methods[name], flights[name] = method_metrics(name, world, params, order,
                                                      paper_plan=plan, paper_measure=measure,
                                                      baseline=baseline)
    with_optimum(world, methods, flights, params.sim.a_max)
    table_methods = dict(methods, apf_paper=methods['apf']['paper_measure'])
    sweep = cruise_sweep(world, params, baseline, order)
    noise = noise_table(world, params, order)
    scenarios = run_scenarios(args.leo_world, args.leo_params)
    result = {
        'world': _rel(args.world),
        'order': [world.target_names[i] for i in order],
        'params': _rel(args.params), 'baseline_params': _rel(args.baseline_params),
        'methods': {k: methods[k] for k in FLOWN},
        'optimum_note': 'optimum: the minimum-fuel trajectory at each flight\'s mission time '
                        '(debris_eval.optimum; rest: legs end at rest on their targets, '
                        'capture: anywhere in the capture ball), a local optimum over the '
                        'homotopy classes tried',
        'flown_path_bound_note': 'rest-to-rest delta-v of each flight\'s own legs (flown '
                                 'lengths and times), |a| <= a_max sqrt(dim): not a floor',
        'cruise_sweep': sweep,
        'noise': noise,
        'grid': {'cells': GridConfig().cells, 'smooth': GridConfig().smooth},
        'machine': {'python': sys.version.split()[0], 'platform': platform.platform(),
                    'cpus': os.cpu_count()},
        'date': datetime.datetime.now().isoformat(timespec='seconds'),
        'scenarios': scenarios,
        'scenarios_note': SCENARIO_NOTE,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1, default=float) + '\n')
    grid = GridAstar(world, GridConfig())
    figures = draw_figures(world, params, order, flights, measure, plan, grid,
                           Path(args.figures))
    print(f'Table I on {result["world"]} (order: dock -> {" -> ".join(result["order"])} '
          f'-> dock)\n')
    print(format_table(table_methods))
    figures.append(draw_pareto(sweep, Path(args.figures)))
    print('\nNavigation noise (default controller, headless, mean of '
          f'{len(NOISE_SEEDS)} seeds):\n')
    print(format_noise(noise))
    first = next(iter(scenarios.values()))
    print(f'\nOrbital scenarios on {first["world"]} ({first["dim"]}D, plant '
          f'{first["plant"]["model"]}, n = {first["plant"]["mean_motion_radps"]:.6g} rad/s, '
          f'dt {first["plant"]["dt_s"]:g} s; order: dock -> {" -> ".join(first["order"])} '
          f'-> dock)\n')
    print(format_table({k: v['metrics'] for k, v in scenarios.items()},
                       tuple((k, v['label']) for k, v in scenarios.items())))
    print(f'\n{SCENARIO_NOTE}')
    print(f'wrote {out}')
    for p in figures:
        print(f'wrote {p}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
