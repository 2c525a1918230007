"""The car (eq. (2)) and the car with trailers in MuJoCo: MJCF sizing and adapters.

The running gear follows the wheelbase L alone (wheel radius 0.125 L, track 0.45 L), so
an adapter built from the system knows the wheel radius and track its commands assume;
the chassis boxes follow the footprint. Masses come from the footprint area (150 kg/m²
per body), and actuator gains from the nominal masses, so mismatch scales change the
physics while the actuators stay tuned for the nominal robot.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

import mujoco
import numpy as np

from wf_mujoco import resources
from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import RectangleChainFootprint, RectangleFootprint
from wf_mujoco.sim._robot_common import (
    GRAVITY,
    FreeBaseAdapter,
    RobotModel,
    yaw_of_quat,
)
from wf_mujoco.systems import CarTrailers, SimpleCar

WHEEL_RADIUS_RATIO = 0.125
"""Wheel radius r / wheelbase L."""
TRACK_RATIO = 0.45
"""Track (distance between the left and right wheel centres) / wheelbase L."""
TRAILER_TRACK_RATIO = 0.8
"""A trailer's track / its body width."""
AREAL_DENSITY = 150.0
"""Chassis mass per footprint area (kg/m²)."""
WHEEL_MASS_RATIO = 0.025
"""Mass of one wheel / mass of its chassis."""
KNUCKLE_MASS_RATIO = 0.005
"""Mass of one steering knuckle / mass of the chassis."""
HEIGHT_RATIO = 0.25
"""Chassis box height / its width; its bottom clears the floor by half a wheel radius."""
DRIVE_TIME_CONSTANT = 0.1
"""Time constant (s) of the speed response of the velocity servos under zero slip."""
STEER_FREQUENCY = 20.0
"""Natural frequency (rad/s) of the critically damped steering servo."""
STEER_INERTIA_RATIO = 0.2
"""Steering armature / (tractor mass · r²): the steering column's inertia."""
STEER_RANGE = 1.5
"""Steering joint and servo range (rad)."""
BEARING_DAMPING_RATIO = 1e-3
"""Wheel bearing damping / drive servo gain kv."""

_SIDES = (("l", 1.0), ("r", -1.0))


def running_gear(wheelbase: float) -> tuple[float, float]:
    """Wheel radius r and track t (m) of a car with wheelbase ``wheelbase`` (m)."""
    return WHEEL_RADIUS_RATIO * wheelbase, TRACK_RATIO * wheelbase


def car_footprint(system: SimpleCar) -> RectangleFootprint:
    """The default chassis of a car: 1.2 L × 0.6 L, centred 0.4 L ahead of the rear axle."""
    length = system.wheelbase
    return RectangleFootprint(1.2 * length, 0.6 * length, 0.4 * length)


def trailers_footprint(system: CarTrailers) -> RectangleChainFootprint:
    """The default tractor (1.4 L × 0.72 L) and trailers (1.25 d_i × 0.8 L, front at the hitch)."""
    length, hitch = system.wheelbase, system.hitch_lengths
    return RectangleChainFootprint(
        hitch_lengths=hitch,
        lengths=(1.4 * length, *(1.25 * d for d in hitch)),
        widths=(0.72 * length, *(0.8 * length for _ in hitch)),
        offsets=(0.48 * length, *(0.375 * d for d in hitch)),
    )


# ------------------------------------------------------------------------ building


def _size_box(geom: mujoco.MjsGeom, length: float, width: float, x: float, r: float) -> None:
    """A chassis box ``length`` × ``width`` centred ``x`` ahead of its axle (at height r)."""
    height = HEIGHT_RATIO * width
    geom.size = [0.5 * length, 0.5 * width, 0.5 * height]
    geom.pos = [x, 0.0, -0.5 * r + 0.5 * height]


def _size_wheel(spec: mujoco.MjSpec, name: str, r: float, mass: float, damping: float) -> None:
    """A wheel: a massless collision sphere plus a visual cylinder carrying its mass."""
    spec.geom(name).size = [r, 0.0, 0.0]
    visual = spec.geom(f"{name}_visual")
    visual.size = [r, 0.3 * r, 0.0]
    visual.mass = mass
    spec.joint(name).damping = [damping, 0.0, 0.0]


