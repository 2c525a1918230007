"""Model mismatch: named, typed perturbations of the true world.

A mismatch kind (:data:`MISMATCH_KINDS`) is one physical way the true world differs from
the simplified model: a heavier robot, slippery floor, a weaker or slower servo, a bent
thruster, latency. A :class:`MismatchSpec` maps kind names to a :class:`Distribution` and
a magnitude ε; :meth:`MismatchSpec.sample` draws one :class:`MismatchSample` (the values
of one rollout's world, recorded with it). The sample reaches the world by its kind:

- ``model``: :func:`apply_to_model` edits a compiled ``MjModel`` in place;
  :func:`apply_to_batch` writes the same values per simulation of a ``mujoco.batch.Batch``.
- ``rebuild``: :func:`geometry_overrides` for the robot builder (geometry changes need a
  recompile through ``MjSpec``).
- ``sensor``: :func:`sensor_noise` scales and biases a :class:`~wf_mujoco.sim.sensors.SensorNoise`.
- ``latency``: :func:`latency_periods`, whole control periods of delay for the executor.
- ``initial_state``: :func:`initial_state_offset`, a Gaussian error of the start state.

A value is always nominal + ε·ξ (ξ = 1 for ``fixed``): ``gravity_scale=fixed:-0.5``
halves gravity, ``gravity_scale=fixed:0.5`` makes it 1.5 g (a bare number is the value
itself: ``gravity_scale=0.5`` is half of g). Every function that draws takes an explicit
``numpy.random.Generator``.

Every kind states the range of its value (:attr:`MismatchKind.low`, ``high``), and a
value outside it is an error, never clipped:

=====================================================  ===============  ================
kinds                                                  range            unit
=====================================================  ===============  ================
``*_scale`` (mass, friction, actuator gain and limit,  [0.05, 20]       ×
wheel radius, wheelbase, track, hitch length, thrust,
gravity)
``sensor_noise_scale``                                 [0, 100]         ×
``actuator_lag``                                       [0, 10]          s
``thrust_misalignment``                                [−π/2, π/2]      rad
``sensor_bias``                                        [−100, 100]      sensor units
``control_latency``                                    whole, [0, 100]  control periods
``initial_state_error``                                [0, 100]         × scale
=====================================================  ===============  ================

A spec is checked against the range when it is made (:class:`MismatchSpec`): a
``fixed`` value must lie in it; a ``uniform`` or ``normal`` spread ε may be at most the
distance from the nominal to the nearer end of the range (for one-sided kinds, to the
upper end; :meth:`MismatchKind.max_spread`). Uniform draws then stay inside; a normal
draw outside is drawn again from the same stream, so ``normal`` is N(nominal, ε²)
truncated to the range (at most about a third of draws are redrawn).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import zlib
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.registry import Registry
from wf_mujoco.sim.sensors import SensorNoise

__all__ = [
    "DISTRIBUTIONS",
    "KINDS",
    "MAX_LATENCY",
    "MISMATCH",
    "MISMATCH_KINDS",
    "SCALE_RANGE",
    "Distribution",
    "MismatchKind",
    "MismatchSample",
    "MismatchSpec",
    "MismatchTargets",
    "Perturbation",
    "apply_to_batch",
    "apply_to_model",
    "geometry_overrides",
    "initial_state_offset",
    "latency_periods",
    "mismatch_kind",
    "prepare_spec",
    "register_mismatch",
    "sensor_noise",
]

KINDS = ("model", "rebuild", "sensor", "latency", "initial_state")
SCALE_RANGE = (0.05, 20.0)
"""The range [low, high] of every multiplicative ``*_scale`` kind but sensor noise (×)."""
MAX_LATENCY = 100
"""The most control periods of ``control_latency`` (each one an action held in a queue)."""
_REDRAWS = 10_000  # a truncated normal redraws at most this often (p ≥ 0.68 per draw)

_FILTERS = (int(mujoco.mjtDyn.mjDYN_FILTER), int(mujoco.mjtDyn.mjDYN_FILTEREXACT))
_GAINS = (int(mujoco.mjtGain.mjGAIN_FIXED), int(mujoco.mjtGain.mjGAIN_AFFINE))
_BIASES = (int(mujoco.mjtBias.mjBIAS_NONE), int(mujoco.mjtBias.mjBIAS_AFFINE))
# Fields mj_setConst reads: after editing one, the derived constants must follow.
_SETCONST_INPUTS = frozenset(mujoco.MjModel._setconst_inputs)


# ----------------------------------------------------------------------------- targets


@dataclass(frozen=True)
class MismatchTargets:
    """The elements of one compiled model that ``model``-kind perturbations edit.

    Attributes:
        robot_body_ids: bodies whose mass and inertia ``mass_scale`` scales.
        actuator_ids: actuators that ``actuator_gain_scale``, ``actuator_limit_scale``
            and ``actuator_lag`` act on.
        thruster_ids: actuators that ``thrust_scale`` and ``thrust_misalignment`` act on
            (site transmissions).
        geom_ids: geoms whose sliding friction ``friction_scale`` scales.
        thruster_axis: body-frame axis ``(3,)`` about which ``thrust_misalignment``
            rotates the thruster sites (the normal of their plane of motion).
    """

    robot_body_ids: tuple[int, ...]
    actuator_ids: tuple[int, ...]
    thruster_ids: tuple[int, ...]
    geom_ids: tuple[int, ...]
    thruster_axis: tuple[float, float, float] = (0.0, 1.0, 0.0)

    @classmethod
    def from_model(
        cls,
        model: mujoco.MjModel,
        *,
        robot_body_ids: Iterable[int] | None = None,
        actuator_ids: Iterable[int] | None = None,
        thruster_ids: Iterable[int] | None = None,
        geom_ids: Iterable[int] | None = None,
        thruster_plane: str = "xz",
    ) -> MismatchTargets:
        """Targets by the asset conventions, where not given.

        Defaults: the robot is body ``base`` and every body in its kinematic tree; all
        actuators; thrusters are the actuators named ``thruster_*`` or acting on a site
        named ``thruster_*``; all geoms (contact
        friction is the larger of the two geoms', so scaling every geom scales every
        contact). ``thruster_plane`` ``"xz"`` rotates thrusters about y, ``"xy"`` about z.
        """
        if robot_body_ids is None:
            base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
            robot_body_ids = (
                () if base < 0 else np.flatnonzero(model.body_rootid == model.body_rootid[base])
            )
        if actuator_ids is None:
            actuator_ids = range(model.nu)
        if thruster_ids is None:
            thruster_ids = [i for i in range(model.nu) if _is_thruster(model, i)]
        if geom_ids is None:
            geom_ids = range(model.ngeom)
        axes = {"xz": (0.0, 1.0, 0.0), "xy": (0.0, 0.0, 1.0)}
        if thruster_plane not in axes:
            raise ConfigError(f"unknown thruster_plane {thruster_plane!r}; use 'xz' or 'xy'")
        ids = {}
        for name, given, count in (
            ("robot_body_ids", robot_body_ids, model.nbody),
            ("actuator_ids", actuator_ids, model.nu),
            ("thruster_ids", thruster_ids, model.nu),
            ("geom_ids", geom_ids, model.ngeom),
        ):
            arr = tuple(int(i) for i in given)
            bad = [i for i in arr if not 0 <= i < count]
            if bad:
                raise ConfigError(f"{name} has id {bad[0]} outside [0, {count}) of this model")
            ids[name] = arr
        return cls(**ids, thruster_axis=axes[thruster_plane])


def _is_thruster(model: mujoco.MjModel, i: int) -> bool:
    if model.actuator(i).name.startswith("thruster_"):
        return True
    if model.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_SITE:
        return False
    return model.site(int(model.actuator_trnid[i, 0])).name.startswith("thruster_")


# ----------------------------------------------------------------------------- edits


class _Fields:
    """Working copies of model fields (``"body_mass"``, ``"opt.gravity"``) being edited."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.edited: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.edited:
            self.edited[name] = np.array(_read(self.model, name), dtype=None, copy=True)
        return self.edited[name]


