"""The leg controller's measurement-delay compensation (no ROS).

A command acts from the step's time on; a sample that is ``delay`` old at the step is
predicted to the step with the model and the last command held. Checked against the
controller handed the predicted state directly (equal commands), its bounds (too old,
stamped ahead, off) and a closed loop with a late-acting command.
"""
import numpy as np
import pytest

from debris_core.config import ConfigError
from debris_core.units import NS_PER_S
from nmpc_controller.controller import LegController
from nmpc_controller.ocp import NmpcConfig
from nmpc_controller.params import ControllerParams

LEG = np.array([[0.0, 0.0], [1.5, 0.4], [3.0, 0.0]])  # m
SPHERE_C, SPHERE_R = np.array([[1.6, -0.3]]), np.array([0.3])  # m
T0_NS = 5 * NS_PER_S


def controller(reference: str = 'path', max_s: float = 0.5) -> LegController:
    ctrl = LegController(NmpcConfig(), 2, 0.4, 0.08, reference=reference,
                         delay_compensation_max_s=max_s)
    ctrl.set_obstacles(SPHERE_C, SPHERE_R)
    ctrl.adopt_path(T0_NS, LEG)
    return ctrl


def predicted(ctrl: LegController, x: np.ndarray, u: np.ndarray, delay_s: float) -> np.ndarray:
    a_d, b_d = ctrl.solver.model.discretize(delay_s)  # written out: the test's own propagation
    return a_d @ x + b_d @ u


@pytest.mark.parametrize('reference', ['path', 'fuel_optimal'])
def test_a_late_sample_is_answered_as_the_predicted_state_at_the_step(reference):
    late, direct = controller(reference), controller(reference)
    x = np.array([0.05, -0.02, 0.12, 0.03])
    stamp, delay_ns = T0_NS, 40_000_000
    for k in range(3):  # the first step (no command yet), then with a command held
        u_held = late.u_prev.copy()
        got = late.step(stamp, x, now_ns=stamp + delay_ns)
        want = direct.step(stamp + delay_ns, predicted(direct, x, u_held, delay_ns / NS_PER_S))
        np.testing.assert_array_equal(got.u, want.u)
        assert late.counters['delay_compensated'] == k + 1
        assert direct.counters['delay_compensated'] == 0  # handed the state at the step
        assert late.last_cmd_stamp_ns == stamp  # the period rule stays on the stamps
        x = predicted(late, x, got.u, 0.1) + np.array([0.001, 0.0, 0.0, 0.0])
        stamp += 100_000_000
    assert late.counters['delay_compensated'] == 3
    assert late.counters['delay_not_compensated'] == 0


@pytest.mark.parametrize('now_offset_ns, max_s, counted', [
    (600_000_000, 0.5, 1),   # older than the bound (a clock offset, a stall)
    (-20_000_000, 0.5, 1),   # stamped ahead of the node's clock
    (40_000_000, 0.0, 0),    # compensation off
    (0, 0.5, 0),             # lockstep: the clock is the stamp
])
def test_a_sample_outside_the_bound_is_used_as_sampled(now_offset_ns, max_s, counted):
    ctrl, plain = controller(max_s=max_s), controller(max_s=max_s)
    x = np.array([0.05, -0.02, 0.12, 0.03])
    got = ctrl.step(T0_NS, x, now_ns=T0_NS + now_offset_ns)
    want = plain.step(T0_NS, x)
    np.testing.assert_array_equal(got.u, want.u)
    assert ctrl.counters['delay_not_compensated'] == counted
    assert ctrl.counters['delay_compensated'] == 0


def test_the_bound_is_checked():
    for bad in (-0.1, float('inf'), True):
        with pytest.raises(ValueError, match='delay_compensation_max_s'):
            controller(max_s=bad)
    with pytest.raises(ConfigError, match='delay_compensation_max_s'):
        ControllerParams(delay_compensation_max_s=float('nan'))


def fly(delay_s: float, compensate: bool, steps: int = 120) -> np.ndarray:
    """Closed loop whose commands act ``delay_s`` after the sample they answer; the states at
    the instants the commands start to act, (steps, 4)."""
    ctrl = controller(max_s=0.5 if compensate else 0.0)
    dt = ctrl.config.dt
    x, u_acting = np.array([0.0, 0.0, 0.0, 0.0]), np.zeros(2)
    stamp, acting = T0_NS, []
    for _ in range(steps):
        step = ctrl.step(stamp, x, now_ns=stamp + round(delay_s * NS_PER_S))
        if delay_s > 0.0:  # the previous command acts until the new one arrives
            x = predicted(ctrl, x, u_acting, delay_s)
        acting.append(x)
        x = predicted(ctrl, x, step.u, dt - delay_s)
        u_acting = step.u
        stamp += round(dt * NS_PER_S)
    return np.array(acting)


def test_a_late_acting_command_flies_the_undelayed_flight_only_with_compensation():
    """The undelayed flight, shifted by the delay, is what a compensated controller flies
    (the model is exact here); without compensation every command is planned from a state
    the chaser has already left."""
    nominal = fly(0.0, compensate=False)
    late = fly(0.06, compensate=False)
    compensated = fly(0.06, compensate=True)
    np.testing.assert_allclose(compensated, nominal, rtol=0.0, atol=1e-9)
    assert np.abs(late[:, :2] - nominal[:, :2]).max() > 5e-3  # m: 7 mm uncompensated here
    for flight in (nominal, late, compensated):
        gap = np.linalg.norm(flight[:, :2] - SPHERE_C[0], axis=1) - SPHERE_R[0]
        assert gap.min() > 0.0