def _build_tractor(
    spec: mujoco.MjSpec,
    wheelbase: float,
    chassis: tuple[float, float, float],
    scales: Mapping[str, float],
    carried_mass: float,
) -> None:
    """Size the car part of a template and tune its servos.

    Args:
        wheelbase: nominal L (m).
        chassis: the chassis footprint (length, width, offset), m.
        scales: the mismatch scales (``wheel_radius_scale``, ...).
        carried_mass: nominal mass (kg) of what the car pulls, for the drive gains.
    """
    r0, t0 = running_gear(wheelbase)
    length_l = wheelbase * scales["wheelbase_scale"]
    r = r0 * scales["wheel_radius_scale"]
    half_track = 0.5 * t0 * scales["track_scale"]
    mass_scale = scales["mass_scale"]
    length, width, offset = chassis
    chassis_mass = AREAL_DENSITY * length * width
    wheel_mass, knuckle_mass = WHEEL_MASS_RATIO * chassis_mass, KNUCKLE_MASS_RATIO * chassis_mass
    car_mass = chassis_mass + 4 * wheel_mass + 2 * knuckle_mass
    total = car_mass + carried_mass

    kv = total * r0 * r0 / (2.0 * DRIVE_TIME_CONSTANT)
    armature = STEER_INERTIA_RATIO * car_mass * r0 * r0
    spec.body("base").pos = [0.0, 0.0, r]
    body = spec.geom("chassis")
    _size_box(body, length, width, offset, r)
    body.mass = chassis_mass * mass_scale
    for side, sign in _SIDES:
        spec.body(f"wheel_r{side}").pos = [0.0, sign * half_track, 0.0]
        knuckle = spec.body(f"knuckle_f{side}")
        knuckle.pos = [length_l, sign * half_track, 0.0]
        knuckle.mass = knuckle_mass * mass_scale
        knuckle.inertia = [knuckle_mass * mass_scale * (0.2 * r) ** 2] * 3
        for wheel in (f"wheel_r{side}", f"wheel_f{side}"):
            _size_wheel(spec, wheel, r, wheel_mass * mass_scale, BEARING_DAMPING_RATIO * kv)
        steer = spec.joint(f"steer_f{side}")
        steer.armature = armature
        steer.range = [-STEER_RANGE, STEER_RANGE]
        servo = spec.actuator(f"steer_f{side}")
        servo.set_to_position(kp=armature * STEER_FREQUENCY**2, kv=2.0 * STEER_FREQUENCY * armature)
        servo.ctrlrange = [-STEER_RANGE, STEER_RANGE]
        drive = spec.actuator(f"drive_r{side}")
        drive.set_to_velocity(kv=kv)
        torque = 0.5 * total * GRAVITY * r0
        drive.forcerange = [-torque, torque]
        drive.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE


def build_car(
    spec: mujoco.MjSpec,
    system: SimpleCar,
    footprint: RectangleFootprint,
    scales: Mapping[str, float],
) -> None:
    """Size ``car.xml`` to ``system``'s wheelbase and the footprint's chassis box."""
    chassis = (footprint.length, footprint.width, footprint.offset)
    _build_tractor(spec, system.wheelbase, chassis, scales, carried_mass=0.0)


_TRAILER_NAME = re.compile(r"^(trailer|hitch)_1(?=_|$)")


def _replicate_trailer(spec: mujoco.MjSpec, index: int) -> None:
    """Attach a copy of the template's ``trailer_1`` to ``trailer_{index-1}``, renamed."""
    prefix = f"copy{index}_"
    template = mujoco.MjSpec.from_string(resources.asset_xml("trailer"))
    # An identity frame, so that the copy's own pos (set when sizing) places it.
    frame = spec.body(f"trailer_{index - 1}").add_frame()
    body = frame.attach_body(template.body("trailer_1"), prefix)
    elements = [body]
    for kind in (
        mujoco.mjtObj.mjOBJ_BODY,
        mujoco.mjtObj.mjOBJ_JOINT,
        mujoco.mjtObj.mjOBJ_GEOM,
        mujoco.mjtObj.mjOBJ_SITE,
    ):
        elements += body.find_all(kind)
    sensors = [s for s in spec.sensors if s.name.startswith(prefix)]

    def rename(name: str) -> str:
        return _TRAILER_NAME.sub(rf"\g<1>_{index}", name.removeprefix(prefix))

    for element in elements + sensors:
        element.name = rename(element.name)
    for sensor in sensors:
        sensor.objname = rename(sensor.objname)


