"""The true world's scene: a robot's MJCF plus the scenario's obstacles, walls and goal.

:func:`build_scene` adds to (a copy of) a robot's :class:`mujoco.MjSpec`, in its
worldbody, the planner's obstacles with exactly the planner's geometry extruded out of
the motion plane (Box → box, Disc → cylinder, Polygon → one convex mesh prism per convex
piece), four walls whose inner faces lie on the workspace bounds, a translucent goal
marker, optionally the planned path, a light, a textured floor and two cameras
(``track`` follows the robot, ``top`` frames the whole workspace).

Ground robots move in the world x–y plane, obstacles stand on the floor (z ∈ [0, h]).
The lander moves in the x–z plane: the workspace's (x, y) is the world's (x, z), the
floor is at z = ymin, and obstacles are slabs y ∈ [−d/2, d/2] thick enough to cover
the lander.

Contact bits follow :mod:`wf_mujoco.sim.robots`: obstacles and walls keep MuJoCo's
default contype = conaffinity = :data:`OBSTACLE_BITS` (1), which robot chassis carry and
wheels (ground bit only) do not. The scene brings its own light: lights in the robot's
worldbody (there for running the asset standalone) are removed.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import mujoco
import numpy as np

from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.geometry import Box, Disc, Obstacle, Polygon
from wf_mujoco.scenarios import Scenario
from wf_mujoco.sim.base import OBSTACLE_GROUP, VISUAL_GROUP
from wf_mujoco.systems.base import real_param

__all__ = [
    "OBSTACLE_BITS",
    "Scene",
    "build_scene",
    "robot_obstacle_contacts",
]

OBSTACLE_BITS = 1

ROBOT_BODY = "base"
CAMERAS = ("track", "top")
# Offscreen framebuffer of a scene, enough for 1080p video.
_OFFSCREEN = (1920, 1080)
_MAX_PATH_SEGMENTS = 400

_OBSTACLE_RGBA = (0.58, 0.40, 0.30, 1.0)
_WALL_RGBA = (0.28, 0.30, 0.36, 1.0)
_GOAL_RGBA = (0.10, 0.80, 0.25, 0.35)
_HEADING_RGBA = (0.05, 0.55, 0.15, 0.9)
_PATH_RGBA = (1.00, 0.55, 0.00, 1.0)  # opaque: translucent geoms are slow on llvmpipe

# World directions of the plane's u and v axes and of its normal (u × v).
_AXES = {
    "xy": np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
    "xz": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
}


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled scene: the robot in the scenario's world.

    Attributes:
        spec: the composed MjSpec (recompile it after edits).
        model: the compiled model.
        plane: ``"xy"`` (ground robots) or ``"xz"`` (the lander).
        obstacle_geom_ids: ``(K,)`` ids of every obstacle and wall geom.
        robot_geom_ids: ``(R,)`` ids of every geom on a moving body (the robot's).
        goal_geom_ids: ``(G,)`` ids of the goal marker geoms (visual only).
        path_geom_ids: ``(P,)`` ids of the planned-path capsules (visual only).
        cameras: names of the scene's cameras.
    """

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    plane: str
    obstacle_geom_ids: np.ndarray
    robot_geom_ids: np.ndarray
    goal_geom_ids: np.ndarray
    path_geom_ids: np.ndarray
    cameras: tuple[str, ...] = CAMERAS
    _robot_obstacle: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("obstacle_geom_ids", "robot_geom_ids", "goal_geom_ids", "path_geom_ids"):
            ids = np.asarray(getattr(self, name), dtype=int).copy()
            ids.setflags(write=False)
            object.__setattr__(self, name, ids)
        # (ngeom, ngeom) lookup: is this geom pair robot–obstacle (either order)?
        pair = np.zeros((self.model.ngeom, self.model.ngeom), dtype=bool)
        pair[np.ix_(self.robot_geom_ids, self.obstacle_geom_ids)] = True
        pair |= pair.T
        object.__setattr__(self, "_robot_obstacle", pair)

    def robot_obstacle_contacts(self, data: mujoco.MjData) -> bool:
        """Whether any robot geom touches an obstacle or wall geom in ``data``'s contacts.

        Reads the contacts of the last ``mj_step``/``mj_forward``/``mj_collision``; a
        contact counts when the geoms touch or penetrate (dist ≤ 0), not when they are
        merely inside a geom margin.
        """
        if data.ncon == 0:
            return False
        con = data.contact  # the ncon active contacts
        hit = self._robot_obstacle[con.geom1, con.geom2] & (con.dist <= 0.0)
        return np.count_nonzero(hit) > 0


