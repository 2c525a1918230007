"""Pieces shared by the robot models: the model record, MJCF loading, frames, name
lookups, scale checks."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from wf_mujoco import resources
from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError, unknown_keys
from wf_mujoco.geometry import Footprint
from wf_mujoco.scenarios.base import MjcfSource
from wf_mujoco.sim.base import Adapter, BoundIndices
from wf_mujoco.systems import System
from wf_mujoco.systems.base import real_param

GRAVITY = 9.81
"""Standard gravity (m/s²) of the ground robots' templates."""

OBSTACLE_BIT = 1
"""Contact bit (contype/conaffinity value) of obstacles: MuJoCo's default, kept by the scene."""

GROUND_BIT = 4
"""Contact bit of the ground: the floor has it, and wheels have nothing else."""


@dataclass(frozen=True)
class RobotModel:
    """How one family of systems becomes a MuJoCo model.

    Registered by template name in :data:`wf_mujoco.sim.robots.ROBOTS`; a System names
    its template in its ``robot`` class attribute.

    Attributes:
        asset: the MJCF template in ``assets/``.
        geometry_keys: the multiplicative overrides :func:`build` accepts.
        footprint_types: the footprint classes the chassis can be sized to.
        default_footprint: the footprint used when none is given.
        build: edits the template spec in place for a system, a footprint and the scales.
        adapter: the adapter of a system instance.
    """

    asset: str
    geometry_keys: tuple[str, ...]
    footprint_types: tuple[type[Footprint], ...]
    default_footprint: Callable[[Any], Footprint]
    build: Callable[[mujoco.MjSpec, Any, Any, Mapping[str, float]], None]
    adapter: Callable[[Any], Adapter]


def one_line(exc: BaseException) -> str:
    """MuJoCo's (multi-line) message on one line."""
    return "; ".join(part.strip() for part in str(exc).splitlines() if part.strip())


def load_spec(
    mjcf: MjcfSource | str | os.PathLike | None, asset: str | None = None
) -> tuple[mujoco.MjSpec, str]:
    """The editable spec of an MJCF and where it came from, for messages.

    ``mjcf``: a :class:`~wf_mujoco.scenarios.base.MjcfSource` (compiled from memory: its
    includes through a MuJoCo VFS, its assets through ``spec.assets``, so nothing is read
    from the disk), a path, or None for the template ``asset`` in ``assets/``.
    Invalid MJCF raises a one-line ConfigError with MuJoCo's message and the file.
    """
    if isinstance(mjcf, MjcfSource):
        source = mjcf.location
    elif mjcf is None:
        source = f"assets/{asset}.xml"
    else:
        source = os.fspath(mjcf)
    try:
        if isinstance(mjcf, MjcfSource):
            files = mjcf.references()
            vfs = mujoco.MjVfs()
            for name, data in files.items():
                vfs[name] = data
            try:
                spec = mujoco.MjSpec.from_string(mjcf.xml, vfs=vfs)
            finally:
                vfs.close()
            # Meshes and textures are read when compiling: the spec keeps them with it.
            spec.assets = files
        elif mjcf is None:
            spec = mujoco.MjSpec.from_string(resources.asset_xml(asset))
        else:
            spec = mujoco.MjSpec.from_file(source)
    except ValueError as exc:
        raise ConfigError(f"invalid MJCF: {one_line(exc)}", source=source) from None
    return spec, source


