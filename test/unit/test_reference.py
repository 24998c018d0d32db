"""Tests of the NMPC path reference (nmpc_controller.reference)."""
import numpy as np
import pytest

from nmpc_controller.reference import PathReference

DT = 0.1  # s
N = 20
V_CRUISE = 0.3  # m/s
A_REF = 0.05  # m/s^2


def follow(ref: PathReference, start: np.ndarray, steps: int) -> list:
    """Move a chaser exactly along the reference (one sample per period); return horizons."""
    pos, vel = start.astype(float), np.zeros(start.shape)
    horizons = []
    for _ in range(steps):
        ref_pos, ref_vel = ref.horizon(pos, N, DT, velocity=vel)
        horizons.append((ref_pos, ref_vel))
        pos, vel = ref_pos[0], ref_vel[0]
    return horizons


def test_ends_at_goal_at_rest():
    points = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.5], [3.0, 2.0]])
    ref = PathReference(points, V_CRUISE, A_REF)
    horizons = follow(ref, points[0], 400)
    ref_pos, ref_vel = horizons[-1]
    np.testing.assert_allclose(ref_pos, np.tile(points[-1], (N, 1)), atol=1e-12)
    np.testing.assert_allclose(ref_vel, 0.0, atol=1e-12)
    assert (ref.length - ref.project(ref_pos[0])) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_array_equal(ref.goal, points[-1])


def test_speed_profile_bounded_and_consistent_with_positions():
    points = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]])  # straight, 3-D
    ref = PathReference(points, V_CRUISE, A_REF)
    for ref_pos, ref_vel in follow(ref, points[0], 250):
        speed = np.linalg.norm(ref_vel, axis=1)
        assert np.all(speed <= V_CRUISE + 1e-12)
        assert np.all(np.abs(np.diff(speed)) <= A_REF * DT + 1e-12)  # |dv| <= a_ref dt
        # positions advance by the trapezoid of the speeds (exact within one phase; a phase
        # change inside a step costs at most a_ref dt^2 / 4 of distance)
        step = np.linalg.norm(np.diff(ref_pos, axis=0), axis=1)
        trapezoid = 0.5 * (speed[1:] + speed[:-1]) * DT
        np.testing.assert_allclose(step, trapezoid, atol=A_REF * DT * DT / 4 + 1e-12)
        # velocity points along the path (+x)
        np.testing.assert_allclose(ref_vel[:, 1:], 0.0, atol=1e-12)
        assert np.all(ref_vel[:, 0] >= 0.0)


def test_start_ramp_from_current_speed():
    ref = PathReference(np.array([[0.0, 0.0], [10.0, 0.0]]), V_CRUISE, A_REF)
    ref_pos, ref_vel = ref.horizon(np.zeros(2), N, DT, velocity=np.array([0.1, 0.05]))
    speed = np.linalg.norm(ref_vel, axis=1)
    expected = np.minimum(0.1 + A_REF * DT * np.arange(1, N + 1), V_CRUISE)
    np.testing.assert_allclose(speed, expected, atol=1e-12)
    # without a velocity the first call starts from rest
    ref2 = PathReference(np.array([[0.0, 0.0], [10.0, 0.0]]), V_CRUISE, A_REF)
    _, ref_vel2 = ref2.horizon(np.zeros(2), N, DT)
    assert np.linalg.norm(ref_vel2[0]) == pytest.approx(A_REF * DT)


def test_progress_is_monotone_on_a_self_approaching_path():
    # a hairpin: the return leg passes 0.2 m from the outbound leg
    points = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 0.2], [0.0, 0.2]])
    ref = PathReference(points, V_CRUISE, A_REF)
    s_out = ref.project(np.array([1.0, 0.12]))  # nearer the return leg, but not reached yet
    assert s_out == pytest.approx(1.0)
    s_back = ref.project(np.array([3.0, 0.1]))
    s_back = ref.project(np.array([2.0, 0.2]))
    assert s_back == pytest.approx(3.0 + 0.2 + 1.0)
    # now near the outbound leg again: progress must not jump back
    assert ref.project(np.array([2.0, 0.0])) >= s_back
    rng = np.random.default_rng(4)
    last = ref.progress
    for _ in range(200):
        ref.project(rng.uniform([-0.5, -0.5], [3.5, 0.7]))
        assert ref.progress >= last
        last = ref.progress


def test_single_point_path_holds_the_point():
    ref = PathReference(np.array([[1.0, 2.0]]), V_CRUISE, A_REF)
    ref_pos, ref_vel = ref.horizon(np.array([0.0, 0.0]), 5, DT)
    np.testing.assert_array_equal(ref_pos, np.tile([1.0, 2.0], (5, 1)))
    np.testing.assert_array_equal(ref_vel, 0.0)
    assert ref.length == 0.0


@pytest.mark.parametrize('points, v_cruise, a_ref', [
    (np.zeros((0, 2)), V_CRUISE, A_REF),
    (np.array([[0.0, np.nan], [1.0, 0.0]]), V_CRUISE, A_REF),
    (np.array([[0.0, 0.0, 0.0, 0.0]]), V_CRUISE, A_REF),
    (np.array([0.0, 1.0]), V_CRUISE, A_REF),
    (np.array([[0.0, 0.0], [1.0, 0.0]]), 0.0, A_REF),
    (np.array([[0.0, 0.0], [1.0, 0.0]]), V_CRUISE, -1.0),
    (np.array([[0.0, 0.0], [1.0, 0.0]]), float('nan'), A_REF),
])
def test_bad_path_rejected(points, v_cruise, a_ref):
    with pytest.raises(ValueError):
        PathReference(points, v_cruise, a_ref)


def test_bad_queries_rejected():
    ref = PathReference(np.array([[0.0, 0.0], [1.0, 0.0]]), V_CRUISE, A_REF)
    with pytest.raises(ValueError, match='position'):
        ref.horizon(np.zeros(3), N, DT)
    with pytest.raises(ValueError, match='position'):
        ref.project(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match='n must'):
        ref.horizon(np.zeros(2), 0, DT)
    with pytest.raises(ValueError, match='dt'):
        ref.horizon(np.zeros(2), N, -0.1)
    with pytest.raises(ValueError, match='velocity'):
        ref.horizon(np.zeros(2), N, DT, velocity=np.zeros(3))
