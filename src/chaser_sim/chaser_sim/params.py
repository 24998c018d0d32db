"""Parameters of the simulator node (one dataclass; the defaults are defined here once)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from chaser_sim.orbit import check_orbit, OrbitParams
from debris_core.checks import is_finite_real, is_frame_id, is_positive_real
from debris_core.config import ConfigError, setting
from debris_core.dynamics import make_model, MODEL_FACTORIES, SUPPORTED_DIMS
from debris_core.limits import MAX_COORDINATE_M, MAX_SPEED_MPS

MODES = ('lockstep', 'realtime')
BASILISK_MODEL = 'basilisk'  # target and chaser as Basilisk spacecraft (chaser_sim.plant)
PLANT_MODELS = tuple(MODEL_FACTORIES) + (BASILISK_MODEL,)


@dataclass(frozen=True)
class SimParams:
    """The ``chaser_sim`` node's parameters (SI units; frames by name)."""

    dim: int = setting(2, choices=SUPPORTED_DIMS)
    """Spatial axes of the world: 2 (x-y plane) or 3."""
    model: str = setting('double_integrator', choices=PLANT_MODELS)
    """Plant: double_integrator, clohessy_wiltshire (debris_core.dynamics) or basilisk."""
    mean_motion_radps: float = setting(0.0, range=(0.0, 1.0))
    """rad/s, mean motion of the reference orbit (clohessy_wiltshire; 0 = not used)."""
    orbit: OrbitParams = setting(default_factory=OrbitParams)
    """The target's orbit and the environment of the basilisk plant (orbit.*)."""
    dt: float = setting(0.1, range=(0.0, 3600.0))
    """s, integration step (= the NMPC's control period nmpc.dt)."""
    a_max: float = setting(0.2, range=(0.0, 1.0e3))
    """m/s^2 per axis, thruster saturation of the plant."""
    mode: str = setting('lockstep', choices=MODES)
    """lockstep: step when the command answering the odometry arrived; realtime: wall timer."""
    initial_position: tuple[float, ...] = (0.0, 0.0)
    """m, initial position in the world frame (the launcher sets the world's dock); each
    |p_i| <= 1e5 m."""
    initial_velocity: tuple[float, ...] = (0.0, 0.0)
    """m/s, initial velocity in the world frame; each |v_i| <= 1e4 m/s."""
    lockstep_timeout_s: float = setting(2.0, range=(0.0, 3600.0), dynamic=True)
    """s wall, lockstep: step anyway with the held command if none answered within this."""
    command_timeout_s: float = setting(0.5, range=(0.0, 3600.0), dynamic=True)
    """s sim, a command older than this is not applied (thrusters off)."""
    await_consumers: bool = True
    """Lockstep: start once the graph's odometry consumers (planner, NMPC) subscribe, by name."""
    await_nodes: tuple[str, ...] = ()
    """Lockstep: ... and these nodes on the odometry (e.g. the recorder)."""
    start_resend_period_s: float = setting(0.5, range=(0.0, 3600.0), dynamic=True)
    """s wall, before the first command the initial odometry is re-sent this often."""
    max_sim_time_s: float = setting(0.0, range=(0.0, 1.0e9))
    """s sim, the simulation stops here (0 = no limit)."""
    frame_id: str = 'map'
    """World frame of the odometry and the parent of the TF broadcast (REP 105 map, or lvlh)."""
    child_frame_id: str = 'chaser'
    """Body frame of the chaser (Odometry.child_frame_id, the child of frame_id on /tf)."""

    def __post_init__(self) -> None:
        """Check the values that the ranges cannot express (one-line ConfigError)."""
        for name in ('dt', 'a_max', 'lockstep_timeout_s', 'command_timeout_s',
                     'start_resend_period_s'):
            value = getattr(self, name)
            if not is_positive_real(value):
                raise ConfigError(f'{name}: must be a finite number > 0, got {value!r}')
        for name, bound, unit in (('initial_position', MAX_COORDINATE_M, 'm'),
                                  ('initial_velocity', MAX_SPEED_MPS, 'm/s')):
            value = list(getattr(self, name))
            if len(value) != self.dim or not all(is_finite_real(v) for v in value):
                raise ConfigError(f'{name}: must be {self.dim} finite numbers, got {value}')
            if any(abs(v) > bound for v in value):
                raise ConfigError(f'{name}: each |value| must be <= {bound:g} {unit} '
                                  f'(debris_core.limits), got {value}')
        for name in ('frame_id', 'child_frame_id'):
            if not is_frame_id(getattr(self, name)):
                raise ConfigError(f'{name}: must be a frame name (non-empty, no leading /, '
                                  f'no spaces), got {getattr(self, name)!r}')
        if self.frame_id == self.child_frame_id:
            raise ConfigError(f'child_frame_id: must differ from frame_id, got '
                              f'{self.child_frame_id!r} for both')
        if self.model == BASILISK_MODEL:
            if self.mean_motion_radps != 0:
                raise ConfigError(f'mean_motion_radps: model basilisk takes its orbit from '
                                  f'orbit.* (give 0), got {self.mean_motion_radps!r}')
            try:
                check_orbit(self.orbit)
            except ValueError as exc:
                raise ConfigError(str(exc)) from None
            return
        for field in dataclasses.fields(OrbitParams):
            if getattr(self.orbit, field.name) != getattr(OrbitParams(), field.name):
                raise ConfigError(f'orbit.{field.name}: only the basilisk plant has an orbit '
                                  f'(model is {self.model!r}): remove it')
        try:
            make_model(self.model, self.dim, self.mean_motion_radps)
        except ValueError as exc:
            raise ConfigError(f'model, mean_motion_radps: {exc}') from None
