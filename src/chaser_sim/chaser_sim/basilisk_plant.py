"""The flight-grade plant: target and chaser as Basilisk spacecraft around the Earth (no ROS).

Basilisk (AVS Lab, ISC licence, PyPI ``bsk``) integrates both spacecraft in the inertial
frame N (Earth-centred, the Earth's axis along z): point-mass gravity plus J2 (a degree-2
spherical-harmonics field built from the J2 coefficient, ``C20 = -J2 / sqrt(5)`` normalised,
so no data file is needed), and optionally drag in an exponential atmosphere co-rotating with
the Earth, each spacecraft with its own ballistic coefficient ``m / (C_D A)``. The target is
the origin of the LVLH frame the world is written in (x radial outward, y along-track, z
along the orbit normal: Basilisk's Hill frame); its orbit comes from the ``orbit.*``
parameters (:mod:`chaser_sim.orbit`).

The state this plant reports is the chaser relative to the target in the target's LVLH
frame, ``x = [p, v]`` with ``p = C (r_c - r_t)`` and ``v = C (v_c - v_t) - omega x p`` (the
velocity seen in the rotating frame). ``omega`` is the LVLH frame's angular velocity,
``[r a_n / h, 0, h / r^2]`` in LVLH: the orbit rate about the normal, plus the rotation of
the osculating orbit plane about the radial axis driven by the target's normal acceleration
``a_n`` (J2's, from Basilisk's gravity field; the normal part of the target's drag in the
co-rotating atmosphere, below 1e-5 of J2's, is left out).

The command (m/s^2 in LVLH, saturated per axis as the linear plant does) is a constant force
in LVLH over each control period (zero-order hold): the chaser's attitude is held to the
target's LVLH frame (thrusters along the LVLH axes), and Basilisk's external-force effector
applies the command as a body-fixed force. At the start of each period the chaser's attitude
and body rate are set to the LVLH frame's and its rate ``omega`` (a spherical inertia and no
torques: the body turns at that rate through the period, as the frame does up to its rate's
change over a period, ~1e-9 of it in LEO). Time is an integer number of nanoseconds
(Basilisk's own clock), so stamps are exact and runs repeatable.
"""
from __future__ import annotations

import math

from Basilisk.architecture import messaging
from Basilisk.simulation import (dragDynamicEffector, exponentialAtmosphere, extForceTorque,
                                 spacecraft, sphericalHarmonicsGravityModel, zeroWindModel)
from Basilisk.utilities import (orbitalMotion, RigidBodyKinematics, SimulationBaseClass,
                                simIncludeGravBody)
import numpy as np

from chaser_sim.orbit import check_orbit, OrbitParams
from debris_core.dynamics import MU_EARTH_M3PS2, R_EARTH_M, saturate
from debris_core.units import NS_PER_S

