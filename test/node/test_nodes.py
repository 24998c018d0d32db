"""Node-level tests of the planner, NMPC and queue nodes (in-process, real DDS)."""

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.srv import SelfTest
from geometry_msgs.msg import AccelStamped, PoseArray
from nav_msgs.msg import Odometry, Path
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from visualization_msgs.msg import MarkerArray
import yaml

from apf_planner.apf import ApfConfig
from apf_planner.planner_node import PlannerNode
from debris_core.generator import generate_world, GeneratorConfig, world_to_dict
from debris_core.geometry import path_clearance
from debris_core import topics
from debris_core.ros import contract, convert
from debris_core.ros.runner import EXECUTORS, make_executor, SINGLE_THREADED
from debris_testing.fixtures import wait_for
from debris_queue.ordering import mission_sequence
from debris_queue.queue_node import QueueNode
from nmpc_controller.nmpc_node import NmpcNode

DEADLINE_S = 30.0
CENTERS = np.array([[1.5, 0.1]])
RADII = np.array([0.4])
TOUR = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 0.0]])
LEG = np.array([[0.0, -1.0], [3.0, -1.0]])  # m, a leg clear of the obstacle X


class Harness:
    """A test node playing the rest of the graph: publishes inputs, records outputs."""

    def __init__(self, *nodes, executor: str = SINGLE_THREADED):
        self.node = rclpy.create_node('harness')
        self.ex = make_executor(executor)
        for n in (self.node, *nodes):
            self.ex.add_node(n)
        self.nodes = nodes
        self.got = {'path': [], 'status': [], 'cmd': [], 'nmpc': [], 'targets': []}
        pub = self.node.create_publisher
        self.targets = pub(PoseArray, topics.TARGETS_TOPIC, contract.LATCHED_QOS)
        self.obstacles = pub(MarkerArray, topics.OBSTACLES_TOPIC, contract.LATCHED_QOS)
        self.odom = pub(Odometry, topics.ODOM_TOPIC, contract.STREAM_QOS)
        self.path = pub(Path, topics.PATH_TOPIC, contract.LATCHED_QOS)
        sub = self.node.create_subscription
        sub(Path, topics.PATH_TOPIC, self.got['path'].append, contract.LATCHED_QOS)
        sub(DiagnosticArray, topics.MISSION_STATUS_TOPIC, self.got['status'].append,
            contract.LATCHED_QOS)
        sub(AccelStamped, topics.ACCEL_CMD_TOPIC, self.got['cmd'].append, contract.STREAM_QOS)
        sub(DiagnosticArray, topics.NMPC_STATUS_TOPIC, self.got['nmpc'].append,
            contract.STREAM_QOS)
        sub(PoseArray, topics.TARGETS_TOPIC, self.got['targets'].append, contract.LATCHED_QOS)

    def world(self):
        stamp = convert.time_msg(0.0)
        self.targets.publish(convert.pose_array_msg(TOUR, stamp, 'map'))
        self.obstacles.publish(convert.obstacle_markers_msg(CENTERS, RADII, ('X',), stamp,
                                                            'map', 2))

    def give_world(self, planner):
        """Publish the world; wait until ``planner`` has the tour and the obstacle."""
        self.world()
        sup = planner.supervisor
        assert self.spin_until(lambda: sup.tour is not None and len(sup.radii) == 1)

    def give_leg(self, nmpc, points=LEG):
        """Publish the world and a leg; wait until ``nmpc`` has both."""
        self.world()
        self.path.publish(convert.path_msg(points, convert.time_msg(0), 'map'))
        assert self.spin_until(lambda: nmpc.path is not None and len(nmpc.radii) == 1)

    def send_odom(self, t, x):
        self.odom.publish(convert.odom_msg(np.asarray(x, float), 2, convert.time_msg(t), 'map',
                                           'chaser'))

    def spin_until(self, predicate, what: str = 'the condition'):
        return wait_for(predicate, what, step=lambda: self.ex.spin_once(timeout_sec=0.02))

    def close(self):
        self.ex.shutdown()
        for n in (*self.nodes, self.node):
            n.destroy_node()


