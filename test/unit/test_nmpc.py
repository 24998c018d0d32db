"""Tests of the NMPC core (nmpc_controller.ocp, nmpc_controller.solver): agreement, bounds,
convergence, keep-out, fallback and input validation. No timing is asserted."""
import numpy as np
import pytest

from debris_core.dynamics import DiscreteModel, make_model, saturate
from nmpc_controller.ocp import NmpcConfig, NmpcProblem
from nmpc_controller.reference import PathReference
from nmpc_controller.solver import nearest_obstacles, NmpcSolver

N = 20
A_MAX = 0.2  # m/s^2


def fixed_problem():
    """A chaser heading at 0.2 m/s past a circle whose keep-out is active, one far one."""
    x0 = np.array([0.0, 0.0, 0.2, 0.02])
    u_prev = np.array([0.05, 0.0])
    ref_pos = np.array([[0.025 * (k + 1), 0.0] for k in range(N)])
    ref_vel = np.tile([0.25, 0.0], (N, 1))
    centers = np.array([[0.45, 0.04], [3.0, 3.0]])
    radii = np.array([0.2, 0.5])
    return x0, u_prev, ref_pos, ref_vel, centers, radii


def closed_loop(solver, x0, reference, centers, radii, steps, dim=2):
    """Fly ``steps`` periods on the exact plant; return states, commands and results."""
    cfg = solver.config
    plant = DiscreteModel(make_model(cfg.model, dim), cfg.dt)
    x, u = np.asarray(x0, dtype=float), np.zeros(dim)
    states, commands, results = [x], [], []
    for _ in range(steps):
        ref_pos, ref_vel = reference(x)
        result = solver.solve(x, u, ref_pos, ref_vel, centers, radii)
        u = result.u
        x = plant.step(x, saturate(u, cfg.a_max))
        states.append(x)
        commands.append(u)
        results.append(result)
    return np.array(states), np.array(commands), results


def test_structured_solvers_agree_with_ipopt_on_a_fixed_problem():
    problem = fixed_problem()
    reference = NmpcSolver(NmpcConfig(solver='ipopt', rti=False, tol=1e-10, max_iter=500), 2)
    ref = reference.solve(*problem)
    assert ref.success
    # the keep-out of the first circle (0.2 m + 0.1 m margin) is active in the solution
    clearance = np.linalg.norm(ref.x_plan[:, :2] - problem[4][0], axis=1) - 0.3
    assert clearance.min() == pytest.approx(0.0, abs=1e-6)
    for solver in ('sqp_daqp', 'sqp_qpoases', 'sqp_hpipm', 'fatrop'):
        result = NmpcSolver(NmpcConfig(solver=solver, rti=False, tol=1e-6, max_iter=500),
                            2).solve(*problem)
        assert result.success, (solver, result.status)
        # tolerance: 1e-5 m/s^2 on every planned command, 1e-5 m / m/s on every state
        np.testing.assert_allclose(result.u_plan, ref.u_plan, atol=1e-5, err_msg=solver)
        np.testing.assert_allclose(result.x_plan, ref.x_plan, atol=1e-5, err_msg=solver)
        assert result.max_slack_m < 1e-6


def leader(path):
    """Reference of a virtual leader flying the path's profile from its start (time-based)."""
    state = {'pos': path.points[0].copy(), 'vel': np.zeros(path.dim)}

    def reference(_x):
        ref_pos, ref_vel = path.horizon(state['pos'], N, 0.1, velocity=state['vel'])
        state['pos'], state['vel'] = ref_pos[0], ref_vel[0]
        return ref_pos, ref_vel
    return reference