def _read(model: mujoco.MjModel, name: str) -> np.ndarray:
    if name.startswith("opt."):
        return np.asarray(getattr(model.opt, name[4:]))
    return getattr(model, name)


def _needs_setconst(name: str) -> bool:
    return name.startswith("opt.") or name in _SETCONST_INPUTS


_FIX_BODIES = "name the robot's main body 'base' or pass robot_body_ids"
_FIX_ACTUATORS = "the model has no actuators to act on; pass actuator_ids"
_FIX_THRUSTERS = "name the thruster sites or actuators 'thruster_*', or pass thruster_ids"


def _need(ids: tuple[int, ...], kind: str, what: str, fix: str) -> np.ndarray:
    """``ids`` as an index array; a perturbation with nothing to act on is an error."""
    if not ids:
        raise ConfigError(f"{kind} has no {what} in this model; {fix}")
    return np.asarray(ids, dtype=np.intp)


def _edit_mass(f: _Fields, value: float, t: MismatchTargets) -> None:
    b = _need(t.robot_body_ids, "mass_scale", "robot bodies", _FIX_BODIES)
    f["body_mass"][b] *= value
    f["body_inertia"][b] *= value


def _edit_friction(f: _Fields, value: float, t: MismatchTargets) -> None:
    f["geom_friction"][np.asarray(t.geom_ids, dtype=np.intp), 0] *= value
    if f.model.npair:
        # explicit contact pairs carry their own friction: scale both sliding coefficients
        f["pair_friction"][:, :2] *= value


