"""The headless mission loop flies a 3D world on the Clohessy-Wiltshire plant (issue 7)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import yaml

from debris_bringup.config_files import config_file
from debris_core.dynamics import DiscreteModel, make_model
from debris_core.world import parse_world
from debris_eval.headless import (flight_metrics, fly_mission, load_mission_params,
                                  MissionParams, STATE_COMPLETE)

LEO_PARAMS = config_file('leo_mission.yaml')
SMALL_LEO_WORLD = {  # LVLH frame, m: two targets, one keep-out sphere head-on on dock - A
    'frame_id': 'lvlh',
    'dock': [0.0, 0.0, 0.0],
    'targets': [{'name': 'A', 'position': [30.0, 40.0, 10.0]},
                {'name': 'B', 'position': [-20.0, 50.0, -15.0]}],
    'obstacles': [{'name': 'X', 'position': [15.0, 20.0, 5.0], 'radius': 6.0}],
}


@pytest.fixture(scope='module')
def leo_params() -> MissionParams:
    return load_mission_params(LEO_PARAMS)


@pytest.fixture(scope='module')
def leo_flight(leo_params):
    return fly_mission(parse_world(SMALL_LEO_WORLD), leo_params)


def test_the_plant_mean_motion_is_read_from_the_parameter_file(leo_params):
    sim = yaml.safe_load(LEO_PARAMS.read_text())['chaser_sim']['ros__parameters']
    assert leo_params.sim.model == 'clohessy_wiltshire'
    assert leo_params.sim.mean_motion_radps == sim['mean_motion_radps']
    assert leo_params.controller.nmpc.mean_motion == leo_params.sim.mean_motion_radps
    assert load_mission_params(config_file('mission.yaml')).sim.mean_motion_radps == 0.0


def test_an_orbital_plant_without_a_mean_motion_is_rejected(leo_params):
    with pytest.raises(ValueError, match='mean_motion'):
        replace(leo_params.sim, mean_motion_radps=0.0)
    with pytest.raises(ValueError, match='mean_motion_radps'):
        replace(leo_params.sim, mean_motion_radps=-1e-3)
    with pytest.raises(ValueError, match='mean_motion'):
        replace(leo_params.sim, model='double_integrator')  # keeps n > 0: would be ignored


def test_a_small_3d_world_flies_to_success_on_the_cw_plant(leo_params, leo_flight):
    metrics = flight_metrics(leo_flight, leo_params.planner.capture_radius_m)
    assert leo_flight.state == STATE_COMPLETE, leo_flight.reason
    assert metrics['success'] and metrics['returned_to_dock']
    assert metrics['targets_visited'] == 2
    assert metrics['collisions'] == 0
    assert metrics['min_clearance_m'] > 0.0
    assert leo_flight.x.shape[1] == 6


def test_the_headless_plant_is_the_cw_model(leo_params, leo_flight):
    """Replaying the commands through the CW model gives the flight; the DI does not."""
    n, dt = leo_params.sim.mean_motion_radps, leo_params.sim.dt
    cw = DiscreteModel(make_model('clohessy_wiltshire', 3, n), dt)
    di = DiscreteModel(make_model('double_integrator', 3), dt)
    x_cw = x_di = leo_flight.x[0]
    for u in leo_flight.cmd_u:
        x_cw, x_di = cw.step(x_cw, u), di.step(x_di, u)
    assert len(leo_flight.cmd_u) == len(leo_flight.x) - 1
    np.testing.assert_allclose(x_cw[:3], leo_flight.x[-1, :3], atol=1e-9)
    assert np.linalg.norm(x_di[:3] - leo_flight.x[-1, :3]) > 1.0  # m: CW drift is not small
