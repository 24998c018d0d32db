"""Bad input by class: any byte stream as a world, parameter or bag metadata file is one
line (debris_core.yaml_input), absurd magnitudes are refused at validation
(debris_core.limits), and fuzz tests (hypothesis) of the parsers and the message converters:
whatever they are given, they return valid data or raise the one error type of user mistakes.
"""
from geometry_msgs.msg import AccelStamped, Pose, PoseArray, PoseStamped
from hypothesis import given, HealthCheck, settings, strategies as st
from nav_msgs.msg import Odometry, Path
import numpy as np
import pytest
import yaml
from visualization_msgs.msg import Marker, MarkerArray

from chaser_sim.params import SimParams
from debris_bag.metadata import read_metadata
from debris_bringup.params import check_mode_params, DERIVED, load_params, UserError
from debris_core.config import ConfigError
from debris_core.limits import MAX_COORDINATE_M, MAX_RADIUS_M
from debris_core.odometry import OdometryInput
from debris_core.ros import convert
from debris_core.world import load_world, parse_world, World, WorldError
from debris_core.yaml_input import MAX_DEPTH, MAX_FILE_BYTES
from debris_eval.headless import load_mission_params

# Deterministic, no deadline (a deadline is a timed assertion), no example database on disk.
FUZZ = settings(max_examples=300, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])

GOOD_WORLD = {'dock': [0.0, 0.0], 'targets': [{'name': 'T1', 'position': [5.0, 5.0]}],
              'obstacles': [{'name': 'O1', 'position': [2.0, 2.0], 'radius': 0.5}]}
BILLION_LAUGHS = 'a: &a ["x","x"]\nb: &b [*a,*a]\nc: &c [*b,*b]\nd: [*c,*c]\n'

# (id, file content, words the one line must hold): every class of byte stream.
BYTE_STREAMS = [
    ('latin1', 'dock: [0.0, 0.0]  # caf\u00e9\n'.encode('latin-1'), 'not UTF-8 text (byte'),
    ('binary', bytes(range(256)) * 8, 'not UTF-8 text (byte'),
    ('nul_bytes', b'dock: [0.0, 0.0]\n\x00\x00\x00\n', 'not valid YAML'),
    ('not_yaml', b'dock: [0, 0\n', 'not valid YAML (line'),
    ('two_documents', b'a: 1\n---\nb: 2\n', 'not valid YAML'),
    ('anchor_bomb', BILLION_LAUGHS.encode(), 'alias *a is not supported'),
    ('deep_nesting', b'[' * 5000 + b']' * 5000, f'nested deeper than {MAX_DEPTH} levels'),
    ('huge_integer', b'dock: [' + b'9' * 5000 + b', 0.0]\n', 'not a valid'),
    ('bad_timestamp', b'dock: 2001-13-01\n', 'not a valid'),
    ('duplicate_key', b'dock: [0.0, 0.0]\ntargets: []\ndock: [1.0, 0.0]\n',
     "not valid YAML (line 3): duplicate key 'dock' (first on line 1)"),
    ('duplicate_nested_key', b'a:\n  b: 1\n  c: 2\n  b: 3\n',
     "not valid YAML (line 4): duplicate key 'b' (first on line 2)"),
]


def write(path, content: bytes):
    path.write_bytes(content)
    return path


def one_line(exc: BaseException, path) -> str:
    msg = str(exc)
    assert '\n' not in msg and msg.startswith(f'{path}: '), msg
    return msg


@pytest.mark.parametrize('content, words', [b[1:] for b in BYTE_STREAMS],
                         ids=[b[0] for b in BYTE_STREAMS])
