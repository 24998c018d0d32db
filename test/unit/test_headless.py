"""The headless mission loop: parameters, ordering, failures and limits (the comparison with
the graph is in system/test_graph.py)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import yaml

from debris_bringup.config_files import config_file
from debris_core.world import parse_world
from debris_eval.headless import (flight_metrics, fly_mission, load_mission_params,
                                  mission_order, MissionParams, STATE_FAILED,
                                  STATE_TIMEOUT)
from debris_queue.ordering import mission_sequence
from debris_testing.worlds import SMALL_WORLD


@pytest.fixture(scope='module')
def params() -> MissionParams:
    return load_mission_params(config_file('mission.yaml'))


def test_params_are_read_from_the_graph_parameter_file(params):
    data = yaml.safe_load((config_file('mission.yaml')).read_text())
    planner = data['apf_planner']['ros__parameters']
    ctrl = data['nmpc_controller']['ros__parameters']
    assert params.planner.capture_radius_m == planner['capture_radius_m']
    assert params.controller.v_cruise_mps == ctrl['v_cruise_mps']
    assert params.planner.apf.escape == planner['apf']['escape']
    assert params.controller.nmpc.horizon == ctrl['nmpc']['horizon']
    assert params.sim.a_max == data['chaser_sim']['ros__parameters']['a_max']
    assert params.queue.apf == params.planner.apf


def test_headless_orders_tsp_obstacle_with_the_planner_tuning(params):
    world = parse_world(SMALL_WORLD)
    apf = replace(params.planner.apf, influence_distance=2.0, safety_margin=0.2)
    tuned = replace(params, queue=replace(params.queue, ordering='tsp_obstacle', apf=apf),
                    planner=replace(params.planner, apf=apf))
    expected = mission_sequence(world.dock, world.targets, 'tsp_obstacle',
                                centers=world.obstacle_centers, radii=world.obstacle_radii,
                                apf_config=apf)
    assert mission_order(world, tuned) == expected
    flight = fly_mission(world, tuned)  # the default order (was: ValueError, no obstacles)
    assert flight.order == expected and flight.state == 'COMPLETE'


def test_params_reject_a_control_period_other_than_the_step(params):
    with pytest.raises(ValueError, match='nmpc.dt'):
        replace(params, sim=replace(params.sim, dt=0.05))


def test_a_planning_failure_ends_the_mission_with_its_reason(params):
    ring = [{'name': f'R{k}', 'radius': 0.5,
             'position': [5.0 + np.cos(k * np.pi / 4), 5.0 + np.sin(k * np.pi / 4)]}
            for k in range(8)]
    world = parse_world({'dock': [0.0, 0.0], 'targets': [{'position': [5.0, 5.0]}],
                         'obstacles': ring}, 'ring')
    flight = fly_mission(world, params)
    assert flight.state == STATE_FAILED and 'unreachable' in flight.reason
    assert len(flight.cmd_t) == 0       # the first leg failed: no command, as in the graph
    metrics = flight_metrics(flight, params.planner.capture_radius_m)
    assert metrics['success'] is False and metrics['final_state'] == STATE_FAILED


def test_the_simulator_time_limit_ends_the_mission(params):
    world = parse_world(SMALL_WORLD, 'small')
    flight = fly_mission(world, replace(params, sim=replace(params.sim, max_sim_time_s=5.0)))
    assert flight.state == STATE_TIMEOUT and flight.t[-1] == pytest.approx(5.0)
    assert flight_metrics(flight, params.planner.capture_radius_m)['success'] is False
