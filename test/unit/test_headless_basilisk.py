"""The headless loop takes its plant from the parameters: the Basilisk plant (issue 16)."""
from __future__ import annotations

import numpy as np
import pytest

from chaser_sim.basilisk_plant import BasiliskPlant
from chaser_sim.orbit import OrbitParams
from debris_bringup.config_files import config_file
from debris_core.dynamics import clohessy_wiltshire, DiscreteModel
from debris_core.world import parse_world
from debris_eval.headless import (flight_metrics, fly_mission, load_mission_params,
                                  MissionParams, STATE_COMPLETE)
from debris_testing.worlds import SMALL_3D_WORLD


@pytest.fixture(scope='module')
def params() -> MissionParams:
    return load_mission_params(config_file('leo_basilisk.yaml'))


@pytest.fixture(scope='module')
def flight(params):
    return fly_mission(parse_world(SMALL_3D_WORLD), params)


def test_the_orbit_is_read_from_the_parameter_file(params):
    assert params.sim.model == 'basilisk' and params.sim.mean_motion_radps == 0.0
    assert params.sim.orbit == OrbitParams(altitude_m=450e3, inclination_deg=51.6, drag=True)
    assert params.controller.nmpc.model == 'clohessy_wiltshire'


def test_a_small_3d_world_flies_to_success_on_the_basilisk_plant(params, flight):
    metrics = flight_metrics(flight, params.planner.capture_radius_m)
    assert flight.state == STATE_COMPLETE, flight.reason
    assert metrics['success'] and metrics['returned_to_dock']
    assert metrics['targets_visited'] == 2 and metrics['collisions'] == 0
    assert metrics['min_clearance_m'] > 0.0


def test_the_headless_plant_is_basilisk(params, flight):
    """The flight's commands through a fresh Basilisk plant give the flight bit for bit; the
    same commands through CW end elsewhere (J2, drag, the nonlinear terms)."""
    plant = BasiliskPlant(params.sim.orbit, params.sim.dt, params.sim.a_max, flight.x[0])
    cw = DiscreteModel(clohessy_wiltshire(3, params.controller.nmpc.mean_motion), params.sim.dt)
    x_cw = flight.x[0]
    for u in flight.cmd_u:
        plant.step(u)
        x_cw = cw.step(x_cw, u)
    np.testing.assert_array_equal(plant.x, flight.x[-1])
    assert np.linalg.norm(x_cw[:3] - flight.x[-1, :3]) > 0.1  # m (0.34 m after 1394 s)