def planner_node():
    """The planner awaiting the harness (no NMPC here) before its first status."""
    return PlannerNode(parameter_overrides=[Parameter('await_consumers', value=False),
                                            Parameter('await_nodes', value=['harness'])])


def last_status(h):
    return convert.diagnostic_values(h.got['status'][-1], 'mission')


@pytest.mark.parametrize('executor', EXECUTORS)
def test_planner_plans_clear_legs_and_advances_on_capture(executor):
    planner = planner_node()
    h = Harness(planner, executor=executor)
    h.give_world(planner)
    h.send_odom(0.0, [0.0, 0.0, 0.0, 0.0])
    assert h.spin_until(lambda: len(h.got['path']) == 1)
    leg0 = convert.points_from_path(h.got['path'][0], 2)
    assert path_clearance(leg0, CENTERS, RADII) > 0.0
    np.testing.assert_allclose(leg0[-1], TOUR[1])
    assert h.spin_until(lambda: h.got['status'] and last_status(h)['state'] == 'EXECUTING')
    # the service answers the mission status as it stands (what a restarted simulator asks)
    client = h.node.create_client(SelfTest, f'/apf_planner/{topics.MISSION_STATUS_SERVICE}')
    assert h.spin_until(client.service_is_ready)
    answer = client.call_async(SelfTest.Request())
    assert h.spin_until(answer.done)
    assert len(answer.result().status) == 1
    assert convert.diagnostic_values(answer.result(), 'mission') == last_status(h)
    # near the target but too fast: not captured
    h.send_odom(1.0, [2.95, 0.0, 0.5, 0.0])
    assert h.spin_until(lambda: last_status(h)['odom_stamp'] == str(1_000_000_000))
    assert last_status(h)['leg'] == '0' and len(h.got['path']) == 1
    # slow inside the capture radius: target visited, leg 1 planned from the actual state
    h.send_odom(2.0, [2.95, 0.02, 0.01, 0.0])
    assert h.spin_until(lambda: len(h.got['path']) == 2)
    leg1 = convert.points_from_path(h.got['path'][1], 2)
    np.testing.assert_allclose(leg1[0], [2.95, 0.02])
    np.testing.assert_allclose(leg1[-1], TOUR[2])
    assert h.spin_until(lambda: last_status(h)['targets_visited'] == '1')
    # NaN odometry is rejected, the mission state does not move
    h.send_odom(3.0, [np.nan, 0.0, 0.0, 0.0])
    assert h.spin_until(lambda: planner.rejected_odom == 1)
    h.send_odom(4.0, [0.0, 0.03, 0.0, 0.0])
    assert h.spin_until(lambda: last_status(h)['state'] == 'COMPLETE')
    assert last_status(h)['targets_visited'] == '1' and last_status(h)['targets_total'] == '1'
    h.close()


def test_planner_reports_a_leg_it_cannot_plan():
    planner = planner_node()
    h = Harness(planner)
    h.give_world(planner)
    # the chaser starts inside an obstacle's safety margin: no leg can be planned from there
    h.send_odom(0.0, [1.5, 0.55, 0.0, 0.0])
    assert h.spin_until(lambda: h.got['status'] and last_status(h)['state'] == 'FAILED')
    assert h.got['path'] == []
    assert h.got['status'][-1].status[0].level == b'\x02'
    h.close()


def nmpc_node(**params):
    base = {'sync_with_planner': False, 'odom_timeout_s': 0.3, 'await_consumers': False}
    base.update(params)
    return NmpcNode(parameter_overrides=[Parameter(k, value=v) for k, v in base.items()])


