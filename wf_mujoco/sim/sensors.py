"""Simulated sensors: MuJoCo sensor elements, the observation vector y, and its noise.

A :class:`~wf_mujoco.scenarios.sensors.SensorSuite` (part of the scenario, re-exported
here) says which sensors a robot carries. :func:`add_sensors` adds them
to an ``MjSpec`` before compiling (sensors named ``wf_*``, all at the ``imu`` site of body
``base``, see :mod:`wf_mujoco.sim.base`). An :class:`ObservationLayout` binds a suite to a
compiled model and turns ``sensordata`` ``(B, nsensordata)`` into observations y
``(B, dim)`` with named components; a :class:`SensorNoise` corrupts y with Gaussian noise,
biases and dropouts.

Plane conventions (``plane="xy"`` for ground robots, ``"xz"`` for the lander): planar
components are the plane's two world axes (``gps_x``, ``gps_y`` or ``gps_x``, ``gps_z``);
angles are rotations about the plane normal n (+z for ``xy``, +y for ``xz``, right-hand
rule, as MuJoCo's gyro measures them), so in the x–z plane a positive angle tips +x
toward −z. The heading is that angle of the imu's x axis, wrapped to (−π, π].
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import mujoco
import numpy as np

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError, InvalidStateError, UnknownNameError
from wf_mujoco.scenarios.sensors import SensorSuite

__all__ = [
    "SENSOR_GROUPS",
    "Bias",
    "Dropout",
    "GaussianNoise",
    "ObservationLayout",
    "SensorNoise",
    "SensorSuite",
    "add_sensors",
]

# Sensor groups in the order their components appear in y; also the keys of
# ObservationLayout.slices.
SENSOR_GROUPS = (
    "gps",
    "compass",
    "gyro",
    "accelerometer",
    "velocimeter",
    "encoders",
    "rangefinders",
)

# plane -> (first in-plane world axis, second in-plane world axis, normal axis)
_PLANES = {"xy": (0, 1, 2), "xz": (0, 2, 1)}
_AXIS = "xyz"
# Sign of the second in-plane axis in n × x̂: z × x = +y, y × x = −z.
_SIDE = {"xy": 1.0, "xz": -1.0}

_S = mujoco.mjtSensor
_SENSOR_TYPES = {
    "gps": _S.mjSENS_FRAMEPOS,
    "compass": _S.mjSENS_FRAMEXAXIS,
    "gyro": _S.mjSENS_GYRO,
    "accelerometer": _S.mjSENS_ACCELEROMETER,
    "velocimeter": _S.mjSENS_FRAMELINVEL,
}
_SENSOR_NAMES = {
    "gps": "wf_gps",
    "compass": "wf_compass",
    "gyro": "wf_gyro",
    "accelerometer": "wf_accel",
    "velocimeter": "wf_vel",
}
_RANGE_SITE_GROUP = 4  # hidden in default renders


def _check_plane(plane: str) -> None:
    if plane not in _PLANES:
        raise ConfigError(f"unknown plane {plane!r}; use 'xy' (ground robots) or 'xz' (lander)")


def _ray_direction(angle: float, plane: str) -> np.ndarray:
    """Body-frame unit vector ``(3,)``: the x axis rotated by ``angle`` about the plane normal."""
    a1, a2, _ = _PLANES[plane]
    d = np.zeros(3)
    d[a1] = math.cos(angle)
    d[a2] = _SIDE[plane] * math.sin(angle)
    return d


def _z_to(direction: np.ndarray, plane: str) -> np.ndarray:
    """Quaternion ``(4,)`` of a frame whose z axis is ``direction`` (a rangefinder's ray)."""
    normal = np.zeros(3)
    normal[_PLANES[plane][2]] = 1.0
    # Columns x' = n × d, y' = n, z' = d: right-handed, since (n × d) × n = d for d ⟂ n.
    mat = np.column_stack([np.cross(normal, direction), normal, direction])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.reshape(-1))
    return quat


