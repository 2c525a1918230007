"""Robots without wheels on slide joints: the lander (eq. (4)) and the puck (double integrator)."""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import DiscFootprint, RectangleFootprint
from wf_mujoco.sim._robot_common import (
    BoundAdapter,
    RobotModel,
    actuator_index,
    joint_dofs,
    joint_qpos,
)
from wf_mujoco.sim.base import BoundIndices
from wf_mujoco.systems import DoubleIntegrator, Lander

THRUST_TIME_CONSTANT = 0.05
"""Time constant (s) of the thrusters' first-order lag."""
LANDER_DEPTH_RATIO = 0.6
"""The lander's extent across the x–z plane (y) / its width (x)."""
PUCK_MASS = 1.0
"""Nominal puck mass (kg): the force the adapter commands is PUCK_MASS · u."""
PUCK_HALF_HEIGHT = 0.05
"""Half the puck's thickness (m)."""
PUCK_HOVER = 0.01
"""Gap (m) between the puck and the floor: an air-hockey puck, frictionless by never touching."""


def lander_footprint(system: Lander) -> RectangleFootprint:
    """The default lander: 1.0 m wide (x), 0.8 m tall (z), centred on its reference point."""
    return RectangleFootprint(1.0, 0.8)


def puck_footprint(system: DoubleIntegrator) -> DiscFootprint:
    """The default puck: a disc of radius 0.2 m."""
    return DiscFootprint(0.2)


def build_lander(
    spec: mujoco.MjSpec,
    system: Lander,
    footprint: RectangleFootprint,
    scales: Mapping[str, float],
) -> None:
    """Size ``lander.xml`` to the footprint (width along x, height along z) and eq. (4)'s params.

    The hull fills the upper part of the rectangle, two legs reach its bottom corners;
    thrust magnitudes are the actuators' gains, gravity is the system's.
    """
    width, height = footprint.length, footprint.width
    depth = LANDER_DEPTH_RATIO * width
    spec.option.gravity = [0.0, 0.0, -system.gravity]
    base = spec.body("base")
    mass = system.mass * scales["mass_scale"]
    base.mass = mass
    sq = np.array([width, depth, height]) ** 2
    base.inertia = list(mass * (sq.sum() - sq) / 12.0)
    hull = spec.geom("hull")
    hull.size = [0.3 * width, 0.5 * depth, 0.25 * height]
    hull.pos = [0.0, 0.0, 0.2 * height]
    leg_radius = 0.03 * height
    for name, sign in (("leg_left", -1.0), ("leg_right", 1.0)):
        leg = spec.geom(name)
        leg.size = [leg_radius, 0.0, 0.0]
        leg.fromto = [
            sign * 0.25 * width,
            0.0,
            0.0,
            sign * 0.44 * width,
            0.0,
            -0.5 * height + leg_radius,
        ]
    spec.site("thruster_left").pos = [-0.3 * width, 0.0, 0.2 * height]
    spec.site("thruster_right").pos = [0.3 * width, 0.0, 0.2 * height]
    spec.site("thruster_up").pos = [0.0, 0.0, -0.05 * height]
    for name, thrust in (
        ("thrust_left", system.thrust_left),
        ("thrust_right", system.thrust_right),
        ("thrust_up", system.thrust_up),
    ):
        actuator = spec.actuator(name)
        actuator.gainprm[0] = thrust
        actuator.dynprm[0] = THRUST_TIME_CONSTANT


def build_puck(
    spec: mujoco.MjSpec,
    system: DoubleIntegrator,
    footprint: DiscFootprint | RectangleFootprint,
    scales: Mapping[str, float],
) -> None:
    """Size ``puck.xml`` to the footprint; mass PUCK_MASS, force range PUCK_MASS · accel_max."""
    if system.dim != 2:
        raise ConfigError(
            f"the puck model moves in the plane and needs a double integrator with dim=2; "
            f"got dim={system.dim}"
        )
    geom = spec.geom("puck")
    if isinstance(footprint, DiscFootprint):
        geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        geom.size = [footprint.radius, PUCK_HALF_HEIGHT, 0.0]
        geom.pos = [0.0, 0.0, 0.0]
    else:
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = [0.5 * footprint.length, 0.5 * footprint.width, PUCK_HALF_HEIGHT]
        geom.pos = [footprint.offset, 0.0, 0.0]
    geom.mass = PUCK_MASS * scales["mass_scale"]
    spec.body("base").pos = [0.0, 0.0, PUCK_HALF_HEIGHT + PUCK_HOVER]
    force = PUCK_MASS * system.accel_max
    for name in ("force_x", "force_y"):
        spec.actuator(name).ctrlrange = [-force, force]