def _checked_actuators(f: _Fields, ids: tuple[int, ...], kind: str) -> np.ndarray:
    if kind.startswith("thrust"):
        a = _need(ids, kind, "thrusters", _FIX_THRUSTERS)
    else:
        a = _need(ids, kind, "actuators", _FIX_ACTUATORS)
    m = f.model
    for i in a:
        if m.actuator_gaintype[i] not in _GAINS or m.actuator_biastype[i] not in _BIASES:
            raise ConfigError(
                f"{kind}: actuator {m.actuator(i).name!r} has a nonlinear gain or bias; "
                "only fixed/affine gains and none/affine biases can be scaled"
            )
    return a


def _scale_force(f: _Fields, a: np.ndarray, value: float) -> None:
    # force = gain·act + bias, both affine: scaling all of them scales the force at every
    # state, so a servo keeps its set point but pushes (value×) as hard towards it.
    f["actuator_gainprm"][a, :3] *= value
    f["actuator_biasprm"][a, :3] *= value


def _edit_gain(f: _Fields, value: float, t: MismatchTargets) -> None:
    _scale_force(f, _checked_actuators(f, t.actuator_ids, "actuator_gain_scale"), value)


def _edit_limit(f: _Fields, value: float, t: MismatchTargets) -> None:
    a = _need(t.actuator_ids, "actuator_limit_scale", "actuators", _FIX_ACTUATORS)
    f["actuator_ctrlrange"][a] *= value
    f["actuator_forcerange"][a] *= value


def _edit_lag(f: _Fields, value: float, t: MismatchTargets) -> None:
    a = _need(t.actuator_ids, "actuator_lag", "actuators", _FIX_ACTUATORS)
    m = f.model
    for i in a:
        if m.actuator_dyntype[i] not in _FILTERS:
            raise ConfigError(
                f"actuator_lag: actuator {m.actuator(i).name!r} has no first-order filter "
                "to lag; build the spec through mismatch.prepare_spec(spec) before compiling"
            )
    f["actuator_dynprm"][a, 0] += value


def _edit_thrust(f: _Fields, value: float, t: MismatchTargets) -> None:
    _scale_force(f, _checked_actuators(f, t.thruster_ids, "thrust_scale"), value)


def _edit_misalignment(f: _Fields, value: float, t: MismatchTargets) -> None:
    a = _need(t.thruster_ids, "thrust_misalignment", "thrusters", _FIX_THRUSTERS)
    m = f.model
    turn = np.zeros(4)
    mujoco.mju_axisAngle2Quat(turn, np.asarray(t.thruster_axis, dtype=float), value)
    quat = f["site_quat"]
    for i in a:
        if m.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_SITE:
            raise ConfigError(
                f"thrust_misalignment: thruster {m.actuator(i).name!r} does not act through "
                'a site; give it site="..." in the MJCF'
            )
        s = int(m.actuator_trnid[i, 0])
        out = np.zeros(4)
        mujoco.mju_mulQuat(out, turn, quat[s])
        quat[s] = out


def _edit_gravity(f: _Fields, value: float, t: MismatchTargets) -> None:
    f["opt.gravity"][:] *= value


# ----------------------------------------------------------------------------- registry

_Edit = Callable[[_Fields, float, MismatchTargets], None]