@pytest.mark.parametrize('executor', EXECUTORS)
def test_nmpc_commands_within_bounds_never_nan_and_brakes_on_stale_odometry(executor):
    nmpc = nmpc_node()
    h = Harness(nmpc, executor=executor)
    h.give_leg(nmpc)
    for k in range(5):  # each sample answered by a command with its stamp (however slow)
        h.send_odom(0.1 * k, [0.0, -1.0, 0.3, 0.0])
        stamp = round(0.1 * k * 1e9)
        assert h.spin_until(lambda: any(convert.time_ns(c.header.stamp) == stamp
                                        for c in h.got['cmd']))
    u = np.array([convert.accel_from_msg(c, 2) for c in h.got['cmd']])
    assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= 0.2 + 1e-9)
    # NaN odometry: rejected, no command answers it
    h.send_odom(0.5, [np.nan, -1.0, 0.3, 0.0])
    assert h.spin_until(lambda: nmpc.counters['rejected_odom'] == 1)
    # odometry stops: after the time-out the node brakes against the last velocity (+x)
    n_before = len(h.got['cmd'])
    assert h.spin_until(lambda: len(h.got['cmd']) >= n_before + 3)
    brake = np.array([convert.accel_from_msg(c, 2) for c in h.got['cmd'][n_before:]])
    assert np.all(np.isfinite(brake)) and brake[0, 0] < 0.0
    assert np.all(np.abs(brake) <= 0.2 + 1e-9)
    stale = [convert.diagnostic_values(m, 'nmpc') for m in h.got['nmpc']]
    assert any(v['fallback'] == 'odom_stale' for v in stale)
    # fresh odometry: the NMPC resumes tracking
    h.send_odom(3.0, [0.5, -1.0, 0.0, 0.0])
    assert h.spin_until(lambda: nmpc.stale_state is None
                        and any(convert.time_ns(c.header.stamp) == 3_000_000_000
                                for c in h.got['cmd']))
    h.close()


def test_stale_dead_reckoning_uses_the_prediction_model():
    # 10 km radially out on a LEO orbit, at rest: Clohessy-Wiltshire accelerates the chaser
    # outwards at 3 n^2 x = 0.038 m/s^2, which the double integrator would not see
    n = 1.119e-3  # rad/s
    nmpc = nmpc_node(**{'nmpc.model': 'clohessy_wiltshire', 'nmpc.mean_motion': n})
    h = Harness(nmpc)
    h.send_odom(0.0, [1.0e4, 0.0, 0.0, 0.0])
    assert h.spin_until(lambda: nmpc.odom is not None)
    assert h.spin_until(lambda: nmpc.stale_state is not None and len(h.got['cmd']) >= 2)
    assert nmpc.stale_state[2] > 0.0  # m/s, outward drift dead reckoned
    brake = np.array([convert.accel_from_msg(c, 2) for c in h.got['cmd']])
    assert brake[-1, 0] < 0.0 and np.all(np.abs(brake) <= 0.2 + 1e-9)
    h.close()


def test_nmpc_tracks_the_last_path_when_the_planner_goes_silent():
    # lockstep, but no planner answers: after sync_timeout_s of wall time the NMPC flies on
    nmpc = nmpc_node(sync_with_planner=True, sync_timeout_s=0.3)
    h = Harness(nmpc)
    h.give_leg(nmpc)
    h.send_odom(0.0, [0.0, -1.0, 0.0, 0.0])
    assert h.spin_until(lambda: len(h.got['cmd']) == 1 and len(h.got['nmpc']) == 1)
    assert nmpc.counters['sync_timeouts'] == 1
    status = convert.diagnostic_values(h.got['nmpc'][-1], 'nmpc')
    assert float(status['sync_wait_ms']) >= 300.0 and status['fallback'] == ''
    u = convert.accel_from_msg(h.got['cmd'][0], 2)
    assert u[0] > 0.0 and np.all(np.abs(u) <= 0.2 + 1e-9)  # towards the path's goal (+x)
    h.close()


