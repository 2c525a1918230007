"""MuJoCo models of the simplified systems: MJCF templates, builders and adapters.

>>> from wf_mujoco import scenarios
>>> sc = scenarios.load("open-field")
>>> model = robot_spec(sc.system, sc.footprint).compile()
>>> adapter = adapter_for(sc.system)
>>> adapter.bind(model)

Templates are registered by name in :data:`ROBOTS` (``car``, ``trailer``,
``diff_drive``, ``lander``, ``puck``), and a system says which one models it in its
``robot`` class attribute (``SimpleCar.robot = "car"``); a plugin system may name a
registered template, a ``"package.module:ATTRIBUTE"`` :class:`RobotModel`, or none.
:func:`robot_spec` loads the template from ``assets/`` and sizes it through
``mujoco.MjSpec`` so that its geometry matches the simplified model (wheelbase, wheel
radius, axle length, hitch lengths, masses, thrusts) and its chassis matches the planning
footprint. Optional multiplicative ``geometry`` overrides change the MuJoCo model only,
for model mismatch; the adapter keeps commanding the nominal robot. Structure never
depends on the values, so models built with different overrides share one layout
(``mujoco.batch`` can run them side by side).

A robot of the user's own — any MJCF with an adapter table (``[true_world.adapter]``,
see :mod:`wf_mujoco.scenarios.loader`) — can be the true world of any system:
pass ``adapter_spec`` to :func:`robot_spec`, :func:`adapter_for` and
:func:`geometry_keys` (see :mod:`wf_mujoco.sim._robot_custom`).

Contact convention (all templates): obstacles keep MuJoCo's default contact bit
:data:`OBSTACLE_BIT`; the floor has it and :data:`GROUND_BIT`; wheels and casters have
only :data:`GROUND_BIT`, so they touch nothing but the floor, while chassis boxes, the
lander and the puck touch obstacles. The puck hovers 1 cm above the floor.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import mujoco

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.geometry import Footprint
from wf_mujoco.registry import Registry
from wf_mujoco.scenarios.base import AdapterSpec, MjcfSource
from wf_mujoco.sim._robot_common import (
    GROUND_BIT,
    OBSTACLE_BIT,
    CheckedSpec,
    RobotModel,
    check_scales,
    load_spec,
)
from wf_mujoco.sim._robot_custom import CustomAdapter, build_custom
from wf_mujoco.sim.base import Adapter
from wf_mujoco.systems import System

__all__ = [
    "GROUND_BIT",
    "OBSTACLE_BIT",
    "ROBOTS",
    "RobotModel",
    "adapter_for",
    "asset_name",
    "default_footprint",
    "geometry_keys",
    "names",
    "robot_spec",
    "template",
]

MjcfLike = MjcfSource | str | os.PathLike


def _builtins() -> None:
    from wf_mujoco.sim._robot_car import CAR, TRAILERS
    from wf_mujoco.sim._robot_diff_drive import DIFF_DRIVE
    from wf_mujoco.sim._robot_point import LANDER, PUCK

    # Each template's builder and adapter read the parameters these tags promise.
    ROBOTS.register("car", CAR, requires=("car",))
    ROBOTS.register("trailer", TRAILERS, requires=("trailers",))
    ROBOTS.register("diff_drive", DIFF_DRIVE, requires=("differential",))
    ROBOTS.register("lander", LANDER, requires=("thrusters",))
    ROBOTS.register("puck", PUCK, requires=("point-mass", "!thrusters"))


ROBOTS = Registry("robot", group="wf_mujoco.robots", builtins=_builtins, value_rule=False)
"""The MuJoCo robot templates (:class:`RobotModel`) by name; requirements are the system
tags the template's builder and adapter need."""


def names() -> list[str]:
    """Names of the registered robot templates, sorted."""
    return ROBOTS.names()


def _no_template(system: System) -> ConfigError:
    return ConfigError(
        f"system {system.name or type(system).__name__!r} has no MuJoCo robot template; give "
        'its true world an MJCF and an adapter table: [true_world] model = "my_robot.xml" '
        "plus [true_world.adapter] (see wf_mujoco.scenarios.loader)"
    )


def template(system: System) -> RobotModel:
    """The template that models ``system``, by its ``robot`` class attribute.

    Raises:
        UnknownNameError: ``system`` is not a System.
        ConfigError: the system has no template, names an unknown one, or lacks the tags
            the template needs.
    """
    if not isinstance(system, System):
        raise UnknownNameError("MuJoCo robot model", str(system), names())
    name = getattr(system, "robot", None)
    if name is None:
        raise _no_template(system)
    entry = ROBOTS.get(name)
    missing = entry.missing(system.tags)
    if missing:
        raise ConfigError(
            f"system {system.name!r} declares robot = {name!r}, whose template needs the "
            f"tags {', '.join(missing)}; give the system those tags or an adapter table"
        )
    if not isinstance(entry.factory, RobotModel):
        raise ConfigError(
            f"robot {name!r} is {entry.factory!r}, not a wf_mujoco.sim.robots.RobotModel"
        )
    return entry.factory


