"""MuJoCo models of the simplified systems: MJCF builders and per-system adapters.

>>> from wf_mujoco import scenarios
>>> sc = scenarios.load("open-field")
>>> model = robot_spec(sc.system, sc.footprint).compile()
>>> adapter = adapter_for(sc.system)
>>> adapter.bind(model)

:func:`robot_spec` loads a system's template from ``assets/`` (``car``, ``trailer``,
``diff_drive``, ``lander``, ``puck``) and sizes it through ``mujoco.MjSpec`` so that its
geometry matches the simplified model (wheelbase, wheel radius, axle length, hitch
lengths, masses, thrusts) and its chassis matches the planning footprint. Optional
multiplicative ``geometry`` overrides change the MuJoCo model only, for model mismatch;
the adapter keeps commanding the nominal robot. Structure never depends on the values,
so models built with different overrides share one layout (``mujoco.batch`` can run
them side by side).

Contact convention (all templates): obstacles keep MuJoCo's default contact bit
:data:`OBSTACLE_BIT`; the floor has it and :data:`GROUND_BIT`; wheels and casters have
only :data:`GROUND_BIT`, so they touch nothing but the floor, while chassis boxes, the
lander and the puck touch obstacles. The puck hovers 1 cm above the floor.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco

from wf_mujoco import resources
from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.geometry import Footprint
from wf_mujoco.sim._robot_car import CAR, TRAILERS
from wf_mujoco.sim._robot_common import GROUND_BIT, OBSTACLE_BIT, RobotModel, check_scales
from wf_mujoco.sim._robot_diff_drive import DIFF_DRIVE
from wf_mujoco.sim._robot_point import LANDER, PUCK
from wf_mujoco.sim.base import Adapter
from wf_mujoco.systems import System

__all__ = [
    "GROUND_BIT",
    "OBSTACLE_BIT",
    "adapter_for",
    "asset_name",
    "default_footprint",
    "geometry_keys",
    "names",
    "robot_spec",
]

_MODELS: dict[str, RobotModel] = {
    "simple-car": CAR,
    "dubins": CAR,
    "reeds-shepp": CAR,
    "car-trailers": TRAILERS,
    "diff-drive": DIFF_DRIVE,
    "double-integrator": PUCK,
    "lander": LANDER,
}


def names() -> list[str]:
    """System names that have a MuJoCo model, sorted."""
    return sorted(_MODELS)


def _lookup(system: System) -> RobotModel:
    name = getattr(system, "name", None)
    if not isinstance(system, System) or name not in _MODELS:
        raise UnknownNameError("MuJoCo robot model", str(name or system), names())
    return _MODELS[name]


def asset_name(system: System) -> str:
    """The MJCF template in ``assets/`` that models ``system`` (``"car"``, ``"lander"``, ...)."""
    return _lookup(system).asset


def geometry_keys(system: System) -> tuple[str, ...]:
    """The ``geometry`` override keys :func:`robot_spec` accepts for ``system``."""
    return _lookup(system).geometry_keys


def default_footprint(system: System) -> Footprint:
    """The footprint :func:`robot_spec` sizes the chassis to when none is given."""
    return _lookup(system).default_footprint(system)


def robot_spec(
    system: System,
    footprint: Footprint | None = None,
    *,
    geometry: Mapping[str, float] | None = None,
    mjcf: str | None = None,
) -> mujoco.MjSpec:
    """The MuJoCo model of ``system`` as an editable spec, sized to the system and footprint.

    Args:
        system: the simplified model; its parameters fix the running gear, masses, thrusts.
        footprint: the robot's planning footprint, which the chassis (the geometry that
            meets obstacles) matches; None for :func:`default_footprint`.
        geometry: multiplicative overrides of the true robot, each a number > 0:
            ``wheel_radius_scale``, ``wheelbase_scale``, ``track_scale``, ``mass_scale``
            (and ``hitch_length_scale`` for car-trailers); :func:`geometry_keys` lists the
            ones a system accepts.
        mjcf: path of an MJCF file to use instead of the template; it must have the
            template's element names, which the builder edits.

    Raises:
        UnknownNameError: no MuJoCo model for this system.
        ConfigError: an override key the system does not accept, a bad value, or a
            footprint the model cannot take.
    """
    robot = _lookup(system)
    scales = check_scales(system, robot.geometry_keys, geometry)
    if footprint is None:
        footprint = robot.default_footprint(system)
    if not isinstance(footprint, robot.footprint_types):
        allowed = ", ".join(t.__name__ for t in robot.footprint_types)
        raise ConfigError(
            f"the {robot.asset} model of {system.name!r} takes a footprint of type {allowed}; "
            f"got {type(footprint).__name__}"
        )
    source = mjcf or f"assets/{robot.asset}.xml"
    try:
        spec = (
            mujoco.MjSpec.from_file(mjcf)
            if mjcf
            else mujoco.MjSpec.from_string(resources.asset_xml(robot.asset))
        )
    except ValueError as exc:
        raise ConfigError(f"invalid MJCF: {' '.join(str(exc).split())}", source=source) from None
    try:
        robot.build(spec, system, footprint, scales)
    except (AttributeError, KeyError, IndexError, TypeError) as exc:
        raise ConfigError(
            f"the {system.name} builder cannot size this model ({type(exc).__name__}: {exc}); "
            f"give it the element names of assets/{robot.asset}.xml",
            source=source,
        ) from None
    return spec


def adapter_for(system: System) -> Adapter:
    """A new adapter between ``system``'s x, u and its MuJoCo model (call ``bind`` next).

    Raises:
        UnknownNameError: no MuJoCo model for this system.
    """
    return _lookup(system).adapter(system)
