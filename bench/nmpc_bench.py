"""NMPC benchmark: the project's solver against CasADi+IPOPT and do-mpc on one OCP.

Run as ``python bench/nmpc_bench.py`` (``make bench-nmpc``); this is a measurement, not a
test. A fixed, seeded closed-loop scenario (a polyline leg through a field of 8 obstacles
placed near it, 400 control periods of 0.1 s) is flown once per solver. All solvers run in
this one process, interleaved period by period (the order rotates every period), each in its
own closed loop on the identical scenario: the same exact-ZOH double integrator with thruster
saturation as the plant, the same reference generator, the same cost, bounds and soft
keep-out constraints. Solve time is the wall time of the whole controller call a user makes
(``NmpcSolver.solve``; do-mpc's ``make_step``). Writes ``bench/results/nmpc.json`` and prints
a markdown table.
"""
from __future__ import annotations

import os

# Single-threaded linear algebra: the problems are tiny, and OpenMP/OpenBLAS worker threads
# only add wake-up jitter (measured: p99 several times worse with them on this machine).
for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import datetime  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

from debris_core.dynamics import DiscreteModel, make_model, saturate  # noqa: E402
from nmpc_controller.ocp import NmpcConfig  # noqa: E402
from nmpc_controller.reference import PathReference  # noqa: E402
from nmpc_controller.solver import NmpcSolver  # noqa: E402
from machine import cpu_model  # noqa: E402

SEED = 20240613
STEPS = 400  # control periods (>= 300 required), 0.1 s each
N_OBSTACLES = 8
WAYPOINTS = np.array([[0.0, 0.0], [3.0, 1.0], [5.0, -0.5], [7.5, 1.0]])  # m, map frame
V_CRUISE = 0.3  # m/s
A_REF = 0.05  # m/s^2, reference ramp and braking (below the 0.2 m/s^2 thruster bound)
RESULT_PATH = Path(__file__).resolve().parent / 'results' / 'nmpc.json'
PROJECT = 'project (sqp_daqp, RTI, compiled kernel)'
PREVIOUS = 'sqp_daqp, RTI, NumPy kernel (the previous default)'
QPOASES = 'sqp_qpoases, RTI'
IPOPT = 'casadi_ipopt'
DO_MPC = 'do_mpc'


def make_scenario(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Obstacle centres (8, 2) and radii (8,) near the polyline, from a seeded generator."""
    rng = np.random.default_rng(seed)
    path = PathReference(WAYPOINTS, V_CRUISE, A_REF)
    centers, radii = [], []
    for s in np.linspace(0.9, path.length - 0.9, N_OBSTACLES):
        idx = min(int(np.searchsorted(path_arc(path), s, side='right')) - 1,
                  len(path.points) - 2)
        seg = path.points[idx + 1] - path.points[idx]
        tangent = seg / np.linalg.norm(seg)
        normal = np.array([-tangent[1], tangent[0]])
        foot = path.points[idx] + (s - path_arc(path)[idx]) * tangent
        radius = rng.uniform(0.2, 0.4)
        # centre 0.3 to 1.0 inflated radii off the path: the leg grazes or cuts each one
        offset = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1.0) * (radius + 0.1)
        centers.append(foot + offset * normal)
        radii.append(radius)
    return np.array(centers), np.array(radii)


def path_arc(path: PathReference) -> np.ndarray:
    """Arc length at each waypoint of ``path`` (m)."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path.points, axis=0),
                                                           axis=1))])


class ProjectController:
    """The project's NmpcSolver behind the common controller interface."""

    def __init__(self, config: NmpcConfig) -> None:
        self.solver = NmpcSolver(config, 2)
        self.fallbacks = 0

    def __call__(self, x, u_prev, ref_pos, ref_vel, centers, radii) -> np.ndarray:
        result = self.solver.solve(x, u_prev, ref_pos, ref_vel, centers, radii)
        self.fallbacks += bool(result.fallback)
        return result.u


