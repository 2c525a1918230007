"""The Scenario: a system model f, a workspace with obstacles, a start, a goal region.

Also the pieces of a scenario's ``[true_world]`` that describe a robot of the user's own:
the MJCF model held in memory with every file it references (:class:`MjcfSource`) and
the adapter table that maps the system's x and u to it (:class:`AdapterSpec`).
"""

from __future__ import annotations

import hashlib
import posixpath
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType

import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import CollisionChecker, GoalRegion, Workspace
from wf_mujoco.scenarios.limits import check_timing
from wf_mujoco.systems import System

STATE_READERS = ("qpos", "qvel", "yaw")
"""How a state component is read from MuJoCo: a joint's qpos, its qvel, or the heading of
a free or ball joint's quaternion (see :mod:`wf_mujoco.scenarios.loader`)."""


@dataclass(frozen=True)
class StateMap:
    """One state component of the system and where it lives in MuJoCo.

    Attributes:
        component: the state component's name (``system.state_names``).
        reader: one of :data:`STATE_READERS`.
        joint: the MJCF joint it reads.
        index: the component of the joint's qpos (qvel) for ``qpos``/``qvel``; None for a
            hinge or slide joint's one value, and for ``yaw``.
    """

    component: str
    reader: str
    joint: str
    index: int | None = None

    def __str__(self) -> str:
        suffix = "" if self.index is None else f"[{self.index}]"
        return f"{self.reader}:{self.joint}{suffix}"


@dataclass(frozen=True)
class ActuatorMap:
    """One MJCF actuator driven by one action component: ``ctrl = scale * u + offset``.

    Attributes:
        name: the MJCF actuator.
        action: the component of u (``system.action_names``), or None for a constant
            ``ctrl = offset``.
        scale, offset: the affine map from the (clipped) action to ``ctrl``.
    """

    name: str
    action: str | None
    scale: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class AdapterSpec:
    """A ``[true_world.adapter]`` table: how a system's x and u meet a user's MJCF robot.

    Attributes:
        base: the robot's root body (a child of ``<worldbody>``); its subtree is the
            robot (contacts with obstacles, mass mismatch, sensors at its ``imu`` site).
        state: one :class:`StateMap` per state component, in the system's order.
        actuators: the driven actuators; the others get ``ctrl = 0``.
    """

    base: str
    state: tuple[StateMap, ...]
    actuators: tuple[ActuatorMap, ...]

    def check(self, system: System) -> None:
        """ConfigError unless the table maps every state and action component of ``system``."""
        names = [m.component for m in self.state]
        if names != list(system.state_names):
            raise ConfigError(
                f"the adapter maps the state components {names} but {system.name!r} has "
                f"{list(system.state_names)}; give one [true_world.adapter.state] entry each",
                key="true_world.adapter.state",
            )
        driven = {a.action for a in self.actuators}
        for a in self.actuators:
            if a.action is not None and a.action not in system.action_names:
                raise ConfigError(
                    f"actuator {a.name!r} is driven by {a.action!r}, which is not an action "
                    f"component of {system.name!r} ({', '.join(system.action_names)})",
                    key="true_world.adapter.actuators",
                )
        for action in system.action_names:
            if action not in driven:
                raise ConfigError(
                    f"the action component {action!r} drives no actuator; add a "
                    f"[[true_world.adapter.actuators]] table with action = {action!r}",
                    key="true_world.adapter.actuators",
                )


class MjcfSource:
    """An MJCF model and every file it references (includes, meshes, textures), in memory.

    Args:
        path: the model's posix path relative to the scenario's directory.
        files: posix paths relative to the scenario's directory → contents; holds
            ``path`` itself and everything it references.
        location: where the model is, for messages (the scenario's directory joined
            with ``path``).
    """

    def __init__(self, path: str, files: Mapping[str, bytes], location: str | None = None):
        if path not in files:
            raise ConfigError(f"the MJCF files do not hold the model {path!r} itself")
        self.path = path
        self.files: Mapping[str, bytes] = MappingProxyType(dict(sorted(files.items())))
        self.location = location or path

    @cached_property
    def digest(self) -> str:
        """sha256 (hex) over every file's path and contents."""
        h = hashlib.sha256()
        for name, data in self.files.items():
            h.update(f"{len(name)}:{name}:{len(data)}:".encode())
            h.update(data)
        return h.hexdigest()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MjcfSource):
            return NotImplemented
        return self.path == other.path and self.digest == other.digest

    def __hash__(self) -> int:
        return hash((self.path, self.digest))

    def __repr__(self) -> str:
        return f"<MjcfSource {self.location!r}, {len(self.files)} files>"

    def __reduce__(self):
        # A mapping proxy does not pickle; scenarios are pickled for Dask workers.
        return (type(self), (self.path, dict(self.files), self.location))

    @property
    def xml(self) -> str:
        """The model's MJCF text."""
        try:
            return self.files[self.path].decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ConfigError(
                f"the MJCF is not UTF-8 text ({exc.reason} at byte {exc.start}); save it as UTF-8",
                source=self.location,
            ) from None

    def references(self) -> dict[str, bytes]:
        """The referenced files keyed as MuJoCo asks for them: relative to the model's
        directory (MuJoCo resolves includes and assets from the main file's directory)."""
        here = posixpath.dirname(self.path) or "."
        return {
            posixpath.relpath(name, here): data
            for name, data in self.files.items()
            if name != self.path
        }


