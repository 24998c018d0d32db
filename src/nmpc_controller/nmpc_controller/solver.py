"""The NMPC at run time: one solve of the problem of ``nmpc_controller.ocp`` per period.

``NmpcSolver`` builds an ``NmpcProblem`` once, then every control period:

1. checks its inputs (shapes, finiteness, the obstacle arrays),
2. warm starts from the last good solution shifted by one period (structured: with states
   consistent with the dynamics and ``z_0 = [x0, u_prev]`` fixed by the bounds),
3. picks the K obstacles nearest to the horizon (padding unused slots with far-away dummies),
4. writes the parameters and calls the CasADi function,
5. reads the status and checks that the solution is finite,
6. takes the plan (clipped to the box), or falls back to the shifted previous plan while one
   is left, else to braking within the box, so that the command is always finite.

The CasADi solvers are called through a ``FunctionBuffer`` bound once to persistent numpy
arrays: converting numpy arrays to CasADi matrices costs tens of microseconds per argument,
more than the rest of the Python side of a step. ``sqp_daqp`` with RTI (the default) has no
CasADi call at run time: steps 2-5 are the NumPy linearisation and DAQP solve of
``nmpc_controller.daqp_rti`` on the same problem, warm started from the same shifted plan.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import time

import numpy as np

from debris_core.checks import all_finite, check_obstacles
from nmpc_controller import _rti_kernel
from nmpc_controller.daqp_rti import DaqpRti
from nmpc_controller.ocp import NmpcConfig, NmpcProblem, quiet_stdout

DUMMY_OFFSET_M = 1.0e3  # m, padded obstacle slots sit this far from the chaser, radius 0
RTI_STATUS = 'RTI step: QP solved'
FALLBACK_NONE = ''
FALLBACK_SHIFTED = 'shifted_plan'
FALLBACK_BRAKE = 'brake'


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
    """The NMPC of the mission graph: builds its ``NmpcProblem`` once, solves it every period."""

    def __init__(self, config: NmpcConfig, dim: int) -> None:
        problem = NmpcProblem(config, dim)
        self.problem = problem
        self.config = problem.config
        self.dim = problem.dim
        self.model = problem.model  # the prediction model (continuous), also for dead reckoning
        self.a_d, self.b_d = problem.a_d, problem.b_d
        self._layout = lay = problem.layout
        self._zero_u_ref = np.zeros((config.horizon, self.dim))
        # obstacle slots of the OCP: centres (K, dim), inflated radii (K,)
        self._slot_c = np.zeros((lay.n_obs, self.dim))
        self._slot_r = np.zeros(lay.n_obs)
        self._daqp: DaqpRti | None = None
        self._io: dict[str, np.ndarray] = {}
        if problem.condensed is not None:
            self._daqp = DaqpRti(problem.condensed, lay.n_obs, self.config.a_max,
                                 self.config.rti_kernel)
            self._io['x'] = np.zeros(lay.n_var)  # the last good solution
            self._io['x0'] = np.zeros(lay.n_var)  # the guess: the last one shifted
        else:
            self._bind(problem.function)
            for name, value in problem.bounds().items():
                self._io[name][:] = value
        stages = lay.stage_view(self._io['x'])  # views of the solution: commands, slacks
        self._sol_u = stages[:, lay.u_col:lay.u_col + lay.dim]
        self._sol_slack = stages[:, lay.u_col + lay.dim]
        # the compiled arithmetic (sqp_daqp, RTI, rti_kernel compiled), else None: NumPy
        self._kernel = _rti_kernel if self._daqp is not None and self._daqp.compiled else None
        self.reset()

    def _bind(self, function) -> None:
        """Bind persistent numpy arrays once to the CasADi function's inputs and outputs."""
        with quiet_stdout():
            self._buf, self._eval = function.buffer()
        self._first_call = True
        for i, name in enumerate(function.name_in()):
            self._io[name] = np.zeros(function.nnz_in(i))
            self._buf.set_arg(i, memoryview(self._io[name]))
        for i, name in enumerate(function.name_out()):
            self._io[name] = np.zeros(function.nnz_out(i))
            self._buf.set_res(i, memoryview(self._io[name]))

    # --- public API -----------------------------------------------------------------------

    def reset(self) -> None:
        """Drop the warm start and the stored plan."""
        self._warm = False  # io['x'] (and io['lam_x'], io['lam_g']) hold the last good solution
        self._plan_prev: np.ndarray | None = None  # (N, dim) commands of the last good plan
        self._plan_age = 0  # control periods since the last good plan
        if self._daqp is not None:
            self._daqp.reset()

    def solve(self, x0: np.ndarray, u_prev: np.ndarray, ref_pos: np.ndarray,
              ref_vel: np.ndarray, obstacle_centers: np.ndarray,
              obstacle_radii: np.ndarray, u_ref: np.ndarray | None = None) -> NmpcResult:
        """Solve the OCP from state ``x0`` and return the command to apply now.

        ``x0`` (2 dim,) is [p, v]; ``u_prev`` (dim,) the command applied last; ``ref_pos``
        and ``ref_vel`` (N, dim) the reference at steps 1..N; ``obstacle_centers`` (M, dim)
        and ``obstacle_radii`` (M,) any number M >= 0 of spheres (the K nearest to the
        horizon enter the OCP); ``u_ref`` (N, dim) the feed-forward commands of a
        time-parametrised reference (None: zero, the paper's eq. 8). The returned ``u`` is
        always finite and inside the box.
        """
        t_start = time.perf_counter()
        x0, u_prev, ref_pos, ref_vel, centers, radii = self._check_inputs(
            x0, u_prev, ref_pos, ref_vel, obstacle_centers, obstacle_radii)
        u_ref = (self._zero_u_ref if u_ref is None
                 else _checked('u_ref', u_ref, (self.config.horizon, self.dim)))
        if self._daqp is not None:
            ok, status, iterations, chosen = self._step_daqp(
                x0, u_prev, ref_pos, ref_vel, u_ref, centers, radii)
        else:
            chosen = self._choose(self._warm_start(x0, u_prev), ref_pos, centers, radii)
            self._set_parameters(x0, u_prev, ref_pos, ref_vel, u_ref, centers, radii, chosen)
            self._call()
            ok, status, iterations = self._read_status()
        self._warm = ok
        if ok:
            u_plan, x_plan, max_slack = self._take_plan(x0)
            fallback = FALLBACK_NONE
        else:
            u_plan, fallback = self._fallback(x0)
            x_plan = self.problem.predict(x0, u_plan)
            max_slack = _violation(x_plan[1:, :self.dim], self._slot_c, self._slot_r)
        return NmpcResult(
            u=u_plan[0].copy(), u_plan=u_plan, x_plan=x_plan, success=ok, status=status,
            fallback=fallback, solve_time_s=time.perf_counter() - t_start,
            iterations=iterations, max_slack_m=max_slack, obstacle_indices=chosen)

    def brake_command(self, velocity: np.ndarray) -> np.ndarray:
        """The braking law of the fallbacks: ``clip(-v / dt)`` in the box, m/s^2."""
        return np.clip(-np.asarray(velocity, dtype=float) / self.config.dt, -self.config.a_max,
                       self.config.a_max)

    # --- the steps of solve ---------------------------------------------------------------

    def _check_inputs(self, x0: np.ndarray, u_prev: np.ndarray, ref_pos: np.ndarray,
                      ref_vel: np.ndarray, centers: np.ndarray,
                      radii: np.ndarray) -> tuple[np.ndarray, ...]:
        """The inputs of ``solve`` as float arrays; ``ValueError`` naming the bad one."""
        n, d = self.config.horizon, self.dim
        x0 = _checked('x0', x0, (2 * d,))
        u_prev = _checked('u_prev', u_prev, (d,))
        ref_pos = _checked('ref_pos', ref_pos, (n, d))
        ref_vel = _checked('ref_vel', ref_vel, (n, d))
        centers, radii = check_obstacles(centers, radii, d, allow_zero_radius=True)
        # C order: the compiled kernel reads them (no copy when they are already)
        return (x0, u_prev, ref_pos, ref_vel, np.ascontiguousarray(centers),
                np.ascontiguousarray(radii))

    def _warm_start(self, x0: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Initial guess and multipliers: the last good solution shifted by one period.

        Cold (no good solution yet): zeros. Structured: the states are replaced by those the
        guessed commands give from ``x0`` and ``z_0`` is fixed to ``[x0, u_prev]`` by its
        bounds. Returns the guessed positions at steps 1..N, (N, dim).
        """
        lay, io = self._layout, self._io
        n, d, nx, nz = lay.horizon, lay.dim, lay.nx, lay.nz
        guess, lam_x0, lam_g0 = io['x0'], io['lam_x0'], io['lam_g0']
        if self._warm:  # the last good solution is still in io['x']
            _shift_into(guess, io['x'], n, lay.x_stride, lay.x_tail)
            _shift_into(lam_x0, io['lam_x'], n, lay.x_stride, lay.x_tail)
            _shift_into(lam_g0, io['lam_g'], n, lay.g_stride, 0)
        else:
            guess[:] = 0.0
            lam_x0[:] = 0.0
            lam_g0[:] = 0.0
        guess_u = lay.controls_view(guess)
        guess_x = self.problem.predict(x0, guess_u)
        if lay.structured:  # dynamically consistent states; z_0 = [x0, u_prev] via bounds
            z0 = np.concatenate([x0, u_prev])
            io['lbx'][:nz] = io['ubx'][:nz] = z0
            stages = lay.stage_view(guess)
            stages[:, :nx] = guess_x[:-1]
            stages[0, nx:nz] = u_prev
            stages[1:, nx:nz] = guess_u[:-1]
            guess[n * lay.x_stride:n * lay.x_stride + nx] = guess_x[-1]
            guess[n * lay.x_stride + nx:] = guess_u[-1]
        return guess_x[1:, :d]

    def _step_daqp(self, x0: np.ndarray, u_prev: np.ndarray, ref_pos: np.ndarray,
                   ref_vel: np.ndarray, u_ref: np.ndarray, centers: np.ndarray,
                   radii: np.ndarray) -> tuple[bool, str, int, np.ndarray]:
        """Warm start, obstacle choice and the DAQP RTI step; ``(ok, status, iterations,
        chosen)``, the solution in ``io['x']`` when ok."""
        nw = self._layout.nw
        sol, guess = self._io['x'], self._io['x0']
        if self._warm:  # the last good solution shifted by one stage, the last one repeated
            guess[:-nw] = sol[nw:]
            guess[-nw:] = sol[-nw:]
        else:
            guess[:] = 0.0
        pos_guess = self._daqp.guess_positions(x0, guess)
        chosen = self._choose(pos_guess, ref_pos, centers, radii)
        self._fill_slots(x0, centers, radii, chosen)
        cost_param = np.concatenate([x0, u_prev, ref_pos.ravel(), ref_vel.ravel(),
                                     u_ref.ravel()])
        ok = self._daqp.solve(cost_param, pos_guess, self._slot_c, self._slot_r, out=sol)
        return ok, self._daqp.status, 1, chosen  # one SQP iteration (RTI)

    def _choose(self, guess_pos: np.ndarray, ref_pos: np.ndarray, centers: np.ndarray,
                radii: np.ndarray) -> np.ndarray:
        """Indices of the spheres that get the OCP's slots: all of them while they fit, else
        the K nearest to the guessed horizon and the reference."""
        if centers.shape[0] <= self.config.max_obstacles:
            return np.arange(centers.shape[0])
        return nearest_obstacles(np.concatenate([guess_pos, ref_pos]), centers, radii,
                                 self.config.max_obstacles)

    def _set_parameters(self, x0: np.ndarray, u_prev: np.ndarray, ref_pos: np.ndarray,
                        ref_vel: np.ndarray, u_ref: np.ndarray, centers: np.ndarray,
                        radii: np.ndarray, chosen: np.ndarray) -> None:
        """Write the parameter vector of the CasADi function, its obstacle slots included."""
        lay = self._layout
        param = self._io['p']
        param[:lay.p_ref] = np.concatenate([x0, u_prev, ref_pos.ravel(), ref_vel.ravel(),
                                            u_ref.ravel()])
        self._fill_slots(x0, centers, radii, chosen)
        obs_c, obs_r = lay.obstacle_views(param)
        obs_c[:] = self._slot_c
        obs_r[:] = self._slot_r

    def _fill_slots(self, x0: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    chosen: np.ndarray) -> None:
        """The OCP's obstacle slots: the ``chosen`` spheres (at most K) with inflated radii,
        the unused slots dummies of radius 0 far away from the chaser."""
        obs_c, obs_r, k = self._slot_c, self._slot_r, chosen.shape[0]
        if self._kernel is not None:
            self._kernel.fill_slots(obs_r.shape[0], self.dim, centers.shape[0], centers, radii,
                                    chosen, self.config.keepout_margin, DUMMY_OFFSET_M, x0,
                                    obs_c, obs_r)
            return
        np.take(centers, chosen, axis=0, out=obs_c[:k])
        np.take(radii, chosen, out=obs_r[:k])
        obs_r[:k] += self.config.keepout_margin
        if k < obs_r.shape[0]:  # far-away dummies of radius 0 fill the unused slots
            obs_c[k:] = x0[:self.dim]
            obs_c[k:, 0] += DUMMY_OFFSET_M
            obs_r[k:] = 0.0

    def _call(self) -> None:
        """Run the CasADi function on the bound arrays (zero-copy)."""
        if self._first_call:  # qpOASES prints its banner again when its memory is set up
            with quiet_stdout():
                self._eval()
            self._first_call = False
        else:
            self._eval()

    def _read_status(self) -> tuple[bool, str, int]:
        """``(ok, status, iterations)`` of the last call; not ok on a non-finite solution."""
        io = self._io
        code = self._buf.ret()
        if self.problem.rti and code == 0:  # one SQP step: the QP's success is the step's
            ok, status, iterations = True, RTI_STATUS, 1
        else:
            stats = self._buf.stats()
            status = str(stats.get('return_status', 'unknown'))
            iterations = 1 if self.problem.rti else int(stats.get('iter_count', 0) or 0)
            ok = code == 0 and bool(stats.get('success', False))
        if ok and not (all_finite(io['x']) and all_finite(io['lam_x'])
                       and all_finite(io['lam_g'])):
            ok, status = False, f'{status} (non-finite solution)'
        return ok, status, iterations

    def _take_plan(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The solved commands clipped to the box (kept for the fallback), the states they
        give and the max slack: ``(u_plan, x_plan, slack)`` (compiled: in one C call)."""
        lay, a_max = self._layout, self.config.a_max
        if self._kernel is not None:
            u_plan = np.empty((lay.horizon, lay.dim))
            x_plan = np.empty((lay.horizon + 1, lay.nx))
            phi, gamma = self.problem.prediction_matrices
            max_slack = self._kernel.plan(lay.horizon, lay.dim, lay.x_stride, lay.u_col, a_max,
                                          lay.nx, self._io['x'], phi, gamma, x0, u_plan,
                                          x_plan)
        else:
            u_plan = np.minimum(np.maximum(self._sol_u, -a_max), a_max)
            x_plan = self.problem.predict(x0, u_plan)
            max_slack = max(float(self._sol_slack.max()), 0.0)
        self._plan_prev = u_plan
        self._plan_age = 0
        return u_plan, x_plan, max_slack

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


def nearest_obstacles(points: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                      k: int) -> np.ndarray:
    """Ascending indices of the (at most ``k``) spheres whose surface is closest to ``points``.

    ``points`` (P, dim) are the positions the OCP looks at (the guessed horizon and the
    reference); ``centers`` (M, dim), ``radii`` (M,) in m.
    """
    if centers.shape[0] <= k:
        return np.arange(centers.shape[0])
    dist2 = ((centers * centers).sum(axis=1)[:, None] + (points * points).sum(axis=1)[None, :]
             - 2.0 * centers @ points.T)  # m^2, (M, P)
    clearance = np.sqrt(np.maximum(dist2.min(axis=1), 0.0)) - radii
    # ascending indices: the slot order changes only when the selected set changes, so
    # the warm start (and the QP solver's active set) stays meaningful
    return np.sort(np.argpartition(clearance, k - 1)[:k])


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
    arr = np.asarray(value, dtype=float, order='C')  # C order: the compiled kernel reads it
    if arr.shape != shape:
        raise ValueError(f'{name} must have shape {shape}, got {arr.shape}')
    if not all_finite(arr):
        raise ValueError(f'{name} must be finite (no NaN or inf)')
    return arr