def test_rti_closed_loop_matches_the_converged_sqp():
    # a leader on a straight line through a sphere 0.1 m off the line: hard avoidance
    center, radius = np.array([2.0, 0.1]), 0.5
    runs = {}
    for rti in (True, False):
        path = PathReference(np.array([[0.0, 0.0], [4.0, 0.0]]), 0.3, 0.05)
        nmpc = NmpcSolver(NmpcConfig(rti=rti), 2)
        states, commands, results = closed_loop(
            nmpc, np.zeros(4), leader(path), center[None, :], np.array([radius]), 400)
        assert all(r.fallback == '' for r in results)
        runs[rti] = (states, np.sum(np.linalg.norm(commands, axis=1)) * 0.1)
    # one SQP step per period flies like the converged SQP: delta-v within 2 % on this
    # manoeuvre (measured 1.3 %), the same side of the sphere, the same end point
    assert runs[True][1] == pytest.approx(runs[False][1], rel=0.02)
    abeam = [states[np.argmin(np.abs(states[:, 0] - center[0])), 1] for states, _ in
             runs.values()]  # lateral position when passing the centre
    assert abeam[0] * abeam[1] > 0.0 and min(abs(y) for y in abeam) > radius
    np.testing.assert_allclose(runs[True][0][-1], runs[False][0][-1], atol=1e-3)


@pytest.mark.parametrize('solver, rti', [('sqp_daqp', True), ('sqp_qpoases', True),
                                         ('sqp_hpipm', True), ('sqp_qpoases', False)])
def test_bounds_hold_and_fixed_target_reached_at_rest(solver, rti):
    target = np.array([3.0, -2.0])
    nmpc = NmpcSolver(NmpcConfig(solver=solver, rti=rti), 2)
    states, commands, results = closed_loop(
        nmpc, np.zeros(4), lambda x: (np.tile(target, (N, 1)), np.zeros((N, 2))),
        np.zeros((0, 2)), np.zeros(0), 400)
    assert all(r.success and r.fallback == '' for r in results)
    assert np.all(np.abs(commands) <= A_MAX + 1e-12)
    assert np.abs(commands).max() == pytest.approx(A_MAX)  # saturation was needed
    for r in results:
        assert np.all(np.abs(r.u_plan) <= A_MAX + 1e-12)
    np.testing.assert_allclose(states[-1, :2], target, atol=1e-3)
    np.testing.assert_allclose(states[-1, 2:], 0.0, atol=1e-3)


def test_three_dimensional_target_reached():
    target = np.array([1.0, 0.5, -0.8])
    nmpc = NmpcSolver(NmpcConfig(), 3)
    states, commands, _ = closed_loop(
        nmpc, np.zeros(6), lambda x: (np.tile(target, (N, 1)), np.zeros((N, 3))),
        np.array([[5.0, 5.0, 5.0]]), np.array([0.5]), 300, dim=3)
    assert np.all(np.abs(commands) <= A_MAX + 1e-12)
    np.testing.assert_allclose(states[-1, :3], target, atol=1e-3)
    np.testing.assert_allclose(states[-1, 3:], 0.0, atol=1e-3)


@pytest.mark.parametrize('solver', ['sqp_daqp', 'sqp_qpoases', 'sqp_hpipm'])
def test_keepout_respected_around_a_sphere_on_the_straight_line(solver):
    # the reference runs straight through the sphere (centre 3 cm off the line)
    center, radius, margin = np.array([2.0, 0.03]), 0.5, 0.1
    path = PathReference(np.array([[0.0, 0.0], [4.0, 0.0]]), 0.3, 0.05)
    nmpc = NmpcSolver(NmpcConfig(solver=solver, keepout_margin=margin), 2)
    states, _, results = closed_loop(
        nmpc, np.zeros(4), leader(path), center[None, :], np.array([radius]), 400)
    distance = np.linalg.norm(states[:, :2] - center, axis=1)
    assert distance.min() >= radius + margin - 1e-3  # the margin holds, not only the sphere
    assert distance.min() <= radius + margin + 0.05  # and the straight line was left for it
    assert all(r.max_slack_m <= 1e-3 and r.fallback == '' for r in results)
    np.testing.assert_allclose(states[-1, :2], [4.0, 0.0], atol=1e-3)