def robot_obstacle_contacts(model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> bool:
    """Whether the robot touches an obstacle or wall in ``data`` (see :class:`Scene`).

    ``model`` may be a perturbed copy of ``scene.model`` with the same geoms.
    """
    if model.ngeom != scene.model.ngeom:
        raise ConfigError(
            f"model has {model.ngeom} geoms but the scene's has {scene.model.ngeom}; pass "
            "the model compiled from scene.spec (or a copy with the same geoms)"
        )
    return scene.robot_obstacle_contacts(data)


def build_scene(
    scenario: Scenario,
    robot: mujoco.MjSpec,
    *,
    plan_path: np.ndarray | None = None,
    height: float = 1.0,
    plane: str | None = None,
    aspect: float = 4.0 / 3.0,
) -> Scene:
    """Compose and compile the scene of ``scenario`` around ``robot`` (which is not changed).

    Args:
        scenario: a :class:`wf_mujoco.scenarios.Scenario`.
        robot: the robot's MjSpec, main body ``base`` (see :mod:`wf_mujoco.sim.base`).
        plan_path: ``(T, 2)`` planned path in workspace coordinates (m), drawn as
            visual capsules; None draws none.
        height: extrusion of obstacles and walls out of the plane, m (x–z plane: their
            depth along y, enlarged to cover the lander if needed).
        plane: ``"xy"`` or ``"xz"``; None takes the system's ``plane`` attribute (``"xy"``
            by default; the lander: ``"xz"``).
        aspect: width / height of the images the ``top`` camera is framed for.

    Raises:
        ConfigError: a bad argument, a robot without a ``base`` body, or MJCF that
            MuJoCo does not compile (the message quotes MuJoCo's).
    """
    plane = getattr(scenario.system, "plane", "xy") if plane is None else plane
    if plane not in _AXES:
        raise ConfigError(f"plane must be 'xy' or 'xz'; got {plane!r}")
    height = real_param("height", height, low=0.0, unit="m, the obstacles' extrusion")
    aspect = real_param("aspect", aspect, low=0.0, unit="image width / height")
    path = None if plan_path is None else _check_path(plan_path)
    where = f"{scenario.source} (robot model {robot.modelname!r})"
    spec = robot.copy()
    if spec.body(ROBOT_BODY) is None:
        bodies = ", ".join(b.name or "<unnamed>" for b in spec.bodies[1:]) or "none"
        raise ConfigError(
            f"the robot has no body named {ROBOT_BODY!r} (bodies: {bodies}); name the "
            f"robot's main body {ROBOT_BODY!r} as wf_mujoco.sim.base describes",
            source=where,
        )
    robot_model = _compile(spec, where)
    builder = _Builder(scenario, spec, robot_model, plane, height, aspect)
    try:
        builder.compose(path)
    except ValueError as exc:  # MuJoCo refuses an element (a repeated name, say)
        raise ConfigError(f"cannot compose the scene: {_one_line(exc)}", source=where) from None
    model = _compile(spec, where)

    def ids(names: list[str]) -> np.ndarray:
        return np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names], dtype=int
        )

    return Scene(
        spec=spec,
        model=model,
        plane=plane,
        obstacle_geom_ids=ids(builder.obstacle_names),
        robot_geom_ids=np.flatnonzero(model.geom_bodyid != 0),
        goal_geom_ids=ids(builder.goal_names),
        path_geom_ids=ids(builder.path_names),
    )


def _one_line(exc: BaseException) -> str:
    return "; ".join(s.strip() for s in str(exc).splitlines() if s.strip())


def _compile(spec: mujoco.MjSpec, where: str) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise ConfigError(
            f"MuJoCo cannot compile the scene: {_one_line(exc)}", source=where
        ) from None


def _check_path(plan_path: np.ndarray) -> np.ndarray:
    try:
        p = np.asarray(plan_path, dtype=float)
    except (TypeError, ValueError):
        raise InvalidStateError(
            f"plan_path must be a (T, 2) array; got {plan_path!r:.60}"
        ) from None
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2 or not np.isfinite(p).all():
        raise InvalidStateError(
            f"plan_path must be a finite (T, 2) array of workspace points with T >= 2; got "
            f"shape {p.shape}"
        )
    if len(p) > _MAX_PATH_SEGMENTS + 1:
        p = p[np.linspace(0, len(p) - 1, _MAX_PATH_SEGMENTS + 1).round().astype(int)]
    return p


