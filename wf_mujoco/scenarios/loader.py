"""Scenario files (TOML): parsing and validation into a :class:`Scenario`.

The format, with every key::

    name = "parallel-parking"          # optional, defaults to the file stem
    description = "..."
    tags = ["smoke"]

    [system]                           # the model f; other keys are its parameters
    name = "reeds-shepp"
    wheelbase = 2.6

    [robot]                            # the footprint
    shape = "rectangle"                # "disc" (radius) | "rectangle" (length, width,
    length = 4.4                       #  offset) | "rectangle-chain" (lengths, widths,
    width = 1.8                        #  offsets; hitch lengths come from the system)
    offset = 1.3

    [workspace]
    bounds = [0.0, 0.0, 24.0, 12.0]    # xmin, ymin, xmax, ymax [m]

    [[obstacles]]                      # any number; kind = "box" | "polygon" | "disc"
    kind = "box"
    center = [6.0, 1.0]
    size = [4.4, 1.8]
    angle = 0.0

    [start]
    state = [2.0, 4.0, 0.0]            # x_I, one value per state component

    [goal]
    center = [12.0, 1.2, 0.0]          # per-component centre and tolerance (inf: any)
    tolerance = [0.5, 0.3, 0.15]

    [true_world]                       # see TrueWorldSettings and check_timing
    physics_dt = 0.002                 # s, in [1e-5, 0.1]
    control_period = 0.05              # s, a whole number (1 to 10,000) of physics_dt
    horizon = 60.0                     # s, in [control_period, 86,400]; at most
                                       #  1,000,000 control periods and 1e8 physics steps
    model = "my_car.xml"               # optional: an MJCF file, relative to this file's
                                       #  directory; alone, it replaces the system's
                                       #  template and keeps its element names

    [true_world.adapter]               # optional: the MJCF is a robot of your own; the
    base = "chassis"                   #  robot's root body, a child of <worldbody>: its
                                       #  subtree is the robot (obstacle contacts, the
                                       #  mass mismatch); sensors sit at its site "imu",
                                       #  added at the body's origin if absent

    [true_world.adapter.state]         # every state component of the system, by name:
    x = "qpos:root[0]"                 #  "qpos:<joint>" a hinge's or slide's position,
    y = "qpos:root[1]"                 #  "qpos:<joint>[i]" component i of any joint's
    theta = "yaw:root"                 #  qpos (free: x y z qw qx qy qz), "qvel:<joint>"
                                       #  and "qvel:<joint>[i]" the same for velocities
                                       #  (free: world vx vy vz, then body-frame angular),
                                       #  "yaw:<joint>" the heading of a free or ball
                                       #  joint's quaternion about the plane's normal

    [[true_world.adapter.actuators]]   # one table per driven actuator of the MJCF
    name = "left_motor"                #  the actuator
    action = "omega_l"                 #  the action component (system.action_names)
    scale = 1.0                        #  ctrl = scale * u + offset (u clipped to U);
    offset = 0.0                       #  without action, ctrl = offset

    [sensors]                          # optional, see wf_mujoco.scenarios.sensors; default
    gps = true                         # gps + compass + gyro (wheeled robots) or
    compass = true                     # gps + velocimeter (puck, lander)
    rangefinders = 16
    range_max = 3.0

The robot of an adapter table moves in the system's plane (``System.plane``: x–y, the
lander x–z). Placing it (``set_state``) writes the mapped components and puts every other
joint of the robot at its MJCF reference position (``qpos0``: a free joint's height and
tilt are the body's ``pos`` and ``quat``) with zero velocity. Actuators without a table
get ``ctrl = 0``; every action component must drive at least one. Any geom of the robot
that touches an obstacle or a wall is a collision; the scene's obstacles carry MuJoCo's
default contact bit 1 (contype = conaffinity = 1), so give wheels that should touch only
the floor another bit (the templates use 4) and the MJCF a plane geom named ``floor``
with both (contype = conaffinity = 5); without one, the scene adds a floor with bit 1.

Files: the MJCF, its ``<include>`` files and its assets (``file`` of mesh, skin, hfield
and texture, through ``<compiler meshdir texturedir assetdir>``) resolve as MuJoCo
resolves them, from the main MJCF file's directory, and must stay inside the scenario's
directory (no absolute paths, no ``..`` above it); ``<model file=...>`` sub-models are
not supported. They are read when the scenario is loaded — at most 1000 files of 64 MiB
each — so that the world is built without the disk; :mod:`wf_mujoco.scenarios.bundle`
keeps them with the text.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from wf_mujoco import systems
from wf_mujoco.errors import ConfigError, read_text_file, shorten
from wf_mujoco.geometry import (
    Box,
    CollisionChecker,
    Disc,
    DiscFootprint,
    GoalRegion,
    Polygon,
    RectangleChainFootprint,
    RectangleFootprint,
    Workspace,
)
from wf_mujoco.scenarios.base import (
    STATE_READERS,
    ActuatorMap,
    AdapterSpec,
    MjcfSource,
    Scenario,
    StateMap,
    TrueWorldSettings,
)
from wf_mujoco.scenarios.limits import (  # noqa: F401 - re-exported: the loader's ranges
    MAX_HORIZON,
    MAX_PHYSICS_STEPS,
    MAX_STEPS,
    MAX_SUBSTEPS,
    PHYSICS_DT_RANGE,
    check_horizon,
    check_timing,
)
from wf_mujoco.scenarios.sources import DiskFiles, MemoryFiles, mjcf_files, scenario_path
from wf_mujoco.scenarios.toml_tools import (
    TomlSource,
    as_float,
    as_str,
    as_table,
    as_vector,
    check_keys,
    require,
)

TOP_KEYS = [
    "name",
    "description",
    "tags",
    "system",
    "robot",
    "workspace",
    "obstacles",
    "start",
    "goal",
    "true_world",
    "sensors",
]
FOOTPRINT_KEYS = {
    "disc": ["shape", "radius"],
    "rectangle": ["shape", "length", "width", "offset"],
    "rectangle-chain": ["shape", "lengths", "widths", "offsets"],
}
OBSTACLE_KEYS = {
    "box": ["kind", "center", "size", "angle"],
    "polygon": ["kind", "vertices"],
    "disc": ["kind", "center", "radius"],
}
TRUE_WORLD_KEYS = ["physics_dt", "control_period", "horizon", "model", "adapter"]

ADAPTER_KEYS = ["base", "state", "actuators"]
ACTUATOR_KEYS = ["name", "action", "scale", "offset"]
MAX_NAME_LENGTH = 100
"""The longest scenario ``name`` (characters): names become parts of file names."""
_READER = re.compile(r"^(?P<reader>[a-z]+):(?P<joint>[^\[\]]+?)(?:\[(?P<index>\d+)\])?$")


def read_text(path: str | Path) -> str:
    """The text of the scenario file at ``path``; ConfigError (one line) if unreadable."""
    return read_text_file(path, what="scenario file")


def load_file(path: str | Path) -> Scenario:
    """Load and validate the scenario file at ``path`` (and the files it references)."""
    path = Path(path)
    return load_text(
        read_text(path), origin=str(path), default_name=path.stem, base_dir=path.parent
    )


def load_text(
    text: str,
    *,
    origin: str = "<string>",
    default_name: str = "scenario",
    files: Mapping[str, bytes] | None = None,
    base_dir: str | Path | None = None,
) -> Scenario:
    """Parse and validate a scenario from TOML ``text``; errors name ``origin``.

    Args:
        text: the scenario's TOML.
        origin: where it came from, for messages (a file path, ``"<string>"``).
        default_name: the name when the TOML has none.
        files: the files it references (its MJCF and the MJCF's includes and assets),
            posix paths relative to the scenario's directory → contents; given, the disk
            is never read. None: read them from ``base_dir``.
        base_dir: the scenario's directory on the disk; default the directory of
            ``origin`` when it is a path, else the working directory.
    """
    if files is not None:
        source: DiskFiles | MemoryFiles = MemoryFiles(files, origin)
    elif base_dir is not None:
        source = DiskFiles(base_dir)
    else:
        source = DiskFiles(Path(origin).parent if not origin.startswith("<") else Path.cwd())
    src = TomlSource(text, origin)
    doc = src.parse()
    check_keys(doc, TOP_KEYS, src, None)

    name = as_str(doc.get("name", default_name), src, "name")
    if not 0 < len(name) <= MAX_NAME_LENGTH or not name.isprintable():
        raise src.error(
            "name",
            f"a scenario name is 1 to {MAX_NAME_LENGTH} printable characters (it names "
            f"files and table rows); got {len(name)} characters: {shorten(repr(name))}",
        )
    description = as_str(doc.get("description", ""), src, "description")
    tags = doc.get("tags", [])
    if not isinstance(tags, list) or not all(isinstance(t, str) for t in tags):
        raise src.error("tags", f"expected a list of strings, got {tags!r}")

    system = _system(as_table(require(doc, "system", src, None), src, "system"), src)
    workspace = _workspace(doc, src)
    footprint = _footprint(as_table(require(doc, "robot", src, None), src, "robot"), system, src)
    checker = CollisionChecker(workspace, footprint, system.config_indices)

    start_table = as_table(require(doc, "start", src, None), src, "start")
    check_keys(start_table, ["state"], src, "start")
    start = _state(require(start_table, "state", src, "start"), system, src, "start.state")
    _check_bounds(start, system, src, "start.state")
    if not checker.is_free(start):
        raise src.error(
            "start.state",
            f"the start {start.tolist()} is in collision or outside the workspace "
            f"{workspace.bounds}; move it into free space",
        )

    goal = _goal(as_table(require(doc, "goal", src, None), src, "goal"), system, workspace, src)
    if not checker.is_free(goal.center):
        raise src.error(
            "goal.center",
            f"the goal centre {goal.center.tolist()} is in collision; move it into free space",
        )

    true_world = _true_world(doc.get("true_world", {}), src, source, system)
    sensors = _sensors(doc["sensors"], src) if "sensors" in doc else None
    return Scenario(
        name=name,
        system=system,
        workspace=workspace,
        checker=checker,
        start=start,
        goal=goal,
        true_world=true_world,
        sensors=sensors,
        description=description,
        tags=tuple(tags),
        source=origin,
    )


def _sensors(value: Any, src: TomlSource):
    from wf_mujoco.scenarios.sensors import SensorSuite

    table = as_table(value, src, "sensors")
    try:
        return SensorSuite.from_mapping(table)
    except ConfigError as exc:
        raise src.error(exc.key or "sensors", exc.detail) from None


def _system(table: dict[str, Any], src: TomlSource) -> systems.System:
    name = as_str(require(table, "name", src, "system"), src, "system.name")
    params = {k: v for k, v in table.items() if k != "name"}
    try:
        return systems.make(name, **params)
    except ConfigError as exc:
        key = "system.name" if exc.key is None and name not in systems.names() else exc.key
        dotted = f"system.{key}" if key and not key.startswith("system") else key
        raise ConfigError(exc.detail, source=src.where(dotted or "system"), key=dotted) from None


def _workspace(doc: dict[str, Any], src: TomlSource) -> Workspace:
    table = as_table(require(doc, "workspace", src, None), src, "workspace")
    check_keys(table, ["bounds"], src, "workspace")
    bounds = as_vector(
        require(table, "bounds", src, "workspace"), src, "workspace.bounds", length=4
    )
    if not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
        raise src.error(
            "workspace.bounds", f"bounds {bounds.tolist()} must be [xmin, ymin, xmax, ymax]"
        )
    raw = doc.get("obstacles", [])
    if not isinstance(raw, list):
        raise src.error("obstacles", "obstacles must be an array of tables: [[obstacles]]")
    obstacles = [_obstacle(o, i, src) for i, o in enumerate(raw)]
    return _build(src, "workspace", Workspace, bounds=tuple(bounds), obstacles=tuple(obstacles))


def _obstacle(table: Any, i: int, src: TomlSource):
    section = f"obstacles.{i}"
    table = as_table(table, src, section)
    kind = as_str(require(table, "kind", src, section), src, f"{section}.kind")
    if kind not in OBSTACLE_KEYS:
        raise src.error(
            f"{section}.kind", f"unknown obstacle kind {kind!r}; known: {', '.join(OBSTACLE_KEYS)}"
        )
    check_keys(table, OBSTACLE_KEYS[kind], src, section)

    def vec(key: str, length: int) -> np.ndarray:
        return as_vector(require(table, key, src, section), src, f"{section}.{key}", length=length)

    if kind == "box":
        angle = as_float(table.get("angle", 0.0), src, f"{section}.angle")
        return _build(src, section, Box, center=vec("center", 2), size=vec("size", 2), angle=angle)
    if kind == "disc":
        radius = as_float(require(table, "radius", src, section), src, f"{section}.radius")
        return _build(src, section, Disc, center=vec("center", 2), radius=radius)
    vertices = require(table, "vertices", src, section)
    if not isinstance(vertices, list) or not all(
        isinstance(v, list) and len(v) == 2 for v in vertices
    ):
        raise src.error(f"{section}.vertices", "vertices must be a list of [x, y] pairs")
    rows = [as_vector(v, src, f"{section}.vertices") for v in vertices]
    return _build(src, section, Polygon, vertices=np.array(rows))


def _footprint(table: dict[str, Any], system: systems.System, src: TomlSource):
    shape = as_str(require(table, "shape", src, "robot"), src, "robot.shape")
    if shape not in FOOTPRINT_KEYS:
        raise src.error(
            "robot.shape", f"unknown robot shape {shape!r}; known: {', '.join(FOOTPRINT_KEYS)}"
        )
    check_keys(table, FOOTPRINT_KEYS[shape], src, "robot")
    if shape == "disc":
        radius = as_float(require(table, "radius", src, "robot"), src, "robot.radius")
        return _build(src, "robot", DiscFootprint, radius=radius)
    if shape == "rectangle":
        length = as_float(require(table, "length", src, "robot"), src, "robot.length")
        width = as_float(require(table, "width", src, "robot"), src, "robot.width")
        offset = as_float(table.get("offset", 0.0), src, "robot.offset")
        return _build(src, "robot", RectangleFootprint, length=length, width=width, offset=offset)
    hitches = getattr(system, "hitch_lengths", None)
    if hitches is None:
        raise src.error(
            "robot.shape",
            f"a rectangle-chain footprint needs a system with trailers, not {system.name!r}; "
            "use shape = 'rectangle' or system name 'car-trailers'",
        )
    k = len(hitches) + 1
    lists = {
        key: as_vector(require(table, key, src, "robot"), src, f"robot.{key}", length=k)
        for key in ("lengths", "widths", "offsets")
    }
    return _build(src, "robot", RectangleChainFootprint, hitch_lengths=tuple(hitches), **lists)


def _state(value: Any, system: systems.System, src: TomlSource, key: str) -> np.ndarray:
    names = ", ".join(system.state_names)
    if not isinstance(value, list) or len(value) != system.state_dim:
        got = len(value) if isinstance(value, list) else type(value).__name__
        raise src.error(
            key, f"expected {system.state_dim} values ({names}) for {system.name}, got {got}"
        )
    return system.wrap(as_vector(value, src, key, length=system.state_dim))


def _check_bounds(x: np.ndarray, system: systems.System, src: TomlSource, key: str) -> None:
    low, high = system.state_lower, system.state_upper
    bad = np.flatnonzero((x < low) | (x > high))
    if bad.size:
        i = int(bad[0])
        raise src.error(
            key,
            f"{system.state_names[i]} = {x[i]} is outside its bounds [{low[i]}, {high[i]}]",
        )


def _goal(
    table: dict[str, Any], system: systems.System, workspace: Workspace, src: TomlSource
) -> GoalRegion:
    check_keys(table, ["center", "tolerance"], src, "goal")
    center = _state(require(table, "center", src, "goal"), system, src, "goal.center")
    tol_raw = require(table, "tolerance", src, "goal")
    tolerance = as_vector(tol_raw, src, "goal.tolerance", length=system.state_dim, allow_inf=True)
    if not (tolerance > 0).all():
        raise src.error("goal.tolerance", "every tolerance must be positive (use inf for 'any')")
    xmin, ymin, xmax, ymax = workspace.bounds
    px, py = center[list(system.config_indices[:2])]
    if not (xmin < px < xmax and ymin < py < ymax):
        raise src.error(
            "goal.center",
            f"the goal position ({px}, {py}) is outside the workspace bounds "
            f"{list(workspace.bounds)}; move it inside",
        )
    return _build(
        src,
        "goal",
        GoalRegion,
        center=center,
        tolerance=tolerance,
        angle_indices=system.angle_indices,
    )


def _true_world(
    value: Any, src: TomlSource, files: DiskFiles | MemoryFiles, system: systems.System
) -> TrueWorldSettings:
    table = as_table(value, src, "true_world")
    check_keys(table, TRUE_WORLD_KEYS, src, "true_world")
    kwargs: dict[str, Any] = {}
    for key in ("physics_dt", "control_period", "horizon"):
        if key in table:
            kwargs[key] = as_float(table[key], src, f"true_world.{key}", positive=True)
    defaults = TrueWorldSettings()
    try:
        check_timing(*(kwargs.get(k, getattr(defaults, k)) for k in TRUE_WORLD_KEYS[:3]))
    except ConfigError as exc:
        given = [f"true_world.{k}" for k in TRUE_WORLD_KEYS[:3] if k in table]
        key = exc.key if exc.key[11:] in table else next(iter(given), "true_world")
        raise src.error(key, exc.detail) from None
    if "model" in table:
        given = as_str(table["model"], src, "true_world.model")
        try:
            rel = scenario_path(given, what="the MJCF file", source=None)
        except ConfigError as exc:
            raise src.error("true_world.model", exc.detail) from None
        location = files.location(rel)
        if not files.exists(rel):
            raise src.error(
                "true_world.model",
                f"no MJCF file at {location}; give a path (relative to the scenario file) to "
                "a model with the element names of the system's template in assets/, or to "
                "your robot's MJCF with a [true_world.adapter] table",
            )
        kwargs["model"] = location
        kwargs["mjcf"] = MjcfSource(rel, mjcf_files(rel, files), location)
    if "adapter" in table:
        if "model" not in table:
            raise src.error(
                "true_world.adapter",
                'an adapter table needs the robot\'s MJCF: add model = "my_robot.xml" to '
                "[true_world]",
            )
        kwargs["adapter"] = _adapter(table["adapter"], src, system)
    return _build(src, "true_world", TrueWorldSettings, **kwargs)


def _adapter(value: Any, src: TomlSource, system: systems.System) -> AdapterSpec:
    """The ``[true_world.adapter]`` table, checked against the system's x and u."""
    section = "true_world.adapter"
    table = as_table(value, src, section)
    check_keys(table, ADAPTER_KEYS, src, section)
    base = as_str(require(table, "base", src, section), src, f"{section}.base")
    if not base:
        raise src.error(f"{section}.base", "give the name of the robot's root body")
    state_table = as_table(require(table, "state", src, section), src, f"{section}.state")
    check_keys(state_table, list(system.state_names), src, f"{section}.state")
    state = []
    for name in system.state_names:
        key = f"{section}.state.{name}"
        if name not in state_table:
            raise ConfigError(
                f"the state component {name!r} of {system.name!r} is not mapped; add "
                f'{name} = "qpos:<joint>" (or qvel:, yaw:) to [{section}.state]',
                source=src.where(f"{section}.state"),
                key=key,
            )
        state.append(_state_map(name, as_str(state_table[name], src, key), src, key))
    raw = require(table, "actuators", src, section)
    if not isinstance(raw, list) or not raw:
        raise src.error(
            f"{section}.actuators",
            "actuators must be a non-empty array of tables: [[true_world.adapter.actuators]]",
        )
    actuators = [_actuator(item, i, src, system) for i, item in enumerate(raw)]
    names = [a.name for a in actuators]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise src.error(
                f"{section}.actuators.{i}.name",
                f"actuator {name!r} is listed twice; give each actuator one table",
            )
    spec = AdapterSpec(base, tuple(state), tuple(actuators))
    try:
        spec.check(system)
    except ConfigError as exc:
        raise src.error(exc.key or section, exc.detail) from None
    return spec


def _state_map(name: str, text: str, src: TomlSource, key: str) -> StateMap:
    match = _READER.match(text.strip())
    if match is None or match["reader"] not in STATE_READERS:
        raise src.error(
            key,
            f'{text!r} is not a state reader; use "qpos:<joint>", "qpos:<joint>[i]", '
            '"qvel:<joint>", "qvel:<joint>[i]" or "yaw:<joint>"',
        )
    index = None if match["index"] is None else int(match["index"])
    if match["reader"] == "yaw" and index is not None:
        raise src.error(key, f"{text!r}: yaw reads the whole quaternion; drop the [index]")
    return StateMap(name, match["reader"], match["joint"].strip(), index)


def _actuator(value: Any, i: int, src: TomlSource, system: systems.System) -> ActuatorMap:
    section = f"true_world.adapter.actuators.{i}"
    table = as_table(value, src, section)
    check_keys(table, ACTUATOR_KEYS, src, section)
    name = as_str(require(table, "name", src, section), src, f"{section}.name")
    action = None
    if "action" in table:
        action = as_str(table["action"], src, f"{section}.action")
        if action not in system.action_names:
            raise src.error(
                f"{section}.action",
                f"{action!r} is not an action component of {system.name!r}; use one of "
                f"{', '.join(system.action_names)}",
            )
    scale = as_float(table.get("scale", 1.0), src, f"{section}.scale")
    offset = as_float(table.get("offset", 0.0), src, f"{section}.offset")
    for key, v in (("scale", scale), ("offset", offset)):
        if not np.isfinite(v):
            raise src.error(f"{section}.{key}", f"{key} must be finite, got {v}")
    return ActuatorMap(name, action, scale, offset)


def _build(src: TomlSource, key: str, cls, **kwargs):
    """Construct ``cls``; a ConfigError or ValueError from its validation gets located."""
    try:
        return cls(**kwargs)
    except (ConfigError, ValueError) as exc:
        detail = exc.detail if isinstance(exc, ConfigError) else str(exc)
        raise src.error(key, detail) from None