def test_nearest_obstacles_are_selected():
    rng = np.random.default_rng(11)
    far = rng.uniform(20.0, 30.0, size=(10, 2))
    near = np.array([[0.5, 0.3], [1.0, -0.4], [1.5, 0.5]])
    centers = np.vstack([far[:4], near, far[4:]])
    radii = np.full(centers.shape[0], 0.1)
    nmpc = NmpcSolver(NmpcConfig(max_obstacles=3), 2)
    x0, u_prev, ref_pos, ref_vel, _, _ = fixed_problem()
    result = nmpc.solve(x0, u_prev, ref_pos, ref_vel, centers, radii)
    assert sorted(result.obstacle_indices.tolist()) == [4, 5, 6]
    empty = nmpc.solve(x0, u_prev, ref_pos, ref_vel, np.zeros((0, 2)), np.zeros(0))
    assert empty.success and empty.obstacle_indices.size == 0


def test_nearest_obstacles_rank_by_surface_distance():
    points = np.array([[0.0, 0.0], [1.0, 0.0]])
    centers = np.array([[5.0, 0.0], [0.0, 3.0], [3.0, 0.0], [1.0, 9.0]])
    radii = np.array([4.5, 0.1, 0.1, 8.5])  # surface distances -0.5, 2.9, 1.9, 0.5 m
    np.testing.assert_array_equal(nearest_obstacles(points, centers, radii, 2), [0, 3])
    np.testing.assert_array_equal(nearest_obstacles(points, centers, radii, 4), [0, 1, 2, 3])


@pytest.mark.parametrize('solver, n_var, n_con', [
    ('sqp_qpoases', N * 3, N * 8),  # condensed: [u_k, sigma_k] per stage, keep-out rows
    ('sqp_hpipm', N * (6 + 3) + 6, N * (6 + 8)),  # structured: [z_k, w_k] ... z_N, gaps too
])
def test_problem_layout_and_bounds(solver, n_var, n_con):
    problem = NmpcProblem(NmpcConfig(solver=solver), 2)
    lay = problem.layout
    assert (lay.n_var, lay.n_con) == (n_var, n_con)
    assert problem.nlp['x'].shape[0] == n_var and problem.nlp['g'].shape[0] == n_con
    assert problem.nlp['p'].shape[0] == lay.n_param
    bounds = problem.bounds()
    u_lb = lay.controls_view(bounds['lbx'])
    assert np.all(u_lb == -A_MAX) and np.all(lay.controls_view(bounds['ubx']) == A_MAX)
    assert np.all(lay.stage_view(bounds['lbx'])[:, lay.u_col + 2] == 0.0)  # slack >= 0
    assert np.isinf(bounds['lbx']).sum() == n_var - N * 3  # states free
    rows = bounds['ubg'].reshape(N, lay.g_stride)
    assert np.all(np.isinf(rows[:, -8:])) and np.all(rows[:, :-8] == 0.0)  # keep-out, gaps
    assert np.all(bounds['lbg'] == 0.0)


def test_fallback_brakes_when_the_solver_cannot_converge():
    # one SQP iteration cannot converge on the active keep-out: no plan yet, so brake
    nmpc = NmpcSolver(NmpcConfig(rti=False, max_iter=1), 2)
    problem = fixed_problem()
    result = nmpc.solve(*problem)
    assert not result.success
    assert result.fallback == 'brake'
    np.testing.assert_allclose(result.u, np.clip(-problem[0][2:] / 0.1, -A_MAX, A_MAX))
    assert np.all(np.isfinite(result.u_plan)) and np.all(np.abs(result.u_plan) <= A_MAX)
    assert np.all(np.isfinite(result.x_plan))


@pytest.mark.parametrize('solver, rti', [('sqp_daqp', True), ('sqp_qpoases', True),
                                         ('sqp_hpipm', True), ('sqp_qpoases', False),
                                         ('ipopt', False)])