def _nice_step(length: float) -> float:
    """The largest of 1, 2, 5 × 10^k not above ``length``."""
    base = 10.0 ** np.floor(np.log10(length))
    return float(base * max(s for s in (1.0, 2.0, 5.0) if s * base <= length))


class _Builder:
    """Adds the scenario's elements to ``spec``; remembers the names of what it added."""

    def __init__(
        self,
        scenario: Scenario,
        spec: mujoco.MjSpec,
        robot_model: mujoco.MjModel,
        plane: str,
        height: float,
        aspect: float,
    ):
        self.sc = scenario
        self.spec = spec
        self.world = spec.worldbody
        self.plane = plane
        self.axes = _AXES[plane]
        self.aspect = aspect
        xmin, ymin, xmax, ymax = scenario.workspace.bounds
        self.lo, self.hi = np.array([xmin, ymin]), np.array([xmax, ymax])
        self.center = 0.5 * (self.lo + self.hi)
        self.span = float(max(xmax - xmin, ymax - ymin))
        self.wall = max(0.1, 0.01 * self.span)  # wall thickness, m
        # Robot at qpos0: its body frame and how far its geoms reach off the plane.
        data = mujoco.MjData(robot_model)
        mujoco.mj_kinematics(robot_model, data)
        bid = mujoco.mj_name2id(robot_model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY)
        self.base_mat = data.xmat[bid].reshape(3, 3).copy()
        moving = robot_model.geom_bodyid != 0
        normal = self.axes[2]
        off_plane = np.abs(data.geom_xpos[moving] @ normal) + robot_model.geom_rbound[moving]
        reach = float(off_plane.max()) if moving.any() else 0.0
        if plane == "xy":
            self.w_lo, self.w_hi = 0.0, height
        else:
            half = max(0.5 * height, reach + 0.1)
            self.w_lo, self.w_hi = -half, half
        self.robot_reach = reach
        q = np.asarray(scenario.start, dtype=float)[list(scenario.system.config_indices)]
        fx0, fy0, fx1, fy1 = scenario.footprint.shapely_at(q).bounds
        self.robot_size = float(max(fx1 - fx0, fy1 - fy0))
        self.obstacle_names: list[str] = []
        self.goal_names: list[str] = []
        self.path_names: list[str] = []

    # --------------------------------------------------------------- helpers

    def world_point(self, u: float, v: float, w: float) -> np.ndarray:
        """World position of plane coordinates (u, v) at offset w along the normal."""
        return u * self.axes[0] + v * self.axes[1] + w * self.axes[2]

    def frame_quat(self, angle: float = 0.0) -> np.ndarray:
        """Quaternion of a frame whose x axis is at ``angle`` in the plane, z on the normal."""
        c, s = np.cos(angle), np.sin(angle)
        local = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        mat = self.axes.T @ local
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, mat.reshape(-1))
        return quat

    def add_box(self, name, center, half, w_range, rgba, group, angle=0.0, bits=OBSTACLE_BITS):
        w0, w1 = w_range
        return self.world.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=self.world_point(center[0], center[1], 0.5 * (w0 + w1)),
            quat=self.frame_quat(angle),
            size=[half[0], half[1], 0.5 * (w1 - w0)],
            rgba=rgba,
            group=group,
            contype=bits,
            conaffinity=bits,
        )

    def add_capsule(self, name, a, b, w, radius, rgba):
        return self.world.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*self.world_point(a[0], a[1], w), *self.world_point(b[0], b[1], w)],
            size=[radius, 0.0, 0.0],
            rgba=rgba,
            group=VISUAL_GROUP,
            contype=0,
            conaffinity=0,
        )

    # --------------------------------------------------------------- elements

    def compose(self, path: np.ndarray | None) -> None:
        self.add_look()
        for i, ob in enumerate(self.sc.workspace.obstacles):
            self.add_obstacle(i, ob)
        self.add_walls()
        self.add_goal()
        if path is not None:
            self.add_path(path)
        self.add_cameras()

    def add_look(self) -> None:
        spec = self.spec
        g = spec.visual.global_
        g.offwidth, g.offheight = max(g.offwidth, _OFFSCREEN[0]), max(g.offheight, _OFFSCREEN[1])
        # The sun (added last) lights the scene; a dim headlight keeps shaded sides readable.
        spec.visual.headlight.diffuse = [0.2, 0.2, 0.2]
        spec.visual.headlight.ambient = [0.1, 0.1, 0.1]
        for light in list(self.world.lights):
            spec.delete(light)
        spec.add_texture(
            name="wf_sky",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=[0.62, 0.76, 0.90],
            rgb2=[0.95, 0.96, 0.98],
            width=256,
            height=1536,
        )
        spec.add_texture(
            name="wf_checker",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            rgb1=[0.80, 0.80, 0.77],
            rgb2=[0.68, 0.68, 0.65],
            mark=mujoco.mjtMark.mjMARK_EDGE,
            markrgb=[0.62, 0.62, 0.60],
            width=256,
            height=256,
        )
        cell = _nice_step(self.span / 20.0)
        mat = spec.add_material(
            name="wf_floor", texrepeat=[0.5 / cell, 0.5 / cell], texuniform=True, reflectance=0.1
        )
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "wf_checker"
        floor = spec.geom("floor")
        if floor is None:
            floor = self.world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE)
        margin = 0.25 * self.span
        half_u = 0.5 * (self.hi[0] - self.lo[0]) + margin
        if self.plane == "xy":
            floor.pos = [*self.center, 0.0]
            floor.size = [half_u, 0.5 * (self.hi[1] - self.lo[1]) + margin, cell]
        else:
            floor.pos = [self.center[0], 0.0, self.lo[1]]
            floor.size = [half_u, max(self.w_hi, 0.25 * self.span), cell]
        floor.material = "wf_floor"
        floor.rgba = [0.5, 0.5, 0.5, 1.0]  # MJCF's default, so the material's colours show
        # Aimed at the workspace centre: the shadow map is centred on the light's ray.
        sun = np.array([0.3, 0.5, -1.0]) / np.linalg.norm([0.3, 0.5, -1.0])
        self.world.add_light(
            name="wf_sun",
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
            pos=self.world_point(self.center[0], self.center[1], 0.0) - 2.0 * self.span * sun,
            dir=sun,
            diffuse=[0.45, 0.45, 0.45],
            ambient=[0.25, 0.25, 0.25],
            specular=[0.1, 0.1, 0.1],
            castshadow=True,
        )

    def add_obstacle(self, i: int, ob: Obstacle) -> None:
        w_mid = 0.5 * (self.w_lo + self.w_hi)
        bits, w_half = OBSTACLE_BITS, 0.5 * (self.w_hi - self.w_lo)
        common = dict(rgba=_OBSTACLE_RGBA, group=OBSTACLE_GROUP, contype=bits, conaffinity=bits)
        if isinstance(ob, Box):
            name = f"obstacle_{i}"
            half = (0.5 * ob.size[0], 0.5 * ob.size[1])
            w_range = (self.w_lo, self.w_hi)
            self.add_box(name, ob.center, half, w_range, _OBSTACLE_RGBA, OBSTACLE_GROUP, ob.angle)
            self.obstacle_names.append(name)
        elif isinstance(ob, Disc):
            name = f"obstacle_{i}"
            self.world.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                pos=self.world_point(ob.center[0], ob.center[1], w_mid),
                quat=self.frame_quat(),
                size=[ob.radius, w_half, 0.0],
                **common,
            )
            self.obstacle_names.append(name)
        elif isinstance(ob, Polygon):
            for j, piece in enumerate(ob.convex_pieces):
                name = f"obstacle_{i}_{j}"
                prism = [
                    self.world_point(u, v, w) for w in (self.w_lo, self.w_hi) for u, v in piece
                ]
                self.spec.add_mesh(name=name, uservert=np.concatenate(prism).tolist())
                self.world.add_geom(
                    name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, **common
                )
                self.obstacle_names.append(name)
        else:
            raise ConfigError(
                f"obstacle {i} is a {type(ob).__name__}; the scene builds Box, Disc and "
                "Polygon obstacles"
            )

    def add_walls(self) -> None:
        (u0, v0), (u1, v1) = self.lo, self.hi
        t = self.wall
        hu, hv = 0.5 * (u1 - u0) + t, 0.5 * (v1 - v0) + t
        cu, cv = self.center
        walls = {
            "wall_xmin": ((u0 - 0.5 * t, cv), (0.5 * t, hv)),
            "wall_xmax": ((u1 + 0.5 * t, cv), (0.5 * t, hv)),
            "wall_ymin": ((cu, v0 - 0.5 * t), (hu, 0.5 * t)),
            "wall_ymax": ((cu, v1 + 0.5 * t), (hu, 0.5 * t)),
        }
        for name, (center, half) in walls.items():
            self.add_box(name, center, half, (self.w_lo, self.w_hi), _WALL_RGBA, OBSTACLE_GROUP)
            self.obstacle_names.append(name)

    def add_goal(self) -> None:
        goal, system = self.sc.goal, self.sc.system
        pos = list(system.config_indices[:2])
        c = np.asarray(goal.center)[pos]
        tol = np.asarray(goal.tolerance)[pos]
        lo, hi = np.maximum(c - tol, self.lo), np.minimum(c + tol, self.hi)
        if self.plane == "xy":
            w_range = (0.002, 0.022)
        else:
            r = max(self.robot_reach, 0.05)
            w_range = (-r, r)
        center, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        self.add_box("goal_marker", center, half, w_range, _GOAL_RGBA, VISUAL_GROUP, bits=0)
        self.goal_names.append("goal_marker")
        h = system.heading_index
        if h is not None and goal.tolerance[h] < np.pi:
            length = max(self.robot_size, 2.0 * float(np.max(np.minimum(tol, self.span))))
            theta = float(goal.center[h])
            tip = c + length * np.array([np.cos(theta), np.sin(theta)])
            self.add_capsule("goal_heading", c, tip, 0.04, 0.03 * length, _HEADING_RGBA)
            self.goal_names.append("goal_heading")

    def add_path(self, path: np.ndarray) -> None:
        radius = max(0.02, 0.004 * self.span)
        w = 0.05 if self.plane == "xy" else 0.0
        for k, (a, b) in enumerate(itertools.pairwise(path)):
            if np.allclose(a, b, rtol=0.0, atol=1e-9):
                continue
            name = f"plan_path_{k}"
            self.add_capsule(name, a, b, w, radius, _PATH_RGBA)
            self.path_names.append(name)

    def add_cameras(self) -> None:
        # top: orthographic, fovy is then the image's vertical extent in metres.
        extent_u = self.hi[0] - self.lo[0] + 2.0 * self.wall
        extent_v = self.hi[1] - self.lo[1] + 2.0 * self.wall
        distance = 2.0 * self.span + self.w_hi
        # Seen from the normal's side (above for x–y, from −y for x–z), v axis up.
        normal = self.axes[2]
        self.world.add_camera(
            name="top",
            pos=self.world_point(*self.center, 0.0) + distance * normal,
            quat=self._look_quat(-normal, self.axes[1]),
            proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC,
            fovy=1.04 * max(extent_v, extent_u / self.aspect),
        )
        # track: follows the robot's centre of mass; ground robots seen from behind
        # (−y) looking down at 60°, the lander from the side (−y).
        d = max(4.0 * self.robot_size, 0.2 * self.span, 2.0)
        if self.plane == "xy":
            pitch = np.deg2rad(60.0)
            view = np.array([0.0, np.cos(pitch), -np.sin(pitch)])
            up_hint = np.array([0.0, 0.0, 1.0])
        else:
            view = np.array([0.0, 1.0, 0.0])
            up_hint = np.array([0.0, 0.0, 1.0])
        world_quat = self._look_quat(view, up_hint)
        world_mat = np.empty(9)
        mujoco.mju_quat2Mat(world_mat, world_quat)
        # The camera lives in the base body; express its world pose in the body frame.
        local_mat = self.base_mat.T @ world_mat.reshape(3, 3)
        local_quat = np.empty(4)
        mujoco.mju_mat2Quat(local_quat, local_mat.reshape(-1))
        self.spec.body(ROBOT_BODY).add_camera(
            name="track",
            mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
            pos=self.base_mat.T @ (-d * view),
            quat=local_quat,
            fovy=45.0,
        )

    @staticmethod
    def _look_quat(view: np.ndarray, up_hint: np.ndarray) -> np.ndarray:
        """Quaternion of a camera looking along ``view`` with image-up nearest ``up_hint``."""
        z = -np.asarray(view, dtype=float)
        z /= np.linalg.norm(z)
        x = np.cross(up_hint, z)
        if np.linalg.norm(x) < 1e-9:  # looking straight along the hint: world y is up
            x = np.cross(np.array([0.0, 1.0, 0.0]), z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.column_stack([x, y, z]).reshape(-1))
        return quat
