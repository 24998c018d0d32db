"""Tests of the shared validation (debris_core.checks): the obstacle arrays."""
import numpy as np
import pytest

from debris_core.checks import check_obstacles


def test_obstacles_come_back_as_float_arrays():
    centers, radii = check_obstacles([[1, 2], [3, 4]], [1, 2], 2)
    assert centers.dtype == radii.dtype == np.float64
    np.testing.assert_array_equal(centers, [[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(radii, [1.0, 2.0])
    centers, _ = check_obstacles(np.zeros((1, 3)), [0.5])  # dim from the centres
    assert centers.shape == (1, 3)


@pytest.mark.parametrize('centers, dim, shape', [
    ([], 2, (0, 2)), (np.zeros((0, 3)), 3, (0, 3)), (np.zeros((0, 3)), None, (0, 3))])
def test_no_obstacles_give_empty_arrays_of_the_dimension(centers, dim, shape):
    c, r = check_obstacles(centers, [], dim)
    assert c.shape == shape and r.shape == (0,)


@pytest.mark.parametrize('centers, radii, dim, match', [
    ([[0.0, 0.0, 0.0]], [1.0], 2, r'obstacle_centers must have shape \(M, 2\)'),
    ([0.0, 0.0], [1.0], None, r'obstacle_centers must have shape \(M, dim\)'),
    ([[0.0, 0.0]], [1.0, 2.0], 2, r'obstacle_radii must have shape \(1,\)'),
    ([[0.0, 0.0]], [[1.0]], 2, r'obstacle_radii must have shape \(1,\)'),
    ([[0.0, np.inf]], [1.0], 2, 'obstacle_centers contain NaN or inf'),
    ([[0.0, 0.0], [1.0, 1.0]], [1.0, np.nan], 2, 'finite and > 0 m, got nan at index 1'),
    ([[0.0, 0.0], [1.0, 1.0]], [1.0, 0.0], 2, 'obstacle_radii must be finite and > 0 m'),
])
def test_bad_obstacles_rejected_naming_the_rule(centers, radii, dim, match):
    with pytest.raises(ValueError, match=match):
        check_obstacles(centers, radii, dim)


def test_zero_radius_allowed_on_request_but_never_negative():
    _, radii = check_obstacles([[0.0, 0.0]], [0.0], 2, allow_zero_radius=True)
    assert radii[0] == 0.0
    with pytest.raises(ValueError, match=r'finite and >= 0 m, got -0.5 at index 0'):
        check_obstacles([[0.0, 0.0]], [-0.5], 2, allow_zero_radius=True)