def add_sensors(spec: mujoco.MjSpec, suite: SensorSuite, *, plane: str = "xy") -> None:
    """Add the suite's MuJoCo sensors (and rangefinder sites) to ``spec``, in place.

    Sensors are named ``wf_gps``, ``wf_compass``, ``wf_gyro``, ``wf_accel``, ``wf_vel``,
    ``wf_enc_<joint>`` and ``wf_range_<k>``; the ring's sites are ``wf_range_<k>`` on body
    ``base``, at the imu's height, ``suite.range_start`` out from it.

    Raises:
        ConfigError: the spec has no site ``imu`` on body ``base``, or already has a
            ``wf_*`` sensor (add sensors once per spec).
        UnknownNameError: an encoder joint is not in the spec.
    """
    _check_plane(plane)
    imu = spec.site("imu")
    if imu is None:
        raise ConfigError(
            "the robot model has no site 'imu'; add <site name=\"imu\"/> to body 'base' "
            "at the robot's reference point"
        )
    base = imu.parent
    if base.name != "base":
        raise ConfigError(
            f"site 'imu' is on body {base.name!r}; move it to the robot's main body 'base'"
        )
    existing = {s.name for s in spec.sensors}
    taken = sorted(n for n in existing if n.startswith("wf_"))
    if taken:
        raise ConfigError(
            f"the spec already has sensor {taken[0]!r}; call add_sensors once per spec"
        )
    for joint in suite.encoders:  # checked first, so that an error leaves the spec as it was
        if spec.joint(joint) is None:
            raise UnknownNameError("joint", joint, [j.name for j in spec.joints if j.name])
    site = mujoco.mjtObj.mjOBJ_SITE
    for group, stype in _SENSOR_TYPES.items():
        if getattr(suite, group):
            spec.add_sensor(name=_SENSOR_NAMES[group], type=stype, objtype=site, objname="imu")
    for joint in suite.encoders:
        spec.add_sensor(
            name=f"wf_enc_{joint}",
            type=_S.mjSENS_JOINTPOS,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            objname=joint,
        )
    origin = np.asarray(imu.pos, dtype=float)
    for k, angle in enumerate(suite.ray_angles()):
        d = _ray_direction(float(angle), plane)
        base.add_site(
            name=f"wf_range_{k}",
            pos=origin + suite.range_start * d,
            quat=_z_to(d, plane),
            size=[0.01, 0.0, 0.0],
            group=_RANGE_SITE_GROUP,
        )
        sensor = spec.add_sensor(
            name=f"wf_range_{k}", type=_S.mjSENS_RANGEFINDER, objtype=site, objname=f"wf_range_{k}"
        )
        sensor.intprm[0] = 1 << int(mujoco.mjtRayDataField.mjRAYDATA_DIST)


