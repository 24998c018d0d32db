"""Node-level tests of the simulator: lockstep stepping, stamps, saturation, bad commands."""
import contextlib

from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.srv import SelfTest
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from apf_planner.planner_node import PlannerNode
from chaser_sim.basilisk_plant import BasiliskPlant
from chaser_sim.orbit import OrbitParams
from chaser_sim.sim_node import SimNode
from debris_core.ros.runner import EXECUTORS, make_executor, NodeExit
from debris_core.status import MissionStatus
from debris_core.config import ConfigError
from debris_core.dynamics import clohessy_wiltshire, mean_motion_from_altitude
from debris_core import topics
from debris_core.ros import contract, convert
from debris_testing.fixtures import stamp_s, wait_for

DEADLINE_S = 20.0
N_LEO = mean_motion_from_altitude(450e3)  # rad/s


class Commander:
    """A test node answering every odometry sample with a fixed (possibly bad) command."""

    def __init__(self, node, command, frame_id='map', ahead_ns=0):
        self.node = node
        self.command = command
        self.frame_id = frame_id    # the command's frame (the simulator's is 'map')
        self.ahead_ns = ahead_ns    # stamp the command this far after the odometry it answers
        self.odom = []
        self.pub = node.create_publisher(AccelStamped, topics.ACCEL_CMD_TOPIC,
                                         contract.STREAM_QOS)
        node.create_subscription(Odometry, topics.ODOM_TOPIC, self.on_odom,
                                 contract.STREAM_QOS)

    def on_odom(self, msg):
        self.odom.append(msg)
        cmd = AccelStamped()
        cmd.header.stamp = convert.time_msg_ns(convert.time_ns(msg.header.stamp) + self.ahead_ns)
        cmd.header.frame_id = self.frame_id
        cmd.accel.linear.x, cmd.accel.linear.y = self.command[:2]
        if len(self.command) == 3:
            cmd.accel.linear.z = self.command[2]
        self.pub.publish(cmd)


def spin_until(executor, predicate, what: str = 'the condition'):
    return wait_for(predicate, what, step=lambda: executor.spin_once(timeout_sec=0.05))