def test_nmpc_counts_and_reports_solves_longer_than_the_control_period():
    # a 10 us control period: no solve (Python glue alone takes longer) fits in it
    nmpc = nmpc_node(**{'nmpc.dt': 1e-5, 'odom_timeout_s': 0.5})
    h = Harness(nmpc)
    diagnostics = []
    h.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS_TOPIC, diagnostics.append,
                               contract.STREAM_QOS)
    h.give_leg(nmpc)
    for k in range(3):
        h.send_odom(0.1 * k, [0.0, -1.0, 0.0, 0.0])
        assert h.spin_until(lambda: len(h.got['cmd']) == k + 1)
    assert nmpc.counters['overruns'] == 3 and nmpc.counters['steps'] == 3

    def reported():
        values = [convert.diagnostic_values(m, 'nmpc_controller: control') for m in diagnostics]
        return [v for v in values if v is not None and v.get('overruns') == '3']
    assert h.spin_until(lambda: reported())
    assert all(np.all(np.isfinite(convert.accel_from_msg(c, 2))) for c in h.got['cmd'])
    h.close()


def test_nmpc_rejects_a_path_into_an_obstacle():
    nmpc = nmpc_node()
    h = Harness(nmpc)
    h.world()
    assert h.spin_until(lambda: len(nmpc.radii) == 1)
    h.path.publish(convert.path_msg(np.array([[0.0, 0.0], [3.0, 0.0]]), convert.time_msg(0),
                                    'map'))
    assert h.spin_until(lambda: nmpc.counters['rejected_paths'] == 1)
    assert nmpc.path is None
    h.close()


def absurd_messages():
    """A tour, obstacles and a path with a NaN or a finite but absurd (1e300 m) number."""
    stamp = convert.time_msg(0.0)
    for bad in (np.nan, 1.0e300):
        tour, centers = TOUR.copy(), CENTERS.copy()
        tour[1, 0] = centers[0, 1] = bad
        yield (convert.pose_array_msg(tour, stamp, 'map'),
               convert.obstacle_markers_msg(centers, RADII, ('X',), stamp, 'map', 2),
               convert.path_msg(LEG * [1.0, bad], stamp, 'map'))
    yield (None, convert.obstacle_markers_msg(CENTERS, np.array([1.0e300]), ('X',), stamp,
                                              'map', 2), None)


def finite_values(messages):
    """No key-value of these DiagnosticArrays is a NaN or an Inf."""
    return not any(kv.value.lower() in ('nan', 'inf', '-inf')
                   for m in messages for s in m.status for kv in s.values)


def test_planner_rejects_nan_and_absurd_world_messages_and_goes_on():
    planner = planner_node()
    h = Harness(planner)
    for targets, obstacles, _ in absurd_messages():
        for msg, pub in ((targets, h.targets), (obstacles, h.obstacles)):
            if msg is not None:
                pub.publish(msg)
        h.send_odom(0.0, [0.0, 0.0, 0.0, 0.0])
        h.spin_until(lambda: len(h.got['targets']) >= 1)
        for _ in range(20):
            h.ex.spin_once(timeout_sec=0.01)
        assert planner.supervisor.tour is None and len(planner.supervisor.radii) == 0
    assert h.got['path'] == [] and finite_values(h.got['status'])
    h.give_world(planner)  # alive: the good world that follows is flown
    h.send_odom(0.1, [0.0, 0.0, 0.0, 0.0])
    assert h.spin_until(lambda: len(h.got['path']) == 1)
    assert np.all(np.isfinite(convert.points_from_path(h.got['path'][0], 2)))
    assert finite_values(h.got['status'])
    h.close()


def test_nmpc_rejects_nan_and_absurd_paths_and_obstacles_and_goes_on():
    nmpc = nmpc_node()
    h = Harness(nmpc)
    rejected = 0
    for _, obstacles, path in absurd_messages():
        h.obstacles.publish(obstacles)
        if path is not None:
            h.path.publish(path)
            rejected += 1
            assert h.spin_until(lambda: nmpc.counters['rejected_paths'] == rejected)
        h.send_odom(0.0, [0.0, -1.0, 0.0, 0.0])
        for _ in range(20):
            h.ex.spin_once(timeout_sec=0.01)
        assert nmpc.path is None and len(nmpc.radii) == 0
    h.give_leg(nmpc)  # alive: the good leg that follows is tracked
    h.send_odom(0.1, [0.0, -1.0, 0.0, 0.0])
    assert h.spin_until(lambda: any(convert.time_ns(c.header.stamp) == 100_000_000
                                    for c in h.got['cmd']))
    assert all(np.all(np.isfinite(convert.accel_from_msg(c, 2))) for c in h.got['cmd'])
    assert finite_values(h.got['nmpc'])
    h.close()