class CheckedSpec:
    """An MjSpec whose lookups by name (``body``, ``geom``, ``joint``, ``site``,
    ``actuator``) raise a one-line ConfigError naming the element, its kind and the file
    instead of returning None; everything else is the spec's.

    Args:
        spec: the spec the builder edits.
        source: the MJCF file, for messages.
        fix: what to do about a missing element, for messages.
    """

    _KINDS = ("body", "geom", "joint", "site", "actuator")

    def __init__(self, spec: mujoco.MjSpec, source: str, fix: str):
        self._spec, self._source, self._fix = spec, source, fix

    def __getattr__(self, name: str) -> Any:
        return getattr(self._spec, name)

    def find(self, kind: str, name: str) -> Any:
        """The element ``name`` of ``kind``; ConfigError when the MJCF has none."""
        element = getattr(self._spec, kind)(name)
        if element is None:
            raise ConfigError(
                f"the MJCF has no {kind} named {name!r}; {self._fix}", source=self._source
            )
        return element

    def body(self, name: str) -> Any:
        return self.find("body", name)

    def geom(self, name: str) -> Any:
        return self.find("geom", name)

    def joint(self, name: str) -> Any:
        return self.find("joint", name)

    def site(self, name: str) -> Any:
        return self.find("site", name)

    def actuator(self, name: str) -> Any:
        return self.find("actuator", name)


def check_scales(
    system: System, allowed: tuple[str, ...], geometry: Mapping[str, float] | None
) -> dict[str, float]:
    """Every key of ``allowed`` mapped to its scale (1.0 unless ``geometry`` overrides it).

    Raises ConfigError for a key outside ``allowed`` (naming the allowed ones) and for a
    scale that is not a finite number > 0.
    """
    given = dict(geometry or {})
    unknown_keys(given, allowed, section=f"geometry of {system.name!r}")
    scales = dict.fromkeys(allowed, 1.0)
    for key, value in given.items():
        scales[key] = real_param(key, value, low=0.0)
    return scales


def yaw_of_quat(quat: np.ndarray, turn: np.ndarray | float = 0.0) -> np.ndarray:
    """Heading (rad) of the x axis of frame ``R(quat) · Rz(turn)`` projected on the ground.

    ``quat`` ``(..., 4)`` is MuJoCo's (w, x, y, z); ``turn`` (rad) broadcasts to ``(...)``.
    With ``turn = 0`` this is the body's yaw; a chain of vertical hinges adds its angles
    to ``turn``. Result in (−π, π].
    """
    w, x, y, z = (quat[..., i] for i in range(4))
    r00, r01 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z)
    r10, r11 = 2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z)
    c, s = np.cos(turn), np.sin(turn)
    return np.arctan2(r10 * c + r11 * s, r00 * c + r01 * s)