def build_trailers(
    spec: mujoco.MjSpec,
    system: CarTrailers,
    footprint: RectangleChainFootprint,
    scales: Mapping[str, float],
) -> None:
    """Size ``trailer.xml`` to ``system`` and the footprint, with one trailer body per d_i."""
    k = system.num_trailers
    if footprint.trailer_count != k:
        raise ConfigError(
            f"the footprint has {footprint.trailer_count} trailers but the car-trailers "
            f"system has num_trailers={k}; give a RectangleChainFootprint with {k} hitch_lengths"
        )
    for i in range(2, k + 1):
        _replicate_trailer(spec, i)
    # Only parent–child contacts are filtered by MuJoCo; the planning footprint ignores
    # self-collision (RectangleChainFootprint), so every other pair of bodies is excluded.
    chain = ["base", *(f"trailer_{i}" for i in range(1, k + 1))]
    for a in range(len(chain)):
        for b in range(a + 2, len(chain)):
            spec.add_exclude(bodyname1=chain[a], bodyname2=chain[b])

    r0 = running_gear(system.wheelbase)[0]
    r = r0 * scales["wheel_radius_scale"]  # the tractor's: the trailers ride level
    mass_scale = scales["mass_scale"]
    carried = 0.0
    for i in range(1, k + 1):
        d = system.hitch_lengths[i - 1] * scales["hitch_length_scale"]
        length, width = footprint.lengths[i], footprint.widths[i]
        trailer_mass = AREAL_DENSITY * length * width
        wheel_mass = WHEEL_MASS_RATIO * trailer_mass
        carried += trailer_mass + 2 * wheel_mass
        box = spec.geom(f"trailer_{i}_chassis")
        _size_box(box, length, width, footprint.offsets[i] - d, r)
        box.mass = trailer_mass * mass_scale
        spec.site(f"trailer_{i}_axle").pos = [-d, 0.0, 0.0]
        if i < k:
            spec.body(f"trailer_{i + 1}").pos = [-d, 0.0, 0.0]
        half_track = 0.5 * TRAILER_TRACK_RATIO * width
        for side, sign in _SIDES:
            wheel = f"trailer_{i}_wheel_{side}"
            spec.body(wheel).pos = [-d, sign * half_track, 0.0]
            # Bearing damping as the tractor's, for a drive gain sized to this trailer.
            damping = BEARING_DAMPING_RATIO * trailer_mass * r0 * r0 / (2 * DRIVE_TIME_CONSTANT)
            _size_wheel(spec, wheel, r, wheel_mass * mass_scale, damping)
    chassis = (footprint.lengths[0], footprint.widths[0], footprint.offsets[0])
    _build_tractor(spec, system.wheelbase, chassis, scales, carried_mass=carried)


# ------------------------------------------------------------------------ adapters


