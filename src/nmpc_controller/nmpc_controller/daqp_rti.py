"""One real-time iteration of the condensed NMPC problem, solved by DAQP (hot started).

The QP of one Gauss-Newton SQP step of ``nmpc_controller.ocp`` (condensed layout, decision
vector ``w`` of ``N`` rows ``[u_k, sigma_k]``) is::

    min  0.5 w' H w + (Q p + c)' w
    s.t. -a_max <= u_k,i <= a_max,  sigma_k >= 0    (box)
         A_kj w >= A_kj w0 - g_kj(w0)                 (keep-out, linearised at the guess w0)

with ``A_kj w = n_kj' G_k w + sigma_k`` and ``n_kj`` the unit vector from the sphere's centre to
the guessed position. ``H`` is constant, so it is factorised once (``H = R' R``) and the QP is
posed to DAQP as the least-distance problem in ``y = R w``: ``min 0.5 |y|^2 + f' y`` with
``f = R^-T (Q p + c)``, the box as the constant rows ``R^-1`` and the keep-out rows
``A R^-1 = n' (G R^-1) + (R^-1)_sigma``, where ``G R^-1`` is constant too. With an identity
Hessian DAQP forms nothing per period (posed with ``H`` it re-solves ``A R^-1`` row by row,
measured 4-5x the cost of the whole hot-started solve); its working set is kept from one
period to the next (hot start). The solution is the same QP's: ``w = R^-1 y``; multipliers are
unchanged by the change of variables.

The arithmetic around the solve (the guess's positions, the keep-out rows and their bounds,
the clipped plan and its states) runs in C (``nmpc_controller._rti_kernel``, built with the
package) with ``kernel='compiled'`` (the default) or in NumPy with ``kernel='numpy'`` (the
previous path, kept for ``make bench-nmpc`` and as the reference of the unit tests): the same
arithmetic, equal to rounding. On a problem of this size each NumPy call costs more in
dispatch than in flops (about 20 calls per period, 150-250 us on the project's machine).

DAQP (Arnström, Bemporad, Axehill; MIT licence) is a dual active-set solver for dense QPs
of real-time MPC; ``bench/nmpc_bench.py`` measures this path against qpOASES through CasADi.
"""
from __future__ import annotations

import daqp
import numpy as np

from debris_core.checks import all_finite
from nmpc_controller import _rti_kernel
from nmpc_controller.ocp import CondensedQp, DISTANCE_EPS_M2, RTI_KERNELS

DAQP_INF = 1.0e30  # DAQP's "no bound" (its internal infinity)
DAQP_PRIMAL_TOL = 1.0e-9  # constraint violation DAQP accepts (its default 1e-6: m, m/s^2)
DAQP_OPTIMAL = (1, 2)  # exit flags: optimal, soft optimal
DAQP_STATUS = {flag: f'RTI step: DAQP {text}' for flag, text in (  # exit flag -> status
    (1, 'optimal'), (2, 'soft optimal'), (-1, 'infeasible'), (-2, 'cycling'),
    (-3, 'unbounded'), (-4, 'iteration limit'), (-5, 'non-convex'),
    (-6, 'overdetermined initial active set'))}