def make_sim(**params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return SimNode(parameter_overrides=overrides)


@pytest.mark.parametrize('executor', EXECUTORS)
def test_lockstep_steps_once_per_answered_command_and_saturates(executor):
    sim = make_sim(a_max=0.2, await_consumers=False, await_nodes=['commander'],
                   initial_position=[1.0, 2.0])
    helper = rclpy.create_node('commander')
    cmd = Commander(helper, (1.0, -0.1))       # x beyond the 0.2 m/s^2 thruster limit
    ex = make_executor(executor)
    ex.add_node(sim)
    ex.add_node(helper)
    assert spin_until(ex, lambda: len({convert.time_ns(m.header.stamp) for m in cmd.odom}) > 20)
    stamps = sorted({convert.time_ns(m.header.stamp) for m in cmd.odom})
    assert stamps[:21] == [k * 100_000_000 for k in range(21)]   # exact 0.1 s steps from 0
    last = [m for m in cmd.odom if convert.time_ns(m.header.stamp) == stamps[20]][-1]
    x = convert.state_from_odom(last, 2)
    t = 2.0
    np.testing.assert_allclose(x, [1.0 + 0.5 * 0.2 * t * t, 2.0 - 0.5 * 0.1 * t * t,
                                   0.2 * t, -0.1 * t], atol=1e-12)
    assert sim.timeouts == 0
    ex.shutdown()
    sim.destroy_node()
    helper.destroy_node()


@contextlib.contextmanager
def sim_beside(planner):
    """A simulator and a commander beside ``planner`` on one executor: (sim, commander, ex)."""
    sim = make_sim(await_consumers=False, await_nodes=['commander'])
    helper = rclpy.create_node('commander')
    cmd = Commander(helper, (0.0, 0.0))
    ex = SingleThreadedExecutor()
    for node in (planner, sim, helper):
        ex.add_node(node)
    try:
        yield sim, cmd, ex
    finally:
        ex.shutdown()
        for node in (planner, sim, helper):
            node.destroy_node()


def test_a_fresh_planner_answers_waiting_and_the_simulator_starts():
    """The planner in the graph is asked before the first odometry; WAITING lets it start."""
    planner = PlannerNode(parameter_overrides=[Parameter('await_consumers', value=False)])
    with sim_beside(planner) as (sim, cmd, ex):
        assert spin_until(ex, lambda: len(cmd.odom) > 3)
        assert sim.status_query is not None and sim.status_query.done()


@pytest.mark.parametrize('state', ['EXECUTING', 'PLANNING', 'COMPLETE', 'FAILED'])
def test_a_restarted_simulator_refuses_a_mission_under_way_before_any_odometry(state):
    """A planner reporting anything but WAITING: the simulator ends (NodeExit), no odometry."""
    planner = rclpy.create_node(topics.PRODUCERS[topics.MISSION_STATUS_TOPIC])
    values = MissionStatus(state=state, leg=1, legs_total=3, targets_visited=1, targets_total=2,
                           goal='target 2', capture_radius_m=0.1, odom_stamp=10_900_000_000,
                           path_stamp=10_000_000_000, seq=110).to_values()

    def answer(request, response):
        response.status = list(convert.diagnostic_msg(
            topics.MISSION_STATUS_NAME, DiagnosticStatus.OK, state, values,
            convert.time_msg_ns(0)).status)
        return response

    planner.create_service(SelfTest, f'~/{topics.MISSION_STATUS_SERVICE}', answer)
    with sim_beside(planner) as (sim, cmd, ex):
        with pytest.raises(NodeExit, match=f'a mission is under way .*{state}, leg 1 of 3, '
                                           r't = 10\.9 s'):
            spin_until(ex, lambda: False, 'the refusal')
        assert cmd.odom == [] and not sim.published


def test_a_simulator_refuses_to_start_when_the_planner_s_answer_holds_no_valid_status():
    """Whether a mission is under way is unknown: refused, never a start by default."""
    planner = rclpy.create_node(topics.PRODUCERS[topics.MISSION_STATUS_TOPIC])
    planner.create_service(SelfTest, f'~/{topics.MISSION_STATUS_SERVICE}',
                           lambda request, response: response)   # no status in it
    with sim_beside(planner) as (sim, cmd, ex):
        with pytest.raises(NodeExit, match='without a valid mission status .*unknown'):
            spin_until(ex, lambda: False, 'the refusal')
        assert cmd.odom == [] and not sim.published


def test_nan_command_is_rejected_and_never_reaches_the_state():
    sim = make_sim(await_consumers=False, await_nodes=['commander'], lockstep_timeout_s=0.2,
                   command_timeout_s=0.1)
    helper = rclpy.create_node('commander')
    commander = Commander(helper, (float('nan'), 0.0))
    ex = SingleThreadedExecutor()
    ex.add_node(sim)
    ex.add_node(helper)
    # the clock never starts: no valid command ever answered the first odometry
    assert spin_until(ex, lambda: sim.rejected >= 2)
    assert sim.sim.steps == 0 and np.all(np.isfinite(sim.sim.x))
    assert {convert.time_ns(m.header.stamp) for m in commander.odom} == {0}
    ex.shutdown()
    sim.destroy_node()
    helper.destroy_node()


def test_an_absurd_finite_command_is_saturated_and_the_state_stays_finite():
    sim = make_sim(a_max=0.2, await_consumers=False, await_nodes=['commander'])
    helper = rclpy.create_node('commander')
    commander = Commander(helper, (1.0e300, -1.0e300))
    ex = SingleThreadedExecutor()
    ex.add_node(sim)
    ex.add_node(helper)
    assert spin_until(ex, lambda: sim.sim.steps >= 10)
    states = [convert.state_from_odom(m, 2) for m in commander.odom]
    assert all(np.all(np.isfinite(x)) for x in states)
    assert np.all(np.abs(np.diff([x[2:] for x in states], axis=0)) <= 0.2 * 0.1 + 1e-12)
    ex.shutdown()
    sim.destroy_node()
    helper.destroy_node()


@pytest.mark.parametrize('name, value', [('initial_position', [1.0e300, 0.0]),
                                         ('initial_velocity', [0.0, float('inf')])])
def test_an_absurd_initial_state_is_one_config_error(name, value):
    with pytest.raises(ConfigError) as err:
        make_sim(**{name: value})
    assert str(err.value).startswith(f'parameter {name}: ') and '\n' not in str(err.value)


@pytest.mark.parametrize('frame_id, ahead_ns', [('odom', 0), ('map', 100_000_000)],
                         ids=['other_frame', 'stamped_ahead'])
def test_command_in_another_frame_or_stamped_ahead_is_rejected(frame_id, ahead_ns):
    sim = make_sim(await_consumers=False, await_nodes=['commander'], lockstep_timeout_s=0.2,
                   command_timeout_s=0.1)
    helper = rclpy.create_node('commander')
    Commander(helper, (0.1, 0.0), frame_id=frame_id, ahead_ns=ahead_ns)
    ex = SingleThreadedExecutor()
    ex.add_node(sim)
    ex.add_node(helper)
    assert spin_until(ex, lambda: sim.rejected >= 2)
    assert sim.cmd is None and not sim.started   # never applied, the clock never started
    ex.shutdown()
    sim.destroy_node()
    helper.destroy_node()


@pytest.mark.parametrize('name, value, message', [
    ('mode', 'fast', 'mode'),
    ('dt', -0.1, 'dt'),
    ('initial_position', [0.0, 0.0, 0.0], 'initial_position'),
    ('dim', 4, 'dim'),
])
def test_bad_parameters_raise_value_error_naming_the_parameter(name, value, message):
    with pytest.raises(ValueError, match=message):
        make_sim(**{name: value})


def test_realtime_mode_steps_on_wall_time_without_waiting_for_commands():
    sim = make_sim(mode='realtime', dt=0.02, initial_velocity=[1.0, 0.0])
    helper = rclpy.create_node('listener')
    odom = []
    helper.create_subscription(Odometry, topics.ODOM_TOPIC, odom.append, contract.STREAM_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(sim)
    ex.add_node(helper)
    assert spin_until(ex, lambda: len(odom) >= 10)
    # no command: free flight at 1 m/s, every sample exactly on its stamp's position
    for msg in odom:
        t = stamp_s(msg.header.stamp)
        x = convert.state_from_odom(msg, 2)
        np.testing.assert_allclose(x, [t, 0.0, 1.0, 0.0], atol=1e-12)
    ex.shutdown()
    sim.destroy_node()
    helper.destroy_node()


def test_sim_node_builds_the_cw_plant_from_its_parameters():
    sim = make_sim(model='clohessy_wiltshire', mean_motion_radps=N_LEO, dim=3, dt=2.0,
                   initial_position=[10.0, 0.0, 0.0], initial_velocity=[0.0, 0.0, 0.0])
    model = sim.sim.discrete.model
    assert model.name == 'clohessy_wiltshire' and model.dim == 3 and model.mean_motion == N_LEO
    np.testing.assert_array_equal(sim.sim.discrete.a_d, clohessy_wiltshire(3, N_LEO)
                                  .discretize(2.0)[0])
    sim.destroy_node()


@pytest.mark.parametrize('params', [
    {'model': 'clohessy_wiltshire'},                                # n missing
    {'model': 'clohessy_wiltshire', 'mean_motion_radps': 0.064},    # deg/s
    {'model': 'double_integrator', 'mean_motion_radps': 1.1e-3},    # n never used
])
def test_sim_node_rejects_a_bad_mean_motion_naming_the_parameter(params):
    with pytest.raises(ValueError, match='mean_motion_radps'):
        make_sim(**params)


BASILISK = {'model': 'basilisk', 'dim': 3, 'dt': 2.0, 'a_max': 0.02,
            'initial_position': [10.0, -20.0, 5.0], 'initial_velocity': [0.0, 0.0, 0.0],
            'orbit.altitude_m': 450e3, 'orbit.inclination_deg': 97.0, 'orbit.drag': True}


def test_sim_node_flies_the_basilisk_plant_in_lockstep():
    """The orbit.* parameters build the plant; the odometry in lockstep is the pure plant's
    under the same (saturated) commands, bit for bit."""
    sim = make_sim(await_consumers=False, await_nodes=['commander'], **BASILISK)
    assert isinstance(sim.sim, BasiliskPlant)
    assert sim.sim.orbit == OrbitParams(altitude_m=450e3, inclination_deg=97.0, drag=True)
    helper = rclpy.create_node('commander')
    cmd = Commander(helper, (0.05, -0.01, 0.002))   # x beyond the 0.02 m/s^2 thruster limit
    ex = SingleThreadedExecutor()
    ex.add_node(sim)
    ex.add_node(helper)
    assert spin_until(ex, lambda: len({convert.time_ns(m.header.stamp) for m in cmd.odom}) > 5)
    by_stamp = {convert.time_ns(m.header.stamp): m for m in cmd.odom}
    assert sorted(by_stamp)[:6] == [k * 2_000_000_000 for k in range(6)]
    reference = BasiliskPlant(sim.sim.orbit, 2.0, 0.02, np.array([10.0, -20.0, 5.0, 0, 0, 0]))
    for k in range(6):
        np.testing.assert_array_equal(convert.state_from_odom(by_stamp[k * 2_000_000_000], 3),
                                      reference.x)
        reference.step(np.array([0.05, -0.01, 0.002]))
    assert sim.timeouts == 0
    ex.shutdown()
    sim.destroy_node()
    helper.destroy_node()


def test_sim_node_flies_the_basilisk_plant_in_realtime():
    sim = make_sim(mode='realtime', **dict(BASILISK, dt=0.05))
    helper = rclpy.create_node('listener')
    odom = []
    helper.create_subscription(Odometry, topics.ODOM_TOPIC, odom.append, contract.STREAM_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(sim)
    ex.add_node(helper)
    assert spin_until(ex, lambda: len(odom) >= 5)
    # no command: free flight, every sample the pure plant's at its stamp
    reference = BasiliskPlant(sim.sim.orbit, 0.05, 0.02, np.array([10.0, -20.0, 5.0, 0, 0, 0]))
    states = {0: reference.x.copy()}
    for k in range(1, 200):
        reference.step(np.zeros(3))
        states[k * 50_000_000] = reference.x.copy()
    for msg in odom:
        np.testing.assert_array_equal(convert.state_from_odom(msg, 3),
                                      states[convert.time_ns(msg.header.stamp)])
    ex.shutdown()
    sim.destroy_node()
    helper.destroy_node()


@pytest.mark.parametrize('changes, message', [
    ({'orbit.altitude_m': 0.0}, 'orbit.altitude_m, orbit.semi_major_axis_m: give exactly one'),
    ({'orbit.eccentricity': 1.0}, r'parameter orbit.eccentricity: must be in \[0, 1\)'),
    ({'orbit.eccentricity': 0.1}, 'perigee .* below the Earth'),
    ({'orbit.semi_major_axis_m': 7.0e6}, 'give exactly one of the two'),
    ({'orbit.inclination_deg': 200.0}, r'orbit.inclination_deg: must be in \[0, 180\]'),
    ({'mean_motion_radps': N_LEO}, 'mean_motion_radps: model basilisk takes its orbit'),
    ({'model': 'clohessy_wiltshire', 'mean_motion_radps': N_LEO},
     'orbit.altitude_m: only the basilisk plant has an orbit'),
    ({'dim': 2, 'initial_position': [0.0, 0.0], 'initial_velocity': [0.0, 0.0]},
     'use a 3D world, got dim 2'),
])
def test_sim_node_rejects_a_bad_orbit_naming_the_parameter(changes, message):
    with pytest.raises(ValueError, match=message):
        make_sim(**dict(BASILISK, **changes))