@dataclass(frozen=True)
class MismatchKind:
    """One named perturbation of the true world.

    Attributes:
        name: registry name (``"mass_scale"``).
        kind: how it reaches the world, one of :data:`KINDS`.
        nominal: the value of the unperturbed world (1 for scales, 0 for offsets).
        low, high: the valid range of the value; a value outside it is an error
            (:meth:`check`), never clipped.
        unit: unit of the value (``"×"`` for scales).
        description: one line for listings.
        integer: values are whole numbers (random draws are rounded).
        one_sided: the nominal sits at ``low``: random draws use |ξ|, so that a spread ε
            gives values in [nominal, nominal + ε] rather than half of them at nominal.
        requires: capability tags the robot's system needs for the kind to act on it
            (``("thrusters",)`` for the thrust kinds); ``rebuild`` kinds also need their
            key among the robot builder's geometry keys.
        edit: for ``model`` kinds, ``edit(fields, value, targets)``: ``fields[name]`` is a
            writable working copy of model field ``name`` (``"opt.<name>"`` for options)
            holding its nominal value, to be changed in place.
    """

    name: str
    kind: str
    nominal: float
    low: float
    high: float
    unit: str
    description: str
    integer: bool = False
    one_sided: bool = False
    edit: _Edit | None = None
    requires: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"mismatch kind {self.kind!r} unknown; use one of {KINDS}")
        if not self.low <= self.nominal <= self.high:
            raise ConfigError(
                f"{self.name}: nominal {self.nominal} outside [{self.low}, {self.high}]"
            )
        if (self.kind == "model") != (self.edit is not None):
            raise ConfigError(f"{self.name}: exactly the 'model' kinds have an edit function")

    def in_range(self, value: float) -> bool:
        """Whether ``value`` is a valid value: in [low, high] (and whole, if integer)."""
        ok = math.isfinite(value) and self.low <= value <= self.high
        return ok and (not self.integer or float(value).is_integer())

    def range_text(self) -> str:
        """``"[0.05, 20] (×)"``: the range and unit, for messages."""
        whole = ", whole numbers" if self.integer else ""
        return f"[{self.low:g}, {self.high:g}] ({self.unit}{whole})"

    def check(self, value: float) -> float:
        """``value`` as a float, or a one-line ConfigError naming the range."""
        if not self.in_range(value):
            raise ConfigError(
                f"{self.name} = {value:g} is outside its range {self.range_text()}; "
                f"give a value in it (nominal {self.nominal:g})",
                key=f"mismatch.{self.name}",
            )
        return float(value)

    def max_spread(self) -> float:
        """The largest ε of a ``uniform`` or ``normal`` distribution of this kind.

        The distance from the nominal to the nearer end of the range (to ``high`` for
        one-sided kinds, whose draws use |ξ|); ``inf`` for an unbounded range.
        """
        up = self.high - self.nominal
        return up if self.one_sided else min(self.nominal - self.low, up)


MISMATCH = Registry("mismatch", group="wf_mujoco.mismatch")
"""Every mismatch kind by name; a plugin (``module:attr`` or an entry point in the group
``wf_mujoco.mismatch``) names a :class:`MismatchKind` (a ``model`` kind with its ``edit``
works on every robot)."""


class _Kinds(Mapping):
    """The registry as a read-only mapping name → MismatchKind (plugins resolved on use)."""

    def __getitem__(self, name: str) -> MismatchKind:
        try:
            kind = MISMATCH.get(name).factory
        except ConfigError:
            raise KeyError(name) from None
        if not isinstance(kind, MismatchKind):
            raise ConfigError(f"mismatch {name!r} is {kind!r}, not a MismatchKind")
        return kind

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in MISMATCH

    def __iter__(self) -> Iterator[str]:
        return iter(MISMATCH.names())

    def __len__(self) -> int:
        return len(MISMATCH.names())


MISMATCH_KINDS: Mapping[str, MismatchKind] = _Kinds()


def register_mismatch(kind: MismatchKind) -> MismatchKind:
    """Add ``kind`` to :data:`MISMATCH_KINDS`; names are unique."""
    if not isinstance(kind, MismatchKind):
        raise ConfigError(f"register_mismatch takes a MismatchKind, not {kind!r}")
    MISMATCH.register(kind.name, kind, tags=(), requires=kind.requires)
    return kind


def mismatch_kind(name: str) -> MismatchKind:
    """The registered kind ``name``; UnknownNameError lists the known ones."""
    if name not in MISMATCH:
        MISMATCH.get(name)  # raises UnknownNameError (or why a plugin does not load)
    return MISMATCH_KINDS[name]


def _scale(name: str, kind: str, description: str, edit: _Edit | None = None) -> MismatchKind:
    """A multiplicative kind: nominal 1, range :data:`SCALE_RANGE`."""
    low, high = SCALE_RANGE
    return MismatchKind(name, kind, 1.0, low, high, "×", description, edit=edit)


