"""A robot of the user's own: any MJCF and an adapter table as the true world of any f.

The adapter table (``[true_world.adapter]``, documented in
:mod:`wf_mujoco.scenarios.loader`, parsed into a
:class:`~wf_mujoco.scenarios.base.AdapterSpec`) names the robot's root body, where each
state component of the system lives in MuJoCo (a joint's qpos or qvel component, or the
heading of a free or ball joint), and which action component drives each actuator
(``ctrl = scale * u + offset``).

:func:`build_custom` makes the MJCF follow the conventions the scene, the sensors and
the mismatch find the robot by (:mod:`wf_mujoco.sim.base`): the root body is renamed
``base`` (with every reference to it), and gets a site ``imu`` at its origin if it has
none. Its subtree is the robot: the world's contact sensors report its geoms touching
obstacles, and ``mass_scale`` scales its bodies. Every element the table names is looked
up before compiling, so a missing one is a one-line ConfigError naming it, its kind and
the file.
"""

from __future__ import annotations

import mujoco
import numpy as np

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.scenarios.base import AdapterSpec, StateMap
from wf_mujoco.sim._robot_common import BoundAdapter, quat_of_yaw, yaw_of_quat
from wf_mujoco.sim.base import BoundIndices
from wf_mujoco.systems import System

ROBOT_BODY = "base"
"""The name the robot's root body gets (the scene, the sensors and mismatch find it so)."""

_J = mujoco.mjtJoint
_QPOS_WIDTH = {int(_J.mjJNT_FREE): 7, int(_J.mjJNT_BALL): 4}
_DOF_WIDTH = {int(_J.mjJNT_FREE): 6, int(_J.mjJNT_BALL): 3}
_QUAT_OFFSET = {int(_J.mjJNT_FREE): 3, int(_J.mjJNT_BALL): 0}
_JOINT_KIND = {
    int(_J.mjJNT_FREE): "free",
    int(_J.mjJNT_BALL): "ball",
    int(_J.mjJNT_SLIDE): "slide",
    int(_J.mjJNT_HINGE): "hinge",
}
_BODY_TYPES = (int(mujoco.mjtObj.mjOBJ_BODY), int(mujoco.mjtObj.mjOBJ_XBODY))


def _error(message: str, source: str) -> ConfigError:
    return ConfigError(message, source=source)


def _width(joint_type: int, reader: str) -> int:
    table = _DOF_WIDTH if reader == "qvel" else _QPOS_WIDTH
    return table.get(joint_type, 1)


def _check_reader(m: StateMap, joint_type: int, source: str) -> None:
    """ConfigError unless reader ``m`` can read a joint of ``joint_type``."""
    kind = _JOINT_KIND.get(joint_type, "unknown")
    if m.reader == "yaw":
        if joint_type not in _QUAT_OFFSET:
            raise _error(
                f"state component {m.component!r} = {str(m)!r}: joint {m.joint!r} is a {kind} "
                f'joint; yaw reads a free or ball joint, use "qpos:{m.joint}" for a hinge',
                source,
            )
        return
    width = _width(joint_type, m.reader)
    if m.index is None and width > 1:
        raise _error(
            f"state component {m.component!r} = {str(m)!r}: joint {m.joint!r} is a {kind} "
            f"joint with {width} {m.reader} values; pick one with {m.reader}:{m.joint}[i]",
            source,
        )
    if m.index is not None and m.index >= width:
        raise _error(
            f"state component {m.component!r} = {str(m)!r}: joint {m.joint!r} is a {kind} "
            f"joint with {width} {m.reader} values, indices 0..{width - 1}",
            source,
        )


def _rename_body(spec: mujoco.MjSpec, old: str, new: str) -> None:
    """Rename body ``old`` to ``new`` and every reference to it by name.

    MjSpec refers to elements by name, so a rename alone would leave the user's own
    sensors, exclusions, welds, body actuators and tracking cameras pointing at nothing.
    """
    spec.body(old).name = new
    for sensor in spec.sensors:
        if int(sensor.objtype) in _BODY_TYPES and sensor.objname == old:
            sensor.objname = new
        if int(sensor.reftype) in _BODY_TYPES and sensor.refname == old:
            sensor.refname = new
    for exclude in spec.excludes:
        if exclude.bodyname1 == old:
            exclude.bodyname1 = new
        if exclude.bodyname2 == old:
            exclude.bodyname2 = new
    for eq in spec.equalities:
        if int(eq.objtype) in _BODY_TYPES:
            if eq.name1 == old:
                eq.name1 = new
            if eq.name2 == old:
                eq.name2 = new
    for actuator in spec.actuators:
        if actuator.trntype == mujoco.mjtTrn.mjTRN_BODY and actuator.target == old:
            actuator.target = new
    for element in [*spec.cameras, *spec.lights]:
        if element.targetbody == old:
            element.targetbody = new


