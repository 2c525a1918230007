"""The true world's interfaces: how a simplified model's x and u meet a MuJoCo model.

Conventions every robot asset in ``assets/`` follows, so that scenes, sensors, mismatch
and adapters can find their parts by name:

- The robot's main body is named ``base``; a site ``imu`` on it sits at the model's
  reference point (the rear-axle midpoint for cars and the trailer's tractor, the axle
  midpoint for the differential drive, the centre for the lander and the puck), with
  the body's x axis pointing forward.
- A floor plane geom named ``floor`` (z = 0) is in the asset, so that it runs standalone.
- Planar robots (cars, diff drive, trailer, puck) move in the world x–y plane; the
  lander moves in the x–z plane (its ``q2`` is the height z, gravity along −z).
- Every robot geom that can touch an obstacle is in geom group 0..2; the scene builder
  puts obstacle and wall geoms in group :data:`OBSTACLE_GROUP` and the goal marker in
  :data:`VISUAL_GROUP` (contype = conaffinity = 0).
- Contact bits: obstacles keep MuJoCo's default contype = conaffinity = 1; the floor
  carries that bit and the ground bit 4; wheels and casters carry only the ground bit, so
  they touch nothing but the floor, and a robot meets obstacles with its chassis (sized
  to the planning footprint) — see :mod:`wf_mujoco.sim.robots`.

A robot of the user's own (any MJCF with a ``[true_world.adapter]`` table) is brought to
these conventions when it is built (:mod:`wf_mujoco.sim._robot_custom`): its root body is
renamed ``base``, gets an ``imu`` site at its origin if it has none, and its geoms meet
obstacles through whatever contact bits the MJCF gives them.

An :class:`Adapter` maps between a system's state x / action u and MuJoCo's
``qpos``/``qvel``/``ctrl``. Its methods take arrays with a leading batch axis, so the same
code serves one ``MjData`` (batch of 1) and a ``mujoco.batch.Batch``'s bound arrays.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import mujoco
import numpy as np

OBSTACLE_GROUP = 3
VISUAL_GROUP = 5


@dataclass(frozen=True)
class BoundIndices:
    """Addresses of an adapter's joints and actuators in one compiled model."""

    qpos: dict[str, np.ndarray]
    qvel: dict[str, np.ndarray]
    ctrl: dict[str, int]


class Adapter(ABC):
    """Maps a system's x and u to and from a MuJoCo model of that system.

    Attributes:
        system_name: the registry name of the simplified model (``"dubins"``, ...).
        asset: the MJCF model name in ``assets/`` (``"car"``, ...), ``"custom"`` for a
            robot of the user's own.
        plane: ``"xy"`` for ground robots, ``"xz"`` for the lander (the system's plane).
    """

    system_name: str
    asset: str
    plane: str = "xy"

    def required_names(self) -> dict[str, tuple[str, ...]]:
        """MJCF element kind (``"joint"``, ``"actuator"``, ...) → the names :meth:`bind`
        looks up, so that a user's MJCF is checked (one line per missing element) before
        it is compiled. None by default."""
        return {}

    @abstractmethod
    def bind(self, model: mujoco.MjModel) -> None:
        """Resolve joint, actuator and body addresses by name in a compiled ``model``.

        Called once per compiled model before the other methods.
        """

    @abstractmethod
    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, x: np.ndarray) -> None:
        """Write states ``x`` ``(B, n)`` into ``qpos`` ``(B, nq)``, ``qvel`` ``(B, nv)`` in place.

        The robot is placed at the pose of x, resting on the floor, with the velocities
        x implies (zero wheel slip); components x does not determine are set to rest.
        Actuator states (``act``, e.g. the lander's thrust lag) are not touched.
        """

    @abstractmethod
    def get_state(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """The system's states ``(B, n)`` read from ``qpos`` ``(B, nq)``, ``qvel`` ``(B, nv)``.

        Headings come from the free joint's quaternion (yaw), wrapped to (−π, π].
        """

    @abstractmethod
    def ctrl(self, u: np.ndarray) -> np.ndarray:
        """MuJoCo controls ``(B, nu)`` for actions ``u`` ``(B, m)`` (clipped to U)."""