@pytest.mark.parametrize('factory, name, value, field', [
    (nmpc_node, 'nmpc.a_maxx', 0.3, 'nmpc.a_maxx'),
    (nmpc_node, 'nmpc.horizon', 0, 'horizon'),
    (nmpc_node, 'v_cruise_mps', -1.0, 'v_cruise'),
])
def test_nmpc_bad_parameters_name_the_parameter(factory, name, value, field):
    with pytest.raises(ValueError, match=field):
        factory(**{name: value})


def test_planner_and_queue_reject_unknown_and_bad_parameters(repo):
    with pytest.raises(ValueError, match='capture_radius_mm'):
        PlannerNode(parameter_overrides=[Parameter('capture_radius_mm', value=0.1)])
    with pytest.raises(ValueError, match='world_file'):
        QueueNode()
    with pytest.raises(ValueError, match='polygon'):
        QueueNode(parameter_overrides=[
            Parameter('world_file', value=str(repo / 'config/default_world.yaml')),
            Parameter('ordering', value='random')])


def test_queue_latches_the_ordered_tour(repo):
    queue = QueueNode(parameter_overrides=[
        Parameter('world_file', value=str(repo / 'config/default_world.yaml'))])
    h = Harness(queue)
    assert h.spin_until(lambda: len(h.got['targets']) == 1)
    tour = convert.points_from_pose_array(h.got['targets'][0], 2)
    assert len(tour) == 8
    np.testing.assert_allclose(tour[0], [0.0, 0.0])
    np.testing.assert_allclose(tour[-1], [0.0, 0.0])
    h.close()


def test_queue_plans_tsp_obstacle_costs_with_its_apf_parameters(tmp_path):
    # generated world 9 of seed 7: its tsp_obstacle order depends on the planner tuning
    world = generate_world(7, 9, GeneratorConfig(n_targets=4, n_obstacles=6))
    world_file = tmp_path / 'world.yaml'
    world_file.write_text(yaml.safe_dump(world_to_dict(world)))
    tuned = ApfConfig(influence_distance=2.0, safety_margin=0.25)
    obstacles = {'centers': world.obstacle_centers, 'radii': world.obstacle_radii}
    expected = mission_sequence(world.dock, world.targets, 'tsp_obstacle', **obstacles,
                                apf_config=tuned)
    assert expected != mission_sequence(world.dock, world.targets, 'tsp_obstacle', **obstacles)
    queue = QueueNode(parameter_overrides=[
        Parameter('world_file', value=str(world_file)),
        Parameter('ordering', value='tsp_obstacle'),
        Parameter('apf.influence_distance', value=2.0),
        Parameter('apf.safety_margin', value=0.25)])
    assert queue.params.apf == tuned
    assert queue.order == expected
    queue.destroy_node()
    with pytest.raises(ValueError, match=r'parameter apf.influence_distance: must be in'):
        QueueNode(parameter_overrides=[Parameter('world_file', value=str(world_file)),
                                       Parameter('apf.influence_distance', value=-1.0)])


def test_nmpc_rejects_absurd_odometry_and_resets_when_time_goes_backwards():
    nmpc = nmpc_node(max_speed_mps=5.0)
    h = Harness(nmpc)
    h.give_leg(nmpc)
    h.send_odom(1.0, [0.0, -1.0, 0.1, 0.0])
    assert h.spin_until(lambda: len(h.got['cmd']) == 1)
    h.send_odom(1.1, [0.0, -1.0, 50.0, 0.0])        # 50 m/s: a navigation glitch
    assert h.spin_until(lambda: nmpc.counters['rejected_odom'] == 1)
    h.send_odom(0.2, [0.0, -1.0, 0.1, 0.0])         # the clock was reset
    assert h.spin_until(lambda: nmpc.counters['time_resets'] == 1 and len(h.got['cmd']) >= 2)
    # the reset sample is answered next (dead-reckoning brakes may follow once it is stale)
    assert convert.time_ns(h.got['cmd'][1].header.stamp) == 200_000_000
    assert all(np.all(np.isfinite(convert.accel_from_msg(c, 2))) for c in h.got['cmd'])
    h.close()