class ObservationLayout:
    """The named components of the observation vector y for one compiled model.

    Components, in this order (shown for ``plane="xy"``; ``"xz"`` uses ``_z`` for the
    second axis and ``gyro_y``): ``gps_x, gps_y`` (m), ``heading`` (rad, (−π, π]),
    ``gyro_z`` (rad/s), ``accel_x, accel_y`` (m/s², imu frame), ``vel_x, vel_y`` (m/s,
    world frame), ``enc_<joint>`` (rad), ``range_<k>`` (m from the imu; no hit within
    ``range_max`` — MuJoCo's −1 — and hits beyond it both read ``range_max``).

    Attributes:
        suite, plane: what the layout was built from.
        names: component names, ``(dim,)``.
        dim: number of components.
        slices: sensor group (:data:`SENSOR_GROUPS`, present ones only) → slice of y.
        angle_mask: ``(dim,)`` bool, True for angle components (wrapped after noise).
        nsensordata: the model's ``nsensordata``, the width :meth:`read` expects.
    """

    def __init__(self, model: mujoco.MjModel, suite: SensorSuite, *, plane: str = "xy"):
        _check_plane(plane)
        self.suite = suite
        self.plane = plane
        self.nsensordata = int(model.nsensordata)
        a1, a2, n = _PLANES[plane]
        names: list[str] = []
        src: list[int] = []  # sensordata index per direct component, -1 for computed ones
        slices: dict[str, slice] = {}
        self._heading: tuple[int, int, int] | None = None  # (column, x̂ index, side index)
        range_cols: list[int] = []
        range_src: list[int] = []

        def adr(sensor_name: str, stype: mujoco.mjtSensor) -> int:
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, sensor_name)
            if sid < 0 or model.sensor_type[sid] != stype:
                raise ConfigError(
                    f"the model has no {stype.name[7:].lower()} sensor {sensor_name!r}; "
                    "call sensors.add_sensors(spec, suite) before compiling"
                )
            return int(model.sensor_adr[sid])

        def group(name: str, entries: list[tuple[str, int]]) -> None:
            slices[name] = slice(len(names), len(names) + len(entries))
            for comp, index in entries:
                names.append(comp)
                src.append(index)

        if suite.gps:
            g = adr("wf_gps", _SENSOR_TYPES["gps"])
            group("gps", [(f"gps_{_AXIS[a1]}", g + a1), (f"gps_{_AXIS[a2]}", g + a2)])
        if suite.compass:
            c = adr("wf_compass", _SENSOR_TYPES["compass"])
            self._heading = (len(names), c + a1, c + a2)
            group("compass", [("heading", -1)])
        if suite.gyro:
            w = adr("wf_gyro", _SENSOR_TYPES["gyro"])
            group("gyro", [(f"gyro_{_AXIS[n]}", w + n)])
        if suite.accelerometer:
            acc = adr("wf_accel", _SENSOR_TYPES["accelerometer"])
            group(
                "accelerometer",
                [(f"accel_{_AXIS[a1]}", acc + a1), (f"accel_{_AXIS[a2]}", acc + a2)],
            )
        if suite.velocimeter:
            v = adr("wf_vel", _SENSOR_TYPES["velocimeter"])
            group("velocimeter", [(f"vel_{_AXIS[a1]}", v + a1), (f"vel_{_AXIS[a2]}", v + a2)])
        if suite.encoders:
            group(
                "encoders",
                [(f"enc_{j}", adr(f"wf_enc_{j}", _S.mjSENS_JOINTPOS)) for j in suite.encoders],
            )
        if suite.rangefinders:
            entries = []
            for k in range(suite.rangefinders):
                range_cols.append(len(names) + k)
                range_src.append(adr(f"wf_range_{k}", _S.mjSENS_RANGEFINDER))
                entries.append((f"range_{k}", -1))
            group("rangefinders", entries)

        self.names: tuple[str, ...] = tuple(names)
        self.dim = len(names)
        self.slices: Mapping[str, slice] = MappingProxyType(slices)
        src_arr = np.asarray(src, dtype=np.intp)
        self._direct_cols = np.flatnonzero(src_arr >= 0)
        self._direct_src = src_arr[self._direct_cols]
        self._range_cols = np.asarray(range_cols, dtype=np.intp)
        self._range_src = np.asarray(range_src, dtype=np.intp)
        mask = np.zeros(self.dim, dtype=bool)
        if self._heading is not None:
            mask[self._heading[0]] = True
        mask.flags.writeable = False
        self.angle_mask = mask
        self._index = {name: i for i, name in enumerate(names)}

    def index(self, name: str) -> int:
        """Position of component ``name`` in y."""
        try:
            return self._index[name]
        except KeyError:
            raise UnknownNameError("observation component", name, self.names) from None

    def read(self, sensordata: np.ndarray) -> np.ndarray:
        """Observations y ``(B, dim)`` from ``sensordata`` ``(B, nsensordata)``.

        Takes a ``mujoco.batch.Batch``'s bound ``sensordata`` or one MjData's
        ``data.sensordata[None]``. The values are MuJoCo's as of the last forward pass:
        after ``mj_step`` they describe the state before the step's last substep; run
        ``mj_forward`` (a Batch: ``step(..., stage=mjSTAGE_ACC)`` or ``forward()``) for the
        current state; the accelerometer needs the acceleration stage. A Batch fills a
        bound field only in calls made after ``bind("sensordata")``.
        """
        sd = np.asarray(sensordata, dtype=float)
        if sd.ndim != 2 or sd.shape[1] != self.nsensordata:
            raise InvalidStateError(
                f"sensordata must have shape (B, {self.nsensordata}), got {sd.shape}; "
                "pass data.sensordata[None] for one MjData"
            )
        y = np.empty((sd.shape[0], self.dim))
        y[:, self._direct_cols] = sd[:, self._direct_src]
        if self._heading is not None:
            col, ix, iside = self._heading
            y[:, col] = wrap_angle(np.arctan2(_SIDE[self.plane] * sd[:, iside], sd[:, ix]))
        if self._range_cols.size:
            raw = sd[:, self._range_src]
            r = raw + self.suite.range_start
            y[:, self._range_cols] = np.where(
                (raw < 0.0) | (r > self.suite.range_max), self.suite.range_max, r
            )
        return y


