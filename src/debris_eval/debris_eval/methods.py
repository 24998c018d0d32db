"""The methods of the paper's Table I, flown in the headless mission loop: :func:`method_metrics`.

Every method flies the same world, the same target order (``params.queue.ordering``, the paper's
polygon by default), the same simulator, capture logic and metrics code
(:mod:`debris_eval.headless`):

``apf`` -- the paper's potential planner alone (:mod:`debris_eval.paper_apf`), measured as
    the paper measures it and flown by a saturated PD tracker (:func:`fly_paper_apf`).

``astar`` -- A* on a grid (:class:`~debris_eval.grid_astar.GridAstar`) flown by the NMPC in
    the paper's configuration (path following, eq. 8 weights, raw odometry: the
    ``baseline`` parameters, by default :func:`paper_configuration`) (:func:`fly_astar`).

``apf_mpc_paper`` -- the integrated APF-MPC in the paper's configuration: ``plan_leg`` + the
    path-following NMPC (the ``baseline`` parameters).

``astar_fuel`` -- A* legs flown by the project's NMPC (the fuel-optimal reference): the same
    controller as ``apf_mpc`` on the grid's homotopy classes.

``apf_mpc`` -- the mission graph itself: ``plan_leg`` + the project's NMPC
    (:func:`fly_apf_mpc`).

Each flight also gets the rest-to-rest delta-v of its own legs
(:func:`debris_eval.bounds.flown_path_bound`; not the mission's floor: :mod:`debris_eval.optimum`).
"""
from __future__ import annotations

import dataclasses

from debris_core.world import World
from debris_eval.bounds import flown_path_bound
from debris_eval.grid_astar import GridAstar, GridConfig
from debris_eval.headless import (Flight, flight_metrics, fly_mission, mission_controller,
                                  mission_order, MissionParams)
from debris_eval.paper_apf import (fly_paper_apf, paper_apf_measure, paper_apf_plan,
                                   PaperMeasure, PaperPlan)
from nmpc_controller.controller import REFERENCE_PATH
from nmpc_controller.solver import NmpcSolver

METHODS = ('apf', 'astar', 'apf_mpc_paper', 'astar_fuel', 'apf_mpc')
BASELINE_METHODS = ('astar', 'apf_mpc_paper')  # flown with the baseline (paper) parameters


def paper_configuration(params: MissionParams) -> MissionParams:
    """``params`` with the paper's tracking: path following on the raw odometry.

    The NMPC weights stay those of ``params`` (give a parameter file with the eq. 8 weights,
    ``config/paper.yaml``, as the ``baseline`` to fly the paper's cost as well).
    """
    controller = dataclasses.replace(params.controller, reference=REFERENCE_PATH,
                                     estimator='none')
    return dataclasses.replace(params, controller=controller)


def fly_apf_mpc(world: World, params: MissionParams, order: list[int] | None = None,
                solver: NmpcSolver | None = None) -> Flight:
    """The mission graph (plan_leg + NMPC) headless.

    ``solver``: an NmpcSolver of ``params.nmpc`` to reuse (it is ``reset()`` first); None
    builds a fresh one, as a graph run starts a fresh node (bit-identical to the graph). A
    reused solver keeps qpOASES' hot-start memory across ``reset()``: results then differ
    from a fresh solver's by round-off (1e-15 m measured).
    """
    order = mission_order(world, params) if order is None else order
    return fly_mission(world, params, order=order,
                       tracker=mission_controller(params, world.dim, _reset(solver)))


def fly_astar(world: World, params: MissionParams, order: list[int] | None = None,
              grid: GridConfig | GridAstar | None = None,
              solver: NmpcSolver | None = None) -> Flight:
    """Grid A* legs (planned from the measured position) tracked by the mission's NMPC.

    ``grid``: the grid's configuration, or a :class:`GridAstar` already built over this world
    (reused). ``solver`` as in :func:`fly_apf_mpc`.
    """
    order = mission_order(world, params) if order is None else order
    planner = grid if isinstance(grid, GridAstar) else GridAstar(world, grid)
    return fly_mission(world, params, order=order, planner=planner,
                       tracker=mission_controller(params, world.dim, _reset(solver)))


def _reset(solver: NmpcSolver | None) -> NmpcSolver | None:
    if solver is not None:
        solver.reset()
    return solver


def method_metrics(method: str, world: World, params: MissionParams,
                   order: list[int] | None = None, grid: GridConfig | GridAstar | None = None,
                   paper_plan: PaperPlan | None = None,
                   solver: NmpcSolver | None = None,
                   paper_measure: PaperMeasure | None = None,
                   baseline: MissionParams | None = None) -> tuple[dict, Flight]:
    """Fly ``method`` (one of :data:`METHODS`) and return (metrics dict, flight).

    The metrics are ``flight_metrics`` (the keys of ``metrics.json``) plus
    ``flown_path_bound`` (:func:`flown_path_bound`), the compute times of ``headless``
    at the top level (``compute_time_per_leg_s``, ``compute_time_mission_s``) and, for
    ``apf``, ``paper_measure`` (:func:`paper_apf_measure`'s metrics, the same keys);
    ``paper_plan`` reuses a :func:`paper_apf_plan`, ``paper_measure`` a
    :func:`paper_apf_measure`, ``solver`` an NmpcSolver (see :func:`fly_apf_mpc`; it must
    have been built from the parameters the method flies with). ``baseline``: the parameters
    of the paper-configuration methods (default :func:`paper_configuration` of ``params``).
    """
    if method not in METHODS:
        raise ValueError(f'unknown method {method!r}; known: {list(METHODS)}')
    order = mission_order(world, params) if order is None else order
    if method in BASELINE_METHODS:
        params = baseline if baseline is not None else paper_configuration(params)
    if method in ('apf_mpc', 'apf_mpc_paper'):
        flight = fly_apf_mpc(world, params, order, solver)
    elif method in ('astar', 'astar_fuel'):
        flight = fly_astar(world, params, order, grid, solver)
    else:
        plan = paper_plan if paper_plan is not None else paper_apf_plan(world, params, order)
        flight = fly_paper_apf(world, params, order, plan)
    metrics = _with_compute_times(flight_metrics(flight, params.planner.capture_radius_m))
    metrics['flown_path_bound'] = flown_path_bound(flight, params.sim.a_max)
    if method == 'apf':
        measure = (paper_measure if paper_measure is not None
                   else paper_apf_measure(world, params, order, plan=plan))
        metrics['paper_measure'] = _with_compute_times(dict(measure.metrics))
    return metrics, flight


def _with_compute_times(metrics: dict) -> dict:
    """``metrics`` with the compute times of its ``headless`` entry at the top level."""
    for key in ('compute_time_per_leg_s', 'compute_time_mission_s'):
        metrics[key] = metrics['headless'][key]
    return metrics


__all__ = ['METHODS', 'BASELINE_METHODS', 'fly_apf_mpc', 'fly_astar', 'method_metrics',
           'paper_configuration']