class DoMpcController:
    """do-mpc with the project's model, cost, bounds and soft keep-out, K = all obstacles.

    The stage cost of do-mpc is ``l(x_k, u_k)`` for k = 0..N-1 plus ``m(x_N)``; its term on
    the fixed ``x_0`` is a constant, so with the time-varying reference shifted by one
    (``tvp_k = r_k``) it is the project's objective. The keep-out of stage k constrains
    ``p_{k+1} = (A x_k + B u_k)_p`` with the slack ``sigma_k`` as a second input, exactly as
    the project's OCP; the smoothness term is do-mpc's ``rterm`` on the acceleration.
    """

    def __init__(self, config: NmpcConfig, centers: np.ndarray, radii: np.ndarray) -> None:
        warnings.filterwarnings('ignore', category=FutureWarning, module='casadi')
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            import do_mpc
        self.version = do_mpc.__version__
        cfg, dim, n_obs = config, 2, centers.shape[0]
        a_d, b_d = make_model(cfg.model, dim).discretize(cfg.dt)
        model = do_mpc.model.Model('discrete', 'SX')
        pos = model.set_variable('_x', 'pos', (dim, 1))
        vel = model.set_variable('_x', 'vel', (dim, 1))
        acc = model.set_variable('_u', 'acc', (dim, 1))
        sig = model.set_variable('_u', 'sig', (1, 1))
        r_pos = model.set_variable('_tvp', 'r_pos', (dim, 1))
        r_vel = model.set_variable('_tvp', 'r_vel', (dim, 1))
        x_next = ca.mtimes(ca.DM(a_d), ca.vertcat(pos, vel)) + ca.mtimes(ca.DM(b_d), acc)
        model.set_rhs('pos', x_next[:dim])
        model.set_rhs('vel', x_next[dim:])
        model.setup()

        # after setup() the expressions must use the model's own symbols
        pos, vel = model.x['pos'], model.x['vel']
        acc, sig = model.u['acc'], model.u['sig']
        r_pos, r_vel = model.tvp['r_pos'], model.tvp['r_vel']
        x_next = ca.mtimes(ca.DM(a_d), ca.vertcat(pos, vel)) + ca.mtimes(ca.DM(b_d), acc)

        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = cfg.horizon
        mpc.settings.t_step = cfg.dt
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {'ipopt.print_level': 0, 'ipopt.sb': 'yes', 'print_time': 0,
                                    'ipopt.max_iter': cfg.max_iter, 'ipopt.tol': cfg.tol}
        err_p, err_v = pos - r_pos, vel - r_vel
        track = cfg.w_track * ca.sumsqr(err_p) + cfg.w_velocity * ca.sumsqr(err_v)
        lterm = (track + cfg.ctrl_effort_weight * ca.sumsqr(acc)
                 + cfg.slack_weight * sig + cfg.slack_weight_l2 * sig ** 2)
        mterm = ((cfg.w_track + cfg.w_terminal) * ca.sumsqr(err_p)
                 + (cfg.w_velocity + cfg.w_terminal) * ca.sumsqr(err_v))
        mpc.set_objective(lterm=lterm, mterm=mterm)
        mpc.set_rterm(acc=cfg.smoothness_weight)
        mpc.bounds['lower', '_u', 'acc'] = -cfg.a_max
        mpc.bounds['upper', '_u', 'acc'] = cfg.a_max
        mpc.bounds['lower', '_u', 'sig'] = 0.0
        p_next = x_next[:dim]
        for j in range(n_obs):
            gap = p_next - ca.DM(centers[j])
            keepout = radii[j] + cfg.keepout_margin - ca.sqrt(ca.sumsqr(gap) + 1e-9) - sig
            mpc.set_nl_cons(f'keepout_{j}', keepout, ub=0.0)
        self._tvp = mpc.get_tvp_template()
        self._ref = (np.zeros((cfg.horizon, dim)), np.zeros((cfg.horizon, dim)))
        mpc.set_tvp_fun(self._tvp_fun)
        mpc.setup()
        mpc.x0 = np.zeros(2 * dim)
        mpc.u0 = np.zeros(dim + 1)
        mpc.set_initial_guess()
        self.mpc = mpc
        self.dim = dim
        self.fallbacks = 0

    def _tvp_fun(self, _t_now: float):
        ref_pos, ref_vel = self._ref
        for k in range(1, ref_pos.shape[0] + 1):  # tvp_k = r_k; tvp_0 only adds a constant
            self._tvp['_tvp', k, 'r_pos'] = ref_pos[k - 1]
            self._tvp['_tvp', k, 'r_vel'] = ref_vel[k - 1]
        return self._tvp

    def __call__(self, x, u_prev, ref_pos, ref_vel, centers, radii) -> np.ndarray:
        self._ref = (ref_pos, ref_vel)  # u_prev: do-mpc keeps its own last input
        u = np.asarray(self.mpc.make_step(x)).ravel()[:self.dim]
        if not self.mpc.solver_stats.get('success', False) or not np.all(np.isfinite(u)):
            self.fallbacks += 1
        return np.nan_to_num(u)


