"""The live view's conversions: numpy in, Foxglove SDK messages out (decoded with their schema)."""
import dataclasses

import numpy as np
import pytest

from debris_core.status import MissionStatus, NmpcStatus
from debris_testing.foxglove_client import decode_sdk
from debris_testing.worlds import small_world
from debris_viz import scene


def _xyz(v):
    return [v.x, v.y, v.z]


def _rgba(c):
    return [c.r, c.g, c.b, c.a]


def _mission(**changes):
    base = MissionStatus(state='EXECUTING', leg=1, legs_total=3, targets_visited=1,
                         targets_total=2, goal='target 2', capture_radius_m=0.1,
                         odom_stamp=5, path_stamp=3)
    return dataclasses.replace(base, **changes)


def test_the_world_is_the_spheres_and_the_numbered_tour():
    world = small_world()
    tour = np.vstack([world.dock, world.targets, world.dock])
    update = decode_sdk(scene.world_update((world.obstacle_centers, world.obstacle_radii),
                                           tour, 0.15, 'map', 2_500_000_001, _mission()))
    obstacles, targets = update.entities
    assert obstacles.id == 'obstacles' and obstacles.frame_id == 'map'
    assert (obstacles.timestamp.seconds, obstacles.timestamp.nanos) == (2, 500_000_001)
    assert [_xyz(s.pose.position) for s in obstacles.spheres] == \
        [[*c, 0.0] for c in world.obstacle_centers.tolist()]
    assert [_xyz(s.size) for s in obstacles.spheres] == [[2 * r] * 3 for r in
                                                         world.obstacle_radii.tolist()]
    assert targets.id == 'targets'
    assert [_xyz(s.pose.position)[:2] for s in targets.spheres] == tour.tolist()
    assert [t.text for t in targets.texts] == ['dock', '1', '2']  # the dock labelled once
    assert all(_xyz(s.size) == pytest.approx([0.2] * 3) for s in targets.spheres)  # capture
    colours = [_rgba(s.color) for s in targets.spheres]
    # leg 1 flies to tour index 2 (target 2); target 1 visited
    assert colours == [_rgba(decode_sdk(c)) for c in (
        scene.DOCK_COLOR, scene.VISITED_COLOR, scene.GOAL_COLOR, scene.DOCK_COLOR)]


def test_progress_follows_the_mission_status():
    assert scene.tour_progress(None) == (0, None)
    assert scene.tour_progress(_mission(state='PLANNING', leg=0, targets_visited=0)) == (0, 1)
    assert scene.tour_progress(_mission(state='COMPLETE', leg=3, targets_visited=2)) == (2, None)
    assert scene.world_update(None, None, 0.15, 'map', 0) is None
    before_status = decode_sdk(scene.world_update(None, np.zeros((3, 2)), 0.15, 'map', 0))
    assert [e.id for e in before_status.entities] == ['targets']
    assert _xyz(before_status.entities[0].spheres[0].size) == pytest.approx([0.15] * 3)
    with pytest.raises(ValueError, match='dock first and last'):
        scene.targets_entity(np.zeros((1, 2)), 0.1, 'map', 0)
    with pytest.raises(ValueError, match='2 centres but 1 radii'):
        scene.obstacles_entity(np.zeros((2, 2)), np.ones(1), 'map', 0)


def test_the_leg_and_the_trail_are_line_strips_and_no_leg_is_a_deletion():
    leg = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.5]])
    path = decode_sdk(scene.path_update(leg, 'map', 7)).entities[0]
    assert path.id == 'path' and len(path.lines) == 1
    assert [_xyz(p)[:2] for p in path.lines[0].points] == leg.tolist()
    gone = decode_sdk(scene.path_update(np.zeros((0, 3)), 'map', 7))
    assert not gone.entities and [d.id for d in gone.deletions] == ['path']
    trail = decode_sdk(scene.trail_update(leg, 'map', 7)).entities[0]
    assert trail.id == 'trail' and len(trail.lines[0].points) == 3


