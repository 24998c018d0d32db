"""The plant interface of the simulator node and the headless loop, and its factory (no ROS).

A plant holds the chaser's state ``x = [p, v]`` in the world frame (m, m/s) at the integer
simulated time ``t_ns`` and advances one control period per :meth:`Plant.step` under a
commanded acceleration held over the period (saturated per axis to its ``a_max``). Two
implementations:

* :class:`chaser_sim.simulator.ChaserSimulator`: exact propagation of a linear model of
  ``debris_core.dynamics`` (``double_integrator``, ``clohessy_wiltshire``), the model the
  NMPC can predict with;
* :class:`chaser_sim.basilisk_plant.BasiliskPlant` (``basilisk``): target and chaser as
  Basilisk spacecraft around the Earth (J2, optional drag), the state in the target's LVLH
  frame. Basilisk is imported only when this model is chosen.

:func:`make_plant` builds the one a :class:`~chaser_sim.params.SimParams` names.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from chaser_sim.params import BASILISK_MODEL, SimParams
from chaser_sim.simulator import ChaserSimulator
from debris_core.config import ConfigError
from debris_core.dynamics import make_model


class Plant(Protocol):
    """What the simulator node and the headless loop need of a plant."""

    x: np.ndarray
    """The state ``[p, v]`` (m, m/s) in the world frame at ``t_ns``."""
    t_ns: int
    """Simulated time, integer ns (exact stamps)."""
    steps: int
    """Steps taken."""
    dt_ns: int
    """The step (control period), ns."""

    @property
    def t(self) -> float:
        """Simulated time in seconds."""

    def step(self, u: np.ndarray) -> np.ndarray:
        """Advance one step under command ``u`` (m/s^2); return the saturated input applied."""


def make_plant(params: SimParams, dim: int, x0: np.ndarray) -> Plant:
    """The plant of ``params.model`` for a ``dim``-D world, starting from ``x0 = [p, v]``.

    ``ConfigError`` for a combination the parameters cannot check alone (the Basilisk plant
    in a 2D world).
    """
    if params.model == BASILISK_MODEL:
        if dim != 3:
            raise ConfigError(f'model: basilisk flies in the 3D LVLH frame (x radial, y '
                              f'along-track, z cross-track): use a 3D world, got dim {dim}')
        from chaser_sim.basilisk_plant import BasiliskPlant  # Basilisk only when used
        return BasiliskPlant(params.orbit, params.dt, params.a_max, x0)
    model = make_model(params.model, dim, params.mean_motion_radps)  # checked by SimParams
    return ChaserSimulator(model, params.dt, params.a_max, x0)