for _kind in (
    _scale("mass_scale", "model", "mass and inertia of the robot's bodies", _edit_mass),
    _scale("friction_scale", "model", "sliding friction of every geom and pair", _edit_friction),
    _scale("actuator_gain_scale", "model", "actuator gain and bias (servo stiffness)", _edit_gain),
    _scale("actuator_limit_scale", "model", "actuator ctrlrange and forcerange", _edit_limit),
    MismatchKind(
        "actuator_lag", "model", 0.0, 0.0, 10.0, "s",
        "time constant added to the actuators' first-order filters",
        one_sided=True, edit=_edit_lag,
    ),
    _scale("wheel_radius_scale", "rebuild", "wheel radius"),
    _scale("wheelbase_scale", "rebuild", "front-to-rear axle distance of cars and tractors"),
    _scale("track_scale", "rebuild", "left-to-right wheel distance (diff drive axle length)"),
    _scale("hitch_length_scale", "rebuild", "trailer hitch lengths"),
    dataclasses.replace(
        _scale("thrust_scale", "model", "force of the thrusters", _edit_thrust),
        requires=("thrusters",),
    ),
    MismatchKind(
        "thrust_misalignment", "model", 0.0, -math.pi / 2, math.pi / 2, "rad",
        "rotation of every thruster's axis about the plane normal", edit=_edit_misalignment,
        requires=("thrusters",),
    ),
    _scale("gravity_scale", "model", "gravity (opt.gravity)", _edit_gravity),
    MismatchKind(
        "sensor_noise_scale", "sensor", 1.0, 0.0, 100.0, "×",
        "standard deviations of the sensor noise",
    ),
    MismatchKind(
        "sensor_bias", "sensor", 0.0, -100.0, 100.0, "sensor units",
        "offset added to every observation component",
    ),
    MismatchKind(
        "control_latency", "latency", 0.0, 0.0, MAX_LATENCY, "control periods",
        "delay between computing an action and applying it", integer=True, one_sided=True,
    ),
    MismatchKind(
        "initial_state_error", "initial_state", 0.0, 0.0, 100.0, "× scale",
        "standard deviation of the start-state error", one_sided=True,
    ),
):  # fmt: skip
    register_mismatch(_kind)


# ----------------------------------------------------------------------------- spec


DISTRIBUTIONS = ("fixed", "uniform", "normal")


@dataclass(frozen=True)
class Distribution:
    """How a magnitude ε becomes a value: ``fixed``, ``uniform`` or ``normal``.

    - ``fixed``: value = nominal + ε (ε may be negative: ``mass_scale`` fixed −0.2 is 0.8).
    - ``uniform``: value = nominal + ε·ξ, ξ ~ U(−1, 1).
    - ``normal``: value = nominal + ε·ξ, ξ ~ N(0, 1).

    For one-sided kinds ξ is replaced by |ξ|; values of integer kinds are rounded. ε = 0
    gives the nominal value. Nothing is clipped: :class:`MismatchSpec` keeps fixed values
    and uniform supports inside the kind's range, and a normal value outside it is drawn
    again (N(nominal, ε²) truncated to the range).
    """

    name: str

    def __post_init__(self) -> None:
        if self.name not in DISTRIBUTIONS:
            raise UnknownNameError("distribution", self.name, DISTRIBUTIONS)

    def draw(self, kind: MismatchKind, eps: float, rng: np.random.Generator) -> float:
        """One value of ``kind`` for magnitude ``eps``."""
        for _ in range(_REDRAWS):
            if self.name == "fixed":
                xi = 1.0
            elif self.name == "uniform":
                xi = float(rng.uniform(-1.0, 1.0))
            else:
                xi = float(rng.standard_normal())
            if kind.one_sided and self.name != "fixed":
                xi = abs(xi)
            value = kind.nominal + eps * xi
            if kind.integer:
                value = float(np.rint(value))
            if kind.in_range(value):
                return value
            if self.name != "normal":
                break
        return kind.check(value)  # a spec checked by MismatchSpec never gets here


@dataclass(frozen=True)
class Perturbation:
    """A distribution and its magnitude ε (in the kind's unit)."""

    distribution: Distribution
    eps: float

    def __post_init__(self) -> None:
        if isinstance(self.distribution, str):
            object.__setattr__(self, "distribution", Distribution(self.distribution))
        eps = self.eps
        if not isinstance(eps, numbers.Real) or isinstance(eps, bool) or not math.isfinite(eps):
            raise ConfigError(f"ε must be a finite number, got {eps!r}")
        if self.distribution.name != "fixed" and eps < 0:
            raise ConfigError(
                f"a {self.distribution.name} spread must be ≥ 0, got {eps}; write {-eps}"
            )
        object.__setattr__(self, "eps", float(eps))

    def __str__(self) -> str:
        return f"{self.distribution.name}:{self.eps!r}"


def _parse_value(name: str, text: object, source: str | None) -> Perturbation:
    """A :class:`Perturbation` from ``"dist:eps"`` or a bare number, the value itself.

    A bare number is the perturbed value (``mass_scale=1.2``: masses ×1.2), that is a
    fixed distribution with ε = value − nominal; ``fixed:0.2`` gives ε directly.
    """
    example = f"{name}=uniform:0.1 or {name}={MISMATCH_KINDS[name].nominal + 0.1:g}"
    nominal = MISMATCH_KINDS[name].nominal
    try:
        if isinstance(text, numbers.Real) and not isinstance(text, bool):
            return Perturbation(Distribution("fixed"), float(text) - nominal)
        if not isinstance(text, str):
            raise ConfigError(f"expected 'dist:eps' or a number, got {text!r}; e.g. {example}")
        dist, sep, eps_text = text.strip().partition(":")
        if not sep:
            try:
                value = float(dist)
            except ValueError:
                raise ConfigError(f"{dist!r} is not a number; e.g. {example}") from None
            return Perturbation(Distribution("fixed"), value - nominal)
        if dist not in DISTRIBUTIONS:
            raise ConfigError(
                f"unknown distribution {dist!r}; use {', '.join(DISTRIBUTIONS)}, e.g. {example}"
            )
        try:
            eps = float(eps_text)
        except ValueError:
            raise ConfigError(f"ε {eps_text!r} is not a number; e.g. {example}") from None
        return Perturbation(Distribution(dist), eps)
    except ConfigError as e:
        raise ConfigError(e.detail, source=source, key=f"mismatch.{name}") from None


