"""The LEO scenario on the flight-grade Basilisk plant against the Clohessy-Wiltshire plant.

Run as ``python bench/orbit_bench.py`` (``make bench-orbit``); a measurement, not a test. The
graph's APF-MPC flies ``config/leo_world.yaml`` headless (the cores of the nodes, no DDS) in
the shortest-tour order, with the NMPC predicting with Clohessy-Wiltshire (n of the circular
450 km orbit) or with the double integrator, on two plants:

* ``basilisk``: ``config/leo_basilisk.yaml``, target and chaser as Basilisk spacecraft (J2,
  drag in a co-rotating exponential atmosphere, the chaser's ballistic coefficient half the
  target's);
* ``cw``: ``config/leo_mission.yaml``, the CW model itself (the NMPC's CW model exact).

Per flight: success, delta-v, mission time, the tracking error (distance of the flown
position from the fuel-optimal reference in force at each control step; re-solves when it
exceeds ``trajectory.replan_error_m``), minimum clearance, and the wall time per simulated
orbit (the whole flight: planning, control and plant); and the plant alone, one orbit of
free flight at the control period. Writes ``bench/results/orbit.json`` and prints the table.
"""
from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
from pathlib import Path  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from chaser_sim.orbit import check_orbit, orbital_period_s  # noqa: E402
from chaser_sim.params import BASILISK_MODEL  # noqa: E402
from chaser_sim.plant import make_plant  # noqa: E402
from debris_core.world import load_world  # noqa: E402
from debris_eval.headless import (flight_metrics, fly_mission, load_mission_params,  # noqa: E402
                                  mission_controller, mission_order, MissionParams)
from nmpc_controller.controller import ControlStep, LegController  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RESULT_PATH = REPO / 'bench' / 'results' / 'orbit.json'
LEO_WORLD = REPO / 'config' / 'leo_world.yaml'
BASILISK_PARAMS = REPO / 'config' / 'leo_basilisk.yaml'
CW_PARAMS = REPO / 'config' / 'leo_mission.yaml'
FLIGHTS = (  # (key, plant parameter file, NMPC prediction model, label)
    ('basilisk_cw', BASILISK_PARAMS, 'clohessy_wiltshire', 'Basilisk plant, CW NMPC'),
    ('basilisk_di', BASILISK_PARAMS, 'double_integrator', 'Basilisk plant, DI NMPC'),
    ('cw_cw', CW_PARAMS, 'clohessy_wiltshire', 'CW plant, CW NMPC'),
    ('cw_di', CW_PARAMS, 'double_integrator', 'CW plant, DI NMPC'),
)


class TrackingProbe:
    """The mission's controller, recording its tracking error at every control step."""

    def __init__(self, controller: LegController, dim: int) -> None:
        self.controller = controller
        self.dim = dim
        self.errors_m: list[float] = []

    def set_obstacles(self, centers: np.ndarray, radii: np.ndarray) -> None:
        """As the controller."""
        self.controller.set_obstacles(centers, radii)

    def adopt_path(self, stamp_ns: int, points: np.ndarray) -> float:
        """As the controller."""
        return self.controller.adopt_path(stamp_ns, points)

    def step(self, stamp_ns: int, x: np.ndarray) -> ControlStep:
        """The controller's step; then the distance of ``x`` from the reference in force."""
        result = self.controller.step(stamp_ns, x)
        if self.controller.trajectory is not None:
            self.errors_m.append(self.controller.trajectory.error_m(stamp_ns, x[:self.dim]))
        return result


def with_nmpc_model(params: MissionParams, model: str) -> MissionParams:
    """``params`` with the NMPC predicting with ``model`` (the DI takes no mean motion)."""
    if model == params.controller.nmpc.model:
        return params
    nmpc = dataclasses.replace(params.controller.nmpc, model=model, mean_motion=0.0)
    return dataclasses.replace(params, controller=dataclasses.replace(params.controller,
                                                                      nmpc=nmpc))


def orbit_period_s(params: MissionParams) -> float:
    """s, the period of the plant's reference orbit."""
    if params.sim.model == BASILISK_MODEL:
        return orbital_period_s(check_orbit(params.sim.orbit))
    return 2.0 * math.pi / params.sim.mean_motion_radps


def plant_alone(params: MissionParams, dim: int) -> dict:
    """Wall time of one orbit of free flight of the plant at the control period."""
    plant = make_plant(params.sim, dim, np.zeros(2 * dim))
    steps = int(round(orbit_period_s(params) / params.sim.dt))
    wall0 = time.perf_counter()
    for _ in range(steps):
        plant.step(np.zeros(dim))
    return {'steps': steps, 'wall_s': time.perf_counter() - wall0}


