"""Real-time NMPC core (CasADi): the paper's eq. 8 under thruster and keep-out limits.

Optimal control problem, solved once per control period (stages ``k = 0 .. N-1``, map frame,
SI units)::

    min  sum_k  lambda_1 |u_k|^2 + lambda_2 |u_k - u_{k-1}|^2 + rho_1 sigma_k + rho_2 sigma_k^2
       + sum_{k=1..N} w_track |p_k - r_k|^2 + w_velocity |v_k - v_ref_k|^2
       + w_terminal (|p_N - r_N|^2 + |v_N - v_ref_N|^2)
    s.t. x_{k+1} = A_d x_k + B_d u_k                   (exact ZOH of debris_core's model)
         |u_k,i| <= a_max                              (thruster box, per axis)
         |p_{k+1} - c_j| + sigma_k >= r_j + margin,  sigma_k >= 0   (soft keep-out, K nearest)

The tracking, effort (``lambda_1``) and smoothness (``lambda_2``, ``u_{-1}`` = the command
applied last) terms are eq. 8 of the paper; the velocity and terminal terms, the box and the
keep-out constraints go beyond it (arrive at rest, thruster saturation, collision avoidance).
The slack keeps every subproblem feasible; its L1 weight makes it an exact penalty.

Two transcriptions of this one OCP are built, both from ``debris_core.dynamics`` (no copy of
the model here):

* structured (``sqp_hpipm``, ``ipopt``, ``fatrop``): decision vector interleaved stage by
  stage ``z_0, w_0, z_1, w_1, ..., z_N`` with the augmented state ``z_k = [p_k, v_k, u_{k-1}]``
  (so the smoothness term keeps the Lagrangian Hessian block diagonal) and stage controls
  ``w_k = [u_k, sigma_k]``; constraints ordered per stage (dynamics gap, then the keep-out
  rows of the stage). This is the layout the Riccati QP solver HPIPM and FATROP require.
* condensed (``sqp_qpoases``): the linear dynamics are eliminated (the states are affine in
  the controls), leaving ``N (dim + 1)`` variables solved by the dense active-set QP solver
  qpOASES, which CasADi hot-starts from the previous control period's active set.

The SQP variants use a Gauss-Newton Hessian: the cost Hessian, constant and positive
definite. The keep-out curvature is left out, so every QP is convex and each linearised
keep-out is the tangent half-plane of its circle (sequential convex programming; a plan with
zero slack is therefore collision-free even after a single step). By default (``rti``) one
full SQP step is taken per control period (real-time iteration), built as one CasADi
function (linearisation + QP); with ``rti=False`` CasADi's ``sqpmethod`` iterates to
convergence. ``ipopt`` solves the structured NLP with its exact Hessian and is the
reference. Every solver is called through a CasADi ``FunctionBuffer`` bound once to
persistent numpy arrays: converting numpy arrays to CasADi matrices costs tens of
microseconds per argument, more than the rest of the Python side of a step.

Why condensed + qpOASES is the default: with the CasADi 3.8.2 wheels on the project's
2-core machine, one HPIPM QP of the structured problem (N = 20, 8 keep-out rows per stage)
takes about 0.5-0.7 ms (its bundled BLASFEO is the generic, non-vectorised build), the
hot-started dense qpOASES QP of the condensed problem about 0.2 ms; ``bench/nmpc_bench.py``
measures all variants side by side.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
import numbers
import os
import sys
import time
from typing import Iterator

import casadi as ca
import numpy as np

from debris_core.checks import all_finite, is_finite_real
from debris_core.dynamics import SUPPORTED_DIMS, make_model

SOLVERS = ('sqp_qpoases', 'sqp_hpipm', 'ipopt', 'fatrop')
STRUCTURED_SOLVERS = ('sqp_hpipm', 'ipopt', 'fatrop')
SQP_SOLVERS = ('sqp_qpoases', 'sqp_hpipm')
HPIPM_MODES = ('speed_abs', 'speed', 'balance', 'robust')
DUMMY_OFFSET_M = 1.0e3  # m, padded obstacle slots sit this far from the chaser, radius 0
DISTANCE_EPS_M2 = 1.0e-9  # m^2, smooths |p - c| at p = c
RTI_STATUS = 'RTI step: QP solved'
FALLBACK_NONE = ''
FALLBACK_SHIFTED = 'shifted_plan'
FALLBACK_BRAKE = 'brake'


@dataclass
class NmpcConfig:
    """Tuning of the NMPC (validated in ``__post_init__``)."""

    horizon: int = 20
    """Prediction horizon N in steps (paper: 20)."""
    dt: float = 0.1
    """Step of the prediction model and control period in s (paper: 0.1)."""
    a_max: float = 0.2
    """Thruster bound in m/s^2 per axis: the box ``|u_i| <= a_max``."""
    w_track: float = 1.0
    """Weight on ``|p_k - r_k|^2`` (paper eq. 8 tracking term), 1/m^2."""
    w_velocity: float = 1.0
    """Weight on ``|v_k - v_ref_k|^2`` (beyond the paper: lets the chaser arrive at rest)."""
    w_terminal: float = 5.0
    """Extra weight on the terminal position and velocity errors at k = N."""
    ctrl_effort_weight: float = 1.0
    """lambda_1 of eq. 8: weight on ``|u_k|^2`` (u in m/s^2)."""
    smoothness_weight: float = 10.0
    """lambda_2 of eq. 8: weight on ``|u_k - u_{k-1}|^2``."""
    keepout_margin: float = 0.1
    """Clearance in m added to every obstacle radius."""
    slack_weight: float = 1.0e3
    """L1 penalty per m of keep-out slack (exact penalty: large against the tracking cost)."""
    slack_weight_l2: float = 1.0e2
    """Small L2 penalty per m^2 of keep-out slack (keeps the slack unique, the QP strict)."""
    max_obstacles: int = 8
    """K: the K obstacles nearest to the horizon enter the OCP (fixed-size parameter)."""
    solver: str = 'sqp_qpoases'
    """One of SOLVERS: 'sqp_qpoases' (default, fastest here), 'sqp_hpipm', 'ipopt', 'fatrop'."""
    max_iter: int = 50
    """Iteration limit of the converged solvers (SQP, IPOPT or FATROP iterations; not RTI)."""
    tol: float = 1e-6
    """Convergence tolerance on primal and dual infeasibility (converged solvers, not RTI)."""
    rti: bool = True
    """Real-time iteration: one full Gauss-Newton SQP step per call (SQP solvers; the
    interior-point solvers 'ipopt' and 'fatrop' always iterate to convergence).

    The default: its time per period is bounded and, because each linearised keep-out is a
    tangent half-plane (inside the free space), every RTI plan with zero slack is
    collision-free. ``False`` iterates sqpmethod to convergence (``max_iter``, ``tol``)."""
    model: str = 'double_integrator'
    """Name of the prediction model in ``debris_core.dynamics.MODEL_FACTORIES``."""
    mean_motion: float = 0.0
    """Mean motion n of the reference orbit in rad/s for 'clohessy_wiltshire' (required > 0
    there); 0 = not used (the other models reject any other value)."""
    hpipm_mode: str = 'balance'
    """HPIPM preset for 'sqp_hpipm': 'speed_abs', 'speed', 'balance' or 'robust'."""
    solver_options: dict = field(default_factory=dict)
    """Extra CasADi options (advanced): merged into the nlpsol options, or with RTI into
    the QP solver's options. Not a ROS parameter."""

    def __post_init__(self) -> None:
        """Check every field; raise ``ValueError`` naming the field and the rule."""
        for name, low in (('horizon', 2), ('max_obstacles', 1), ('max_iter', 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
                raise ValueError(f'{name} must be an integer >= {low}, got {value!r}')
            setattr(self, name, int(value))  # numpy integers in, plain int for CasADi
        for name in ('dt', 'a_max', 'w_track', 'slack_weight', 'tol'):
            _check_real(name, getattr(self, name), positive=True)
        for name in ('w_velocity', 'w_terminal', 'ctrl_effort_weight', 'smoothness_weight',
                     'keepout_margin', 'slack_weight_l2'):
            _check_real(name, getattr(self, name), positive=False)
        if self.solver not in SOLVERS:
            raise ValueError(f'solver must be one of {SOLVERS}, got {self.solver!r}')
        if not isinstance(self.rti, bool):
            raise ValueError(f'rti must be a bool, got {self.rti!r}')
        if self.hpipm_mode not in HPIPM_MODES:
            raise ValueError(f'hpipm_mode must be one of {HPIPM_MODES}, got {self.hpipm_mode!r}')
        if not isinstance(self.model, str):
            raise ValueError(f'model must be a model name string, got {self.model!r}')
        _check_real('mean_motion', self.mean_motion, positive=False)
        make_model(self.model, SUPPORTED_DIMS[0], self.mean_motion)  # name + mean motion rule
        if not isinstance(self.solver_options, dict):
            raise ValueError('solver_options must be a dict')


@dataclass
class NmpcResult:
    """Outcome of one NMPC solve (map frame, SI units)."""

    u: np.ndarray
    """Command to apply now, shape (dim,), m/s^2: always finite and inside the box."""
    u_plan: np.ndarray
    """Planned commands for steps 0..N-1, shape (N, dim), m/s^2."""
    x_plan: np.ndarray
    """Predicted states [p, v] for steps 0..N, shape (N + 1, 2 dim)."""
    success: bool
    """True when the solver converged (RTI: the QP step succeeded) with finite values."""
    status: str
    """Solver return status text (or the reason the solution was rejected)."""
    fallback: str
    """'' (solver output used), 'shifted_plan' or 'brake'."""
    solve_time_s: float
    """Wall time of the whole ``solve`` call, s."""
    iterations: int
    """Solver iterations (SQP or interior-point; 1 in RTI mode)."""
    max_slack_m: float
    """Largest keep-out slack of the plan, m: 0 when every keep-out holds (on a fallback:
    the deepest penetration of the fallback plan into an inflated obstacle)."""
    obstacle_indices: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    """Indices (into the given obstacle arrays) of the obstacles the OCP included."""


class NmpcSolver:
    """The NMPC of the mission graph: builds the OCP once, then solves it every period."""

    def __init__(self, config: NmpcConfig, dim: int) -> None:
        if not isinstance(config, NmpcConfig):
            raise ValueError(f'config must be an NmpcConfig, got {type(config).__name__}')
        if isinstance(dim, bool) or dim not in SUPPORTED_DIMS:
            raise ValueError(f'dim must be one of {SUPPORTED_DIMS}, got {dim!r}')
        self.config = config
        self.dim = dim
        model = make_model(config.model, dim, config.mean_motion)
        if model.nx != 2 * dim or model.nu != dim:
            raise ValueError(f'model {config.model!r} must have state [p, v] and input a')
        self.model = model  # the prediction model (continuous), also for dead reckoning
        self.a_d, self.b_d = model.discretize(config.dt)
        n = config.horizon
        self.nx = 2 * dim  # [p, v]
        self.n_obs = config.max_obstacles
        self._nw = dim + 1  # stage control [u, sigma]
        self._structured = config.solver in STRUCTURED_SOLVERS
        self._rti = config.rti and config.solver in SQP_SOLVERS
        self._nz = 3 * dim  # structured stage state [p, v, u_prev]
        if self._structured:
            self._x_stride, self._x_tail = self._nz + self._nw, self._nz
            self._g_stride = self._nz + self.n_obs
        else:
            self._x_stride, self._x_tail = self._nw, 0
            self._g_stride = self.n_obs
        self._u_col = self._x_stride - self._nw  # column of u_k in a stage row
        self._p_ref = 2 * dim + dim + 2 * n * dim  # parameter offsets: obstacle centres, radii
        self._p_rad = self._p_ref + self.n_obs * dim
        self.n_var = n * self._x_stride + self._x_tail
        self.n_con = n * self._g_stride
        self._phi, self._gamma = self._prediction_matrices()
        with _quiet_stdout():  # qpOASES prints its licence banner on creation
            self._build()
            # persistent numpy arrays bound once to the solver's inputs and outputs
            self._buf, self._eval = self._solver.buffer()
        self._first_call = True
        self._io: dict[str, np.ndarray] = {}
        for i, name in enumerate(self._solver.name_in()):
            self._io[name] = np.zeros(self._solver.nnz_in(i))
            self._buf.set_arg(i, memoryview(self._io[name]))
        for i, name in enumerate(self._solver.name_out()):
            self._io[name] = np.zeros(self._solver.nnz_out(i))
            self._buf.set_res(i, memoryview(self._io[name]))
        self._init_bounds()
        self.reset()

    # --- public API -----------------------------------------------------------------------

    def reset(self) -> None:
        """Drop the warm start and the stored plan."""
        self._warm = False  # io['x'], io['lam_x'], io['lam_g'] hold the last good solution
        self._plan_prev: np.ndarray | None = None  # (N, dim) commands of the last good plan
        self._plan_age = 0  # control periods since the last good plan

    def solve(self, x0: np.ndarray, u_prev: np.ndarray, ref_pos: np.ndarray,
              ref_vel: np.ndarray, obstacle_centers: np.ndarray,
              obstacle_radii: np.ndarray) -> NmpcResult:
        """Solve the OCP from state ``x0`` and return the command to apply now.

        ``x0`` (2 dim,) is [p, v]; ``u_prev`` (dim,) the command applied last; ``ref_pos``
        and ``ref_vel`` (N, dim) the reference at steps 1..N; ``obstacle_centers`` (M, dim)
        and ``obstacle_radii`` (M,) any number M >= 0 of spheres (the K nearest to the
        horizon enter the OCP). The returned ``u`` is always finite and inside the box.
        """
        t_start = time.perf_counter()
        cfg = self.config
        n, d, io = cfg.horizon, self.dim, self._io
        x0 = _checked('x0', x0, (2 * d,))
        u_prev = _checked('u_prev', u_prev, (d,))
        ref_pos = _checked('ref_pos', ref_pos, (n, d))
        ref_vel = _checked('ref_vel', ref_vel, (n, d))
        centers, radii = self._checked_obstacles(obstacle_centers, obstacle_radii)

        # warm start: the last good solution shifted by one period (it is still in io['x'])
        guess, lam_x0, lam_g0 = io['x0'], io['lam_x0'], io['lam_g0']
        if self._warm:
            _shift_into(guess, io['x'], n, self._x_stride, self._x_tail)
            _shift_into(lam_x0, io['lam_x'], n, self._x_stride, self._x_tail)
            _shift_into(lam_g0, io['lam_g'], n, self._g_stride, 0)
        else:
            guess[:] = 0.0
            lam_x0[:] = 0.0
            lam_g0[:] = 0.0
        guess_u = self._stage_view(guess)[:, self._u_col:self._u_col + d]
        guess_x = self._predict(x0, guess_u)
        if self._structured:  # dynamically consistent states; z_0 = [x0, u_prev] via bounds
            z0 = np.concatenate([x0, u_prev])
            io['lbx'][:self._nz] = io['ubx'][:self._nz] = z0
            stages = self._stage_view(guess)
            stages[:, :self.nx] = guess_x[:-1]
            stages[0, self.nx:self._nz] = u_prev
            stages[1:, self.nx:self._nz] = guess_u[:-1]
            guess[n * self._x_stride:n * self._x_stride + self.nx] = guess_x[-1]
            guess[n * self._x_stride + self.nx:] = guess_u[-1]
        guess_pos = guess_x[1:, :d]
        chosen = self._nearest(np.concatenate([guess_pos, ref_pos]), centers, radii)
        param = io['p']
        param[:self._p_ref] = np.concatenate([x0, u_prev, ref_pos.ravel(), ref_vel.ravel()])
        obs_c = param[self._p_ref:self._p_rad].reshape(self.n_obs, d)
        obs_r = param[self._p_rad:]
        obs_c[:] = x0[:d]
        obs_c[:, 0] += DUMMY_OFFSET_M  # far-away dummies of radius 0 fill unused slots
        obs_r[:] = 0.0
        obs_c[:chosen.size] = centers[chosen]
        obs_r[:chosen.size] = radii[chosen] + cfg.keepout_margin

        if self._first_call:  # qpOASES prints its banner again when its memory is set up
            with _quiet_stdout():
                self._eval()
            self._first_call = False
        else:
            self._eval()  # zero-copy call into the solver
        code = self._buf.ret()
        if self._rti and code == 0:  # one SQP step: the QP's success is the step's
            ok, status, iterations = True, RTI_STATUS, 1
        else:
            stats = self._buf.stats()
            status = str(stats.get('return_status', 'unknown'))
            iterations = 1 if self._rti else int(stats.get('iter_count', 0) or 0)
            ok = code == 0 and bool(stats.get('success', False))
        if ok and not (all_finite(io['x']) and all_finite(io['lam_x'])
                       and all_finite(io['lam_g'])):
            ok, status = False, f'{status} (non-finite solution)'
        self._warm = ok

        if ok:
            stages = self._stage_view(io['x'])
            u_plan = np.minimum(np.maximum(stages[:, self._u_col:self._u_col + d],
                                           -cfg.a_max), cfg.a_max)
            max_slack = max(float(stages[:, self._u_col + d].max()), 0.0)
            self._plan_prev = u_plan
            self._plan_age = 0
            fallback = FALLBACK_NONE
        else:
            u_plan, fallback = self._fallback(x0)
        x_plan = self._predict(x0, u_plan)
        if not ok:
            max_slack = _violation(x_plan[1:, :d], obs_c, obs_r)
        return NmpcResult(
            u=u_plan[0].copy(), u_plan=u_plan, x_plan=x_plan, success=ok, status=status,
            fallback=fallback, solve_time_s=time.perf_counter() - t_start,
            iterations=iterations, max_slack_m=max_slack, obstacle_indices=chosen)

    # --- construction ---------------------------------------------------------------------

    def _prediction_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``x_k = Phi_k x0 + Gamma_k U`` for k = 0..N (U the stacked commands)."""
        n, d, nx = self.config.horizon, self.dim, self.nx
        phi = np.zeros((n + 1, nx, nx))
        gamma = np.zeros((n + 1, nx, n * d))
        phi[0] = np.eye(nx)
        for k in range(n):
            phi[k + 1] = self.a_d @ phi[k]
            gamma[k + 1] = self.a_d @ gamma[k]
            gamma[k + 1][:, k * d:(k + 1) * d] = self.b_d
        return phi.reshape((n + 1) * nx, nx), gamma.reshape((n + 1) * nx, n * d)

    def _build(self) -> None:
        """Build the NLP of the chosen transcription and its solver (SX graph: expanded)."""
        cfg = self.config
        n, d, k_obs = cfg.horizon, self.dim, self.n_obs
        a_d, b_d = ca.DM(self.a_d), ca.DM(self.b_d)
        x_init = ca.SX.sym('x_init', 2 * d)
        u_last = ca.SX.sym('u_last', d)
        ref_pos = ca.SX.sym('ref_pos', d, n)  # column k-1 is r_k
        ref_vel = ca.SX.sym('ref_vel', d, n)
        obs_c = ca.SX.sym('obs_c', d, k_obs)
        obs_r = ca.SX.sym('obs_r', k_obs)
        # numpy row-major ravel of (n, d) / (k, d) arrays == CasADi column-major (d, n) / (d, k)
        param = ca.vertcat(x_init, u_last, ca.vec(ref_pos), ca.vec(ref_vel), ca.vec(obs_c),
                           obs_r)

        w = [ca.SX.sym(f'w{k}', self._nw) for k in range(n)]
        z = [ca.SX.sym(f'z{k}', self._nz) for k in range(n + 1)] if self._structured else []
        variables, cons, cost = [], [], 0
        x_k, up_k = x_init, u_last
        for k in range(n):
            if self._structured:
                x_k, up_k = z[k][:2 * d], z[k][2 * d:]
                variables.append(z[k])
            variables.append(w[k])
            u_k, sig_k = w[k][:d], w[k][d]
            x_next = ca.mtimes(a_d, x_k) + ca.mtimes(b_d, u_k)
            if self._structured:
                cons.append(z[k + 1] - ca.vertcat(x_next, u_k))  # dynamics gap of stage k
            for j in range(k_obs):
                gap = x_next[:d] - obs_c[:, j]
                cons.append(ca.sqrt(ca.dot(gap, gap) + DISTANCE_EPS_M2) + sig_k - obs_r[j])
            du = u_k - up_k
            cost += (cfg.ctrl_effort_weight * ca.dot(u_k, u_k)
                     + cfg.smoothness_weight * ca.dot(du, du)
                     + cfg.slack_weight * sig_k + cfg.slack_weight_l2 * sig_k ** 2)
            if self._structured:
                x_k = z[k + 1][:2 * d]
            else:
                x_k, up_k = x_next, u_k
            extra = cfg.w_terminal if k == n - 1 else 0.0
            err_p = x_k[:d] - ref_pos[:, k]
            err_v = x_k[d:] - ref_vel[:, k]
            cost += ((cfg.w_track + extra) * ca.dot(err_p, err_p)
                     + (cfg.w_velocity + extra) * ca.dot(err_v, err_v))
        if self._structured:
            variables.append(z[n])
        x_all = ca.vertcat(*variables)
        g_all = ca.vertcat(*cons)
        self._nlp = {'x': x_all, 'p': param, 'f': cost, 'g': g_all}

        opts = {'print_time': False, 'expand': True, 'error_on_fail': False}
        if cfg.solver in SQP_SOLVERS:
            hess_fn = ca.Function('hess_f', [x_all, param], [ca.hessian(cost, x_all)[0]])
            hess = ca.sparsify(hess_fn(np.zeros(x_all.shape[0]), np.zeros(param.shape[0])))
            if self._rti:
                self._solver = self._rti_function(x_all, param, g_all, cost, hess)
                return
            opts.update(self._sqp_options(x_all, param, g_all, hess))
            plugin = 'sqpmethod'
        elif cfg.solver == 'ipopt':
            opts.update({'ipopt.print_level': 0, 'ipopt.sb': 'yes',
                         'ipopt.max_iter': cfg.max_iter, 'ipopt.tol': cfg.tol})
            plugin = 'ipopt'
        else:
            opts.update({'structure_detection': 'auto',
                         'equality': ([True] * self._nz + [False] * k_obs) * n,
                         'fatrop.print_level': 0, 'fatrop.max_iter': cfg.max_iter,
                         'fatrop.tol': cfg.tol})
            plugin = 'fatrop'
        opts.update(cfg.solver_options)
        self._solver = ca.nlpsol(f'nmpc_{cfg.solver}', plugin, self._nlp, opts)

    def _qp_options(self) -> tuple[str, dict]:
        """QP solver plugin and options of the SQP variants."""
        cfg = self.config
        n = cfg.horizon
        if cfg.solver == 'sqp_hpipm':
            return 'hpipm', {
                'N': n, 'nx': [self._nz] * (n + 1), 'nu': [self._nw] * n + [0],
                'ng': [self.n_obs] * n + [0],
                'hpipm': {'mode': cfg.hpipm_mode, 'iter_max': 100},
                'error_on_fail': False, 'print_problem': False}
        # dense (condensed) QP, positive definite Hessian, no ramping (qpOASES' MPC preset)
        return 'qpoases', {'printLevel': 'none', 'sparse': False, 'hessian_type': 'posdef',
                           'enableRamping': False, 'error_on_fail': False}

    def _sqp_options(self, x_all: ca.SX, param: ca.SX, g_all: ca.SX, hess: ca.DM) -> dict:
        """sqpmethod options: Gauss-Newton (constant) Hessian and the QP solver."""
        cfg = self.config
        lam_f = ca.SX.sym('lam_f')
        lam_g = ca.SX.sym('lam_g', g_all.shape[0])
        hess_lag = ca.Function('nlp_hess_l', [x_all, param, lam_f, lam_g], [lam_f * hess],
                               ['x', 'p', 'lam_f', 'lam_g'], ['hess_gamma_x_x'])
        qpsol, qpsol_options = self._qp_options()
        return {'hess_lag': hess_lag, 'qpsol': qpsol, 'qpsol_options': qpsol_options,
                'max_iter': cfg.max_iter, 'tol_pr': cfg.tol, 'tol_du': cfg.tol,
                'print_header': False, 'print_iteration': False, 'print_status': False}

    def _rti_function(self, x_all: ca.SX, param: ca.SX, g_all: ca.SX, cost: ca.SX,
                      hess: ca.DM) -> ca.Function:
        """One full Gauss-Newton SQP step as a single CasADi function (real-time iteration).

        Same interface as an nlpsol (inputs x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0;
        outputs x, lam_x, lam_g), so the solve path is shared with the converged SQP.
        """
        lin = ca.Function('nmpc_lin', [x_all, param],
                          [ca.gradient(cost, x_all), ca.jacobian(g_all, x_all), g_all])
        qpsol, qpsol_options = self._qp_options()
        qpsol_options.update(self.config.solver_options)
        jac_sp = lin.sparsity_out(1)
        qp = ca.conic('nmpc_qp', qpsol, {'h': hess.sparsity(), 'a': jac_sp}, qpsol_options)
        sym = {name: ca.MX.sym(name, size) for name, size in (
            ('x0', self.n_var), ('p', param.shape[0]), ('lbx', self.n_var),
            ('ubx', self.n_var), ('lbg', self.n_con), ('ubg', self.n_con),
            ('lam_x0', self.n_var), ('lam_g0', self.n_con))}
        grad, jac, g_val = lin(sym['x0'], sym['p'])
        step = qp(h=hess, g=grad, a=jac, lbx=sym['lbx'] - sym['x0'],
                  ubx=sym['ubx'] - sym['x0'], lba=sym['lbg'] - g_val,
                  uba=sym['ubg'] - g_val, lam_x0=sym['lam_x0'], lam_a0=sym['lam_g0'])
        names_in = ['x0', 'p', 'lbx', 'ubx', 'lbg', 'ubg', 'lam_x0', 'lam_g0']
        return ca.Function('nmpc_rti', [sym[name] for name in names_in],
                           [sym['x0'] + step['x'], step['lam_x'], step['lam_a']],
                           names_in, ['x', 'lam_x', 'lam_g'])

    def _init_bounds(self) -> None:
        cfg = self.config
        n, d = cfg.horizon, self.dim
        io = self._io
        io['lbx'][:] = -np.inf
        io['ubx'][:] = np.inf
        offset = self._nz if self._structured else 0
        stages_lb = io['lbx'][:n * self._x_stride].reshape(n, self._x_stride)
        stages_ub = io['ubx'][:n * self._x_stride].reshape(n, self._x_stride)
        stages_lb[:, offset:offset + d] = -cfg.a_max
        stages_ub[:, offset:offset + d] = cfg.a_max
        stages_lb[:, offset + d] = 0.0  # slack >= 0
        io['lbg'][:] = 0.0
        io['ubg'][:] = 0.0
        rows = io['ubg'].reshape(n, self._g_stride)
        rows[:, self._g_stride - self.n_obs:] = np.inf  # keep-out rows: >= 0

    # --- per-step helpers -----------------------------------------------------------------

    def _checked_obstacles(self, centers: np.ndarray,
                           radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = self.dim
        c = np.asarray(centers, dtype=float)
        r = np.asarray(radii, dtype=float)
        if c.size == 0 and r.size == 0:
            return np.zeros((0, d)), np.zeros(0)
        if c.ndim != 2 or c.shape[1] != d:
            raise ValueError(f'obstacle_centers must have shape (M, {d}), got {c.shape}')
        if r.shape != (c.shape[0],):
            raise ValueError(f'obstacle_radii must have shape ({c.shape[0]},), got {r.shape}')
        if not (all_finite(c) and all_finite(r)):
            raise ValueError('obstacle_centers and obstacle_radii must be finite')
        if r.min() < 0.0:
            raise ValueError('obstacle_radii must be >= 0')
        return c, r

    def _predict(self, x0: np.ndarray, u_plan: np.ndarray) -> np.ndarray:
        """States [p, v] for k = 0..N under ``u_plan`` (exact: the model is linear)."""
        x = self._phi @ x0 + self._gamma @ u_plan.ravel()
        return x.reshape(self.config.horizon + 1, self.nx)

    def _stage_view(self, vec: np.ndarray) -> np.ndarray:
        """Per-stage rows (N, stride) of a decision vector (a view, no copy)."""
        n = self.config.horizon
        return vec[:n * self._x_stride].reshape(n, self._x_stride)

    def _nearest(self, points: np.ndarray, centers: np.ndarray,
                 radii: np.ndarray) -> np.ndarray:
        """Indices of the (at most K) obstacles whose surface is closest to the horizon."""
        if centers.shape[0] <= self.n_obs:
            return np.arange(centers.shape[0])
        dist2 = ((centers * centers).sum(axis=1)[:, None] + (points * points).sum(axis=1)[None, :]
                 - 2.0 * centers @ points.T)  # m^2, (M, P)
        clearance = np.sqrt(np.maximum(dist2.min(axis=1), 0.0)) - radii
        # ascending indices: the slot order changes only when the selected set changes, so
        # the warm start (and the QP solver's active set) stays meaningful
        return np.sort(np.argpartition(clearance, self.n_obs - 1)[:self.n_obs])

    def _fallback(self, x0: np.ndarray) -> tuple[np.ndarray, str]:
        """Commands of the shifted previous plan while one is left, else brake in the box."""
        cfg = self.config
        n, d = cfg.horizon, self.dim
        if self._plan_prev is not None and self._plan_age + 1 < n:
            self._plan_age += 1
            remaining = self._plan_prev[self._plan_age:]
            u_plan = np.vstack([remaining, np.zeros((n - remaining.shape[0], d))])
            return u_plan, FALLBACK_SHIFTED
        self._plan_prev = None
        u_plan = np.zeros((n, d))
        x = x0.copy()
        for k in range(n):
            u_plan[k] = self.brake_command(x[d:])
            x = self.a_d @ x + self.b_d @ u_plan[k]
        return u_plan, FALLBACK_BRAKE

    def brake_command(self, velocity: np.ndarray) -> np.ndarray:
        """The braking law of the fallbacks: ``clip(-v / dt)`` in the box, m/s^2."""
        return np.clip(-np.asarray(velocity, dtype=float) / self.config.dt, -self.config.a_max,
                       self.config.a_max)


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence the C-level standard output (file descriptor 1) for the block."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (e.g. captured): nothing to do
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, 'w', encoding='utf-8') as devnull:
            os.dup2(devnull.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def _shift_into(dst: np.ndarray, src: np.ndarray, n: int, stride: int, tail: int) -> None:
    """``dst`` = per-stage blocks of ``src`` one stage earlier, the last stage repeated."""
    body = n * stride
    dst[:body - stride] = src[stride:body]
    dst[body - stride:body] = src[body - stride:body]
    dst[body:body + tail] = src[body:body + tail]


def _violation(pos: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> float:
    """Deepest penetration (m) of the points ``pos`` into the inflated circles."""
    dist = np.linalg.norm(pos[:, None, :] - centers[None, :, :], axis=2)
    return float(max(np.max(radii[None, :] - dist), 0.0))


def _checked(name: str, value: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f'{name} must have shape {shape}, got {arr.shape}')
    if not all_finite(arr):
        raise ValueError(f'{name} must be finite (no NaN or inf)')
    return arr


def _check_real(name: str, value: object, positive: bool) -> None:
    if not is_finite_real(value):
        raise ValueError(f'{name} must be a finite number, got {value!r}')
    if positive and value <= 0.0:
        raise ValueError(f'{name} must be > 0, got {value!r}')
    if not positive and value < 0.0:
        raise ValueError(f'{name} must be >= 0, got {value!r}')