def build_custom(spec: mujoco.MjSpec, system: System, table: AdapterSpec, source: str) -> None:
    """Check a user's MJCF against its adapter table and give it the robot conventions.

    In place: the root body ``table.base`` becomes ``base`` and gets a site ``imu`` at its
    origin unless it has one. ``source`` is the MJCF file, for messages.

    Raises:
        ConfigError: the table does not fit the system, or the MJCF lacks an element the
            table names (one line naming it, its kind and the file), or a joint cannot be
            read as the table says.
    """
    try:
        table.check(system)
    except ConfigError as exc:
        raise ConfigError(exc.detail, source=source, key=exc.key) from None
    body = spec.body(table.base)
    if body is None:
        raise _error(
            f"the MJCF has no body named {table.base!r} (the adapter's base); name the "
            "robot's root body in [true_world.adapter] base",
            source,
        )
    if body.parent is None or body.parent.name != spec.worldbody.name:
        raise _error(
            f"body {table.base!r} (the adapter's base) is inside body {body.parent.name!r}; "
            "base must be the robot's root body, a child of <worldbody>",
            source,
        )
    if table.base != ROBOT_BODY and spec.body(ROBOT_BODY) is not None:
        raise _error(
            f"the MJCF has a body named {ROBOT_BODY!r} that is not the adapter's base "
            f"{table.base!r}; rename it (the robot's root body becomes {ROBOT_BODY!r})",
            source,
        )
    for m in table.state:
        joint = spec.joint(m.joint)
        if joint is None:
            raise _error(
                f"the MJCF has no joint named {m.joint!r} (state component {m.component!r} "
                f"= {str(m)!r}); name one of the robot's joints",
                source,
            )
        _check_reader(m, int(joint.type), source)
    for a in table.actuators:
        if spec.actuator(a.name) is None:
            raise _error(
                f"the MJCF has no actuator named {a.name!r} (in [[true_world.adapter."
                "actuators]]); name one of the MJCF's <actuator> elements",
                source,
            )
    imu = spec.site("imu")
    if imu is not None and imu.parent.name != table.base:
        raise _error(
            f"site 'imu' is on body {imu.parent.name!r}, not on the adapter's base "
            f"{table.base!r}; move it to the base or remove it (one is added at the base's "
            "origin)",
            source,
        )
    if table.base != ROBOT_BODY:
        _rename_body(spec, table.base, ROBOT_BODY)
    if imu is None:
        # Hidden in default renders, like the rangefinder sites.
        body.add_site(name="imu", pos=[0.0, 0.0, 0.0], size=[0.01, 0.0, 0.0], group=4)


def _yaw_quat(theta: np.ndarray, plane: str) -> np.ndarray:
    """Quaternions ``(..., 4)`` of rotations by ``theta`` about the plane's normal."""
    if plane == "xy":
        return quat_of_yaw(theta)
    half = 0.5 * np.asarray(theta, dtype=float)
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), zero, np.sin(half), zero], axis=-1)  # about +y


def _quat_yaw(quat: np.ndarray, plane: str) -> np.ndarray:
    """Heading (rad) of the x axis of ``R(quat)`` ``(..., 4)`` about the plane's normal."""
    if plane == "xy":
        return yaw_of_quat(quat)
    w, x, y, z = (quat[..., i] for i in range(4))
    r00, r20 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * z - w * y)
    return np.arctan2(-r20, r00)  # the sensors' x–z convention: +x tips toward −z


