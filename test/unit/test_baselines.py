"""Baselines (debris_eval: bounds, grid_astar, paper_apf, methods, campaign)."""
from __future__ import annotations

import math

from dask.distributed import Client, LocalCluster
import numpy as np
import pytest

from apf_planner.apf import path_clearance
from chaser_sim.simulator import ChaserSimulator
from debris_bringup.config_files import config_file
from debris_core.dynamics import double_integrator
from debris_core.generator import GeneratorConfig
from debris_testing.worlds import small_world
from debris_core.world import parse_world
from debris_eval.bounds import flown_path_bound, rest_to_rest_delta_v
from debris_eval.campaign import aggregate, CAMPAIGN_METHODS, CampaignTask, campaign_world
from debris_eval.grid_astar import GridAstar, GridConfig
from debris_eval.methods import method_metrics, METHODS
from debris_eval.paper_apf import paper_apf_measure, paper_apf_plan
from debris_eval.headless import load_mission_params, PdTracker

SMALL_WORLD = small_world()
TINY = GeneratorConfig(n_targets=2, n_obstacles=2, field_size_m=3.0,
                       radius_range_m=(0.2, 0.3), min_target_separation_m=0.8)


@pytest.fixture(scope='module')
def params():
    return load_mission_params(config_file('mission.yaml'))


# ---------------------------------------------------------------- lower bound

def test_lower_bound_known_answers():
    assert rest_to_rest_delta_v(1.0, 2.0) == pytest.approx(1.0)          # 2 d / T
    assert rest_to_rest_delta_v(1.0, 2.0, 1.0) == pytest.approx(2.0)     # pure bang-bang
    assert rest_to_rest_delta_v(1.0, 4.0, 1.0) == pytest.approx(4.0 - math.sqrt(12.0))
    assert rest_to_rest_delta_v(0.0, 3.0, 0.5) == 0.0
    # a huge thrust bound tends to the impulsive bound
    assert rest_to_rest_delta_v(2.0, 10.0, 1e6) == pytest.approx(0.4, rel=1e-5)
    with pytest.raises(ValueError, match='needs'):
        rest_to_rest_delta_v(1.0, 1.0, 1.0)   # 4 d / T^2 = 4 > a_max
    with pytest.raises(ValueError, match='duration_s'):
        rest_to_rest_delta_v(1.0, 0.0)


def test_bang_coast_bang_flight_attains_the_bound():
    """1 s at +1 m/s^2, 2 s coasting, 1 s at -1 m/s^2: 3 m in 4 s, rest to rest, dv = 2."""
    dt = 0.01
    sim = ChaserSimulator(double_integrator(2), dt, 1.0, np.zeros(4))
    profile = [1.0] * 100 + [0.0] * 200 + [-1.0] * 100   # along x, m/s^2
    dv = sum(float(np.linalg.norm(sim.step(np.array([a, 0.0])))) * dt for a in profile)
    np.testing.assert_allclose(sim.x, [3.0, 0.0, 0.0, 0.0], atol=1e-9)
    assert dv == pytest.approx(rest_to_rest_delta_v(3.0, 4.0, 1.0), abs=1e-9)
    assert dv > rest_to_rest_delta_v(3.0, 4.0)


# ---------------------------------------------------------------- grid A*

def test_grid_astar_plans_clear_legs_and_smoothing_shortens_them():
    cfg = GridConfig()
    raw_grid = GridAstar(SMALL_WORLD, GridConfig(smooth=False))
    grid = GridAstar(SMALL_WORLD, cfg)
    c, r = SMALL_WORLD.obstacle_centers, SMALL_WORLD.obstacle_radii
    a, b = SMALL_WORLD.dock, SMALL_WORLD.targets[0]
    raw, smooth = raw_grid(a, b, c, r), grid(a, b, c, r)
    assert raw.path is not None and smooth.path is not None
    for path in (raw.path, smooth.path):
        np.testing.assert_array_equal(path[0], a)
        np.testing.assert_array_equal(path[-1], b)
        assert path_clearance(path, c, r) >= cfg.margin_m - 1e-12
    length = [float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
              for p in (raw.path, smooth.path)]
    assert length[1] <= length[0] + 1e-12
    assert len(smooth.path) < len(raw.path)


def test_grid_astar_reports_an_enclosed_goal():
    ring = [{'name': f'R{k}', 'radius': 0.5,
             'position': [5.0 + 1.0 * math.cos(k * math.pi / 4),
                          5.0 + 1.0 * math.sin(k * math.pi / 4)]} for k in range(8)]
    world = parse_world({'dock': [0.0, 0.0], 'targets': [{'position': [5.0, 5.0]}],
                         'obstacles': ring}, 'ring')
    plan = GridAstar(world)(world.dock, world.targets[0], world.obstacle_centers,
                            world.obstacle_radii)
    assert plan.path is None and 'A*' in plan.reason