def quat_of_yaw(theta: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions ``(..., 4)`` of rotations by ``theta`` ``(...)`` (rad) about world z."""
    half = 0.5 * np.asarray(theta, dtype=float)
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), zero, zero, np.sin(half)], axis=-1)


def _named(model: mujoco.MjModel, kind: str, name: str) -> Any:
    try:
        return getattr(model, kind)(name)
    except KeyError:
        raise ConfigError(
            f"the MuJoCo model has no {kind} named {name!r}; build it with "
            "wf_mujoco.sim.robots.robot_spec for this system"
        ) from None


def joint_type(model: mujoco.MjModel, name: str) -> int:
    """The ``mjtJoint`` type of joint ``name``."""
    return int(_named(model, "joint", name).type[0])


_QPOS_WIDTH = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}
_DOF_WIDTH = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3}


def joint_qpos(model: mujoco.MjModel, name: str) -> np.ndarray:
    """The ``qpos`` addresses of joint ``name`` (7 for a free joint, 1 for a hinge or slide)."""
    joint = _named(model, "joint", name)
    width = _QPOS_WIDTH.get(int(joint.type[0]), 1)
    return np.arange(joint.qposadr[0], joint.qposadr[0] + width)


def joint_dofs(model: mujoco.MjModel, name: str) -> np.ndarray:
    """The ``qvel`` addresses of joint ``name`` (6 for a free joint, 1 for a hinge or slide)."""
    joint = _named(model, "joint", name)
    width = _DOF_WIDTH.get(int(joint.type[0]), 1)
    return np.arange(joint.dofadr[0], joint.dofadr[0] + width)


def actuator_index(model: mujoco.MjModel, name: str) -> int:
    """The ``ctrl`` index of actuator ``name``."""
    return int(_named(model, "actuator", name).id)


def rest_height(model: mujoco.MjModel, wheel: str) -> float:
    """Height (m) of the base origin when collision wheel ``wheel`` (a sphere) rests on z = 0.

    The wheel body hangs from the base at the same height, so this is its radius minus
    its body's z offset.
    """
    geom = _named(model, "geom", wheel)
    return float(geom.size[0] - model.body_pos[geom.bodyid[0], 2])


class BoundAdapter(Adapter):
    """Adapter plumbing: the system, the bound flag, and a zero ``ctrl`` of the model's size."""

    def __init__(self, system: System):
        self.system = system
        self.system_name = system.name
        self._nu: int | None = None

    def _require_bound(self) -> int:
        if self._nu is None:
            raise RuntimeError(f"{type(self).__name__}.bind(model) must be called first")
        return self._nu

    def _zero_ctrl(self, u: np.ndarray) -> np.ndarray:
        return np.zeros((*u.shape[:-1], self._require_bound()))

    def _state(self, x: np.ndarray) -> np.ndarray:
        self._require_bound()
        return self.system.check_state(x)


class FreeBaseAdapter(BoundAdapter):
    """A ground robot whose ``base`` rides a free joint ``root``: pose (x, y, θ) in the plane.

    Subclasses name the joints x does not determine (:meth:`_rest_joints`), the actuators
    (``_actuators``, in the order ``ctrl`` fills them) and a collision wheel that fixes the
    resting height (``_wheel``), and implement :meth:`ctrl`.
    """

    _actuators: tuple[str, ...] = ()
    _wheel: str = ""

    def __init__(self, system: System):
        super().__init__(system)
        self.indices: BoundIndices | None = None

    def _rest_joints(self) -> tuple[str, ...]:
        """Joints that x does not determine, set to rest (zero) by :meth:`set_state`."""
        return ()

    def required_names(self) -> dict[str, tuple[str, ...]]:
        return {
            "joint": ("root", *self._rest_joints()),
            "actuator": self._actuators,
            "geom": (self._wheel,),
        }

    def bind(self, model: mujoco.MjModel) -> None:
        rest = self._rest_joints()
        joints = ("root", *rest)
        qpos = {j: joint_qpos(model, j) for j in joints}
        qvel = {j: joint_dofs(model, j) for j in joints}
        ctrl = {a: actuator_index(model, a) for a in self._actuators}
        self.indices = BoundIndices(qpos=qpos, qvel=qvel, ctrl=ctrl)
        self._root_q, self._root_v = qpos["root"], qvel["root"]
        self._rest_q = np.concatenate([qpos[j] for j in rest]).astype(int)
        self._rest_v = np.concatenate([qvel[j] for j in rest]).astype(int)
        self._ctrl_idx = np.array([ctrl[a] for a in self._actuators], dtype=int)
        self._height = rest_height(model, self._wheel)
        self._nu = model.nu

    def _set_pose(self, qpos: np.ndarray, qvel: np.ndarray, x: np.ndarray) -> None:
        root = self._root_q
        qpos[..., root[0]] = x[..., 0]
        qpos[..., root[1]] = x[..., 1]
        qpos[..., root[2]] = self._height
        qpos[..., root[3:7]] = quat_of_yaw(x[..., 2])
        qpos[..., self._rest_q] = 0.0
        qvel[..., self._root_v] = 0.0
        qvel[..., self._rest_v] = 0.0

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, x: np.ndarray) -> None:
        """Place the robot at pose x = (x, y, θ) ``(..., 3)``, at rest on its wheels."""
        self._set_pose(qpos, qvel, self._state(x))

    def get_state(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """(x, y, θ) ``(..., 3)`` of the ``base`` origin, θ its yaw in (−π, π]."""
        self._require_bound()
        root = self._root_q
        theta = wrap_angle(yaw_of_quat(qpos[..., root[3:7]]))
        return np.stack([qpos[..., root[0]], qpos[..., root[1]], theta], axis=-1)