class Run:
    """One closed loop: plant, reference and statistics of one solver."""

    def __init__(self, name: str, controller, config: NmpcConfig) -> None:
        self.name = name
        self.controller = controller
        self.config = config
        self.plant = DiscreteModel(make_model(config.model, 2), config.dt)
        self.reference = PathReference(WAYPOINTS, V_CRUISE, A_REF)
        self.x = np.zeros(4)
        self.u = np.zeros(2)
        self.times: list[float] = []  # s, wall
        self.cpu_times: list[float] = []  # s, CPU time of this thread (load-independent)
        self.delta_v = 0.0
        self.min_clearance = np.inf

    def step(self, centers: np.ndarray, radii: np.ndarray) -> None:
        cfg = self.config
        ref_pos, ref_vel = self.reference.horizon(self.x[:2], cfg.horizon, cfg.dt,
                                                  velocity=self.x[2:])
        c0, t0 = time.thread_time(), time.perf_counter()
        u = self.controller(self.x, self.u, ref_pos, ref_vel, centers, radii)
        self.times.append(time.perf_counter() - t0)
        self.cpu_times.append(time.thread_time() - c0)
        self.u = saturate(u, cfg.a_max)
        self.delta_v += float(np.linalg.norm(self.u)) * cfg.dt  # m/s, integral of |a| dt
        self.x = self.plant.step(self.x, self.u)
        clearance = np.linalg.norm(centers - self.x[:2], axis=1) - radii
        self.min_clearance = min(self.min_clearance, float(clearance.min()))

    def summary(self) -> dict:
        ms = np.array(self.times) * 1e3
        return {'median_ms': float(np.median(ms)), 'p95_ms': float(np.percentile(ms, 95)),
                'p99_ms': float(np.percentile(ms, 99)), 'max_ms': float(ms.max()),
                'delta_v_mps': self.delta_v,
                'final_error_m': float(np.linalg.norm(self.x[:2] - WAYPOINTS[-1]))}