def test_any_byte_stream_as_a_file_is_one_line_naming_the_file(tmp_path, content, words):
    for loader, error, name in ((load_world, WorldError, 'world.yaml'),
                                (load_params, UserError, 'params.yaml'),
                                (load_mission_params, ConfigError, 'mission.yaml')):
        path = write(tmp_path / name, content)
        with pytest.raises(error) as err:
            loader(path)
        assert words in one_line(err.value, path)
    bag = tmp_path / 'bag'
    bag.mkdir()
    path = write(bag / 'metadata.yaml', content)
    with pytest.raises(ValueError) as err:
        read_metadata(bag)
    assert words in one_line(err.value, path)


def test_a_huge_file_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / 'huge.yaml'
    with open(path, 'wb') as f:  # sparse: no disk used
        f.truncate(64 * MAX_FILE_BYTES)
    with pytest.raises(WorldError) as err:
        load_world(path)
    assert 'larger than 4 MiB' in one_line(err.value, path)


def test_a_folder_or_a_missing_file_is_one_line(tmp_path):
    for path in (tmp_path, tmp_path / 'absent.yaml'):
        with pytest.raises(UserError) as err:
            load_params(path)
        assert 'cannot read parameter file' in one_line(err.value, path)


def world_with(**changes):
    data = yaml.safe_load(yaml.safe_dump(GOOD_WORLD))
    data.update(changes)
    return data


@pytest.mark.parametrize('data, field, rule', [
    (world_with(targets=[{'position': [1.0e300, 5.0]}]), 'targets[0].position[0]',
     'beyond the 100000 m'),
    (world_with(dock=[0.0, -1.0e5 - 1.0]), 'dock[1]', 'beyond the 100000 m'),
    (world_with(obstacles=[{'position': [2.0, 2.0], 'radius': 1.0e300}]),
     'obstacles[0].radius', 'in [0.001, 100000] m'),
    (world_with(obstacles=[{'position': [2.0, 2.0], 'radius': 1.0e-9}]),
     'obstacles[0].radius', 'in [0.001, 100000] m'),
    (world_with(targets=[{'position': [float('inf'), 5.0]}]), 'targets[0].position[0]',
     'finite'),
    (world_with(targets=[{'position': [float('nan'), 5.0]}]), 'targets[0].position[0]',
     'finite'),
])
def test_absurd_magnitudes_are_refused_at_validation(data, field, rule):
    with pytest.raises(WorldError) as err:
        parse_world(data, 'w.yaml')
    msg = str(err.value)
    assert msg.startswith(f'w.yaml: {field}: ') and rule in msg and '\n' not in msg


def test_the_limits_themselves_are_valid_worlds():
    world = parse_world(world_with(dock=[-MAX_COORDINATE_M, 0.0],
                                   targets=[{'position': [MAX_COORDINATE_M, 0.0]}],
                                   obstacles=[]))
    assert world.targets[0, 0] == MAX_COORDINATE_M


def test_yaml_nan_and_inf_in_a_world_file_are_one_line(tmp_path):
    for word in ('.nan', '.inf', '-.inf', '1e300'):
        path = write(tmp_path / 'w.yaml', f'dock: [0.0, 0.0]\ntargets:\n  - position: '
                                          f'[{word}, 1.0]\n'.encode())
        with pytest.raises(WorldError) as err:
            load_world(path)
        assert 'targets[0].position[0]' in one_line(err.value, path)


@pytest.mark.parametrize('field, value, rule', [
    ('initial_position', (1.0e300, 0.0), '<= 100000 m'),
    ('initial_velocity', (0.0, -2.0e4), '<= 10000 m/s'),
    ('initial_position', (float('nan'), 0.0), 'finite'),
])
def test_the_simulator_refuses_an_absurd_initial_state(field, value, rule):
    with pytest.raises(ConfigError, match=rule):
        SimParams(**{field: value})


