"""The headless mission loop agrees with the node graph and is measured by the same code."""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import yaml

from debris_core.world import load_world, parse_world
from debris_mission.headless import (flight_metrics, fly_mission, load_mission_params,
                                     mission_order, MissionParams, STATE_FAILED,
                                     STATE_TIMEOUT)
from debris_queue.ordering import mission_sequence
from debris_mission.launcher import main as mission_main
from debris_mission.metrics import held_delta_v, load_recording
from conftest import REPO

SMALL_WORLD = {  # the world of test_graph.py
    'frame_id': 'map',
    'dock': [0.0, 0.0],
    'targets': [{'name': 'A', 'position': [2.5, 0.6]}, {'name': 'B', 'position': [1.0, 2.2]}],
    'obstacles': [{'name': 'X', 'position': [1.3, 0.3], 'radius': 0.35},
                  {'name': 'Y', 'position': [2.2, 1.6], 'radius': 0.3}],
}
COMPARED = ('success', 'targets_visited', 'targets_total', 'collisions', 'legs_planned',
            'returned_to_dock')


@pytest.fixture(scope='module')
def params() -> MissionParams:
    return load_mission_params(REPO / 'config' / 'mission.yaml')


def test_params_are_read_from_the_graph_parameter_file(params):
    data = yaml.safe_load((REPO / 'config' / 'mission.yaml').read_text())
    planner = data['apf_planner']['ros__parameters']
    ctrl = data['nmpc_controller']['ros__parameters']
    assert params.capture_radius_m == planner['capture_radius_m']
    assert params.v_cruise_mps == ctrl['v_cruise_mps']
    assert params.apf.escape == planner['apf']['escape']
    assert params.nmpc.horizon == ctrl['nmpc']['horizon']
    assert params.a_max == data['chaser_sim']['ros__parameters']['a_max']


def test_headless_orders_tsp_obstacle_with_the_planner_tuning(params):
    world = parse_world(SMALL_WORLD)
    tuned = replace(params, ordering='tsp_obstacle',
                    apf=replace(params.apf, influence_distance=2.0, safety_margin=0.2))
    expected = mission_sequence(world.dock, world.targets, 'tsp_obstacle',
                                centers=world.obstacle_centers, radii=world.obstacle_radii,
                                apf_config=tuned.apf)
    assert mission_order(world, tuned) == expected
    flight = fly_mission(world, tuned)  # the default order (was: ValueError, no obstacles)
    assert flight.order == expected and flight.state == 'COMPLETE'


def test_params_reject_a_control_period_other_than_the_step(params):
    with pytest.raises(ValueError, match='nmpc.dt'):
        replace(params, dt=0.05)


def test_headless_and_graph_fly_the_small_world_alike(params, tmp_path):
    world_file = tmp_path / 'small.yaml'
    world_file.write_text(yaml.safe_dump(SMALL_WORLD))
    run = tmp_path / 'run'
    code = mission_main(['--world', str(world_file), '--params',
                         str(REPO / 'config' / 'mission.yaml'), '--run-dir', str(run),
                         '--timeout', '300'])
    assert code == 0
    graph = json.loads((run / 'metrics.json').read_text())
    flight = fly_mission(load_world(world_file), params)
    headless = flight_metrics(flight, params.capture_radius_m)
    for key in COMPARED:
        assert headless[key] == graph[key], key
    assert headless['mission_time_s'] == pytest.approx(graph['mission_time_s'], abs=1e-9)
    # same samples and commands up to COMPLETE (odometry and commands pass DDS as float64)
    rec = load_recording(run / 'bag')
    n = len(flight.t)
    np.testing.assert_allclose(rec.odom_p[:n, :2], flight.x[:, :2], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(rec.cmd_a[:n - 1, :2], flight.cmd_u, rtol=0.0, atol=1e-12)
    # both measure the flight up to COMPLETE with metrics_from_recording
    assert headless['delta_v_mps'] == pytest.approx(graph['delta_v_mps'], rel=1e-12)
    assert headless['path_length_m'] == pytest.approx(graph['path_length_m'], rel=1e-12)
    for key, value in graph['paper'].items():
        assert headless['paper'][key] == pytest.approx(value, rel=1e-12), key
    t_end = headless['mission_time_s']
    before = rec.cmd_t < t_end - 1e-9
    assert headless['delta_v_mps'] == pytest.approx(
        held_delta_v(rec.cmd_t[before], rec.cmd_a[before], t_end), rel=1e-12)


def test_a_planning_failure_ends_the_mission_with_its_reason(params):
    ring = [{'name': f'R{k}', 'radius': 0.5,
             'position': [5.0 + np.cos(k * np.pi / 4), 5.0 + np.sin(k * np.pi / 4)]}
            for k in range(8)]
    world = parse_world({'dock': [0.0, 0.0], 'targets': [{'position': [5.0, 5.0]}],
                         'obstacles': ring}, 'ring')
    flight = fly_mission(world, params)
    assert flight.state == STATE_FAILED and 'unreachable' in flight.reason
    assert len(flight.cmd_t) == 0       # the first leg failed: no command, as in the graph
    metrics = flight_metrics(flight, params.capture_radius_m)
    assert metrics['success'] is False and metrics['final_state'] == STATE_FAILED


def test_the_simulator_time_limit_ends_the_mission(params):
    world = parse_world(SMALL_WORLD, 'small')
    flight = fly_mission(world, replace(params, max_sim_time_s=5.0))
    assert flight.state == STATE_TIMEOUT and flight.t[-1] == pytest.approx(5.0)
    assert flight_metrics(flight, params.capture_radius_m)['success'] is False