def test_absurd_start_never_gives_nan_or_out_of_box(solver, rti):
    nmpc = NmpcSolver(NmpcConfig(solver=solver, rti=rti, max_iter=20), 2)
    # 1e9 m away at 1e4 m/s, inside an obstacle, with a reference at rest at the origin
    x0 = np.array([1e9, -1e9, 1e4, -3e3])
    centers = np.array([[1e9, -1e9], [0.0, 0.0]])
    for _ in range(3):
        result = nmpc.solve(x0, np.array([5.0, -5.0]), np.zeros((N, 2)), np.zeros((N, 2)),
                            centers, np.array([10.0, 1.0]))
        assert np.all(np.isfinite(result.u)) and np.all(np.abs(result.u) <= A_MAX)
        assert np.all(np.isfinite(result.u_plan)) and np.all(np.abs(result.u_plan) <= A_MAX)
        assert result.fallback in ('', 'shifted_plan', 'brake')


def test_fallback_uses_the_shifted_plan_then_brakes_on_garbage_output():
    nmpc = NmpcSolver(NmpcConfig(solver='sqp_qpoases'), 2)  # a CasADi solver: its output
    problem = fixed_problem()
    good = nmpc.solve(*problem)
    assert good.success and good.fallback == ''

    real_eval = nmpc._eval

    def garbage():  # the solver "returns" NaN
        real_eval()
        nmpc._io['x'][:] = np.nan

    nmpc._eval = garbage
    for k in range(1, N):
        result = nmpc.solve(*problem)
        assert not result.success and 'non-finite' in result.status
        assert result.fallback == 'shifted_plan'
        np.testing.assert_array_equal(result.u, good.u_plan[k])
    result = nmpc.solve(*problem)
    assert result.fallback == 'brake'
    np.testing.assert_allclose(result.u, np.clip(-problem[0][2:] / 0.1, -A_MAX, A_MAX))
    nmpc._eval = real_eval
    recovered = nmpc.solve(*problem)
    assert recovered.success and recovered.fallback == ''


@pytest.mark.parametrize('field, value', [
    ('horizon', 1), ('horizon', 2.5), ('dt', 0.0), ('dt', float('nan')), ('a_max', -0.2),
    ('w_track', 0.0), ('smoothness_weight', -1.0), ('slack_weight', 0.0),
    ('max_obstacles', 0), ('solver', 'osqp'), ('max_iter', 0), ('rti', 'yes'),
    ('hpipm_mode', 'fast'), ('tol', float('inf')), ('keepout_margin', -0.1),
])
def test_bad_config_rejected(field, value):
    with pytest.raises(ValueError, match=field):
        NmpcConfig(**{field: value})


def test_bad_model_and_dim_rejected():
    with pytest.raises(ValueError, match='model'):
        NmpcConfig(model='hill')
    with pytest.raises(ValueError, match='mean_motion'):
        NmpcConfig(model='clohessy_wiltshire')  # an orbital model needs its rate
    with pytest.raises(ValueError, match='mean_motion'):
        NmpcConfig(mean_motion=1e-3)  # the double integrator has none
    with pytest.raises(ValueError, match='dim'):
        NmpcSolver(NmpcConfig(), 4)


@pytest.fixture(scope='module')
def shared_solver():
    return NmpcSolver(NmpcConfig(), 2)


@pytest.mark.parametrize('index, value, match', [
    (0, np.zeros(3), 'x0'), (0, np.array([0.0, np.nan, 0.0, 0.0]), 'x0'),
    (1, np.zeros(3), 'u_prev'), (2, np.zeros((N - 1, 2)), 'ref_pos'),
    (3, np.full((N, 2), np.inf), 'ref_vel'), (4, np.zeros((2, 3)), 'obstacle_centers'),
    (5, np.array([0.1]), 'obstacle_radii'), (5, np.array([0.1, -0.5]), 'obstacle_radii'),
    (4, np.array([[np.nan, 0.0], [1.0, 1.0]]), 'finite'),
])
def test_bad_inputs_rejected(shared_solver, index, value, match):
    args = list(fixed_problem())
    args[index] = value
    with pytest.raises(ValueError, match=match):
        shared_solver.solve(*args)