@dataclass(frozen=True)
class TrueWorldSettings:
    """Settings of the MuJoCo "true world" that executes plans for this scenario.

    Attributes:
        physics_dt: MuJoCo integration step [s].
        control_period: time a control is held [s]; a whole number of physics steps.
        horizon: the longest a rollout may run [s].
        model: where the MJCF file of the robot is (for messages and records), or None
            for the system's template in ``assets/``. Without ``adapter`` it replaces
            the template and must have the template's element names.
        mjcf: the MJCF and the files it references, read when the scenario was loaded
            (the world is built from these, never from the disk); None: read ``model``
            from the disk when building the world.
        adapter: the ``[true_world.adapter]`` table of a robot of the user's own, or None.
    """

    physics_dt: float = 0.002
    control_period: float = 0.05
    horizon: float = 60.0
    model: str | None = None
    mjcf: MjcfSource | None = field(default=None, repr=False)
    adapter: AdapterSpec | None = None

    def __post_init__(self) -> None:
        # The ranges of wf_mujoco.scenarios.limits, for settings built in code too.
        check_timing(self.physics_dt, self.control_period, self.horizon)
        ratio = self.control_period / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ConfigError(
                f"control_period {self.control_period} s is not a whole number of physics "
                f"steps of {self.physics_dt} s ({ratio:.4g} steps); choose e.g. "
                f"control_period = {max(1, round(ratio)) * self.physics_dt:g}",
            )
        if self.adapter is not None and self.model is None and self.mjcf is None:
            raise ConfigError(
                'an adapter table needs the robot\'s MJCF: add model = "my_robot.xml" to '
                "[true_world]",
                key="true_world.adapter",
            )

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period / self.physics_dt)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A planning problem on a simplified model, and how its true world is set up.

    Attributes:
        name: the scenario's name (the file stem for library scenarios).
        system: the simplified model x' = f(x, u).
        workspace: 2-D bounds and obstacles; obstacles are lifted into X (Fig. 4).
        checker: the collision checker of the robot's footprint in the workspace.
        start: initial state x_I, shape (n,).
        goal: the goal region X_G.
        true_world: MuJoCo settings.
        sensors: the robot's sensors (a :class:`~wf_mujoco.scenarios.sensors.SensorSuite`),
            or None for the true world's defaults.
        description: one paragraph for people.
        tags: labels such as "smoke" or "reversing".
        source: where the scenario was loaded from.
    """

    name: str
    system: System
    workspace: Workspace
    checker: CollisionChecker
    start: np.ndarray
    goal: GoalRegion
    true_world: TrueWorldSettings = field(default_factory=TrueWorldSettings)
    sensors: object | None = None
    description: str = ""
    tags: tuple[str, ...] = ()
    source: str = "<memory>"

    @property
    def footprint(self):
        """The robot's footprint (its shape in the plane)."""
        return self.checker.footprint

    def is_free(self, states: np.ndarray) -> np.ndarray:
        """Whether each state is collision-free and inside the workspace.

        Args:
            states: (..., n) states; velocity components are ignored (Fig. 4).

        Returns:
            (...) boolean array.
        """
        return self.checker.is_free(states)

    def in_goal(self, states: np.ndarray) -> np.ndarray:
        """Whether each (..., n) state lies in the goal region; returns (...) booleans."""
        return self.goal.contains(states)

    @cached_property
    def summary(self) -> str:
        """A one-line description for listings."""
        sys_ = self.system
        return (
            f"{self.name}: {sys_.name} (n={sys_.state_dim}, m={sys_.action_dim}), "
            f"{len(self.workspace.obstacles)} obstacles"
        )