PerComponent = float | Sequence[float] | Mapping[str, float]


def _is_number(v: object) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _check_term(value: PerComponent, what: str, low: float, high: float) -> PerComponent:
    """``value`` validated (every number finite in [low, high]) and frozen."""
    if isinstance(value, Mapping):
        for k in value:
            if not isinstance(k, str):
                raise ConfigError(f"{what} keys must be component names, got {k!r}")
        nums = list(value.values())
    elif _is_number(value):
        nums = [value]
    elif isinstance(value, Sequence | np.ndarray) and not isinstance(value, str):
        nums = list(np.asarray(value, dtype=object).ravel())
    else:
        raise ConfigError(
            f"{what} must be a number, a list with one per component or a name → value "
            f"table, got {value!r}"
        )
    for v in nums:
        if not _is_number(v) or not math.isfinite(v) or not low <= v <= high:
            raise ConfigError(f"{what} values must be finite numbers in [{low}, {high}], got {v!r}")
    if isinstance(value, Mapping):
        return MappingProxyType({k: float(v) for k, v in value.items()})
    if _is_number(value):
        return float(value)
    return tuple(float(v) for v in nums)


def _resolve(value: PerComponent, layout: ObservationLayout, what: str) -> np.ndarray:
    """``value`` as one number per component of ``layout``, ``(dim,)``.

    A mapping names components (``"gps_x"``) or whole sensor groups (``"gps"``); a
    component's own entry wins over its group's; components not named get 0.
    """
    out = np.zeros(layout.dim)
    if isinstance(value, Mapping):
        known = list(layout.names) + list(layout.slices)
        for key in value:
            if key not in known:
                raise UnknownNameError("observation component", key, known)
        for key, v in value.items():
            if key in layout.slices:
                out[layout.slices[key]] = v
        for key, v in value.items():
            if key in layout.names:
                out[layout.index(key)] = v
    elif isinstance(value, tuple):
        if len(value) != layout.dim:
            raise ConfigError(
                f"{what} has {len(value)} values for {layout.dim} components "
                f"({', '.join(layout.names)}); give one per component or a name → value table"
            )
        out[:] = value
    else:
        out[:] = float(value)
    return out


@dataclass(frozen=True)
class GaussianNoise:
    """Additive zero-mean Gaussian noise; ``sigma`` per component (units of the component).

    ``sigma``: one number for all components, one per component, or a table of component
    or sensor-group names (``{"gps": 0.05, "heading": 0.01}``; unnamed components get 0).
    """

    sigma: PerComponent

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "sigma", _check_term(self.sigma, "GaussianNoise sigma", 0.0, math.inf)
        )


@dataclass(frozen=True)
class Bias:
    """A constant offset added to each component (units of the component); as ``sigma``."""

    offset: PerComponent

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "offset", _check_term(self.offset, "Bias offset", -math.inf, math.inf)
        )


@dataclass(frozen=True)
class Dropout:
    """Each reading is lost independently with probability ``p`` and becomes NaN.

    A filter must treat a NaN component of y as missing (skip its update), never as a
    number. ``p`` is given like ``GaussianNoise.sigma``.
    """

    p: PerComponent

    def __post_init__(self) -> None:
        object.__setattr__(self, "p", _check_term(self.p, "Dropout p", 0.0, 1.0))