class CustomAdapter(BoundAdapter):
    """A system ↔ a user's MJCF robot, through an adapter table.

    ``set_state`` puts every joint of the robot (the subtree of ``base``) at its MJCF
    reference position ``qpos0`` with zero velocity, then writes the mapped components;
    ``get_state`` reads them back (angle components wrapped to (−π, π]); ``ctrl`` clips u
    to U and sets each listed actuator to ``scale * u[action] + offset``, the others to 0.

    Args:
        system: the simplified model.
        table: its adapter table.
    """

    asset = "custom"

    def __init__(self, system: System, table: AdapterSpec):
        table.check(system)
        super().__init__(system)
        self.table = table
        self.plane = system.plane
        self.indices: BoundIndices | None = None

    def required_names(self) -> dict[str, tuple[str, ...]]:
        return {
            "joint": tuple(dict.fromkeys(m.joint for m in self.table.state)),
            "actuator": tuple(a.name for a in self.table.actuators),
        }

    def bind(self, model: mujoco.MjModel) -> None:
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY)
        if base < 0:
            raise ConfigError(
                f"the MuJoCo model has no body {ROBOT_BODY!r}; build it with "
                "wf_mujoco.sim.robots.robot_spec(..., adapter_spec=...)"
            )
        robot_bodies = model.body_rootid == model.body_rootid[base]
        robot_joints = np.flatnonzero(robot_bodies[model.jnt_bodyid])
        writes: dict[tuple[bool, int], str] = {}
        self._readers: list[tuple[str, np.ndarray]] = []
        qpos_of: dict[str, np.ndarray] = {}
        qvel_of: dict[str, np.ndarray] = {}
        for m in self.table.state:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, m.joint)
            if jid < 0:
                raise ConfigError(f"the MuJoCo model has no joint named {m.joint!r}")
            if jid not in robot_joints:
                raise ConfigError(
                    f"joint {m.joint!r} (state component {m.component!r}) is not in the robot, "
                    f"the subtree of its base body; map the robot's own joints"
                )
            jtype = int(model.jnt_type[jid])
            _check_reader(m, jtype, "the MuJoCo model")
            qadr, vadr = int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid])
            qpos_of[m.joint] = np.arange(qadr, qadr + _width(jtype, "qpos"))
            qvel_of[m.joint] = np.arange(vadr, vadr + _width(jtype, "qvel"))
            if m.reader == "yaw":
                adr = qadr + _QUAT_OFFSET[jtype] + np.arange(4)
            elif m.reader == "qpos":
                adr = np.array([qadr + (m.index or 0)])
            else:
                adr = np.array([vadr + (m.index or 0)])
            for a in adr:
                key = (m.reader == "qvel", int(a))
                if key in writes:
                    raise ConfigError(
                        f"state components {writes[key]!r} and {m.component!r} both map to "
                        f"{m.reader} address {int(a)} of joint {m.joint!r}; map each to its own"
                    )
                writes[key] = m.component
            self._readers.append((m.reader, adr))
        rest_q, rest_v = [np.zeros(0, int)], [np.zeros(0, int)]
        for j in robot_joints:
            jtype = int(model.jnt_type[j])
            rest_q.append(model.jnt_qposadr[j] + np.arange(_width(jtype, "qpos")))
            rest_v.append(model.jnt_dofadr[j] + np.arange(_width(jtype, "qvel")))
        self._rest_q = np.concatenate(rest_q).astype(int)
        self._rest_v = np.concatenate(rest_v).astype(int)
        self._qpos0 = np.array(model.qpos0[self._rest_q], dtype=float)
        ctrl: dict[str, int] = {}
        for a in self.table.actuators:
            aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a.name)
            if aid < 0:
                raise ConfigError(f"the MuJoCo model has no actuator named {a.name!r}")
            ctrl[a.name] = int(aid)
        names = self.system.action_names
        self._ctrl_idx = np.array([ctrl[a.name] for a in self.table.actuators], dtype=int)
        self._action_idx = np.array(
            [-1 if a.action is None else names.index(a.action) for a in self.table.actuators],
            dtype=int,
        )
        self._scale = np.array([a.scale for a in self.table.actuators], dtype=float)
        self._offset = np.array([a.offset for a in self.table.actuators], dtype=float)
        self._angles = np.array(self.system.angle_indices, dtype=int)
        self.indices = BoundIndices(qpos=qpos_of, qvel=qvel_of, ctrl=ctrl)
        self._nu = model.nu

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, x: np.ndarray) -> None:
        """Place the robot at x ``(..., n)``: the mapped components, the rest at ``qpos0``
        and at rest."""
        x = self._state(x)
        qpos[..., self._rest_q] = self._qpos0
        qvel[..., self._rest_v] = 0.0
        for i, (reader, adr) in enumerate(self._readers):
            if reader == "yaw":
                qpos[..., adr] = _yaw_quat(x[..., i], self.plane)
            elif reader == "qpos":
                qpos[..., adr[0]] = x[..., i]
            else:
                qvel[..., adr[0]] = x[..., i]

    def get_state(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """x ``(..., n)`` read from the mapped components, angles wrapped to (−π, π]."""
        self._require_bound()
        parts = []
        for reader, adr in self._readers:
            if reader == "yaw":
                parts.append(_quat_yaw(qpos[..., adr], self.plane))
            elif reader == "qpos":
                parts.append(qpos[..., adr[0]])
            else:
                parts.append(qvel[..., adr[0]])
        x = np.stack(parts, axis=-1).astype(float)
        if self._angles.size:
            x[..., self._angles] = wrap_angle(x[..., self._angles])
        return x

    def ctrl(self, u: np.ndarray) -> np.ndarray:
        """Controls ``(..., nu)``: ``scale * u[action] + offset`` per listed actuator, u
        ``(..., m)`` clipped to U first; 0 for the others."""
        u = self.system.clip_action(u)
        out = self._zero_ctrl(u)
        driven = np.where(self._action_idx >= 0, 1.0, 0.0)
        values = u[..., np.maximum(self._action_idx, 0)] * driven
        out[..., self._ctrl_idx] = self._scale * values + self._offset
        return out