def test_command_stamp_equals_a_wall_clock_odometry_stamp_exactly():
    nmpc = nmpc_node()
    h = Harness(nmpc)
    h.give_leg(nmpc)
    stamp_ns = 1_797_163_529_933_968_563          # a system-clock stamp (float s loses ns)
    msg = convert.odom_msg(np.array([0.0, -1.0, 0.1, 0.0]), 2, convert.time_msg_ns(stamp_ns),
                           'map', 'chaser')
    h.odom.publish(msg)
    assert h.spin_until(lambda: len(h.got['cmd']) == 1)
    assert convert.time_ns(h.got['cmd'][0].header.stamp) == stamp_ns
    h.close()


def test_nmpc_checks_a_path_that_arrives_before_the_obstacles():
    nmpc = nmpc_node()
    h = Harness(nmpc)
    # the leg goes straight through X; the obstacles are only published afterwards
    h.path.publish(convert.path_msg(np.array([[0.0, 0.0], [3.0, 0.0]]), convert.time_msg(0),
                                    'map'))
    assert h.spin_until(lambda: nmpc.path_candidate is not None)
    assert nmpc.path is None
    h.world()
    assert h.spin_until(lambda: nmpc.counters['rejected_paths'] == 1)
    assert nmpc.path is None
    h.close()


def test_parameters_are_described_and_a_runtime_change_is_refused():
    nmpc = nmpc_node()
    # the NMPC's weights are compiled into its CasADi function: read-only, refused
    result = nmpc.set_parameters([Parameter('nmpc.w_track', value=2.0)])[0]
    assert not result.successful and 'read-only' in result.reason
    assert nmpc.params.nmpc.w_track == 1.0  # nothing changed behind the refusal
    assert not nmpc.describe_parameter('v_cruise_mps').read_only  # a live one
    desc = nmpc.describe_parameter('nmpc.a_max')
    assert desc.read_only and 'thruster' in desc.description.lower()
    assert desc.floating_point_range[0].from_value == 0.0
    assert 'one of' in nmpc.describe_parameter('reference').additional_constraints
    nmpc.destroy_node()


def test_a_parameter_outside_its_range_is_one_config_error():
    from debris_core.config import ConfigError
    with pytest.raises(ConfigError, match=r'parameter nmpc.a_max: must be in \[0, 1000\]'):
        nmpc_node(**{'nmpc.a_max': -0.2})


def test_a_live_parameter_takes_effect_at_the_next_control_step():
    nmpc = nmpc_node(reference='path')  # path following: the speed profile is visible
    h = Harness(nmpc)
    h.give_leg(nmpc)
    h.send_odom(0.0, [0.0, -1.0, 0.0, 0.0])
    assert h.spin_until(lambda: len(h.got['cmd']) == 1)
    assert nmpc.controller.reference.v_cruise == 0.4
    result = nmpc.set_parameters([Parameter('v_cruise_mps', value=0.15)])[0]
    assert result.successful, result.reason
    h.send_odom(0.1, [0.0, -1.0, 0.0, 0.0])
    assert h.spin_until(lambda: len(h.got['cmd']) == 2)
    assert nmpc.controller.reference.v_cruise == 0.15  # rebuilt from here with the new law
    # the same rules as at start: a refused value changes nothing
    bad = nmpc.set_parameters([Parameter('v_cruise_mps', value=-1.0)])[0]
    assert not bad.successful and 'v_cruise_mps' in bad.reason
    bad = nmpc.set_parameters([Parameter('odom_timeout_s', value=0.05)])[0]
    assert not bad.successful and 'odom_timeout_s' in bad.reason  # not above nmpc.dt
    assert nmpc.params.v_cruise_mps == 0.15 and nmpc.params.odom_timeout_s == 0.3
    h.close()