class DaqpRti:
    """The DAQP solve of one RTI step of a ``CondensedQp`` with ``n_obs`` keep-out slots."""

    def __init__(self, qp: CondensedQp, n_obs: int, a_max: float, kernel: str) -> None:
        if kernel not in RTI_KERNELS:
            raise ValueError(f'kernel must be one of {RTI_KERNELS}, got {kernel!r}')
        n_steps, dim, n_var = qp.pos_control.shape
        self.n_steps, self.dim, self.n_var, self.n_obs = n_steps, dim, n_var, n_obs
        self.compiled = kernel == 'compiled'
        try:
            r_upper = np.linalg.cholesky(qp.hessian).T  # H = R' R, R upper triangular
        except np.linalg.LinAlgError:
            raise ValueError("solver 'sqp_daqp' needs a positive definite cost Hessian: set "
                             'slack_weight_l2 > 0 (and a tracking or effort weight > 0), or '
                             "use 'sqp_qpoases'") from None
        r_inv = np.linalg.inv(r_upper)
        self._r_inv = r_inv
        self._f_param = np.linalg.solve(r_upper.T, qp.grad_param)  # R^-T Q, (n_var, p_ref)
        self._f_const = np.linalg.solve(r_upper.T, qp.grad_const)  # R^-T c
        self._pos_state = np.ascontiguousarray(qp.pos_state.reshape(n_steps * dim, -1))
        # [G R^-1; (R^-1)_sigma] per stage, (N, dim + 1, n_var): with [n_kj, 1] it gives the
        # keep-out rows n' G R^-1 + (R^-1)_sigma
        self._rows_y = np.concatenate([qp.pos_control @ r_inv, r_inv[qp.slack_cols][:, None]],
                                      axis=1)
        if self.compiled:
            self._pos_control = np.ascontiguousarray(qp.pos_control)  # G, (N, dim, n_var)
            self._pos = np.zeros((n_steps, dim))  # the guess's positions, m
            self._offset_pos = np.zeros((n_steps, dim))  # G w0, m
        else:
            # G padded with a zero row per stage, (N (dim + 1), n_var): G w0 lands in _offset
            self._pos_w = np.concatenate([qp.pos_control, np.zeros((n_steps, 1, n_var))],
                                         axis=1).reshape(n_steps * (dim + 1), n_var)
            self._diff = np.zeros((n_steps, n_obs, dim))  # guess minus centre, m
            self._dist = np.zeros((n_steps, n_obs))  # m
            self._normal = np.ones((n_steps, n_obs, dim + 1))  # [n_kj, 1]
            # [G w0; 0] per stage: the guess's positions due to w (m), padded for [n_kj, 1]
            self._offset = np.zeros((n_steps, dim + 1, 1))
        self._f = np.zeros(n_var)
        n_rows = n_var + n_steps * n_obs
        self._m = np.zeros((n_rows, n_var))  # constraint rows in y: box, then keep-out
        self._m[:n_var] = r_inv
        self._m_keep = self._m[n_var:].reshape(n_steps, n_obs, n_var)
        self._upper = np.full(n_rows, DAQP_INF)
        self._lower = np.full(n_rows, -DAQP_INF)
        stages_u = self._upper[:n_var].reshape(n_steps, dim + 1)
        stages_l = self._lower[:n_var].reshape(n_steps, dim + 1)
        stages_u[:, :dim] = a_max
        stages_l[:, :dim] = -a_max
        stages_l[:, dim] = 0.0  # slack >= 0
        self._lower_keep = self._lower[n_var:].reshape(n_steps, n_obs)
        self._model: daqp.Model | None = None
        self.status = ''  # the last solve's outcome

    def reset(self) -> None:
        """Forget the working set: the next solve starts cold."""
        self._model = None

    def guess_positions(self, x0: np.ndarray, w_guess: np.ndarray) -> np.ndarray:
        """Positions of the guess at steps 1..N, (N, dim), m; keeps their part due to the
        commands for ``solve`` (compiled: the array is reused by the next call)."""
        if self.compiled:
            _rti_kernel.guess_positions(self.n_steps, self.dim, self.n_var, x0, w_guess,
                                        self._pos_state, self._pos_control, self._pos,
                                        self._offset_pos)
            return self._pos
        np.matmul(self._pos_w, w_guess, out=self._offset.reshape(-1))
        pos = (self._pos_state @ x0).reshape(self.n_steps, self.dim)
        pos += self._offset[:, :self.dim, 0]
        return pos

    def solve(self, cost_param: np.ndarray, pos_guess: np.ndarray, centers: np.ndarray,
              radii: np.ndarray, out: np.ndarray) -> bool:
        """Solve the step into ``out`` (n_var,); False when DAQP failed (``status`` says why,
        ``out`` is then left as it was).

        ``cost_param`` is ``[x0, u_prev, vec(ref_pos), vec(ref_vel), vec(u_ref)]``;
        ``pos_guess`` comes from ``guess_positions`` (called just before, same guess);
        ``centers`` (n_obs, dim) and ``radii`` (n_obs,) fill every keep-out slot (inflated
        radii, m).
        """
        if self.compiled:  # the same rows and bounds as below, in C
            _rti_kernel.keepout_rows(self.n_steps, self.dim, self.n_obs, self.n_var, pos_guess,
                                     self._offset_pos, centers, radii, self._rows_y,
                                     DISTANCE_EPS_M2, self._m_keep, self._lower_keep)
        else:
            self._keepout_rows_numpy(pos_guess, centers, radii)
        f = self._f
        np.matmul(self._f_param, cost_param, out=f)
        f += self._f_const
        if self._model is None:
            model = daqp.Model()
            settings = model.settings
            settings['primal_tol'] = DAQP_PRIMAL_TOL
            model.settings = settings
            flag, _ = model.setup(np.eye(self.n_var), f, self._m, self._upper, self._lower)
            if flag < 0:
                self.status = f'DAQP setup failed ({flag})'
                return False
            self._model = model
        else:
            self._model.update(f=f, A=self._m, blower=self._lower)
        y, _, flag, _ = self._model.solve()
        self.status = DAQP_STATUS.get(flag) or f'RTI step: DAQP exit flag {flag}'
        if flag not in DAQP_OPTIMAL or not all_finite(y):
            self._model = None  # a failed solve leaves no working set worth keeping
            return False
        np.matmul(self._r_inv, y, out=out)
        return True

    def _keepout_rows_numpy(self, pos_guess: np.ndarray, centers: np.ndarray,
                            radii: np.ndarray) -> None:
        """The keep-out rows ``[n_kj, 1]' rows_y[k]`` and their lower bounds, in NumPy."""
        diff, dist, normal, dim = self._diff, self._dist, self._normal, self.dim
        np.subtract(pos_guess[:, None, :], centers[None, :, :], out=diff)
        np.einsum('nkd,nkd->nk', diff, diff, out=dist)
        dist += DISTANCE_EPS_M2
        np.sqrt(dist, out=dist)
        np.divide(diff, dist[:, :, None], out=normal[:, :, :dim])
        np.matmul(normal, self._rows_y, out=self._m_keep)
        # A w >= A w0 - g(w0): the slack terms cancel, leaving n' G w0 - dist + r
        lower = self._lower_keep
        np.matmul(normal, self._offset, out=lower[:, :, None])
        lower -= dist
        lower += radii
