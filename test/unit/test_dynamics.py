"""Shared dynamics and the simulator plant: exact integration of the paper's eq. 7."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from chaser_sim.simulator import ChaserSimulator
from debris_core.dynamics import (DiscreteModel, double_integrator,
                                  make_model, saturate)


def double_integrator_step(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """Propagate eq. 7 of the paper in closed form (the independent reference)."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    dim = u.shape[0]
    p, v = x[:dim], x[dim:]
    return np.concatenate([p + v * dt + 0.5 * u * dt * dt, v + u * dt])


@pytest.mark.parametrize('dim', [2, 3])
def test_discretization_matches_eq7_closed_form(dim):
    rng = np.random.default_rng(dim)
    model = DiscreteModel(double_integrator(dim), 0.1)
    for _ in range(50):
        x, u = rng.normal(size=2 * dim), rng.normal(size=dim)
        np.testing.assert_allclose(model.step(x, u), double_integrator_step(x, u, 0.1),
                                   rtol=0, atol=1e-14)


def test_discretization_matches_numerical_integration():
    model = double_integrator(2)
    a_d, b_d = model.discretize(0.37)
    x0, u = np.array([1.0, -2.0, 0.3, 0.1]), np.array([0.05, -0.2])
    sol = solve_ivp(lambda t, x: model.a_c @ x + model.b_c @ u, (0.0, 0.37), x0,
                    rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a_d @ x0 + b_d @ u, sol.y[:, -1], atol=1e-10)


def test_simulator_saturates_per_axis_and_keeps_exact_time():
    sim = ChaserSimulator(make_model('double_integrator', 2), 0.1, 0.2, np.zeros(4))
    for _ in range(10):
        applied = sim.step(np.array([1.0, -0.05]))
    np.testing.assert_allclose(applied, [0.2, -0.05])
    assert sim.t_ns == 1_000_000_000 and sim.steps == 10
    # 1 s of constant (saturated) acceleration from rest: p = a t^2 / 2, v = a t
    np.testing.assert_allclose(sim.x, [0.1, -0.025, 0.2, -0.05], atol=1e-14)


def test_saturate_and_bad_inputs():
    np.testing.assert_allclose(saturate(np.array([3.0, -3.0, 0.1]), 1.0), [1.0, -1.0, 0.1])
    with pytest.raises(ValueError):
        saturate(np.zeros(2), 0.0)
    with pytest.raises(ValueError, match='unknown dynamics model'):
        make_model('warp_drive', 2)
    with pytest.raises(ValueError, match='dim'):
        double_integrator(4)
    with pytest.raises(ValueError, match='dt'):
        double_integrator(2).discretize(float('nan'))
    sim = ChaserSimulator(double_integrator(2), 0.1, 0.2, np.zeros(4))
    with pytest.raises(ValueError):
        sim.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError):
        ChaserSimulator(double_integrator(2), 0.1, 0.2, np.zeros(3))