def test_the_mission_file_refuses_absurd_gains_and_times(tmp_path, repo):
    data = yaml.safe_load((repo / 'config' / 'mission.yaml').read_text())
    for node, key, value in (('nmpc_controller', 'v_cruise_mps', 1.0e300),
                             ('apf_planner', 'capture_radius_m', float('inf')),
                             ('chaser_sim', 'dt', 1.0e300)):
        bad = yaml.safe_load(yaml.safe_dump(data))
        bad[node]['ros__parameters'][key] = value
        path = tmp_path / 'mission.yaml'
        path.write_text(yaml.safe_dump(bad))
        with pytest.raises(ConfigError) as err:
            load_mission_params(path)
        assert key in str(err.value) and '\n' not in str(err.value)


DERIVED_CASES = [(node, key) for node, keys in DERIVED.items() for key in keys]


@pytest.mark.parametrize('node, key', DERIVED_CASES + [('/**', 'dim'), ('/**', 'output_dir')])
def test_a_parameter_the_run_sets_is_refused_not_overwritten(tmp_path, node, key):
    """dim, the simulator's start, world_file, the bag folder: set by the run, never by the file
    (the run would overwrite the file's value without a word); one line from the launcher's
    rules and the same line from the headless loop's reader (one copy of the rules)."""
    path = tmp_path / 'mission.yaml'
    path.write_text(yaml.safe_dump({node: {'ros__parameters': {key: [1.0, 2.0]}}}))
    user = load_params(path)
    with pytest.raises(UserError) as launcher:
        check_mode_params(path, user, simulator=True)
    with pytest.raises(ConfigError) as headless:
        load_mission_params(path)
    line = one_line(launcher.value, path)
    assert f'{node}: {key} is set by the run from ' in line and 'remove it' in line
    assert str(headless.value) == line


def test_the_installed_parameter_files_set_nothing_the_run_sets():
    from debris_bringup.config_files import config_file
    folder = config_file('mission.yaml').parent
    param_files = [p for p in sorted(folder.glob('*.yaml'))
                   if 'ros__parameters' in p.read_text(encoding='utf-8')]
    assert {'mission.yaml', 'flight_computer.yaml'} <= {p.name for p in param_files}
    for path in param_files:
        check_mode_params(path, load_params(path), simulator=path.name != 'flight_computer.yaml')


# -- fuzz: the file parsers ---------------------------------------------------------------
WORLD_KEYS = st.sampled_from(['dock', 'targets', 'obstacles', 'frame_id', 'name',
                              'position', 'radius'])
SCALARS = (st.none() | st.booleans() | st.integers() | st.text(max_size=8)
           | st.floats(allow_nan=True, allow_infinity=True))
YAML_DATA = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=4)
                         | st.dictionaries(WORLD_KEYS | st.text(max_size=6), inner, max_size=4),
                         max_leaves=20)


def plausible_world():
    """Worlds of the right shape with arbitrary numbers (most are invalid, some valid)."""
    number = st.floats(allow_nan=True, allow_infinity=True) | st.integers(-10**6, 10**6)
    point = st.lists(number, min_size=2, max_size=2)
    return st.fixed_dictionaries({
        'dock': point,
        'targets': st.lists(st.fixed_dictionaries({'position': point}), max_size=3),
        'obstacles': st.lists(st.fixed_dictionaries({'position': point, 'radius': number}),
                              max_size=3)})


def check_world(world: World) -> None:
    for arr in (world.dock, world.targets, world.obstacle_centers):
        assert np.all(np.isfinite(arr)) and np.all(np.abs(arr) <= MAX_COORDINATE_M)
    assert np.all(world.obstacle_radii > 0) and np.all(world.obstacle_radii <= MAX_RADIUS_M)


@FUZZ
@given(st.one_of(YAML_DATA, plausible_world()))
def test_fuzz_parse_world_returns_a_valid_world_or_one_line(data):
    try:
        world = parse_world(data, 'w.yaml')
    except WorldError as exc:
        assert '\n' not in str(exc) and str(exc).startswith('w.yaml: ')
    else:
        check_world(world)


