"""World files: the default world loads; every broken rule gives a one-line error."""
import pytest

from debris_core.world import load_world, parse_world, WorldError

GOOD = {'dock': [0.0, 0.0], 'targets': [{'name': 'T1', 'position': [5.0, 5.0]}],
        'obstacles': [{'name': 'O1', 'position': [2.0, 2.0], 'radius': 0.5}]}


def test_default_world_loads(repo):
    world = load_world(repo / 'config' / 'default_world.yaml')
    assert world.dim == 2 and world.targets.shape == (6, 2) and len(world.obstacle_radii) == 9


def broken(**changes):
    data = {k: (list(v) if isinstance(v, list) else v) for k, v in GOOD.items()}
    data.update(changes)
    return data


@pytest.mark.parametrize('data, field, rule', [
    (broken(targets=[{'position': [2.1, 2.0]}]), 'targets[0].position', 'inside or on obstacle'),
    (broken(dock=[2.0, 2.4]), 'dock', 'inside or on obstacle'),
    (broken(targets=[]), 'targets', 'non-empty'),
    (broken(targets=[{'name': 'T1'}]), 'targets[0].position', 'missing'),
    (broken(targets=[{'position': [float('nan'), 1.0]}]), 'targets[0].position[0]', 'finite'),
    (broken(obstacles=[{'position': [8.0, 8.0], 'radius': -1.0}]), 'obstacles[0].radius',
     '> 0'),
    (broken(obstacles=[{'position': [8.0, 8.0], 'radius': 'big'}]), 'obstacles[0].radius',
     'number'),
    (broken(targets=[{'position': [5.0, 5.0]}, {'position': [5.0, 5.0]}]),
     'targets[1].position', 'overlaps'),
    (broken(targets=[{'position': [5.0, 5.0, 1.0]}]), 'targets[0].position', 'coordinates'),
    (broken(targtes=[]), 'targtes', 'unknown key'),
    (broken(obstacles=[{'position': [8.0, 8.0], 'radius': 1.0, 'mass': 3}]),
     'obstacles[0].mass', 'unknown key'),
    ({'targets': GOOD['targets']}, 'dock', 'missing'),
    (broken(frame_id='/map'), 'frame_id', 'no leading /'),
    (broken(frame_id=''), 'frame_id', 'non-empty'),
])
def test_rule_violations_name_field_and_rule(data, field, rule):
    with pytest.raises(WorldError) as err:
        parse_world(data, 'w.yaml')
    msg = str(err.value)
    assert msg.startswith(f'w.yaml: {field}: ') and rule in msg and '\n' not in msg


def test_unreadable_and_invalid_yaml(tmp_path):
    with pytest.raises(WorldError, match='cannot read'):
        load_world(tmp_path / 'absent.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('dock: [0, 0\n')
    with pytest.raises(WorldError, match='not valid YAML'):
        load_world(bad)
