"""The chaser plant: exact propagation of the shared dynamics under thruster saturation."""
from __future__ import annotations

import numpy as np

from debris_core.dynamics import DiscreteModel, LinearModel, saturate
from debris_core.units import NS_PER_S


class ChaserSimulator:
    """Propagates a chaser state in fixed steps; the input is held (ZOH) over each step.

    Time is kept as an integer number of nanoseconds so that stamps are exact and a lockstep
    run is bit-for-bit repeatable.
    """

    def __init__(self, model: LinearModel, dt: float, a_max: float,
                 x0: np.ndarray) -> None:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (model.nx,):
            raise ValueError(f'initial state must have {model.nx} entries, got {x0.shape}')
        if not np.all(np.isfinite(x0)):
            raise ValueError('initial state must be finite')
        if not a_max > 0.0:
            raise ValueError(f'a_max must be > 0 m/s^2, got {a_max!r}')
        self.discrete = DiscreteModel(model, dt)
        self.dt_ns = int(round(dt * NS_PER_S))
        if self.dt_ns <= 0:
            raise ValueError(f'dt must be at least 1 ns, got {dt!r}')
        self.a_max = float(a_max)
        self.x = x0.copy()
        self.t_ns = 0
        self.steps = 0

    @property
    def t(self) -> float:
        """Simulated time in seconds."""
        return self.t_ns / NS_PER_S

    def step(self, u: np.ndarray) -> np.ndarray:
        """Advance one step under command ``u`` (m/s^2); return the saturated input applied."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.discrete.model.nu,) or not np.all(np.isfinite(u)):
            raise ValueError(f'command must be {self.discrete.model.nu} finite numbers, got {u}')
        applied = saturate(u, self.a_max)
        self.x = self.discrete.step(self.x, applied)
        self.t_ns += self.dt_ns
        self.steps += 1
        return applied