class SlideAdapter(BoundAdapter):
    """x = (positions of the slide joints, their velocities); subclasses map u to ctrl."""

    _joints: tuple[str, ...] = ()
    _actuators: tuple[str, ...] = ()

    def required_names(self) -> dict[str, tuple[str, ...]]:
        return {"joint": self._joints, "actuator": self._actuators}

    def bind(self, model: mujoco.MjModel) -> None:
        qpos = {j: joint_qpos(model, j) for j in self._joints}
        qvel = {j: joint_dofs(model, j) for j in self._joints}
        ctrl = {a: actuator_index(model, a) for a in self._actuators}
        self.indices = BoundIndices(qpos=qpos, qvel=qvel, ctrl=ctrl)
        self._q = np.concatenate([qpos[j] for j in self._joints])
        self._v = np.concatenate([qvel[j] for j in self._joints])
        self._ctrl_idx = np.array([ctrl[a] for a in self._actuators], dtype=int)
        self._nu = model.nu

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, x: np.ndarray) -> None:
        """Set the slide positions and velocities from x ``(..., 2d)``."""
        x = self._state(x)
        d = len(self._joints)
        qpos[..., self._q] = x[..., :d]
        qvel[..., self._v] = x[..., d:]

    def get_state(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """x ``(..., 2d)``: the slide positions (m), then their velocities (m/s)."""
        self._require_bound()
        return np.concatenate([qpos[..., self._q], qvel[..., self._v]], axis=-1)


class LanderAdapter(SlideAdapter):
    """Lander ↔ ``lander.xml``: x = (x, z, vx, vz) from ``slide_x``/``slide_z``.

    u = (u_l, u_r, u_u) ∈ [0, 1]³ (clipped) are the throttles of ``thrust_left``,
    ``thrust_right``, ``thrust_up``; each thruster's force lags its throttle with time
    constant THRUST_TIME_CONSTANT, so MuJoCo's ``act`` holds the thrust state.
    """

    asset = "lander"
    plane = "xz"
    _joints = ("slide_x", "slide_z")
    _actuators = ("thrust_left", "thrust_right", "thrust_up")

    def ctrl(self, u: np.ndarray) -> np.ndarray:
        """Throttles ``(..., nu)`` for u ``(..., 3)``."""
        u = self.system.clip_action(u)
        out = self._zero_ctrl(u)
        out[..., self._ctrl_idx] = u
        return out


class PuckAdapter(SlideAdapter):
    """Double integrator ↔ ``puck.xml``: x = (x, y, vx, vy), u (m/s²) → force PUCK_MASS · u (N)."""

    asset = "puck"
    plane = "xy"
    _joints = ("slide_x", "slide_y")
    _actuators = ("force_x", "force_y")

    def ctrl(self, u: np.ndarray) -> np.ndarray:
        """Forces ``(..., nu)`` (N) for accelerations u ``(..., 2)`` clipped to ±accel_max."""
        u = self.system.clip_action(u)
        out = self._zero_ctrl(u)
        out[..., self._ctrl_idx] = PUCK_MASS * u
        return out


LANDER = RobotModel(
    asset="lander",
    geometry_keys=("mass_scale",),
    footprint_types=(RectangleFootprint,),
    default_footprint=lander_footprint,
    build=build_lander,
    adapter=LanderAdapter,
)

PUCK = RobotModel(
    asset="puck",
    geometry_keys=("mass_scale",),
    footprint_types=(DiscFootprint, RectangleFootprint),
    default_footprint=puck_footprint,
    build=build_puck,
    adapter=PuckAdapter,
)