@pytest.mark.parametrize('solver, model, mean_motion', [
    ('sqp_qpoases', 'double_integrator', 0.0), ('sqp_hpipm', 'double_integrator', 0.0),
    ('ipopt', 'double_integrator', 0.0), ('sqp_qpoases', 'clohessy_wiltshire', 1.1e-3),
    ('sqp_hpipm', 'clohessy_wiltshire', 1.1e-3), ('sqp_daqp', 'clohessy_wiltshire', 1.1e-3)])
def test_prediction_is_the_shared_exact_model(solver, model, mean_motion):
    nmpc = NmpcSolver(NmpcConfig(solver=solver, rti=False, model=model,
                                 mean_motion=mean_motion), 2)
    plant = DiscreteModel(make_model(model, 2, mean_motion), 0.1)
    np.testing.assert_array_equal(nmpc.a_d, plant.a_d)
    np.testing.assert_array_equal(nmpc.b_d, plant.b_d)
    result = nmpc.solve(*fixed_problem())
    x = result.x_plan[0]
    for k, u in enumerate(result.u_plan):
        x = plant.step(x, u)
        np.testing.assert_allclose(result.x_plan[k + 1], x, atol=1e-12)


def random_problem(rng, n_obs):
    """A random state, reference and field near the horizon (2D), for the DAQP checks."""
    x0 = np.concatenate([rng.uniform(-1.0, 1.0, 2), rng.uniform(-0.3, 0.3, 2)])
    u_prev = rng.uniform(-A_MAX, A_MAX, 2)
    heading = rng.uniform(0.0, 2.0 * np.pi)
    steps = np.arange(1, N + 1)[:, None] * 0.03 * np.array([np.cos(heading), np.sin(heading)])
    ref_pos = x0[:2] + steps
    ref_vel = np.tile(0.3 * np.array([np.cos(heading), np.sin(heading)]), (N, 1))
    centers = x0[:2] + rng.uniform(-0.8, 0.8, (n_obs, 2))
    radii = rng.uniform(0.05, 0.3, n_obs)
    return x0, u_prev, ref_pos, ref_vel, centers, radii


@pytest.mark.parametrize('n_obs', [0, 3, 8, 12])
def test_daqp_rti_step_solves_the_same_qp_as_qpoases(n_obs):
    # cold steps on random problems (fewer spheres than slots, as many, more): same plan
    rng = np.random.default_rng(100 + n_obs)
    for _ in range(10):
        problem = random_problem(rng, n_obs)
        plans = [NmpcSolver(NmpcConfig(solver=solver), 2).solve(*problem)
                 for solver in ('sqp_qpoases', 'sqp_daqp')]
        assert all(p.success for p in plans), [p.status for p in plans]
        np.testing.assert_array_equal(plans[0].obstacle_indices, plans[1].obstacle_indices)
        np.testing.assert_allclose(plans[1].u_plan, plans[0].u_plan, atol=1e-8)
        assert plans[1].max_slack_m == pytest.approx(plans[0].max_slack_m, abs=1e-8)


def test_daqp_closed_loop_follows_the_qpoases_one_around_a_sphere():
    # hot-started steps along a leg that must leave the line for a sphere: same flight
    center, radius = np.array([2.0, 0.03]), 0.5
    flights = [closed_loop(NmpcSolver(NmpcConfig(solver=solver), 2), np.zeros(4),
                           leader(PathReference(np.array([[0.0, 0.0], [4.0, 0.0]]), 0.3, 0.05)),
                           center[None, :], np.array([radius]), 400)
               for solver in ('sqp_qpoases', 'sqp_daqp')]  # a reference each (it is stateful)
    assert all(r.success for r in flights[1][2])
    np.testing.assert_allclose(flights[1][0], flights[0][0], atol=1e-8)
    distance = np.linalg.norm(flights[1][0][:, :2] - center, axis=1)
    assert distance.min() >= radius + 0.1 - 1e-3


