"""The NMPC problem (CasADi): the paper's eq. 8 under thruster and keep-out limits.

This module is the problem: its tuning (``NmpcConfig``), the layout of the decision,
constraint and parameter vectors (``NmpcLayout``), the transcription and the CasADi function
that solves it (``NmpcProblem``). The runtime that calls it once per control period (warm
start, obstacle selection, fallbacks) is ``nmpc_controller.solver``.

Optimal control problem, solved once per control period (stages ``k = 0 .. N-1``, map frame,
SI units)::

    min  sum_k  lambda_1 |u_k - u_ref_k|^2 + lambda_2 |u_k - u_{k-1}|^2
                + rho_1 sigma_k + rho_2 sigma_k^2
       + sum_{k=1..N} w_track |p_k - r_k|^2 + w_velocity |v_k - v_ref_k|^2
       + w_terminal (|p_N - r_N|^2 + |v_N - v_ref_N|^2)
    s.t. x_{k+1} = A_d x_k + B_d u_k                   (exact ZOH of debris_core's model)
         |u_k,i| <= a_max                              (thruster box, per axis)
         |p_{k+1} - c_j| + sigma_k >= r_j + margin,  sigma_k >= 0   (soft keep-out, K nearest)

The tracking, effort (``lambda_1``) and smoothness (``lambda_2``, ``u_{-1}`` = the command
applied last) terms are eq. 8 of the paper (with the feed-forward ``u_ref = 0``; a
time-parametrised reference gives its commands as ``u_ref``, so the effort term weighs the
correction, not the manoeuvre); the velocity and terminal terms, the box and the
keep-out constraints go beyond it (arrive at rest, thruster saturation, collision avoidance).
The slack keeps every subproblem feasible; its L1 weight makes it an exact penalty.

Two transcriptions of this one OCP are built, both from ``debris_core.dynamics`` (no copy of
the model here):

* structured (``sqp_hpipm``, ``ipopt``, ``fatrop``): decision vector interleaved stage by
  stage ``z_0, w_0, z_1, w_1, ..., z_N`` with the augmented state ``z_k = [p_k, v_k, u_{k-1}]``
  (so the smoothness term keeps the Lagrangian Hessian block diagonal) and stage controls
  ``w_k = [u_k, sigma_k]``; constraints ordered per stage (dynamics gap, then the keep-out
  rows of the stage). This is the layout the Riccati QP solver HPIPM and FATROP require.
* condensed (``sqp_daqp``, ``sqp_qpoases``): the linear dynamics are eliminated (the states
  are affine in the controls), leaving ``N (dim + 1)`` variables solved by a dense
  active-set QP solver hot-started from the previous control period's active set: DAQP on
  NumPy data (``CondensedQp``, ``nmpc_controller.daqp_rti``) or qpOASES through CasADi.

The SQP variants use a Gauss-Newton Hessian: the cost Hessian, constant and positive
definite. The keep-out curvature is left out, so every QP is convex and each linearised
keep-out is the tangent half-plane of its circle (sequential convex programming; a plan with
zero slack is therefore collision-free even after a single step). By default (``rti``) one
full SQP step is taken per control period (real-time iteration), built as one CasADi
function (linearisation + QP); with ``rti=False`` CasADi's ``sqpmethod`` iterates to
convergence. ``ipopt`` solves the structured NLP with its exact Hessian and is the
reference.

Why condensed + DAQP is the default: with the CasADi 3.8.2 wheels on the project's 2-core
machine, one HPIPM QP of the structured problem (N = 20, 8 keep-out rows per stage) takes
about 0.5-0.7 ms (its bundled BLASFEO is the generic, non-vectorised build), the hot-started
dense qpOASES QP of the condensed problem about 0.2 ms, and DAQP on the same QP posed as a
least-distance problem (the constant Hessian factorised once) a fraction of that, with no
CasADi call per period; ``bench/nmpc_bench.py`` measures all variants side by side.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
import numbers
import os
import sys
from typing import Iterator

import casadi as ca
import numpy as np

from debris_core.checks import is_finite_real
from debris_core.config import setting
from debris_core.dynamics import LinearModel, SUPPORTED_DIMS, make_model

SOLVERS = ('sqp_daqp', 'sqp_qpoases', 'sqp_hpipm', 'ipopt', 'fatrop')
STRUCTURED_SOLVERS = ('sqp_hpipm', 'ipopt', 'fatrop')
SQP_SOLVERS = ('sqp_daqp', 'sqp_qpoases', 'sqp_hpipm')
HPIPM_MODES = ('speed_abs', 'speed', 'balance', 'robust')
RTI_KERNELS = ('compiled', 'numpy')
"""Arithmetic of the ``sqp_daqp`` RTI step around the DAQP solve (``nmpc_controller.daqp_rti``):
C (``nmpc_controller._rti_kernel``) or NumPy."""
DISTANCE_EPS_M2 = 1.0e-9  # m^2, smooths |p - c| at p = c
FUNCTION_INPUTS = ('x0', 'p', 'lbx', 'ubx', 'lbg', 'ubg', 'lam_x0', 'lam_g0')
"""Inputs of ``NmpcProblem.function`` (an nlpsol's; the RTI step has exactly these)."""


@dataclass
class NmpcConfig:
    """Tuning of the NMPC (validated in ``__post_init__``)."""

    horizon: int = setting(20, range=(2, 1000))
    """Prediction horizon N in steps (paper: 20)."""
    dt: float = setting(0.1, range=(0.0, 3600.0))
    """Step of the prediction model and control period in s (paper: 0.1)."""
    a_max: float = setting(0.2, range=(0.0, 1000.0))
    """Thruster bound in m/s^2 per axis: the box ``|u_i| <= a_max``."""
    w_track: float = setting(1.0, range=(0.0, 1.0e9))
    """Weight on ``|p_k - r_k|^2`` (paper eq. 8 tracking term), 1/m^2."""
    w_velocity: float = setting(1.0, range=(0.0, 1.0e9))
    """Weight on ``|v_k - v_ref_k|^2`` (beyond the paper: lets the chaser arrive at rest)."""
    w_terminal: float = setting(5.0, range=(0.0, 1.0e9))
    """Extra weight on the terminal position and velocity errors at k = N."""
    ctrl_effort_weight: float = setting(1.0, range=(0.0, 1.0e12))
    """lambda_1 of eq. 8: weight on ``|u_k|^2`` (u in m/s^2)."""
    smoothness_weight: float = setting(10.0, range=(0.0, 1.0e12))
    """lambda_2 of eq. 8: weight on ``|u_k - u_{k-1}|^2``."""
    keepout_margin: float = setting(0.1, range=(0.0, 1.0e6))
    """Clearance in m added to every obstacle radius."""
    slack_weight: float = setting(1.0e3, range=(0.0, 1.0e12))
    """L1 penalty per m of keep-out slack (exact penalty: large against the tracking cost)."""
    slack_weight_l2: float = setting(1.0e2, range=(0.0, 1.0e12))
    """Small L2 penalty per m^2 of keep-out slack (keeps the slack unique, the QP strict)."""
    max_obstacles: int = setting(8, range=(1, 64))
    """K: the K obstacles nearest to the horizon enter the OCP (fixed-size parameter)."""
    solver: str = setting('sqp_daqp', choices=SOLVERS)
    """One of SOLVERS: 'sqp_daqp' (default, fastest here: condensed QP, DAQP hot start),
    'sqp_qpoases' (the same QP by qpOASES through CasADi), 'sqp_hpipm', 'ipopt', 'fatrop'."""
    rti_kernel: str = setting('compiled', choices=RTI_KERNELS)
    """'sqp_daqp' with RTI: the arithmetic around the DAQP solve in C ('compiled', default) or
    in NumPy ('numpy', the previous path; equal to rounding, slower: make bench-nmpc)."""
    max_iter: int = setting(50, range=(1, 100000))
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
    mean_motion: float = setting(0.0, range=(0.0, 1.0))
    """Mean motion n of the reference orbit in rad/s for 'clohessy_wiltshire' (required > 0
    there); 0 = not used (the other models reject any other value)."""
    hpipm_mode: str = setting('balance', choices=HPIPM_MODES)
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
        if self.rti_kernel not in RTI_KERNELS:
            raise ValueError(f'rti_kernel must be one of {RTI_KERNELS}, got {self.rti_kernel!r}')
        if self.hpipm_mode not in HPIPM_MODES:
            raise ValueError(f'hpipm_mode must be one of {HPIPM_MODES}, got {self.hpipm_mode!r}')
        if not isinstance(self.model, str):
            raise ValueError(f'model must be a model name string, got {self.model!r}')
        _check_real('mean_motion', self.mean_motion, positive=False)
        make_model(self.model, SUPPORTED_DIMS[0], self.mean_motion)  # name + mean motion rule
        if not isinstance(self.solver_options, dict):
            raise ValueError('solver_options must be a dict')


@dataclass(frozen=True)
class CondensedQp:
    """The condensed OCP as NumPy data (decision vector ``w`` of the condensed layout).

    Cost ``0.5 w' H w + (Q p + c)' w + const`` with ``p`` the first ``p_ref`` parameters
    ``[x0, u_prev, vec(ref_pos), vec(ref_vel), vec(u_ref)]``; predicted positions
    ``p_{k+1} = Phi_k x0 + G_k w`` (m, map frame); keep-out row ``(k, j)`` is
    ``sqrt(|p_{k+1} - c_j|^2 + eps) + w[slack_cols[k]] - r_j >= 0``.
    """

    hessian: np.ndarray
    """H, (n_var, n_var): constant and positive definite (the Gauss-Newton Hessian)."""
    grad_param: np.ndarray
    """Q, (n_var, p_ref): the cost gradient's Jacobian in the parameters."""
    grad_const: np.ndarray
    """c, (n_var,): the cost gradient at w = 0, p = 0 (the L1 slack weight)."""
    pos_state: np.ndarray
    """Phi, (N, dim, 2 dim): position at step k + 1 from the initial state."""
    pos_control: np.ndarray
    """G, (N, dim, n_var): position at step k + 1 from the decision vector."""
    slack_cols: np.ndarray
    """(N,) index of the keep-out slack ``sigma_k`` in ``w``."""


class NmpcLayout:
    """Where each quantity sits in the decision, constraint and parameter vectors.

    Decision vector: ``N`` stage rows of ``x_stride`` entries, then ``x_tail`` entries
    (structured: rows ``[z_k, w_k]`` and the tail ``z_N``; condensed: rows ``w_k``, no tail),
    with ``w_k = [u_k, sigma_k]`` starting at column ``u_col``. Constraint vector: ``N`` rows
    of ``g_stride`` (structured: the dynamics gap of the stage, then its ``n_obs`` keep-out
    rows; condensed: the keep-out rows only). Parameter vector: ``[x0, u_prev, vec(ref_pos),
    vec(ref_vel), vec(u_ref)]`` (``p_ref`` entries), the obstacle centres (``n_obs`` x
    ``dim``, from ``p_ref``) and the inflated radii (``n_obs``, from ``p_rad``).
    """

    def __init__(self, horizon: int, dim: int, n_obs: int, structured: bool) -> None:
        self.horizon = horizon
        self.dim = dim
        self.n_obs = n_obs
        self.structured = structured
        self.nx = 2 * dim  # [p, v]
        self.nw = dim + 1  # stage control [u, sigma]
        self.nz = 3 * dim  # structured stage state [p, v, u_prev]
        if structured:
            self.x_stride, self.x_tail = self.nz + self.nw, self.nz
            self.g_stride = self.nz + n_obs
        else:
            self.x_stride, self.x_tail = self.nw, 0
            self.g_stride = n_obs
        self.u_col = self.x_stride - self.nw  # column of u_k in a stage row
        self.p_ref = 2 * dim + dim + 3 * horizon * dim  # parameter offsets: obstacle centres,
        self.p_rad = self.p_ref + n_obs * dim           # radii
        self.n_param = self.p_rad + n_obs
        self.n_var = horizon * self.x_stride + self.x_tail
        self.n_con = horizon * self.g_stride

    def stage_view(self, vec: np.ndarray) -> np.ndarray:
        """Per-stage rows (N, x_stride) of a decision vector (a view, no copy)."""
        return vec[:self.horizon * self.x_stride].reshape(self.horizon, self.x_stride)

    def controls_view(self, vec: np.ndarray) -> np.ndarray:
        """The commands ``u_k`` (N, dim) of a decision vector (a view, no copy)."""
        return self.stage_view(vec)[:, self.u_col:self.u_col + self.dim]

    def obstacle_views(self, param: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The obstacle slots of a parameter vector: centres (n_obs, dim), radii (n_obs,)."""
        return (param[self.p_ref:self.p_rad].reshape(self.n_obs, self.dim),
                param[self.p_rad:])


class NmpcProblem:
    """The OCP of one (config, dim): model, layout, transcription and the CasADi solver.

    ``function`` is what one control period calls: an nlpsol, or with RTI one Gauss-Newton
    SQP step with the same interface (inputs ``FUNCTION_INPUTS``, outputs ``x``, ``lam_x``,
    ``lam_g``). ``bounds()`` gives its box and constraint bounds. With ``sqp_daqp`` and RTI
    there is no CasADi function: ``condensed`` holds the same problem as NumPy data
    (``CondensedQp``), which ``nmpc_controller.daqp_rti`` solves.
    """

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
        self.model: LinearModel = model  # the prediction model (continuous)
        self.a_d, self.b_d = model.discretize(config.dt)
        self.layout = NmpcLayout(config.horizon, dim, config.max_obstacles,
                                 config.solver in STRUCTURED_SOLVERS)
        self.rti = config.rti and config.solver in SQP_SOLVERS  # function = one SQP step
        self._phi, self._gamma = self._prediction_matrices()
        self._phi.flags.writeable = self._gamma.flags.writeable = False
        with quiet_stdout():  # qpOASES prints its licence banner on creation
            x_all, param, cost, g_all = self._transcribe()
            self.nlp = {'x': x_all, 'p': param, 'f': cost, 'g': g_all}
            self.condensed: CondensedQp | None = None
            self.function: ca.Function | None = None
            if self.rti and config.solver == 'sqp_daqp':
                self.condensed = self._condensed_qp(x_all, param, cost)
            else:
                self.function = self._solver_function(x_all, param, cost, g_all)

    @property
    def prediction_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Phi, Gamma)`` of ``predict``: ``vec(x_0..x_N) = Phi x0 + Gamma vec(u_plan)``,
        shapes ((N + 1) nx, nx) and ((N + 1) nx, N dim); read-only."""
        return self._phi, self._gamma

    def predict(self, x0: np.ndarray, u_plan: np.ndarray) -> np.ndarray:
        """States [p, v] for k = 0..N under ``u_plan`` (exact: the model is linear)."""
        x = self._phi @ x0 + self._gamma @ u_plan.ravel()
        return x.reshape(self.config.horizon + 1, self.layout.nx)

    def bounds(self) -> dict[str, np.ndarray]:
        """The bounds ``lbx``, ``ubx``, ``lbg``, ``ubg`` of ``function`` (new arrays).

        Box: ``|u_k,i| <= a_max``, ``sigma_k >= 0``, the states free (the structured ``z_0``
        is fixed to ``[x0, u_prev]`` by the caller, every period). Constraints: dynamics
        gaps ``= 0``, keep-out rows ``>= 0``.
        """
        cfg, lay = self.config, self.layout
        n, d = cfg.horizon, self.dim
        lbx, ubx = np.full(lay.n_var, -np.inf), np.full(lay.n_var, np.inf)
        offset = lay.u_col
        stages_lb, stages_ub = lay.stage_view(lbx), lay.stage_view(ubx)
        stages_lb[:, offset:offset + d] = -cfg.a_max
        stages_ub[:, offset:offset + d] = cfg.a_max
        stages_lb[:, offset + d] = 0.0  # slack >= 0
        lbg, ubg = np.zeros(lay.n_con), np.zeros(lay.n_con)
        rows = ubg.reshape(n, lay.g_stride)
        rows[:, lay.g_stride - lay.n_obs:] = np.inf  # keep-out rows: >= 0
        return {'lbx': lbx, 'ubx': ubx, 'lbg': lbg, 'ubg': ubg}

    # --- transcription --------------------------------------------------------------------

    def _prediction_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``x_k = Phi_k x0 + Gamma_k U`` for k = 0..N (U the stacked commands)."""
        n, d, nx = self.config.horizon, self.dim, self.layout.nx
        phi = np.zeros((n + 1, nx, nx))
        gamma = np.zeros((n + 1, nx, n * d))
        phi[0] = np.eye(nx)
        for k in range(n):
            phi[k + 1] = self.a_d @ phi[k]
            gamma[k + 1] = self.a_d @ gamma[k]
            gamma[k + 1][:, k * d:(k + 1) * d] = self.b_d
        return phi.reshape((n + 1) * nx, nx), gamma.reshape((n + 1) * nx, n * d)

    def _transcribe(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """Decision vector, parameter, cost and constraints of the chosen transcription (SX)."""
        cfg, lay = self.config, self.layout
        n, d, k_obs = cfg.horizon, self.dim, lay.n_obs
        structured = lay.structured
        a_d, b_d = ca.DM(self.a_d), ca.DM(self.b_d)
        x_init = ca.SX.sym('x_init', 2 * d)
        u_last = ca.SX.sym('u_last', d)
        ref_pos = ca.SX.sym('ref_pos', d, n)  # column k-1 is r_k
        ref_vel = ca.SX.sym('ref_vel', d, n)
        u_ref = ca.SX.sym('u_ref', d, n)      # column k: the feed-forward of u_k
        obs_c = ca.SX.sym('obs_c', d, k_obs)
        obs_r = ca.SX.sym('obs_r', k_obs)
        # numpy row-major ravel of (n, d) / (k, d) arrays == CasADi column-major (d, n) / (d, k)
        param = ca.vertcat(x_init, u_last, ca.vec(ref_pos), ca.vec(ref_vel), ca.vec(u_ref),
                           ca.vec(obs_c), obs_r)

        w = [ca.SX.sym(f'w{k}', lay.nw) for k in range(n)]
        z = [ca.SX.sym(f'z{k}', lay.nz) for k in range(n + 1)] if structured else []
        variables, cons, cost = [], [], 0
        x_k, up_k = x_init, u_last
        for k in range(n):
            if structured:
                x_k, up_k = z[k][:2 * d], z[k][2 * d:]
                variables.append(z[k])
            variables.append(w[k])
            u_k, sig_k = w[k][:d], w[k][d]
            x_next = ca.mtimes(a_d, x_k) + ca.mtimes(b_d, u_k)
            if structured:
                cons.append(z[k + 1] - ca.vertcat(x_next, u_k))  # dynamics gap of stage k
            for j in range(k_obs):
                gap = x_next[:d] - obs_c[:, j]
                cons.append(ca.sqrt(ca.dot(gap, gap) + DISTANCE_EPS_M2) + sig_k - obs_r[j])
            du = u_k - up_k
            dev = u_k - u_ref[:, k]
            cost += (cfg.ctrl_effort_weight * ca.dot(dev, dev)
                     + cfg.smoothness_weight * ca.dot(du, du)
                     + cfg.slack_weight * sig_k + cfg.slack_weight_l2 * sig_k ** 2)
            if structured:
                x_k = z[k + 1][:2 * d]
            else:
                x_k, up_k = x_next, u_k
            extra = cfg.w_terminal if k == n - 1 else 0.0
            err_p = x_k[:d] - ref_pos[:, k]
            err_v = x_k[d:] - ref_vel[:, k]
            cost += ((cfg.w_track + extra) * ca.dot(err_p, err_p)
                     + (cfg.w_velocity + extra) * ca.dot(err_v, err_v))
        if structured:
            variables.append(z[n])
        return ca.vertcat(*variables), param, cost, ca.vertcat(*cons)

    def _condensed_qp(self, x_all: ca.SX, param: ca.SX, cost: ca.SX) -> CondensedQp:
        """The condensed OCP as NumPy data, read off the CasADi transcription above.

        The cost is quadratic in the decision vector and its gradient affine in the
        parameters, so one evaluation at zero gives the Hessian, the gradient's parameter
        Jacobian and its constant part exactly; the keep-out rows are evaluated from the same
        prediction matrices as ``predict``.
        """
        lay = self.layout
        n, d, nx = lay.horizon, lay.dim, lay.nx
        grad = ca.gradient(cost, x_all)
        parts = ca.Function('nmpc_cost_parts', [x_all, param],
                            [ca.jacobian(grad, x_all), ca.jacobian(grad, param), grad])
        hess, grad_p, grad_0 = (np.array(ca.densify(m)) for m in parts(
            np.zeros(lay.n_var), np.zeros(lay.n_param)))
        phi = self._phi.reshape(n + 1, nx, nx)[1:, :d, :]  # p_{k+1} from x0, (N, d, nx)
        gamma = self._gamma.reshape(n + 1, nx, n * d)[1:, :d, :]  # ... from U, (N, d, N d)
        pos_w = np.zeros((n, d, lay.n_var))
        u_cols = (np.arange(n)[:, None] * lay.x_stride + lay.u_col + np.arange(d)).ravel()
        pos_w[:, :, u_cols] = gamma
        return CondensedQp(hessian=hess, grad_param=grad_p[:, :lay.p_ref].copy(),
                           grad_const=grad_0.ravel(), pos_state=phi.copy(), pos_control=pos_w,
                           slack_cols=np.arange(n) * lay.x_stride + lay.u_col + d)

    # --- CasADi solvers -------------------------------------------------------------------

    def _solver_function(self, x_all: ca.SX, param: ca.SX, cost: ca.SX,
                         g_all: ca.SX) -> ca.Function:
        """The solver of the chosen variant: RTI step, sqpmethod, IPOPT or FATROP (expanded)."""
        cfg = self.config
        opts = {'print_time': False, 'expand': True, 'error_on_fail': False}
        if cfg.solver in SQP_SOLVERS:
            hess_fn = ca.Function('hess_f', [x_all, param], [ca.hessian(cost, x_all)[0]])
            hess = ca.sparsify(hess_fn(np.zeros(x_all.shape[0]), np.zeros(param.shape[0])))
            if self.rti:
                return self._rti_function(x_all, param, g_all, cost, hess)
            opts.update(self._sqp_options(x_all, param, g_all, hess))
            plugin = 'sqpmethod'
        elif cfg.solver == 'ipopt':
            opts.update({'ipopt.print_level': 0, 'ipopt.sb': 'yes',
                         'ipopt.max_iter': cfg.max_iter, 'ipopt.tol': cfg.tol})
            plugin = 'ipopt'
        else:
            opts.update({'structure_detection': 'auto',
                         'equality': ([True] * self.layout.nz
                                      + [False] * self.layout.n_obs) * cfg.horizon,
                         'fatrop.print_level': 0, 'fatrop.max_iter': cfg.max_iter,
                         'fatrop.tol': cfg.tol})
            plugin = 'fatrop'
        opts.update(cfg.solver_options)
        return ca.nlpsol(f'nmpc_{cfg.solver}', plugin, self.nlp, opts)

    def _qp_options(self) -> tuple[str, dict]:
        """QP solver plugin and options of the SQP variants."""
        cfg, lay = self.config, self.layout
        n = cfg.horizon
        if cfg.solver == 'sqp_hpipm':
            return 'hpipm', {
                'N': n, 'nx': [lay.nz] * (n + 1), 'nu': [lay.nw] * n + [0],
                'ng': [lay.n_obs] * n + [0],
                'hpipm': {'mode': cfg.hpipm_mode, 'iter_max': 100},
                'error_on_fail': False, 'print_problem': False}
        if cfg.solver == 'sqp_daqp':  # converged SQP only (RTI: nmpc_controller.daqp_rti)
            return 'daqp', {'error_on_fail': False}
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
        lay = self.layout
        lin = ca.Function('nmpc_lin', [x_all, param],
                          [ca.gradient(cost, x_all), ca.jacobian(g_all, x_all), g_all])
        qpsol, qpsol_options = self._qp_options()
        qpsol_options.update(self.config.solver_options)
        jac_sp = lin.sparsity_out(1)
        qp = ca.conic('nmpc_qp', qpsol, {'h': hess.sparsity(), 'a': jac_sp}, qpsol_options)
        sym = {name: ca.MX.sym(name, size) for name, size in (
            ('x0', lay.n_var), ('p', param.shape[0]), ('lbx', lay.n_var),
            ('ubx', lay.n_var), ('lbg', lay.n_con), ('ubg', lay.n_con),
            ('lam_x0', lay.n_var), ('lam_g0', lay.n_con))}
        grad, jac, g_val = lin(sym['x0'], sym['p'])
        step = qp(h=hess, g=grad, a=jac, lbx=sym['lbx'] - sym['x0'],
                  ubx=sym['ubx'] - sym['x0'], lba=sym['lbg'] - g_val,
                  uba=sym['ubg'] - g_val, lam_x0=sym['lam_x0'], lam_a0=sym['lam_g0'])
        return ca.Function('nmpc_rti', [sym[name] for name in FUNCTION_INPUTS],
                           [sym['x0'] + step['x'], step['lam_x'], step['lam_a']],
                           list(FUNCTION_INPUTS), ['x', 'lam_x', 'lam_g'])


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Silence the C-level standard output (file descriptor 1) for the block.

    qpOASES prints its licence banner when a solver is created and again when its memory is
    set up (the first call).
    """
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


def _check_real(name: str, value: object, positive: bool) -> None:
    if not is_finite_real(value):
        raise ValueError(f'{name} must be a finite number, got {value!r}')
    if positive and value <= 0.0:
        raise ValueError(f'{name} must be > 0, got {value!r}')
    if not positive and value < 0.0:
        raise ValueError(f'{name} must be >= 0, got {value!r}')
