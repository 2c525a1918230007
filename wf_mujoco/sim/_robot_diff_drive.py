"""The differential-drive robot in MuJoCo: MJCF sizing and the adapter.

Wheel radius r and axle length b come from the system; the chassis (a cylinder for a
disc footprint, a box for a rectangle) from the footprint, at 28 kg per m² of footprint
(a Roomba: 3.5 kg for a 0.2 m radius). A frictionless caster ahead of the axle carries
about a fifth of the weight; a second one behind, a tenth of r above the floor, stops
the robot from tipping back under hard acceleration.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from wf_mujoco.geometry import DiscFootprint, RectangleFootprint
from wf_mujoco.sim._robot_common import GRAVITY, FreeBaseAdapter, RobotModel
from wf_mujoco.systems import DifferentialDrive

AREAL_DENSITY = 28.0
"""Chassis mass per footprint area (kg/m²)."""
WHEEL_MASS_RATIO = 0.05
"""Mass of one wheel / chassis mass."""
HEIGHT_RATIO = 0.4
"""Chassis height / half its width."""
CLEARANCE_RATIO = 0.25
"""Chassis ground clearance / r."""
CASTER_RADIUS_RATIO = 0.5
"""Caster sphere radius / r."""
CASTER_REACH = 0.7
"""Caster distance from the axle / the footprint's reach on that side."""
COM_RATIO = 0.2
"""Chassis centre of mass ahead of the axle / front caster distance (its load share)."""
BUMPER_GAP_RATIO = 0.1
"""Rear caster's gap above the floor / r."""
DRIVE_TIME_CONSTANT = 0.05
"""Time constant (s) of the speed response of the velocity servos under zero slip."""
BEARING_DAMPING_RATIO = 1e-3
"""Wheel bearing damping / drive servo gain kv."""


def diff_drive_footprint(system: DifferentialDrive) -> DiscFootprint:
    """The default chassis: a disc of radius 0.87 b (a Roomba for b = 0.23 m)."""
    return DiscFootprint(0.87 * system.axle_length)


def _chassis(
    footprint: DiscFootprint | RectangleFootprint,
) -> tuple[float, float, float, float, float]:
    """(area m², half width m, centre x m, front reach m, rear reach m) of a footprint."""
    if isinstance(footprint, DiscFootprint):
        radius = footprint.radius
        return np.pi * radius * radius, radius, 0.0, radius, radius
    half = 0.5 * footprint.length
    area = footprint.length * footprint.width
    off = footprint.offset
    return area, 0.5 * footprint.width, off, off + half, half - off


def build_diff_drive(
    spec: mujoco.MjSpec,
    system: DifferentialDrive,
    footprint: DiscFootprint | RectangleFootprint,
    scales: Mapping[str, float],
) -> None:
    """Size ``diff_drive.xml`` to ``system``'s wheels and axle and the footprint."""
    r0 = system.wheel_radius
    r = r0 * scales["wheel_radius_scale"]
    half_track = 0.5 * system.axle_length * scales["track_scale"]
    mass_scale = scales["mass_scale"]
    area, half_width, centre, front, rear = _chassis(footprint)
    mass = AREAL_DENSITY * area
    wheel_mass = WHEEL_MASS_RATIO * mass
    total = mass + 2 * wheel_mass
    kv = total * r0 * r0 / (2.0 * DRIVE_TIME_CONSTANT)

    height = HEIGHT_RATIO * half_width
    z_centre = -r + CLEARANCE_RATIO * r + 0.5 * height
    base = spec.body("base")
    base.pos = [0.0, 0.0, r]
    chassis = spec.geom("chassis")
    if isinstance(footprint, DiscFootprint):
        chassis.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        chassis.size = [half_width, 0.5 * height, 0.0]
        inertia_xy = mass * (3 * half_width**2 + height**2) / 12.0
        inertia = [inertia_xy, inertia_xy, 0.5 * mass * half_width**2]
    else:
        chassis.type = mujoco.mjtGeom.mjGEOM_BOX
        chassis.size = [0.5 * footprint.length, half_width, 0.5 * height]
        sq = np.array([footprint.length, footprint.width, height]) ** 2
        inertia = list(mass * (sq.sum() - sq) / 12.0)
    chassis.pos = [centre, 0.0, z_centre]
    caster_x = CASTER_REACH * front
    base.mass = mass * mass_scale
    base.ipos = [COM_RATIO * caster_x, 0.0, z_centre]
    base.inertia = [mass_scale * i for i in inertia]
    rc = CASTER_RADIUS_RATIO * r0
    caster = spec.geom("caster")
    caster.size = [rc, 0.0, 0.0]
    caster.pos = [caster_x, 0.0, -r + rc]
    bumper = spec.geom("bumper")
    bumper.size = [rc, 0.0, 0.0]
    bumper.pos = [-CASTER_REACH * rear, 0.0, -r + rc + BUMPER_GAP_RATIO * r0]

    for side, sign in (("l", 1.0), ("r", -1.0)):
        name = f"wheel_{side}"
        spec.body(name).pos = [0.0, sign * half_track, 0.0]
        spec.geom(name).size = [r, 0.0, 0.0]
        visual = spec.geom(f"{name}_visual")
        visual.size = [r, 0.3 * r, 0.0]
        visual.mass = wheel_mass * mass_scale
        spec.joint(name).damping = [BEARING_DAMPING_RATIO * kv, 0.0, 0.0]
        drive = spec.actuator(f"drive_{side}")
        drive.set_to_velocity(kv=kv)
        torque = 0.5 * total * GRAVITY * r0
        drive.forcerange = [-torque, torque]
        drive.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        w = system.wheel_speed_max
        drive.ctrlrange = [-w, w]


class DiffDriveAdapter(FreeBaseAdapter):
    """Differential drive ↔ ``diff_drive.xml``: x = (x, y, θ), u = (ω_l, ω_r) → servo targets.

    The wheel speeds (rad/s, clipped to ±wheel_speed_max) go straight to the velocity
    servos ``drive_l`` and ``drive_r``.
    """

    asset = "diff_drive"
    plane = "xy"
    _actuators = ("drive_l", "drive_r")
    _wheel = "wheel_l"

    def _rest_joints(self) -> tuple[str, ...]:
        return ("wheel_l", "wheel_r")

    def ctrl(self, u: np.ndarray) -> np.ndarray:
        """Servo targets ``(..., nu)`` for wheel speeds (ω_l, ω_r) ``(..., 2)`` (rad/s)."""
        u = self.system.clip_action(u)
        out = self._zero_ctrl(u)
        out[..., self._ctrl_idx] = u
        return out


DIFF_DRIVE = RobotModel(
    asset="diff_drive",
    geometry_keys=("wheel_radius_scale", "track_scale", "mass_scale"),
    footprint_types=(DiscFootprint, RectangleFootprint),
    default_footprint=diff_drive_footprint,
    build=build_diff_drive,
    adapter=DiffDriveAdapter,
)