def test_condensed_qp_is_the_casadi_transcription():
    # the NumPy data of sqp_daqp against CasADi's own cost and keep-out rows at random points
    import casadi as ca
    problem = NmpcProblem(NmpcConfig(solver='sqp_daqp'), 2)
    qp, lay = problem.condensed, problem.layout
    nlp = problem.nlp
    fun = ca.Function('f', [nlp['x'], nlp['p']], [ca.gradient(nlp['f'], nlp['x']), nlp['g']])
    rng = np.random.default_rng(5)
    for _ in range(5):
        w, param = rng.normal(size=lay.n_var), rng.normal(size=lay.n_param)
        param[lay.p_rad:] = np.abs(param[lay.p_rad:])
        grad, g_val = (np.array(v).ravel() for v in fun(w, param))
        np.testing.assert_allclose(qp.hessian @ w + qp.grad_param @ param[:lay.p_ref]
                                   + qp.grad_const, grad, rtol=1e-12, atol=1e-9)
        pos = (qp.pos_state @ param[:4] + qp.pos_control @ w)  # (N, 2)
        centers, radii = lay.obstacle_views(param)
        dist = np.sqrt(((pos[:, None, :] - centers[None]) ** 2).sum(axis=2) + 1e-9)
        keepout = dist + w[qp.slack_cols][:, None] - radii[None, :]
        np.testing.assert_allclose(keepout.ravel(), g_val, rtol=1e-12, atol=1e-12)


def test_daqp_needs_a_positive_definite_hessian():
    # no L2 slack penalty: the slacks enter the cost linearly, the Hessian is singular
    with pytest.raises(ValueError, match='slack_weight_l2'):
        NmpcSolver(NmpcConfig(solver='sqp_daqp', slack_weight_l2=0.0), 2)
    NmpcSolver(NmpcConfig(solver='sqp_qpoases', slack_weight_l2=0.0), 2)  # qpOASES copes


def test_daqp_failure_falls_back_then_recovers(monkeypatch):
    import daqp
    nmpc = NmpcSolver(NmpcConfig(solver='sqp_daqp'), 2)
    problem = fixed_problem()
    good = nmpc.solve(*problem)
    assert good.success and good.fallback == ''

    class NanModel(daqp.Model):  # the QP solver "returns" NaN
        def solve(self):
            y, fval, flag, info = super().solve()
            return y * np.nan, fval, flag, info

    real_model = daqp.Model
    monkeypatch.setattr(daqp, 'Model', NanModel)
    nmpc._daqp.reset()
    result = nmpc.solve(*problem)
    assert not result.success and result.fallback == 'shifted_plan'
    np.testing.assert_array_equal(result.u, good.u_plan[1])
    monkeypatch.setattr(daqp, 'Model', real_model)
    recovered = nmpc.solve(*problem)
    assert recovered.success and recovered.fallback == ''


def test_daqp_rti_step_in_3d_with_the_orbital_model():
    # the LEO configuration's kind of problem: Clohessy-Wiltshire prediction, 3D, heavy effort
    rng = np.random.default_rng(7)
    config = {'model': 'clohessy_wiltshire', 'mean_motion': 1.1e-3, 'dt': 2.0,
              'ctrl_effort_weight': 1.0e4, 'a_max': 1.0e-3}
    for _ in range(5):
        x0 = np.concatenate([rng.uniform(-5.0, 5.0, 3), rng.uniform(-0.05, 0.05, 3)])
        target = x0[:3] + rng.uniform(-3.0, 3.0, 3)
        problem = (x0, np.zeros(3), np.tile(target, (N, 1)), np.zeros((N, 3)),
                   x0[:3] + rng.uniform(-2.0, 2.0, (4, 3)), rng.uniform(0.2, 0.5, 4))
        plans = [NmpcSolver(NmpcConfig(solver=solver, **config), 3).solve(*problem)
                 for solver in ('sqp_qpoases', 'sqp_daqp')]
        assert all(p.success for p in plans), [p.status for p in plans]
        np.testing.assert_allclose(plans[1].u_plan, plans[0].u_plan, atol=1e-9)


