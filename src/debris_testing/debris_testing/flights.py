"""The default mission flown headless, and the check that a graph's run flew it bit for bit."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from debris_analysis.recording import load_recording, Recording
from debris_bringup.config_files import config_file
from debris_core.world import load_world
from debris_eval.headless import Flight, flight_metrics, fly_mission, load_mission_params

COMPARED = ('success', 'targets_visited', 'targets_total', 'collisions', 'legs_planned',
            'returned_to_dock')
"""Metrics a graph's run must equal the headless flight's in exactly."""


def assert_default_mission_is_headless(run_dir: Path) -> tuple[dict, dict, Flight, Recording]:
    """Assert that ``run_dir`` (a launcher run of the default mission) flew the headless loop's
    flight bit for bit: the metrics of ``COMPARED``, the mission time, every odometry sample
    and command up to COMPLETE, the delta-v. Returns ``(graph metrics, headless metrics,
    flight, recording)`` for further checks."""
    graph = json.loads((run_dir / 'metrics.json').read_text())
    params = load_mission_params(config_file('mission.yaml'))
    flight = fly_mission(load_world(config_file('default_world.yaml')), params)
    headless = flight_metrics(flight, params.planner.capture_radius_m)
    for key in COMPARED:
        assert headless[key] == graph[key], key
    assert headless['mission_time_s'] == pytest.approx(graph['mission_time_s'], abs=1e-9)
    rec = load_recording(run_dir / 'bag')
    n = len(flight.t)
    assert n > 100
    # odometry and commands pass DDS as float64: equal, not close
    np.testing.assert_array_equal(rec.odom_p[:n, :2], flight.x[:, :2])
    np.testing.assert_array_equal(rec.cmd_a[:n - 1, :2], flight.cmd_u)
    assert headless['delta_v_mps'] == pytest.approx(graph['delta_v_mps'], rel=1e-12)
    return graph, headless, flight, rec