def _check_range(name: str, kind: MismatchKind, p: Perturbation) -> None:
    """ConfigError unless ``p`` keeps ``kind``'s values in its range (module docstring)."""
    if p.distribution.name == "fixed":
        kind.check(kind.nominal + p.eps)
        return
    limit = kind.max_spread()
    if p.eps > limit:
        side = "above" if kind.one_sided else "outside"
        raise ConfigError(
            f"{name}={p} spreads {side} its range {kind.range_text()} around the nominal "
            f"{kind.nominal:g}; the largest {p.distribution.name} spread is {limit:g}",
            key=f"mismatch.{name}",
        )


@dataclass(frozen=True)
class MismatchSpec(Mapping[str, Perturbation]):
    """A mapping from mismatch names to :class:`Perturbation` (distribution, ε).

    Build it from a dict, from CLI strings with :meth:`parse`, or from a config table
    with :meth:`from_mapping`. Names must be registered in :data:`MISMATCH_KINDS`.
    Every perturbation is checked against its kind's range (the module docstring): a
    fixed value outside it, or a spread beyond :meth:`MismatchKind.max_spread`, is a
    one-line ConfigError.
    """

    perturbations: Mapping[str, Perturbation]

    def __post_init__(self) -> None:
        items = {}
        for name, p in dict(self.perturbations).items():
            kind = mismatch_kind(name)
            if not isinstance(p, Perturbation):
                p = Perturbation(*p)
            if kind.integer and p.distribution.name == "fixed" and not p.eps.is_integer():
                raise ConfigError(
                    f"{name} takes whole {kind.unit}, got {p.eps}; "
                    f"e.g. {name}=fixed:{round(p.eps)}",
                    key=f"mismatch.{name}",
                )
            _check_range(name, kind, p)
            items[name] = p
        object.__setattr__(self, "perturbations", MappingProxyType(dict(sorted(items.items()))))

    @classmethod
    def parse(cls, items: Iterable[str], *, source: str | None = None) -> MismatchSpec:
        """A spec from ``KEY=VALUE`` strings (VALUE: ``dist:eps``, or the value itself).

        ``["mass_scale=uniform:0.2", "control_latency=1", "friction_scale=0.7"]``: mass
        ×U(0.8, 1.2), one period of latency, friction ×0.7.
        """
        out: dict[str, Perturbation] = {}
        for item in items:
            name, sep, value = str(item).partition("=")
            name = name.strip()
            if not sep or not name:
                raise ConfigError(
                    f"mismatch {item!r} is not KEY=VALUE; e.g. mass_scale=uniform:0.2",
                    source=source,
                )
            mismatch_kind(name)
            if name in out:
                raise ConfigError(f"mismatch {name!r} given twice; give it once", source=source)
            out[name] = _parse_value(name, value, source)
        return cls._located(out, source)

    @classmethod
    def _located(cls, items: Mapping[str, Perturbation], source: str | None) -> MismatchSpec:
        try:
            return cls(items)
        except ConfigError as e:
            raise ConfigError(e.detail, source=source, key=e.key) from None

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, object], *, source: str | None = None) -> MismatchSpec:
        """A spec from a table ``{name: "dist:eps" | number}`` (a scenario's ``[mismatch]``)."""
        for name in cfg:
            if name not in MISMATCH_KINDS:
                raise UnknownNameError(
                    "mismatch", name, MISMATCH_KINDS, source=source, key=f"mismatch.{name}"
                )
        return cls._located(
            {name: _parse_value(name, v, source) for name, v in cfg.items()}, source
        )

    def to_strings(self) -> list[str]:
        """The ``KEY=dist:eps`` strings that :meth:`parse` turns back into this spec."""
        return [f"{name}={p}" for name, p in self.perturbations.items()]

    def __getitem__(self, name: str) -> Perturbation:
        return self.perturbations[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.perturbations)

    def __len__(self) -> int:
        return len(self.perturbations)

    def __hash__(self) -> int:
        return hash(tuple(self.perturbations.items()))

    def sample(self, rng: np.random.Generator) -> MismatchSample:
        """One world's values, a :class:`MismatchSample`.

        Draws one integer from ``rng``; each name then draws from its own stream seeded by
        that integer and the name, so a name's value does not depend on which other
        names the spec holds (common random numbers across specs).
        """
        root = int(rng.integers(0, 2**63))
        values = {}
        for name, p in self.perturbations.items():
            stream = np.random.default_rng([root, zlib.crc32(name.encode())])
            values[name] = p.distribution.draw(MISMATCH_KINDS[name], p.eps, stream)
        return MismatchSample(values)