def asset_name(system: System, adapter_spec: AdapterSpec | None = None) -> str:
    """The MJCF template in ``assets/`` that models ``system`` (``"car"``, ``"lander"``, ...);
    ``"custom"`` for a robot of the user's own."""
    return "custom" if adapter_spec is not None else template(system).asset


def geometry_keys(system: System, adapter_spec: AdapterSpec | None = None) -> tuple[str, ...]:
    """The ``geometry`` override keys :func:`robot_spec` accepts for ``system``: none for
    a robot of the user's own or a system without a template."""
    if adapter_spec is not None or getattr(system, "robot", None) is None:
        return ()
    return template(system).geometry_keys


def default_footprint(system: System) -> Footprint:
    """The footprint :func:`robot_spec` sizes the chassis to when none is given."""
    return template(system).default_footprint(system)


def robot_spec(
    system: System,
    footprint: Footprint | None = None,
    *,
    geometry: Mapping[str, float] | None = None,
    mjcf: MjcfLike | None = None,
    adapter_spec: AdapterSpec | None = None,
) -> mujoco.MjSpec:
    """The MuJoCo model of ``system`` as an editable spec, sized to the system and footprint.

    Args:
        system: the simplified model; its parameters fix the running gear, masses, thrusts.
        footprint: the robot's planning footprint, which the chassis (the geometry that
            meets obstacles) matches; None for :func:`default_footprint`. A robot of the
            user's own keeps its MJCF geometry.
        geometry: multiplicative overrides of the true robot, each a number > 0:
            ``wheel_radius_scale``, ``wheelbase_scale``, ``track_scale``, ``mass_scale``
            (and ``hitch_length_scale`` for car-trailers); :func:`geometry_keys` lists the
            ones a system accepts.
        mjcf: the MJCF to use instead of the template (an in-memory
            :class:`~wf_mujoco.scenarios.base.MjcfSource` or a path); without
            ``adapter_spec`` it must have the template's element names, which the
            builder edits.
        adapter_spec: the adapter table of a robot of the user's own (needs ``mjcf``).

    Raises:
        ConfigError: no template for this system (and no adapter table), an override key
            the model does not accept, a bad value, a footprint the model cannot take,
            invalid MJCF, or an element the builder or the adapter needs that the MJCF
            lacks (one line naming the element, its kind and the file).
    """
    if adapter_spec is not None:
        if mjcf is None:
            raise ConfigError(
                'an adapter table needs the robot\'s MJCF: add model = "my_robot.xml" to '
                "[true_world]"
            )
        check_scales(system, (), geometry)
        spec, source = load_spec(mjcf)
        build_custom(spec, system, adapter_spec, source)
        return spec
    robot = template(system)
    scales = check_scales(system, robot.geometry_keys, geometry)
    if footprint is None:
        footprint = robot.default_footprint(system)
    if not isinstance(footprint, robot.footprint_types):
        allowed = ", ".join(t.__name__ for t in robot.footprint_types)
        raise ConfigError(
            f"the {robot.asset} model of {system.name!r} takes a footprint of type {allowed}; "
            f"got {type(footprint).__name__}"
        )
    spec, source = load_spec(mjcf, robot.asset)
    fix = f"give it the element names of assets/{robot.asset}.xml"
    checked = CheckedSpec(spec, source, fix)
    try:
        robot.build(checked, system, footprint, scales)
    except (AttributeError, KeyError, IndexError, TypeError) as exc:
        raise ConfigError(
            f"the {system.name} builder cannot size this model ({type(exc).__name__}: {exc}); "
            f"{fix}",
            source=source,
        ) from None
    # The adapter binds these by name once compiled: check them now, with the file.
    for kind, element_names in robot.adapter(system).required_names().items():
        for name in element_names:
            checked.find(kind, name)
    return spec


def adapter_for(system: System, adapter_spec: AdapterSpec | None = None) -> Adapter:
    """A new adapter between ``system``'s x, u and its MuJoCo model (call ``bind`` next).

    With ``adapter_spec``, the generic adapter of a robot of the user's own.

    Raises:
        ConfigError: no template for this system and no adapter table.
    """
    if adapter_spec is not None:
        return CustomAdapter(system, adapter_spec)
    return template(system).adapter(system)