def machine_info(do_mpc_version: str) -> dict:
    """CPU, cores, interpreter and library versions, date."""
    cpu = cpu_model()
    return {'cpu_model': cpu, 'cores': os.cpu_count(), 'python': platform.python_version(),
            'casadi_version': ca.__version__, 'numpy_version': np.__version__,
            'do_mpc_version': do_mpc_version, 'platform': platform.platform(),
            'load_average_1m': os.getloadavg()[0] if hasattr(os, 'getloadavg') else None,
            'threads': os.environ.get('OMP_NUM_THREADS'),
            'date': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=STEPS, help='control periods per solver')
    parser.add_argument('--output', type=Path, default=RESULT_PATH, help='JSON result file')
    parser.add_argument('--quick', action='store_true',
                        help='only the project solver, IPOPT and do-mpc (no extra variants)')
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error('--steps must be >= 1')

    centers, radii = make_scenario(SEED)
    base = NmpcConfig(max_obstacles=N_OBSTACLES)
    variants = [
        (PROJECT, base),
        (IPOPT, NmpcConfig(max_obstacles=N_OBSTACLES, solver='ipopt', rti=False)),
        (PREVIOUS, NmpcConfig(max_obstacles=N_OBSTACLES, rti_kernel='numpy')),
        (QPOASES, NmpcConfig(max_obstacles=N_OBSTACLES, solver='sqp_qpoases')),
    ]
    if not args.quick:
        variants += [
            ('sqp_qpoases, converged SQP', NmpcConfig(max_obstacles=N_OBSTACLES, rti=False)),
            ('sqp_hpipm (structured), RTI', NmpcConfig(max_obstacles=N_OBSTACLES,
                                                       solver='sqp_hpipm')),
            ('sqp_hpipm (structured), converged SQP',
             NmpcConfig(max_obstacles=N_OBSTACLES, solver='sqp_hpipm', rti=False)),
            ('casadi_fatrop (structured)', NmpcConfig(max_obstacles=N_OBSTACLES,
                                                      solver='fatrop', rti=False)),
        ]
    runs = [Run(name, ProjectController(cfg), cfg) for name, cfg in variants]
    do_mpc_ctrl = DoMpcController(base, centers, radii)
    runs.insert(2, Run(DO_MPC, do_mpc_ctrl, base))

    print(f'NMPC benchmark: N = {base.horizon}, dt = {base.dt} s, {N_OBSTACLES} obstacles, '
          f'{args.steps} periods, {len(runs)} solvers interleaved, each in its own closed loop',
          flush=True)
    gc.collect()
    t_wall = time.perf_counter()
    for k in range(args.steps):
        for i in range(len(runs)):
            runs[(i + k) % len(runs)].step(centers, radii)
    t_wall = time.perf_counter() - t_wall

    solvers = {run.name: run.summary() for run in runs}
    project = solvers[PROJECT]['median_ms']
    result = {'machine': machine_info(do_mpc_ctrl.version), 'solvers': solvers,
              'ratio_ipopt': solvers[IPOPT]['median_ms'] / project,
              'ratio_do_mpc': solvers[DO_MPC]['median_ms'] / project,
              'ratio_previous': solvers[PREVIOUS]['median_ms'] / project,
              'ratio_qpoases': solvers[QPOASES]['median_ms'] / project}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(result, indent=2) + '\n', encoding='utf-8')

    dv_ref = solvers[IPOPT]['delta_v_mps']
    print(f"\nMachine: {result['machine']['cpu_model']}, {result['machine']['cores']} cores, "
          f"Python {result['machine']['python']}, CasADi {ca.__version__}, "
          f"do-mpc {do_mpc_ctrl.version}, {result['machine']['date']}\n")
    print('| solver | median ms | p95 ms | p99 ms | max ms | median CPU ms | delta-v m/s '
          '| dv vs IPOPT | final error m | min clearance m | fallbacks |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for run in runs:
        row = solvers[run.name]
        print(f"| {run.name} | {row['median_ms']:.3f} | {row['p95_ms']:.3f} "
              f"| {row['p99_ms']:.3f} | {row['max_ms']:.3f} "
              f"| {1e3 * np.median(run.cpu_times):.3f} | {row['delta_v_mps']:.4f} "
              f"| {100.0 * (row['delta_v_mps'] - dv_ref) / dv_ref:+.2f} % "
              f"| {row['final_error_m']:.4f} | {run.min_clearance:.3f} "
              f"| {run.controller.fallbacks} |")
    print(f"\nIPOPT median / project median: {result['ratio_ipopt']:.1f}x; "
          f"do-mpc median / project median: {result['ratio_do_mpc']:.1f}x; "
          f"previous default (NumPy kernel) / project: {result['ratio_previous']:.1f}x; "
          f"qpOASES / project: {result['ratio_qpoases']:.1f}x "
          f"(load average {result['machine']['load_average_1m']:.2f}; wall {t_wall:.1f} s; "
          f"written {args.output})")
    cpu = {run.name: float(np.median(run.cpu_times)) for run in runs}
    print(f"CPU-time medians (independent of other load): IPOPT / project "
          f"{cpu[IPOPT] / cpu[PROJECT]:.1f}x, do-mpc / project {cpu[DO_MPC] / cpu[PROJECT]:.1f}x")
    return 0


if __name__ == '__main__':
    sys.exit(main())