@dataclass(frozen=True)
class MismatchSample:
    """The mismatch values of one world: name → value (in the kind's unit).

    Kinds not in ``values`` are at their nominal value (:meth:`get`).
    """

    values: Mapping[str, float]

    def __post_init__(self) -> None:
        vals = {}
        for name, v in dict(self.values).items():
            kind = mismatch_kind(name)
            if not isinstance(v, numbers.Real) or isinstance(v, bool) or not math.isfinite(v):
                raise ConfigError(
                    f"mismatch value must be a finite number, got {v!r}", key=f"mismatch.{name}"
                )
            v = float(v)
            if not kind.low <= v <= kind.high or (kind.integer and not v.is_integer()):
                whole = " whole number" if kind.integer else ""
                raise ConfigError(
                    f"{v} is outside the{whole} range [{kind.low}, {kind.high}] of {name}",
                    key=f"mismatch.{name}",
                )
            vals[name] = v
        object.__setattr__(self, "values", MappingProxyType(dict(sorted(vals.items()))))

    def __hash__(self) -> int:
        return hash(tuple(self.values.items()))

    def get(self, name: str) -> float:
        """The value of ``name``: sampled, or the kind's nominal value."""
        kind = mismatch_kind(name)
        return self.values.get(name, kind.nominal)

    def to_dict(self) -> dict[str, float]:
        """The sampled values, for storage; :meth:`from_dict` reads them back."""
        return dict(self.values)

    @classmethod
    def from_dict(cls, values: Mapping[str, float]) -> MismatchSample:
        """A sample from stored values (validated)."""
        return cls(values)

    def of_kind(self, kind: str) -> dict[str, float]:
        """The sampled values whose kind is ``kind`` (one of :data:`KINDS`)."""
        if kind not in KINDS:
            raise UnknownNameError("mismatch kind", kind, KINDS)
        return {n: v for n, v in self.values.items() if MISMATCH_KINDS[n].kind == kind}


# ----------------------------------------------------------------------------- applying


def _edits(model: mujoco.MjModel, sample: MismatchSample, targets: MismatchTargets) -> dict:
    """The edited fields ``{field: array}`` of ``model`` under the ``model`` kinds of ``sample``.

    Computed from the model's current (nominal) values in registry order, so that one
    model and a batch get bit-identical numbers.
    """
    fields = _Fields(model)
    for name, kind in MISMATCH_KINDS.items():
        if kind.kind == "model" and name in sample.values:
            kind.edit(fields, sample.values[name], targets)  # type: ignore[misc]
    return fields.edited


def _write(model: mujoco.MjModel, name: str, value: np.ndarray) -> None:
    _read(model, name)[...] = value


def apply_to_model(
    model: mujoco.MjModel,
    sample: MismatchSample,
    *,
    robot_body_ids: Iterable[int] | None = None,
    actuator_ids: Iterable[int] | None = None,
    thruster_ids: Iterable[int] | None = None,
    geom_ids: Iterable[int] | None = None,
    thruster_plane: str = "xz",
) -> None:
    """Edit ``model`` in place for the ``model``-kind values of ``sample``.

    Scales are applied to the model's current values: apply once, to a freshly compiled
    model or a copy (``copy.copy(model)``). Other kinds are ignored here. Runs
    ``mj_setConst`` when an edited field is one it reads (masses, site frames, options).
    Targets default as in :meth:`MismatchTargets.from_model`.

    Raises:
        ConfigError: a perturbation has nothing to act on (no thrusters, an actuator
            without a filter for ``actuator_lag``, ...); the message says the fix.
    """
    targets = MismatchTargets.from_model(
        model,
        robot_body_ids=robot_body_ids,
        actuator_ids=actuator_ids,
        thruster_ids=thruster_ids,
        geom_ids=geom_ids,
        thruster_plane=thruster_plane,
    )
    edits = _edits(model, sample, targets)
    for name, value in edits.items():
        _write(model, name, value)
    if any(_needs_setconst(name) for name in edits):
        mujoco.mj_setConst(model, mujoco.MjData(model))


