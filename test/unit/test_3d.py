"""3D missions: ordering, APF, NMPC (both prediction models on the CW plant) and the LEO
scenario's configuration (the 3D graph flight is in system/test_graph.py)."""
import itertools

import numpy as np
import pytest
import yaml

from apf_planner.apf import ApfConfig, path_is_clear, plan_leg
from debris_bringup.config_files import config_file
from debris_core.dynamics import (DiscreteModel, make_model, mean_motion_from_altitude,
                                  saturate)
from debris_core.world import load_world
from debris_queue.ordering import mission_sequence, ORDERING_METHODS, tour_length
from nmpc_controller.ocp import NmpcConfig
from nmpc_controller.reference import PathReference
from nmpc_controller.solver import NmpcSolver

LEO_WORLD = config_file('leo_world.yaml')
LEO_MISSION = config_file('leo_mission.yaml')
N_LEO = mean_motion_from_altitude(450e3)  # rad/s


def leo_params() -> dict:
    return {name: body['ros__parameters']
            for name, body in yaml.safe_load(LEO_MISSION.read_text()).items()}


def nmpc_config(**overrides) -> NmpcConfig:
    values = dict(leo_params()['nmpc_controller']['nmpc'])
    values.update(overrides)
    return NmpcConfig(**values)


def brute_force_length(dock: np.ndarray, targets: np.ndarray) -> float:
    return min(tour_length(np.vstack([dock, targets[list(p)]]))
               for p in itertools.permutations(range(len(targets))))


# ---------------------------------------------------------------- ordering

@pytest.mark.parametrize('seed', range(10))
def test_tsp_ordering_of_3d_points_is_the_shortest_tour(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 8))
    dock, targets = rng.uniform(-200.0, 200.0, 3), rng.uniform(-200.0, 200.0, (n, 3))
    seq = mission_sequence(dock, targets, 'tsp')
    assert sorted(seq) == list(range(n))
    length = tour_length(np.vstack([dock, targets[seq]]))
    # fast-tsp's integer costs: optimal to half a cost level (1/65535 of the longest edge)
    assert length <= brute_force_length(dock, targets) * (1.0 + 1e-4)
    assert seq == mission_sequence(dock.copy(), targets.copy(), 'tsp')  # repeatable


def test_polygon_ordering_refuses_3d_and_the_leo_mission_uses_tsp():
    world = load_world(LEO_WORLD)
    with pytest.raises(ValueError, match='2D'):
        mission_sequence(world.dock, world.targets, 'polygon')
    ordering = leo_params()['debris_queue']['ordering']
    assert ordering in ORDERING_METHODS
    seq = mission_sequence(world.dock, world.targets, ordering)
    assert tour_length(np.vstack([world.dock, world.targets[seq]])) == pytest.approx(
        brute_force_length(world.dock, world.targets), rel=1e-4)


# ---------------------------------------------------------------- LEO configuration

def test_leo_configuration_is_consistent():
    world = load_world(LEO_WORLD)
    params = leo_params()
    sim, nmpc = params['chaser_sim'], params['nmpc_controller']
    assert world.dim == 3 and world.frame_id == sim['frame_id'] == nmpc['frame_id']
    assert sim['model'] == nmpc['nmpc']['model'] == 'clohessy_wiltshire'
    # n of a circular orbit 450 km high, the same in the plant and the prediction model
    assert sim['mean_motion_radps'] == pytest.approx(N_LEO, rel=1e-12)
    assert nmpc['nmpc']['mean_motion'] == sim['mean_motion_radps']
    assert nmpc['nmpc']['dt'] == sim['dt'] and nmpc['nmpc']['a_max'] == sim['a_max']
    assert nmpc['a_ref_mps2'] < sim['a_max']
    assert nmpc_config().horizon == 20
    apf_cfg = ApfConfig(**params['apf_planner']['apf'])
    extent = float(np.ptp(np.vstack([world.dock, world.targets]), axis=0).max())
    assert 100.0 <= extent <= 1000.0  # m: a few hundred metres of field
    # every target can be captured outside the planner's inflated keep-out spheres
    gaps = (np.linalg.norm(world.targets[:, None] - world.obstacle_centers[None], axis=2)
            - world.obstacle_radii[None])
    assert gaps.min() > apf_cfg.safety_margin + params['apf_planner']['capture_radius_m']


def test_every_leo_leg_is_planned_clear_in_3d():
    world = load_world(LEO_WORLD)
    apf_cfg = ApfConfig(**leo_params()['apf_planner']['apf'])
    seq = mission_sequence(world.dock, world.targets, 'tsp')
    tour = np.vstack([world.dock, world.targets[seq], world.dock])
    c, r = world.obstacle_centers, world.obstacle_radii
    for a, b in zip(tour[:-1], tour[1:]):
        leg = plan_leg(a, b, c, r, apf_cfg)
        assert leg.reached, leg.reason
        assert np.array_equal(leg.path[0], a) and np.array_equal(leg.path[-1], b)
        assert leg.path.shape[1] == 3
        assert path_is_clear(leg.path, c, r, apf_cfg.safety_margin)


# ---------------------------------------------------------------- NMPC in 3D on the CW plant

@pytest.mark.parametrize('model', ['clohessy_wiltshire', 'double_integrator'])
def test_nmpc_3d_keepout_around_a_sphere_on_the_straight_line(model):
    # LEO scale: a leader flies 120 m straight through a 15 m sphere (centre 0.5 m off the line
    # in y and z); the CW plant, either prediction model
    cfg = nmpc_config(model=model, mean_motion=N_LEO if model == 'clohessy_wiltshire' else 0.0)
    nmpc = NmpcSolver(cfg, 3)
    plant = DiscreteModel(make_model('clohessy_wiltshire', 3, N_LEO), cfg.dt)
    center, radius = np.array([60.0, 0.5, 0.5]), 15.0
    path = PathReference(np.array([[0.0, 0.0, 0.0], [120.0, 0.0, 0.0]]), 0.15, 0.005)
    leader = {'pos': np.zeros(3), 'vel': np.zeros(3)}
    x, u = np.zeros(6), np.zeros(3)
    distance, results = [], []
    for _ in range(700):
        ref_pos, ref_vel = path.horizon(leader['pos'], cfg.horizon, cfg.dt,
                                        velocity=leader['vel'])
        leader['pos'], leader['vel'] = ref_pos[0], ref_vel[0]
        result = nmpc.solve(x, u, ref_pos, ref_vel, center[None, :], np.array([radius]))
        results.append(result)
        u = result.u
        assert np.all(np.abs(u) <= cfg.a_max + 1e-12)
        x = plant.step(x, saturate(u, cfg.a_max))
        distance.append(np.linalg.norm(x[:3] - center))
    margin = cfg.keepout_margin
    assert min(distance) >= radius + margin - 1e-2     # the margin holds, not only the sphere
    assert min(distance) <= radius + margin + 0.5      # and the straight line was left for it
    assert all(r.fallback == '' and r.max_slack_m <= 1e-2 for r in results)
    np.testing.assert_allclose(x[:3], [120.0, 0.0, 0.0], atol=0.1)
    assert np.linalg.norm(x[3:]) < 0.01