class CarAdapter(FreeBaseAdapter):
    """Simple car ↔ ``car.xml``: x = (x, y, θ) from the free joint, u = (u_s, u_φ) → servos.

    ``ctrl`` drives the rear wheels at ``u_s (1 ∓ (t/2) tan u_φ / L) / r`` rad/s (left,
    right: an electronic differential, so the wheels do not fight each other on a
    curve) and steers the front wheels to the Ackermann angles
    ``atan(L tan u_φ / (L ∓ (t/2) tan u_φ))`` (left, right), which make every wheel roll
    about the turning centre of the kinematic bicycle with steering angle u_φ. L, r and t
    are the nominal values of the system, whatever the MuJoCo model's geometry.
    """

    asset = "car"
    plane = "xy"

    _actuators = ("steer_fl", "steer_fr", "drive_rl", "drive_rr")
    _wheel = "wheel_rl"

    def __init__(self, system: SimpleCar):
        super().__init__(system)
        self.wheelbase = system.wheelbase
        self.wheel_radius, self.track = running_gear(system.wheelbase)

    def _rest_joints(self) -> tuple[str, ...]:
        return ("wheel_rl", "wheel_rr", "steer_fl", "wheel_fl", "steer_fr", "wheel_fr")

    def ctrl(self, u: np.ndarray) -> np.ndarray:
        """Servo targets ``(..., nu)`` for (u_s, u_φ) ``(..., 2)`` (m/s, rad), clipped to U.

        Order of the robot's entries: steer_fl, steer_fr (rad), drive_rl, drive_rr (rad/s).
        """
        u = self.system.clip_action(u)
        out = self._zero_ctrl(u)
        speed, tan_phi = u[..., 0], np.tan(u[..., 1])
        length, half = self.wheelbase, 0.5 * self.track
        out[..., self._ctrl_idx[0]] = np.arctan2(length * tan_phi, length - half * tan_phi)
        out[..., self._ctrl_idx[1]] = np.arctan2(length * tan_phi, length + half * tan_phi)
        rate = half * tan_phi / length
        out[..., self._ctrl_idx[2]] = speed * (1.0 - rate) / self.wheel_radius
        out[..., self._ctrl_idx[3]] = speed * (1.0 + rate) / self.wheel_radius
        return out


class TrailersAdapter(CarAdapter):
    """Car with k trailers ↔ ``trailer.xml``: x = (x, y, θ0, θ1..θk) (absolute headings).

    θ0 is the tractor's yaw; θ_i is the heading of trailer i's x axis, from the tractor's
    orientation turned by the hitch angles ``hitch_1 + ... + hitch_i`` (each hinge turns
    its trailer about the vertical axis of the body in front, so ``hitch_i = θ_i − θ_{i−1}``).
    Controls are the car's.
    """

    asset = "trailer"

    def __init__(self, system: CarTrailers):
        super().__init__(system)
        self.num_trailers = system.num_trailers
        self._hitch_q = np.empty(0, int)

    def _rest_joints(self) -> tuple[str, ...]:
        trailers = range(1, self.num_trailers + 1)
        wheels = tuple(f"trailer_{i}_wheel_{s}" for i in trailers for s in "lr")
        return (*super()._rest_joints(), *wheels, *(f"hitch_{i}" for i in trailers))

    def bind(self, model: mujoco.MjModel) -> None:
        super().bind(model)
        hitches = range(1, self.num_trailers + 1)
        self._hitch_q = np.array([self.indices.qpos[f"hitch_{i}"][0] for i in hitches])

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, x: np.ndarray) -> None:
        """Place tractor and trailers at x ``(..., 3 + k)`` at rest, wheels straight."""
        x = self._state(x)
        self._set_pose(qpos, qvel, x)
        qpos[..., self._hitch_q] = wrap_angle(np.diff(x[..., 2:], axis=-1))

    def get_state(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """(x, y, θ0, θ1..θk) ``(..., 3 + k)``: the tractor's pose and every absolute heading."""
        pose = super().get_state(qpos, qvel)
        turn = np.cumsum(qpos[..., self._hitch_q], axis=-1)
        quat = qpos[..., None, self._root_q[3:7]]
        return np.concatenate([pose, wrap_angle(yaw_of_quat(quat, turn))], axis=-1)


CAR_KEYS = ("wheel_radius_scale", "wheelbase_scale", "track_scale", "mass_scale")

CAR = RobotModel(
    asset="car",
    geometry_keys=CAR_KEYS,
    footprint_types=(RectangleFootprint,),
    default_footprint=car_footprint,
    build=build_car,
    adapter=CarAdapter,
)

TRAILERS = RobotModel(
    asset="trailer",
    geometry_keys=(*CAR_KEYS, "hitch_length_scale"),
    footprint_types=(RectangleChainFootprint,),
    default_footprint=trailers_footprint,
    build=build_trailers,
    adapter=TrailersAdapter,
)
