"""TF without ROS middleware: the world's static frames, and the tf2_msgs the build provides.

The type hash test reads the type description rosidl installed with tf2_msgs (found through
the ament index, as ``ros2 interface`` and the recorder find it): where the build made
tf2_msgs from interfaces/, its TFMessage must be the stock Jazzy type on the wire.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from chaser_sim.params import SimParams
from debris_core.checks import is_frame_id
from debris_core.config import ConfigError
from debris_core.world import parse_world
from debris_queue.frames import static_frames
from debris_queue.params import QueueParams
from debris_testing.worlds import SMALL_WORLD, small_world

# ros2/geometry2 jazzy, tf2_msgs/msg/TFMessage (= `ros2 interface` of a stock Jazzy install)
STOCK_TFMESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def test_static_frames_are_the_dock_then_the_targets_at_the_world_positions():
    world = small_world()
    frames = static_frames(world)
    assert [child for child, _ in frames] == ['dock', 'A', 'B']
    np.testing.assert_array_equal(frames[0][1], world.dock)
    for (_, point), target in zip(frames[1:], world.targets):
        np.testing.assert_array_equal(point, target)
    assert [c for c, _ in static_frames(world, 'base', 'debris_')] == [
        'base', 'debris_A', 'debris_B']


@pytest.mark.parametrize('dock, prefix, target, match', [
    ('A', '', 'B', "'A' is used twice"),          # dock frame = a target frame
    ('dock', '', 'map', "'map' is used twice"),   # a target frame = the world frame
    ('dock', '', 'my target', 'not a frame name'),
    ('dock', 'x/', 'B', None),                     # x/A, x/B: fine
])
def test_static_frames_refuse_names_tf2_cannot_tell_apart(dock, prefix, target, match):
    data = dict(SMALL_WORLD, targets=[SMALL_WORLD['targets'][0],
                                      dict(SMALL_WORLD['targets'][1], name=target)])
    world = parse_world(data, 'w.yaml')
    if match is None:
        assert [c for c, _ in static_frames(world, dock, prefix)] == ['dock', 'x/A', 'x/B']
        return
    with pytest.raises(ValueError, match=match):
        static_frames(world, dock, prefix)


@pytest.mark.parametrize('name, ok', [
    ('map', True), ('chaser', True), ('c1/chaser', True), ('', False), ('/map', False),
    ('base link', False), (3, False)])
def test_frame_names_as_tf2_accepts_them(name, ok):
    assert is_frame_id(name) is ok


@pytest.mark.parametrize('changes, field', [
    ({'frame_id': '/map'}, 'frame_id'),
    ({'child_frame_id': ''}, 'child_frame_id'),
    ({'child_frame_id': 'map'}, 'child_frame_id: must differ'),
])
def test_simulator_frames_are_checked(changes, field):
    with pytest.raises(ConfigError, match=field):
        SimParams(**changes)


def test_queue_frame_parameters_are_checked():
    with pytest.raises(ConfigError, match='dock_frame_id'):
        QueueParams(world_file='w.yaml', dock_frame_id='/dock')
    with pytest.raises(ConfigError, match='target_frame_prefix'):
        QueueParams(world_file='w.yaml', target_frame_prefix='/debris_')


def test_tf2_msgs_tfmessage_is_the_stock_jazzy_type():
    from ament_index_python.packages import get_package_share_directory
    from tf2_msgs.msg import TFMessage

    share = Path(get_package_share_directory('tf2_msgs'))
    description = json.loads((share / 'msg' / 'TFMessage.json').read_text())
    hashes = {h['type_name']: h['hash_string'] for h in description['type_hashes']}
    assert hashes['tf2_msgs/msg/TFMessage'] == STOCK_TFMESSAGE_HASH
    fields = description['type_description_msg']['type_description']['fields']
    assert [(f['name'], f['type']['nested_type_name']) for f in fields] == [
        ('transforms', 'geometry_msgs/msg/TransformStamped')]
    assert (share / 'msg' / 'TFMessage.msg').read_text() == (
        'geometry_msgs/TransformStamped[] transforms\n')
    assert TFMessage().transforms == []