NoiseTerm = GaussianNoise | Bias | Dropout


@dataclass(frozen=True, eq=False)
class SensorNoise:
    """The noise of an observation vector, per component ``(dim,)``: y + bias + σ·N(0, 1).

    Build it with :meth:`build` from a layout and noise terms. Several Gaussian terms add
    in quadrature, biases add, dropouts combine as 1 − Π(1 − p).

    Attributes:
        names: component names of y, ``(dim,)``.
        sigma: standard deviations, ``(dim,)``; bias: offsets, ``(dim,)``;
        dropout: loss probabilities, ``(dim,)``; angle_mask: components wrapped to (−π, π].
    """

    names: tuple[str, ...]
    sigma: np.ndarray
    bias: np.ndarray
    dropout: np.ndarray
    angle_mask: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        dim = len(self.names)
        if self.angle_mask is None:
            object.__setattr__(self, "angle_mask", np.zeros(dim, dtype=bool))
        for name, low, high in (
            ("sigma", 0.0, math.inf),
            ("bias", -math.inf, math.inf),
            ("dropout", 0.0, 1.0),
            ("angle_mask", None, None),
        ):
            arr = np.array(getattr(self, name), dtype=bool if low is None else float)
            if arr.shape != (dim,):
                raise ConfigError(f"SensorNoise {name} must have shape ({dim},), got {arr.shape}")
            if low is not None and not (
                np.isfinite(arr).all() and (arr >= low).all() and (arr <= high).all()
            ):
                raise ConfigError(f"SensorNoise {name} must be finite and in [{low}, {high}]")
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    @classmethod
    def build(cls, layout: ObservationLayout, *terms: NoiseTerm) -> SensorNoise:
        """The combined noise of ``terms`` on the components of ``layout``."""
        var = np.zeros(layout.dim)
        bias = np.zeros(layout.dim)
        drop = np.zeros(layout.dim)
        for term in terms:
            if isinstance(term, GaussianNoise):
                var += _resolve(term.sigma, layout, "GaussianNoise sigma") ** 2
            elif isinstance(term, Bias):
                bias += _resolve(term.offset, layout, "Bias offset")
            elif isinstance(term, Dropout):
                p = _resolve(term.p, layout, "Dropout p")
                drop = drop + p - drop * p  # 1 − (1 − drop)(1 − p), exact for one term
            else:
                raise ConfigError(
                    f"unknown noise term {term!r}; use GaussianNoise, Bias or Dropout"
                )
        return cls(layout.names, np.sqrt(var), bias, drop, layout.angle_mask)

    @classmethod
    def none(cls, layout: ObservationLayout) -> SensorNoise:
        """No noise on the components of ``layout``."""
        return cls.build(layout)

    @property
    def dim(self) -> int:
        """Number of components."""
        return len(self.names)

    def scaled(self, sigma_scale: float = 1.0, extra_bias: float = 0.0) -> SensorNoise:
        """This noise with every σ times ``sigma_scale`` and ``extra_bias`` added to every bias."""
        return SensorNoise(
            self.names,
            self.sigma * sigma_scale,
            self.bias + extra_bias,
            self.dropout,
            self.angle_mask,
        )

    def apply(self, y: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Noisy observations ``(B, dim)`` from true ones ``y`` ``(B, dim)``; y is not changed.

        Adds bias and Gaussian noise, then replaces dropped readings by NaN (a filter must
        treat NaN as missing), then wraps angle components to (−π, π]. Draws B·dim normal
        and B·dim uniform numbers from ``rng`` on every call, whatever the parameters, so
        that the stream does not depend on them.
        """
        y = np.asarray(y, dtype=float)
        if y.ndim != 2 or y.shape[1] != self.dim:
            raise InvalidStateError(f"y must have shape (B, {self.dim}), got {y.shape}")
        out = y + self.bias + self.sigma * rng.standard_normal(y.shape)
        out[rng.random(y.shape) < self.dropout] = np.nan
        if self.angle_mask.any():
            out[:, self.angle_mask] = wrap_angle(out[:, self.angle_mask])
        return out