@FUZZ
@given(st.binary(max_size=512) | st.text(max_size=256).map(str.encode))
def test_fuzz_world_and_parameter_files_from_any_bytes(tmp_path_factory, content):
    path = write(tmp_path_factory.mktemp('fuzz') / 'f.yaml', content)
    for loader, error in ((load_world, WorldError), (load_params, UserError)):
        try:
            loader(path)
        except error as exc:
            one_line(exc, path)


@FUZZ
@given(YAML_DATA)
def test_fuzz_parameter_files_from_any_yaml(tmp_path_factory, data):
    path = write(tmp_path_factory.mktemp('fuzz') / 'p.yaml', yaml.safe_dump(data).encode())
    try:
        load_params(path)
    except UserError as exc:
        one_line(exc, path)


# -- fuzz: the message converters ---------------------------------------------------------
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)
XYZ = st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT)


def pose(p) -> Pose:
    out = Pose()
    out.position.x, out.position.y, out.position.z = p
    return out


@FUZZ
@given(st.lists(XYZ, max_size=5), st.sampled_from([2, 3]))
def test_fuzz_pose_arrays_and_paths(points, dim):
    array = PoseArray(poses=[pose(p) for p in points])
    path = Path(poses=[PoseStamped(pose=pose(p)) for p in points])
    for convert_one, msg in ((convert.points_from_pose_array, array),
                             (convert.points_from_path, path)):
        try:
            out = convert_one(msg, dim)
        except ValueError:
            continue
        assert out.shape == (len(points), dim)
        assert np.all(np.isfinite(out)) and np.all(np.abs(out) <= MAX_COORDINATE_M)


@FUZZ
@given(st.lists(st.tuples(XYZ, ANY_FLOAT, st.sampled_from([Marker.SPHERE, Marker.CUBE]),
                          st.sampled_from([Marker.ADD, Marker.DELETE])), max_size=4),
       st.sampled_from([2, 3]))
def test_fuzz_obstacle_markers(markers, dim):
    msg = MarkerArray()
    for p, scale, kind, action in markers:
        m = Marker(type=kind, action=action, pose=pose(p))
        m.scale.x = scale
        msg.markers.append(m)
    try:
        centers, radii = convert.obstacles_from_markers(msg, dim)
    except ValueError:
        return
    assert np.all(np.isfinite(centers)) and np.all(np.abs(centers) <= MAX_COORDINATE_M)
    assert np.all(radii > 0) and np.all(radii <= MAX_RADIUS_M)


@FUZZ
@given(XYZ, XYZ, st.sampled_from([2, 3]))
def test_fuzz_odometry_and_commands(p, v, dim):
    odom = Odometry()
    odom.pose.pose.position.x, odom.pose.pose.position.y, odom.pose.pose.position.z = p
    odom.twist.twist.linear.x, odom.twist.twist.linear.y, odom.twist.twist.linear.z = v
    limits = OdometryInput()
    try:
        x = limits.check(convert.state_from_odom(odom, dim), dim)
    except ValueError:
        pass
    else:
        assert np.all(np.isfinite(x)) and np.linalg.norm(x[:dim]) <= limits.max_position_m
    cmd = AccelStamped()
    cmd.accel.linear.x, cmd.accel.linear.y, cmd.accel.linear.z = v
    try:
        u = convert.accel_from_msg(cmd, dim)
    except ValueError:
        return
    assert np.all(np.isfinite(u)) and u.shape == (dim,)


@pytest.mark.parametrize('content', [b'[]\n', b'false\n', b'0\n', b'""\n', b'[apf_planner]\n'])
def test_a_parameter_file_that_is_not_a_mapping_is_one_line(tmp_path, content):
    """An empty list or a false scalar is no file of overrides (only an empty file is)."""
    for loader, error in ((load_params, UserError), (load_mission_params, ConfigError)):
        path = write(tmp_path / 'params.yaml', content)
        with pytest.raises(error) as err:
            loader(path)
        assert 'must map node names to {ros__parameters: ...}' in one_line(err.value, path)