SPACECRAFT_MASS_KG = 500.0    # kg, both spacecraft: the translational motion does not depend
#                               on it (force = m a, drag area = m / (C_D B))
SPACECRAFT_INERTIA_KGM2 = 100.0  # kg m^2, spherical: with no torques the rate stays constant
DRAG_COEFFICIENT = 2.2        # C_D of both spacecraft: the area follows from B = m / (C_D A)
EARTH_ROTATION_RADPS = 7.2921150e-5  # rad/s, the Earth's rotation rate (IERS), about z
PROCESS_NAME = 'dynamics'
TASK_NAME = 'dynamics_task'
# task priorities: the environment first (from the states at the start of the step), then
# the spacecraft integrate
ENVIRONMENT_PRIORITY = 20
SPACECRAFT_PRIORITY = 10


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross product of two 3-vectors (numpy.cross's axis handling costs 0.1 ms a call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def lvlh_frame(r_n: np.ndarray, v_n: np.ndarray) -> np.ndarray:
    """The DCM from N to the LVLH frame of ``(r, v)``: its rows are the LVLH axes in N.

    Basilisk's Hill frame: x along r, z along the orbit normal r x v, y = z x x.
    """
    return orbitalMotion.hillFrame(r_n, v_n)


def lvlh_rate(r_n: np.ndarray, v_n: np.ndarray, normal_accel_mps2: float) -> np.ndarray:
    """rad/s, angular velocity of the LVLH frame of ``(r, v)`` expressed in that frame.

    ``[r a_n / h, 0, h / r^2]``: ``a_n`` (m/s^2) is the acceleration along the orbit normal
    (0 for a Keplerian orbit, whose plane is fixed).
    """
    r = float(np.linalg.norm(r_n))
    h = float(np.linalg.norm(cross(r_n, v_n)))
    return np.array([r * normal_accel_mps2 / h, 0.0, h / (r * r)])


def relative_state(c_ln: np.ndarray, omega: np.ndarray, r_t: np.ndarray, v_t: np.ndarray,
                   r_c: np.ndarray, v_c: np.ndarray) -> np.ndarray:
    """The chaser's ``[p, v]`` (m, m/s) in the target's LVLH frame from inertial states.

    ``c_ln``: the target's :func:`lvlh_frame`; ``omega``: its angular velocity in LVLH
    (:func:`lvlh_rate`); the velocity is the one seen in the rotating frame.
    """
    p = c_ln @ (r_c - r_t)
    return np.concatenate([p, c_ln @ (v_c - v_t) - cross(omega, p)])


def chaser_inertial(c_ln: np.ndarray, omega: np.ndarray, r_t: np.ndarray, v_t: np.ndarray,
                    x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The chaser's inertial ``(r, v)`` (m, m/s) from its LVLH state ``x = [p, v]``."""
    p, v = np.asarray(x[:3], dtype=float), np.asarray(x[3:], dtype=float)
    return r_t + c_ln.T @ p, v_t + c_ln.T @ (v + cross(omega, p))


def target_initial_state(orbit: OrbitParams) -> tuple[np.ndarray, np.ndarray]:
    """The target's inertial ``(r, v)`` (m, m/s) at t = 0 from the orbit's elements."""
    elements = orbitalMotion.ClassicElements()
    elements.a = check_orbit(orbit)
    elements.e = orbit.eccentricity
    elements.i = math.radians(orbit.inclination_deg)
    elements.Omega = math.radians(orbit.raan_deg)
    elements.omega = math.radians(orbit.arg_perigee_deg)
    elements.f = math.radians(orbit.true_anomaly_deg)
    r, v = orbitalMotion.elem2rv(MU_EARTH_M3PS2, elements)
    return np.asarray(r, dtype=float), np.asarray(v, dtype=float)


class BasiliskPlant:
    """Target and chaser propagated by Basilisk; the chaser's LVLH state as the plant state.

    The interface of :class:`chaser_sim.simulator.ChaserSimulator` (:class:`chaser_sim.plant.
    Plant`): ``x`` (6,), ``t_ns``, ``t``, ``steps``, ``step(u)`` returning the saturated
    command applied. ``x0`` is the chaser's initial LVLH state ``[p, v]`` (m, m/s).
    """

    def __init__(self, orbit: OrbitParams, dt: float, a_max: float, x0: np.ndarray) -> None:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (6,):
            raise ValueError(f'initial state must have 6 entries (3D LVLH), got {x0.shape}')
        if not np.all(np.isfinite(x0)):
            raise ValueError('initial state must be finite')
        if not a_max > 0.0:
            raise ValueError(f'a_max must be > 0 m/s^2, got {a_max!r}')
        self.dt_ns = int(round(dt * NS_PER_S))
        if self.dt_ns <= 0:
            raise ValueError(f'dt must be at least 1 ns, got {dt!r}')
        self.orbit = orbit
        self.semi_major_axis_m = check_orbit(orbit)
        self.a_max = float(a_max)
        self.dt = self.dt_ns / NS_PER_S
        self.substeps = _substeps(self.dt_ns, int(round(orbit.integration_step_s * NS_PER_S)))
        self.t_ns = 0
        self.steps = 0

        self._sim = SimulationBaseClass.SimBaseClass()
        process = self._sim.CreateNewProcess(PROCESS_NAME)
        process.addTask(self._sim.CreateNewTask(TASK_NAME, self.dt_ns // self.substeps))
        self._gravity = simIncludeGravBody.gravBodyFactory()
        earth = self._gravity.createEarth()
        earth.isCentralBody = True
        earth.mu = MU_EARTH_M3PS2
        earth.radEquator = R_EARTH_M
        self._field = None
        if orbit.j2 > 0.0:
            field = sphericalHarmonicsGravityModel.SphericalHarmonicsGravityModel()
            field.muBody = MU_EARTH_M3PS2
            field.radEquator = R_EARTH_M
            field.maxDeg = 2
            field.cBar = [[1.0], [0.0, 0.0], [-orbit.j2 / math.sqrt(5.0), 0.0, 0.0]]
            field.sBar = [[0.0], [0.0, 0.0], [0.0, 0.0, 0.0]]
            earth.gravityModel = field
            self._field = field

        r_t, v_t = target_initial_state(orbit)
        if self._field is not None:
            self._field.initializeParameters()
        omega = lvlh_rate(r_t, v_t, self._normal_accel(r_t, v_t))
        r_c, v_c = chaser_inertial(lvlh_frame(r_t, v_t), omega, r_t, v_t, x0)
        self.target = self._spacecraft('target', r_t, v_t)
        self.chaser = self._spacecraft('chaser', r_c, v_c)
        self.chaser.hub.sigma_BNInit = _column(
            RigidBodyKinematics.C2MRP(lvlh_frame(r_t, v_t)))
        self.chaser.hub.omega_BN_BInit = _column(omega)
        self._thrust = extForceTorque.ExtForceTorque()
        self._thrust.ModelTag = 'chaser_thrust'
        self.chaser.addDynamicEffector(self._thrust)
        self._sim.AddModelToTask(TASK_NAME, self._thrust, SPACECRAFT_PRIORITY)
        if orbit.drag:
            self._add_drag()
        self._sim.InitializeSimulation()
        states = self.chaser.dynManager
        self._attitude = states.getStateObject(self.chaser.hub.nameOfHubSigma)
        self._body_rate = states.getStateObject(self.chaser.hub.nameOfHubOmega)
        self._read()

    # -- the plant interface -------------------------------------------------------------
    @property
    def t(self) -> float:
        """Simulated time in seconds."""
        return self.t_ns / NS_PER_S

    def step(self, u: np.ndarray) -> np.ndarray:
        """Advance one control period under command ``u`` (m/s^2, LVLH); return it saturated."""
        u = np.asarray(u, dtype=float)
        if u.shape != (3,) or not np.all(np.isfinite(u)):
            raise ValueError(f'command must be 3 finite numbers, got {u}')
        applied = saturate(u, self.a_max)
        # the chaser's body = the LVLH frame now, turning with it: a body force is an LVLH one
        self._attitude.setState(_column(RigidBodyKinematics.C2MRP(self._c_ln)))
        self._body_rate.setState(_column(self._omega))
        self._thrust.extForce_B = [float(a) * SPACECRAFT_MASS_KG for a in applied]
        self.t_ns += self.dt_ns
        self._sim.ConfigureStopTime(self.t_ns)
        self._sim.ExecuteSimulation()
        self.steps += 1
        self._read()
        return applied

    # -- inertial states -----------------------------------------------------------------
    def target_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The target's inertial ``(r, v)`` (m, m/s) now."""
        return self._r_t.copy(), self._v_t.copy()

    def chaser_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The chaser's inertial ``(r, v)`` (m, m/s) now."""
        return self._r_c.copy(), self._v_c.copy()

    # -- internals -----------------------------------------------------------------------
    def _spacecraft(self, name: str, r_n: np.ndarray, v_n: np.ndarray):
        craft = spacecraft.Spacecraft()
        craft.ModelTag = name
        craft.hub.mHub = SPACECRAFT_MASS_KG
        craft.hub.IHubPntBc_B = (np.eye(3) * SPACECRAFT_INERTIA_KGM2).tolist()
        craft.hub.r_CN_NInit = [float(c) for c in r_n]
        craft.hub.v_CN_NInit = [float(c) for c in v_n]
        self._gravity.addBodiesTo(craft)
        self._sim.AddModelToTask(TASK_NAME, craft, SPACECRAFT_PRIORITY)
        return craft

    def _add_drag(self) -> None:
        """Exponential atmosphere (co-rotating: Basilisk's zero-wind model) and drag on both."""
        o = self.orbit
        self._atmosphere = exponentialAtmosphere.ExponentialAtmosphere()
        self._atmosphere.ModelTag = 'atmosphere'
        self._atmosphere.planetRadius = R_EARTH_M
        self._atmosphere.scaleHeight = o.scale_height_m
        # density at altitude h: rho(h) = rho_ref exp(-(h - h_ref) / H), written from sea level
        self._atmosphere.baseDensity = o.density_kgpm3 * math.exp(
            o.density_altitude_m / o.scale_height_m)
        self._wind = zeroWindModel.ZeroWindModel()
        self._wind.ModelTag = 'co_rotating_atmosphere'
        self._wind.setPlanetOmega_N([0.0, 0.0, EARTH_ROTATION_RADPS])
        planet = messaging.SpicePlanetStateMsgPayload()
        planet.PositionVector = [0.0, 0.0, 0.0]
        planet.VelocityVector = [0.0, 0.0, 0.0]
        planet.J20002Pfix = np.eye(3).tolist()
        self._planet_msg = messaging.SpicePlanetStateMsg().write(planet)
        self._wind.planetPosInMsg.subscribeTo(self._planet_msg)
        self._drag = []
        for i, (craft, ballistic) in enumerate(((self.target,
                                                 o.target_ballistic_coefficient_kgpm2),
                                                (self.chaser,
                                                 o.chaser_ballistic_coefficient_kgpm2))):
            self._atmosphere.addSpacecraftToModel(craft.scStateOutMsg)
            self._wind.addSpacecraftToModel(craft.scStateOutMsg)
            drag = dragDynamicEffector.DragDynamicEffector()
            drag.ModelTag = f'{craft.ModelTag}_drag'
            drag.coreParams.dragCoeff = DRAG_COEFFICIENT
            drag.coreParams.projectedArea = SPACECRAFT_MASS_KG / (DRAG_COEFFICIENT * ballistic)
            drag.atmoDensInMsg.subscribeTo(self._atmosphere.envOutMsgs[i])
            drag.windVelInMsg.subscribeTo(self._wind.envOutMsgs[i])
            craft.addDynamicEffector(drag)
            self._sim.AddModelToTask(TASK_NAME, drag, SPACECRAFT_PRIORITY)
            self._drag.append(drag)
        self._sim.AddModelToTask(TASK_NAME, self._atmosphere, ENVIRONMENT_PRIORITY)
        self._sim.AddModelToTask(TASK_NAME, self._wind, ENVIRONMENT_PRIORITY)

    def _normal_accel(self, r_n: np.ndarray, v_n: np.ndarray) -> float:
        """m/s^2, the target's gravitational acceleration along its orbit normal (J2's)."""
        if self._field is None:
            return 0.0  # a central field has none
        accel = np.asarray(self._field.computeField(r_n), dtype=float).reshape(3)
        h = cross(r_n, v_n)
        return float(accel @ h) / float(np.linalg.norm(h))

    def _read(self) -> None:
        """Read both spacecraft's states and update the LVLH frame and the chaser's state."""
        target = self.target.scStateOutMsg.read()
        chaser = self.chaser.scStateOutMsg.read()
        self._r_t = np.array(target.r_CN_N, dtype=float)
        self._v_t = np.array(target.v_CN_N, dtype=float)
        self._r_c = np.array(chaser.r_CN_N, dtype=float)
        self._v_c = np.array(chaser.v_CN_N, dtype=float)
        self._c_ln = lvlh_frame(self._r_t, self._v_t)
        self._omega = lvlh_rate(self._r_t, self._v_t, self._normal_accel(self._r_t, self._v_t))
        self.x = relative_state(self._c_ln, self._omega, self._r_t, self._v_t, self._r_c,
                                self._v_c)


def _column(vector: np.ndarray) -> list[list[float]]:
    """A 3-vector as Basilisk's column (a list of one-element lists)."""
    return [[float(c)] for c in vector]


def _substeps(dt_ns: int, max_step_ns: int) -> int:
    """The number of equal integer-ns integration steps in a period, none above ``max_step``."""
    k = max(1, -(-dt_ns // max(1, max_step_ns)))
    while dt_ns % k:
        k += 1
    return k