def apply_to_batch(
    batch: mujoco.batch.Batch,
    samples: Sequence[MismatchSample],
    *,
    robot_body_ids: Iterable[int] | None = None,
    actuator_ids: Iterable[int] | None = None,
    thruster_ids: Iterable[int] | None = None,
    geom_ids: Iterable[int] | None = None,
    thruster_plane: str = "xz",
) -> None:
    """Give simulation i of ``batch`` the ``model``-kind values of ``samples[i]``.

    Writes per-simulation model fields through ``batch.expand``, computed from
    ``batch.model`` (the nominal model, which is not changed), so simulation i runs
    exactly as ``apply_to_model(copy.copy(batch.model), samples[i])`` would; then
    ``batch.set_const()`` if a field mj_setConst reads was written. Calling it again
    replaces the previous values. Arguments as :func:`apply_to_model`.
    """
    if len(samples) != batch.nsim:
        raise ConfigError(
            f"apply_to_batch got {len(samples)} samples for {batch.nsim} simulations; "
            "pass one MismatchSample per simulation"
        )
    if batch.models is not None:
        raise ConfigError(
            "the batch runs on caller models (set_models); apply_to_model to each of them "
            "and call set_models again"
        )
    model = batch.model
    targets = MismatchTargets.from_model(
        model,
        robot_body_ids=robot_body_ids,
        actuator_ids=actuator_ids,
        thruster_ids=thruster_ids,
        geom_ids=geom_ids,
        thruster_plane=thruster_plane,
    )
    edits = [_edits(model, s, targets) for s in samples]
    names = sorted(set().union(*edits)) if edits else []
    for name in names:
        rows = batch.expand(name)
        nominal = _read(model, name)
        for i, e in enumerate(edits):
            rows[i] = e.get(name, nominal)
    if any(_needs_setconst(name) for name in names):
        batch.set_const()


def prepare_spec(spec: mujoco.MjSpec, actuators: Iterable[str] | None = None) -> None:
    """Give dynamics-free actuators a zero-lag first-order filter, so ``actuator_lag`` applies.

    Each such actuator (all, or the named ones) becomes ``dyntype=filterexact`` with time
    constant 0 and ``actearly``: it acts as before (to rounding, ~1e-15), but has an
    activation whose time constant :func:`apply_to_model` can raise. Adds one activation
    state per actuator (``model.na``). Call before compiling, for every world of a batch.
    """
    chosen = None if actuators is None else set(actuators)
    names = {a.name for a in spec.actuators}
    for name in chosen or ():
        if name not in names:
            raise UnknownNameError("actuator", name, [n for n in names if n])
    for a in spec.actuators:
        if chosen is not None and a.name not in chosen:
            continue
        if a.dyntype == mujoco.mjtDyn.mjDYN_NONE:
            a.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            a.dynprm[0] = 0.0
            a.actearly = True


# ----------------------------------------------------------------------------- other kinds


def geometry_overrides(sample: MismatchSample) -> dict[str, float]:
    """The ``rebuild``-kind values for the robot builder, e.g. ``{"wheel_radius_scale": 1.1}``.

    Only the sampled ones; empty means no rebuild is needed. ``mass_scale`` is a ``model``
    kind (:func:`apply_to_model`), never a geometry override, so it is not scaled twice.
    """
    return sample.of_kind("rebuild")


def latency_periods(sample: MismatchSample) -> int:
    """Whole control periods between computing an action and applying it (≥ 0)."""
    return int(sample.get("control_latency"))


def initial_state_offset(
    sample: MismatchSample,
    rng: np.random.Generator,
    state_dim: int,
    scale: ArrayLike = 1.0,
) -> np.ndarray:
    """A start-state error ``(state_dim,)``: ``initial_state_error · scale · N(0, I)``.

    ``scale`` (scalar or ``(state_dim,)``) gives each component its unit, e.g.
    ``(1 m, 1 m, 0.1 rad)``; add the result to the start state and wrap its angles.
    Always draws ``state_dim`` normals from ``rng``.
    """
    if isinstance(state_dim, bool) or not isinstance(state_dim, numbers.Integral) or state_dim < 0:
        raise ConfigError(f"state_dim must be a whole number ≥ 0, got {state_dim!r}")
    s = np.broadcast_to(np.asarray(scale, dtype=float), (int(state_dim),))
    if not (np.isfinite(s).all() and (s >= 0).all()):
        raise ConfigError(f"scale must be finite and ≥ 0, got {scale!r}")
    return sample.get("initial_state_error") * s * rng.standard_normal(int(state_dim))


def sensor_noise(sample: MismatchSample, base_noise: SensorNoise) -> SensorNoise:
    """``base_noise`` with σ × ``sensor_noise_scale`` and ``sensor_bias`` added to every bias."""
    return base_noise.scaled(sample.get("sensor_noise_scale"), sample.get("sensor_bias"))