def test_grid_config_is_validated():
    with pytest.raises(ValueError, match='cells'):
        GridConfig(cells=1)
    with pytest.raises(ValueError, match='margin_m'):
        GridConfig(margin_m=-1.0)


# ---------------------------------------------------------------- the methods

@pytest.mark.parametrize('method', METHODS)
def test_each_method_flies_the_small_world(method, params):
    metrics, flight = method_metrics(method, SMALL_WORLD, params)
    bound = metrics['flown_path_bound']
    assert metrics['targets_total'] == 2
    if metrics['success']:
        assert metrics['collisions'] == 0 and metrics['targets_visited'] == 2
        assert bound['legs'] == 3
    # physics: no flight beats the bound over the legs it completed
    flown_dv = float(np.sum(np.linalg.norm(flight.cmd_u, axis=1)) * params.sim.dt)
    assert flown_dv == pytest.approx(metrics['delta_v_mps'], rel=1e-9)
    assert bound['rest_to_rest_mps'] <= metrics['delta_v_mps'] + 1e-9
    assert metrics['headless']['compute_time_mission_s'] > 0.0
    if method != 'apf':
        assert metrics['success'], metrics['headless']['reason']
    if method == 'apf':
        assert set(metrics['paper_measure']['paper']) == set(metrics['paper'])


def test_paper_measure_of_an_obstacle_free_leg(params):
    world = parse_world({'dock': [0.0, 0.0], 'targets': [{'position': [3.0, 0.0]}]}, 'free')
    plan = paper_apf_plan(world, params)
    assert plan.reached == [True, True]
    m = paper_apf_measure(world, params, plan=plan).metrics
    assert m['paper']['path_length_m'] == pytest.approx(6.0)      # there and back on a line
    assert m['paper']['total_curvature_rad'] == pytest.approx(math.pi)  # one U-turn
    assert m['paper']['waypoints'] == sum(len(p) for p in plan.paths) - 1
    assert m['success'] is True


def test_pd_tracker_gains_are_validated(params):
    with pytest.raises(ValueError, match='kp'):
        PdTracker(params, 2, kp=0.0)


def test_lower_bound_of_a_flight_uses_the_norm_of_the_thruster_box(params):
    _, flight = method_metrics('apf_mpc', SMALL_WORLD, params)
    bound = flown_path_bound(flight, params.sim.a_max)
    assert bound['a_max_norm_mps2'] == pytest.approx(params.sim.a_max * math.sqrt(2.0))
    assert bound['rest_to_rest_unbounded_mps'] <= bound['rest_to_rest_mps']


# ---------------------------------------------------------------- campaigns

TIMING_KEYS = {'cpu_s', 'obstacle_matrix_s', 'compute_time_s', 'compute_time_per_leg_max_s'}


def _without_timing(value):
    if isinstance(value, dict):
        return {k: _without_timing(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_without_timing(v) for v in value]
    return value


def test_campaign_worlds_on_a_dask_local_cluster_match_direct_evaluation(params):
    # dask[distributed] is pinned in requirements.txt: a missing install must fail, not skip
    tasks = [CampaignTask(3, i, TINY, params) for i in range(3)]
    direct = [campaign_world(t) for t in tasks]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        via_dask = client.gather(client.map(campaign_world, tasks, pure=False))
    assert [r['index'] for r in via_dask] == [0, 1, 2]
    assert _without_timing(via_dask) == _without_timing(direct)
    summary = aggregate(via_dask)
    assert set(summary['methods']) == set(CAMPAIGN_METHODS)
    for method, v in summary['methods'].items():  # the aggregate counts the records
        assert v['success_rate'] == sum(r['methods'][method]['success'] for r in direct) / 3
    assert summary['orderings']['tsp']['tour_length_over_tsp']['mean'] == pytest.approx(1.0)
    assert summary['orderings']['polygon']['tour_length_over_tsp']['min'] >= 1.0 - 1e-6


def test_orderings_not_flown_are_reported_as_not_flown_not_as_failures(params):
    tasks = [CampaignTask(3, i, TINY, params, fly_orderings=False) for i in range(4)]
    records = [campaign_world(t) for t in tasks]
    summary = aggregate(records)
    for name, v in summary['orderings'].items():
        if not isinstance(v, dict):
            continue
        flown = [r['orderings'][name] for r in records if 'flight' in r['orderings'][name]]
        assert v['flown'] == len(flown) and v['flown'] + v['not_flown'] == len(records)
        if flown:  # the rate counts the flown missions only
            assert v['success_rate'] == sum(e['flight']['success'] for e in flown) / len(flown)
        else:
            assert v['success_rate'] is None