def fly(world, params: MissionParams, order: list[int]) -> dict:
    """One flight with the tracking probe; its record."""
    probe = TrackingProbe(mission_controller(params, world.dim), world.dim)
    wall0 = time.perf_counter()
    flight = fly_mission(world, params, order=order, tracker=probe)
    wall_s = time.perf_counter() - wall0
    metrics = flight_metrics(flight, params.planner.capture_radius_m)
    orbits = metrics['mission_time_s'] / orbit_period_s(params) if metrics['success'] else \
        flight.t[-1] / orbit_period_s(params)
    errors = np.array(probe.errors_m)
    return {
        'success': metrics['success'], 'state': flight.state, 'reason': flight.reason,
        'targets_visited': metrics['targets_visited'], 'targets_total': metrics['targets_total'],
        'collisions': metrics['collisions'], 'min_clearance_m': metrics['min_clearance_m'],
        'delta_v_mps': metrics['delta_v_mps'], 'mission_time_s': metrics['mission_time_s'],
        'path_length_m': metrics['path_length_m'],
        'tracking_error_m': {'median': float(np.median(errors)),
                             'p95': float(np.percentile(errors, 95)),
                             'max': float(np.max(errors))},
        'trajectory_solves': dict(probe.controller.counters),
        'orbits': orbits, 'wall_s': wall_s, 'compute_s': flight.compute_s,
        'wall_per_orbit_s': wall_s / orbits,
    }


ROWS = (  # (label, getter, format)
    ('success / targets', lambda r: f'{"yes" if r["success"] else "no"}, '
     f'{r["targets_visited"]}/{r["targets_total"]}', '{}'),
    ('collisions / min clearance (m)', lambda r: f'{r["collisions"]} / '
     f'{r["min_clearance_m"]:.2f}', '{}'),
    ('delta-v (m/s)', lambda r: r['delta_v_mps'], '{:.3f}'),
    ('mission time (s)', lambda r: r['mission_time_s'], '{:.0f}'),
    ('tracking error median / p95 / max (m)', lambda r: '{median:.3f} / {p95:.3f} / '
     '{max:.3f}'.format(**r['tracking_error_m']), '{}'),
    ('trajectory re-solves (error > 5 m)', lambda r: r['trajectory_solves']['trajectory_replans'],
     '{}'),
    ('wall time per simulated orbit (s)', lambda r: r['wall_per_orbit_s'], '{:.1f}'),
    ('plant alone, one orbit of free flight (s)', lambda r: r['plant_alone_s'], '{:.2f}'),
)


def format_table(flights: dict) -> str:
    """Markdown table, one column per flight."""
    lines = ['| LEO 3D, APF-MPC | ' + ' | '.join(r['label'] for r in flights.values()) + ' |',
             '|---' * (len(flights) + 1) + '|']
    for label, get, fmt in ROWS:
        lines.append(f'| {label} | ' + ' | '.join(fmt.format(get(r)) for r in flights.values())
                     + ' |')
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--world', default=str(LEO_WORLD))
    parser.add_argument('--out', default=str(RESULT_PATH))
    args = parser.parse_args(argv)
    world = load_world(args.world)
    flights, plants = {}, {}
    order = None
    for key, params_path, nmpc_model, label in FLIGHTS:
        params = with_nmpc_model(load_mission_params(params_path), nmpc_model)
        order = mission_order(world, params) if order is None else order
        record = fly(world, params, order)
        record.update(label=label, params=str(Path(params_path).relative_to(REPO)),
                      plant=params.sim.model, nmpc_model=nmpc_model)
        plants.setdefault(params.sim.model, plant_alone(params, world.dim))
        record['plant_alone_s'] = plants[params.sim.model]['wall_s']
        flights[key] = record
        print(f'{label}: {record["state"]}, {record["delta_v_mps"]:.3f} m/s, '
              f'{record["wall_s"]:.1f} s wall', flush=True)
    load1, load5, _ = os.getloadavg()
    result = {
        'world': str(Path(args.world).resolve().relative_to(REPO)),
        'order': [world.target_names[i] for i in order],
        'flights': flights, 'plant_alone_one_orbit': plants,
        'machine': {'python': sys.version.split()[0], 'platform': platform.platform(),
                    'cpus': os.cpu_count(), 'load_average_1_5_min': [load1, load5]},
        'date': datetime.datetime.now().isoformat(timespec='seconds'),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1, default=float) + '\n')
    print(f'\nLEO scenario on {result["world"]} (order: dock -> {" -> ".join(result["order"])}'
          f' -> dock)\n')
    print(format_table(flights))
    for model, p in plants.items():
        print(f'\nplant {model} alone: one orbit ({p["steps"]} steps) in {p["wall_s"]:.2f} s')
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
