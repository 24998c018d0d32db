"""The mission state machine: captures, legs, resuming a mission mid-way (no ROS)."""
import numpy as np
import pytest

from debris_core.supervisor import LegPlan, MissionSupervisor
from debris_core import topics

TOUR = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 0.0]])  # dock, 2 targets, dock
RADIUS_M = 0.1
SPEED_MPS = 0.05


def straight(start, goal, centers, radii):
    """A leg planner without obstacles: the straight segment."""
    return LegPlan(path=np.linspace(start, goal, 5))


def supervisor(start_leg: int = 0) -> MissionSupervisor:
    sup = MissionSupervisor(straight, RADIUS_M, SPEED_MPS, 2, start_leg)
    sup.set_tour(TOUR)
    sup.set_obstacles(np.zeros((0, 2)), np.zeros(0))
    return sup


def state(pos, vel=(0.0, 0.0)):
    return np.array([*pos, *vel], dtype=float)


def test_a_fresh_mission_plans_leg_0_from_the_dock_and_advances_on_each_capture():
    sup = supervisor()
    obs = sup.observe(0, state(TOUR[0]))
    assert obs.plan is not None and obs.leg == 0 and obs.resumed_at is None
    assert sup.state == topics.STATE_EXECUTING
    np.testing.assert_allclose(obs.plan.path[-1], TOUR[1])
    fast = sup.observe(1, state(TOUR[1], (0.5, 0.0)))          # at the target, too fast
    assert fast.capture is None and sup.leg == 0
    obs = sup.observe(2, state(TOUR[1] + [0.05, 0.0]))         # inside the radius, slow
    assert obs.capture is not None and obs.capture.leg == 0 and sup.leg == 1
    np.testing.assert_allclose(obs.plan.path[0], TOUR[1] + [0.05, 0.0])  # from the state
    sup.observe(3, state(TOUR[2]))
    obs = sup.observe(4, state(TOUR[3]))
    assert obs.capture.goal == 'dock' and sup.state == topics.STATE_COMPLETE
    assert sup.status(4, 5).targets_visited == 2


@pytest.mark.parametrize('start_leg, at, resumed', [(0, 1, 1), (1, 2, 2), (0, 2, None)])
def test_a_resumed_supervisor_one_leg_behind_resumes_past_the_goal_the_chaser_is_at(
        start_leg, at, resumed):
    """A restart told a leg too few (its predecessor's last status was lost) does not fly
    back to a goal already reached; a goal it is not at is not counted (no skipping ahead:
    target 2 is not leg 0's goal)."""
    sup = supervisor(start_leg)
    obs = sup.observe(10, state(TOUR[at]))
    assert obs.resumed_at == resumed
    expected_leg = start_leg if resumed is None else resumed
    assert sup.leg == expected_leg and obs.plan is not None
    np.testing.assert_allclose(obs.plan.path[-1], TOUR[expected_leg + 1])
    assert sup.status(10, 1).targets_visited == min(expected_leg, 2)


def test_a_resumed_supervisor_at_the_dock_of_its_last_leg_completes():
    sup = supervisor(2)
    obs = sup.observe(10, state(TOUR[3]))
    assert obs.resumed_at == 3 and obs.capture.goal == 'dock' and obs.plan is None
    assert sup.state == topics.STATE_COMPLETE


def test_a_resumed_supervisor_moving_fast_through_its_goal_plans_the_leg_again():
    sup = supervisor(0)
    obs = sup.observe(10, state(TOUR[1], (0.3, 0.0)))
    assert obs.resumed_at is None and sup.leg == 0 and obs.plan is not None


def test_after_its_first_leg_a_supervisor_counts_a_goal_only_on_that_goal_s_leg():
    """A time reset (simulator restart) re-plans the current leg; being at its goal without
    the leg's path does not count it (only the first leg of a supervisor resumes past goals)."""
    sup = supervisor()
    sup.observe(5, state(TOUR[0]))
    obs = sup.observe(1, state(TOUR[1]))                      # time went backwards
    assert obs.time_reset and obs.capture is None and obs.resumed_at is None
    assert sup.leg == 0 and obs.plan is not None
