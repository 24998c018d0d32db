"""Seeded random worlds (debris_core.generator): reproducible, no overlaps, feasible."""
from __future__ import annotations

import numpy as np
import pytest

from apf_planner.apf import ApfConfig, plan_leg
from debris_core.generator import GeneratorConfig, generate_world, world_to_dict
from debris_core.world import parse_world, World
from debris_queue.ordering import mission_sequence

SEEDS = range(40)


def same(a: World, b: World) -> bool:
    return (np.array_equal(a.dock, b.dock) and np.array_equal(a.targets, b.targets)
            and np.array_equal(a.obstacle_centers, b.obstacle_centers)
            and np.array_equal(a.obstacle_radii, b.obstacle_radii))


def test_same_seed_and_index_give_the_same_world_whatever_was_drawn_before():
    first = generate_world(7, 3)
    for i in range(5):  # other worlds in between change nothing
        generate_world(7, i)
    assert same(first, generate_world(7, 3))
    assert not same(first, generate_world(7, 4))
    assert not same(first, generate_world(8, 3))


@pytest.mark.parametrize('seed', SEEDS)
def test_generated_world_obeys_the_geometry_rules(seed):
    cfg = GeneratorConfig()
    w = generate_world(seed, seed % 5, cfg)
    assert isinstance(w, World)
    assert w.targets.shape == (cfg.n_targets, 2) and len(w.obstacle_radii) == cfg.n_obstacles
    assert np.all((w.targets >= 0.0) & (w.targets <= cfg.field_size_m))
    assert np.all((w.obstacle_radii >= cfg.radius_range_m[0])
                  & (w.obstacle_radii <= cfg.radius_range_m[1]))
    points = np.vstack([w.dock[None], w.targets])
    sep = np.linalg.norm(points[:, None] - points[None], axis=-1) + np.eye(len(points)) * 1e9
    assert sep.min() >= cfg.min_target_separation_m
    # no overlap: every pair of spheres keeps the gap between surfaces
    c, r = w.obstacle_centers, w.obstacle_radii
    gaps = np.linalg.norm(c[:, None] - c[None], axis=-1) - r[:, None] - r[None]
    gaps[np.diag_indices(len(r))] = np.inf
    assert gaps.min() >= cfg.obstacle_gap_m
    # dock and targets outside every sphere by the clearance
    clear = np.linalg.norm(points[:, None] - c[None], axis=-1) - r[None]
    assert clear.min() >= cfg.point_clearance_m


def test_generated_world_round_trips_through_the_world_file_rules():
    w = generate_world(2, 0)
    again = parse_world(world_to_dict(w), 'round trip')
    assert same(w, again) and again.target_names == w.target_names


@pytest.mark.parametrize('seed', range(4))
def test_generated_worlds_are_feasible_for_the_project_planner(seed):
    w = generate_world(seed, 0)
    order = mission_sequence(w.dock, w.targets, 'polygon')
    tour = np.vstack([w.dock, w.targets[order], w.dock])
    for a, b in zip(tour[:-1], tour[1:]):
        result = plan_leg(a, b, w.obstacle_centers, w.obstacle_radii, ApfConfig())
        assert result.reached, result.reason


def test_spheres_lie_between_the_points():
    """Each centre lies within the lateral offset of a segment between two mission points."""
    cfg = GeneratorConfig(lateral_offset_m=0.3)
    w = generate_world(11, 0, cfg)
    points = np.vstack([w.dock[None], w.targets])
    for c in w.obstacle_centers:
        best = np.inf
        for i in range(len(points)):
            for j in range(i + 1, len(points)):
                a, b = points[i], points[j]
                t = np.clip((c - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
                best = min(best, float(np.linalg.norm(a + t * (b - a) - c)))
        assert best <= cfg.lateral_offset_m + 1e-9


def test_three_dimensional_worlds():
    w = generate_world(1, 0, GeneratorConfig(dim=3, n_targets=5, n_obstacles=6))
    assert w.dim == 3 and w.targets.shape == (5, 3) and w.obstacle_centers.shape == (6, 3)


@pytest.mark.parametrize('kwargs, field', [
    ({'n_targets': 0}, 'n_targets'), ({'n_obstacles': -1}, 'n_obstacles'),
    ({'dim': 4}, 'dim'), ({'field_size_m': 0.0}, 'field_size_m'),
    ({'radius_range_m': (0.5, 0.2)}, 'radius_range_m'),
    ({'between_fraction': (0.2, 1.5)}, 'between_fraction'),
    ({'obstacle_gap_m': -0.1}, 'obstacle_gap_m'), ({'dock': (0.0,)}, 'dock'),
    ({'field_growth': 1.0}, 'field_growth'), ({'growth_redraws': 0}, 'growth_redraws'),
])
def test_bad_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        GeneratorConfig(**kwargs)


def test_automatic_field_grows_until_the_objects_fit():
    # 40 targets and 90 spheres do not fit a 22 m field; field_size_m=None finds a larger one
    counts = {'n_targets': 40, 'n_obstacles': 90}
    with pytest.raises(ValueError, match='cannot place'):
        generate_world(1, 0, GeneratorConfig(**counts, field_size_m=22.0, max_redraws=1))
    cfg = GeneratorConfig(**counts, field_size_m=None)
    w = generate_world(1, 0, cfg)
    assert w.targets.shape == (40, 2) and w.obstacle_radii.shape == (90,)
    assert float(np.max(w.targets)) > 22.0
    assert same(w, generate_world(1, 0, cfg))  # reproducible
    w3 = generate_world(1, 0, GeneratorConfig(**counts, dim=3, field_size_m=None))
    assert w3.targets.shape == (40, 3) and w3.obstacle_radii.shape == (90,)


def test_automatic_field_keeps_small_worlds_at_the_default_size():
    w = generate_world(1, 0, GeneratorConfig(field_size_m=None))
    assert np.all((w.targets >= 0.0) & (w.targets <= 10.0))


def test_impossible_request_is_a_clear_error():
    cfg = GeneratorConfig(n_obstacles=60, radius_range_m=(1.0, 1.5), max_attempts=20,
                          max_redraws=3)
    with pytest.raises(ValueError, match='cannot place sphere'):
        generate_world(0, 0, cfg)
    with pytest.raises(ValueError, match='seed'):
        generate_world(-1, 0)