@pytest.mark.parametrize('dim, n_obs', [(2, 0), (2, 5), (2, 12), (3, 4), (3, 11)])
def test_compiled_rti_kernel_flies_as_the_numpy_one(dim, n_obs):
    # hot-started closed loops through random fields (fewer spheres than slots, more): the C
    # arithmetic around DAQP gives the NumPy path's commands, states and slacks to rounding
    rng = np.random.default_rng(40 + 10 * dim + n_obs)
    x0 = np.zeros(2 * dim)
    goal = np.full(dim, 3.0)
    centers = rng.uniform(0.5, 2.5, (n_obs, dim))
    radii = rng.uniform(0.1, 0.3, n_obs)
    flights = [closed_loop(NmpcSolver(NmpcConfig(rti_kernel=kernel), dim), x0,
                           leader(PathReference(np.array([np.zeros(dim), goal]), 0.3, 0.05)),
                           centers, radii, 150, dim=dim)
               for kernel in ('compiled', 'numpy')]  # a reference each (it is stateful)
    (x_c, u_c, res_c), (x_n, u_n, res_n) = flights
    assert all(r.success for r in res_c) and all(r.success for r in res_n)
    np.testing.assert_allclose(u_c, u_n, atol=1e-9)
    np.testing.assert_allclose(x_c, x_n, atol=1e-9)
    for a, b in zip(res_c, res_n):
        np.testing.assert_array_equal(a.obstacle_indices, b.obstacle_indices)
        np.testing.assert_allclose(a.x_plan, b.x_plan, atol=1e-9)
        np.testing.assert_allclose(a.u_plan, b.u_plan, atol=1e-9)
        assert a.max_slack_m == pytest.approx(b.max_slack_m, abs=1e-9)
        assert np.all(np.abs(a.u_plan) <= A_MAX)


def test_compiled_rti_kernel_takes_non_contiguous_inputs():
    # views with strides (a caller's slices) are accepted and give the contiguous answer
    x0, u_prev, ref_pos, ref_vel, centers, radii = fixed_problem()
    wide = np.zeros((N, 4))
    wide[:, ::2] = ref_pos
    sphere_cols = np.zeros((2, 4))
    sphere_cols[:, 1::2] = centers
    strided = (np.repeat(x0, 2)[::2], u_prev, wide[:, ::2], ref_vel, sphere_cols[:, 1::2],
               np.repeat(radii, 2)[::2])
    assert not strided[0].flags.c_contiguous and not strided[4].flags.c_contiguous
    plain = NmpcSolver(NmpcConfig(), 2).solve(x0, u_prev, ref_pos, ref_vel, centers, radii)
    views = NmpcSolver(NmpcConfig(), 2).solve(*strided)
    np.testing.assert_array_equal(views.u_plan, plain.u_plan)


def test_compiled_rti_kernel_rejects_wrong_buffers():
    from nmpc_controller import _rti_kernel
    pos, offset = np.zeros((N, 2)), np.zeros((N, 2))
    good = dict(x0=np.zeros(4), guess=np.zeros(60), phi=np.zeros((N * 2, 4)),
                g=np.zeros((N * 2, 60)))
    _rti_kernel.guess_positions(N, 2, 60, *good.values(), pos, offset)
    with pytest.raises(ValueError, match='guess must hold 60 values, got 59'):
        _rti_kernel.guess_positions(N, 2, 60, good['x0'], np.zeros(59), good['phi'],
                                    good['g'], pos, offset)
    with pytest.raises(ValueError, match='x0 must be a float64 array'):
        _rti_kernel.guess_positions(N, 2, 60, np.zeros(4, dtype=np.float32), good['guess'],
                                    good['phi'], good['g'], pos, offset)
    with pytest.raises(ValueError, match='pos must be a C-contiguous writable'):
        _rti_kernel.guess_positions(N, 2, 60, *good.values(), np.zeros((2, N)).T, offset)
    with pytest.raises(ValueError, match='chosen index 3 is outside 0..1'):
        _rti_kernel.fill_slots(8, 2, 2, np.zeros((2, 2)), np.ones(2), np.array([0, 3]), 0.1,
                               1.0e3, np.zeros(4), np.zeros((8, 2)), np.zeros(8))
    with pytest.raises(ValueError, match='rti_kernel must be one of'):
        NmpcConfig(rti_kernel='fortran')