def test_the_chaser_is_a_marker_an_arrow_of_its_velocity_and_a_frame():
    p, v = np.array([1.0, 2.0, 0.5]), np.array([0.0, 0.4, 0.0])
    chaser = decode_sdk(scene.chaser_update(p, v, 0.2, 2.0, 'map', 11)).entities[0]
    assert chaser.id == 'chaser' and _xyz(chaser.spheres[0].pose.position) == p.tolist()
    arrow, = chaser.arrows
    assert arrow.shaft_length + arrow.head_length == pytest.approx(0.8)  # 0.4 m/s for 2 s
    q = arrow.pose.orientation  # +x turned onto +y: a quarter turn about z
    assert [q.x, q.y, q.z, q.w] == pytest.approx([0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])
    at_rest = decode_sdk(scene.chaser_update(p, np.zeros(3), 0.2, 2.0, 'map', 11))
    assert not at_rest.entities[0].arrows
    tf, = decode_sdk(scene.chaser_transform(p, np.array([0.0, 0.0, 0.0, 2.0]), 'map',
                                            'chaser', 11)).transforms
    assert (tf.parent_frame_id, tf.child_frame_id) == ('map', 'chaser')
    assert _xyz(tf.translation) == p.tolist() and tf.rotation.w == 1.0  # normalised
    tf_zero, = decode_sdk(scene.chaser_transform(p, np.zeros(4), 'map', 'c', 0)).transforms
    assert tf_zero.rotation.w == 1.0


@pytest.mark.parametrize('direction', [[1, 0, 0], [-1, 0, 0], [0, 0, 1], [0.3, -0.4, 0.2],
                                       [-1, 1e-9, 0]])
def test_the_arrow_rotation_turns_x_onto_the_direction(direction):
    x, y, z, w = scene.rotation_towards(np.array(direction, dtype=float))
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    d = np.array(direction, dtype=float)
    assert rotation @ np.array([1.0, 0.0, 0.0]) == pytest.approx(d / np.linalg.norm(d),
                                                                 abs=1e-8)


def test_status_records_are_typed_and_match_their_schema():
    nmpc = NmpcStatus(solve_ms=0.4, latency_ms=2.0, sync_wait_ms=1.0, iterations=1,
                      solver_status='Solve_Succeeded', fallback='', max_slack_m=0.0)
    record = scene.status_record(NmpcStatus.from_values(nmpc.to_values()), 'ok')
    assert record == dict(dataclasses.asdict(nmpc), message='ok')
    schema = scene.status_schema(NmpcStatus)
    assert schema['title'] == 'debris.NmpcStatus' and set(schema['required']) == set(record)
    kinds = {'integer': int, 'number': float, 'string': str}
    assert all(isinstance(record[k], kinds[p['type']]) for k, p in schema['properties'].items())
    assert schema['properties']['solve_ms']['description'].startswith('ms, wall time')
    mission = scene.status_schema(MissionStatus)['properties']
    assert mission['leg']['type'] == 'integer' and mission['state']['type'] == 'string'


def test_the_trail_keeps_its_spacing_and_stays_whole_when_thinned():
    trail = scene.Trail(spacing_m=0.1, max_points=8)
    for k in range(13):  # every 4 cm up to 0.48 m
        trail.add(np.array([0.04 * k, 0.0]))
    pts = trail.points()
    assert pts[:, 0] == pytest.approx([0.0, 0.12, 0.24, 0.36, 0.48])
    assert np.all(pts[:, 2] == 0.0)
    trail.add(np.array([0.5, 0.0]))  # too close to be kept, but ends the trail
    assert trail.points()[-1, 0] == pytest.approx(0.5) and len(trail.points()) == 6
    for k in range(6, 20):
        trail.add(np.array([0.1 * k + 0.01, 0.0]))
    pts = trail.points()
    assert len(pts) <= 8 + 1 and pts[0, 0] == 0.0 and pts[-1, 0] == pytest.approx(1.91)
    assert np.all(np.diff(pts[:, 0]) > 0.0)
    trail.clear()
    assert trail.points().shape == (0, 3)
    with pytest.raises(ValueError, match='max_points'):
        scene.Trail(0.1, 1)
