"""Scenes: every scenario composes and compiles, and MuJoCo sees the planner's geometry.

The oracle for the obstacles is the planner's own point test
(``Workspace.point_is_free``, shapely for polygons, exact circles for discs) against
rays cast through MuJoCo's obstacle geoms (``mj_ray`` restricted to OBSTACLE_GROUP).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import shapely

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.geometry import Box, Disc, Polygon
from wf_mujoco.resources import asset_xml
from wf_mujoco.sim import robots
from wf_mujoco.sim.base import OBSTACLE_GROUP, VISUAL_GROUP
from wf_mujoco.sim.scene import OBSTACLE_BITS, Scene, build_scene, robot_obstacle_contacts

# Stand-in for the lander: a 1.0 m wide, 0.8 m tall, 0.8 m deep box sliding in x and z.
LANDER_XML = """
<mujoco model="lander-standin">
  <option gravity="0 0 -1.62"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <body name="base">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <joint name="slide_z" type="slide" axis="0 0 1"/>
      <geom name="hull" type="box" size="0.5 0.4 0.4" mass="1"/>
      <site name="imu"/>
    </body>
  </worldbody>
</mujoco>
"""
RAY_START = 10.0


def puck_spec() -> mujoco.MjSpec:
    """The shipped puck (it hovers over the floor and touches obstacles)."""
    spec = mujoco.MjSpec.from_string(asset_xml("puck"))
    if spec.body("base") is None:  # the asset's body was once named "puck"
        spec.body("puck").name = "base"
    return spec


def robot_spec(sc) -> mujoco.MjSpec:
    return mujoco.MjSpec.from_string(LANDER_XML) if sc.system.name == "lander" else puck_spec()


def place(model: mujoco.MjModel, data: mujoco.MjData, uv) -> None:
    """Put the stand-in robot's centre at plane point ``uv`` (both robots: qpos = (u, v))."""
    data.qpos[:] = 0.0
    data.qpos[:2] = uv
    mujoco.mj_forward(model, data)


@pytest.fixture(scope="module", params=scenarios.names())
def built(request) -> tuple[object, Scene]:
    sc = scenarios.load(request.param)
    return sc, build_scene(sc, robot_spec(sc))


def geom_names(model: mujoco.MjModel, ids) -> list[str]:
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(i)) for i in ids]


def plane_aabb(scene: Scene, name: str) -> np.ndarray:
    """``(2, 2)`` rows lo, hi of a box geom's extent in plane coordinates (u, v)."""
    m, d = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_kinematics(m, d)
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
    half = np.abs(d.geom_xmat[g].reshape(3, 3)) @ m.geom_size[g]
    axes = [0, 1] if scene.plane == "xy" else [0, 2]
    c = d.geom_xpos[g][axes]
    return np.array([c - half[axes], c + half[axes]])


def test_every_scenario_compiles_with_named_parts(built):
    sc, scene = built
    m = scene.model
    expected = []
    for i, ob in enumerate(sc.workspace.obstacles):
        if isinstance(ob, Polygon):
            expected += [f"obstacle_{i}_{j}" for j in range(len(ob.convex_pieces))]
        else:
            expected.append(f"obstacle_{i}")
    expected += ["wall_xmin", "wall_xmax", "wall_ymin", "wall_ymax"]
    assert geom_names(m, scene.obstacle_geom_ids) == expected
    assert (m.geom_group[scene.obstacle_geom_ids] == OBSTACLE_GROUP).all()
    assert (m.geom_contype[scene.obstacle_geom_ids] == OBSTACLE_BITS).all()
    assert (m.geom_conaffinity[scene.obstacle_geom_ids] == OBSTACLE_BITS).all()
    base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
    assert len(scene.robot_geom_ids) > 0 and (m.geom_bodyid[scene.robot_geom_ids] == base).all()
    assert scene.plane == ("xz" if sc.system.name == "lander" else "xy")
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor") >= 0
    assert m.nlight >= 1


def test_obstacle_geoms_match_planner_geometry(built):
    """A point is in an obstacle for the planner iff a ray through it hits an obstacle geom."""
    sc, scene = built
    m, d = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_forward(m, d)
    ws = sc.workspace
    xmin, ymin, xmax, ymax = ws.bounds
    rng = np.random.default_rng(7)
    pts = [rng.uniform((xmin, ymin), (xmax, ymax), size=(1500, 2))]
    for ob in ws.obstacles:  # around each obstacle, and within 1 mm of its boundary
        lo, hi = np.array(ob.bounds[:2]) - 0.3, np.array(ob.bounds[2:]) + 0.3
        pts.append(rng.uniform(lo, hi, size=(200, 2)))
        if isinstance(ob, Disc):
            phi = rng.uniform(0.0, 2.0 * np.pi, 300)
            on_edge = np.array(ob.center) + ob.radius * np.column_stack([np.cos(phi), np.sin(phi)])
        else:
            s = rng.uniform(0.0, ob.shapely.boundary.length, 300)
            on_edge = shapely.get_coordinates(ob.shapely.boundary.interpolate(s))
        phi = rng.uniform(0.0, 2.0 * np.pi, len(on_edge))
        step = rng.uniform(1e-6, 1e-3, len(on_edge))[:, None]
        pts.append(on_edge + step * np.column_stack([np.cos(phi), np.sin(phi)]))
    p = np.concatenate(pts)
    p = p[(p[:, 0] > xmin) & (p[:, 0] < xmax) & (p[:, 1] > ymin) & (p[:, 1] < ymax)]
    # Points within 1e-7 m of an obstacle's boundary are left out (a tie either way).
    edge = np.full(len(p), np.inf)
    for ob in ws.obstacles:
        if isinstance(ob, Disc):
            gap = np.abs(np.hypot(*(p - ob.center).T) - ob.radius)
        else:
            gap = shapely.distance(ob.shapely.boundary, shapely.points(p))
        edge = np.minimum(edge, gap)
    p = p[edge > 1e-7]
    inside_planner = ~ws.point_is_free(p)
    groups = np.zeros(6, dtype=np.uint8)
    groups[OBSTACLE_GROUP] = 1
    geomid = np.array([-1], dtype=np.int32)
    if scene.plane == "xy":
        starts = np.column_stack([p, np.full(len(p), RAY_START)])
        vec = np.array([0.0, 0.0, -1.0])
    else:
        starts = np.column_stack([p[:, 0], np.full(len(p), -RAY_START), p[:, 1]])
        vec = np.array([0.0, 1.0, 0.0])
    obstacle_ids = set(scene.obstacle_geom_ids[:-4].tolist())  # the four walls come last
    inside_mujoco = np.empty(len(p), dtype=bool)
    dists = []
    for k, start in enumerate(starts):
        dist = mujoco.mj_ray(m, d, start, vec, groups, 1, -1, geomid)
        inside_mujoco[k] = dist >= 0
        if dist >= 0:
            assert int(geomid[0]) in obstacle_ids
            dists.append(dist)
    wrong = np.flatnonzero(inside_mujoco != inside_planner)
    assert wrong.size == 0, f"{wrong.size} of {len(p)} points disagree, e.g. {p[wrong[:3]]}"
    assert inside_planner.sum() > 50 or not ws.obstacles
    # The rays meet the obstacles' near faces: the top at 1 m, or the lander's slab face.
    if dists:
        near = scene.model.geom_size[scene.obstacle_geom_ids[-1]][2]  # a wall's half extrusion
        face = 1.0 if scene.plane == "xy" else near
        np.testing.assert_allclose(dists, RAY_START - face, atol=1e-9)


def test_walls_inner_faces_lie_on_bounds(built):
    sc, scene = built
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    walls = {n: plane_aabb(scene, n) for n in ("wall_xmin", "wall_xmax", "wall_ymin", "wall_ymax")}
    tol = 1e-9
    assert walls["wall_xmin"][1, 0] == pytest.approx(xmin, abs=tol)
    assert walls["wall_xmax"][0, 0] == pytest.approx(xmax, abs=tol)
    assert walls["wall_ymin"][1, 1] == pytest.approx(ymin, abs=tol)
    assert walls["wall_ymax"][0, 1] == pytest.approx(ymax, abs=tol)
    for name in ("wall_xmin", "wall_xmax"):  # each wall runs past the corners
        assert walls[name][0, 1] < ymin and walls[name][1, 1] > ymax
    for name in ("wall_ymin", "wall_ymax"):
        assert walls[name][0, 0] < xmin and walls[name][1, 0] > xmax


def test_goal_marker_is_visual_and_covers_the_tolerance(built):
    sc, scene = built
    m = scene.model
    names = geom_names(m, scene.goal_geom_ids)
    assert names[0] == "goal_marker"
    ids = scene.goal_geom_ids
    assert (m.geom_contype[ids] == 0).all() and (m.geom_conaffinity[ids] == 0).all()
    assert (m.geom_group[ids] == VISUAL_GROUP).all()
    assert (m.geom_rgba[ids, 3] < 1.0).all()
    pos = list(sc.system.config_indices[:2])
    c, tol = sc.goal.center[pos], sc.goal.tolerance[pos]
    b = np.array(sc.workspace.bounds)
    lo, hi = np.maximum(c - tol, b[:2]), np.minimum(c + tol, b[2:])
    np.testing.assert_allclose(plane_aabb(scene, "goal_marker"), [lo, hi], atol=1e-9)
    h = sc.system.heading_index
    constrained = h is not None and sc.goal.tolerance[h] < np.pi
    assert ("goal_heading" in names) == constrained


def test_cameras(built):
    sc, scene = built
    m = scene.model
    assert scene.cameras == ("track", "top")
    top = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "top")
    track = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "track")
    assert top >= 0 and track >= 0
    assert m.cam_bodyid[top] == 0
    assert m.cam_projection[top] == mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    # Orthographic fovy is the image height in metres; framed for 4:3 images.
    assert m.cam_fovy[top] >= ymax - ymin and m.cam_fovy[top] * 4 / 3 >= xmax - xmin
    assert m.cam_bodyid[track] == mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
    assert m.cam_mode[track] == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    # Both cameras look at the plane: down for ground robots, along +y for the lander.
    view_top = -d.cam_xmat[top].reshape(3, 3)[:, 2]
    view_track = -d.cam_xmat[track].reshape(3, 3)[:, 2]
    if scene.plane == "xy":
        np.testing.assert_allclose(view_top, [0, 0, -1], atol=1e-12)
        assert view_track[2] == pytest.approx(-np.sin(np.deg2rad(60.0)))
    else:
        np.testing.assert_allclose(view_top, [0, 1, 0], atol=1e-12)
        np.testing.assert_allclose(view_track, [0, 1, 0], atol=1e-12)


def test_contacts_with_every_obstacle_and_wall(built):
    sc, scene = built
    m, d = scene.model, mujoco.MjData(scene.model)
    place(m, d, sc.start[list(sc.system.config_indices[:2])])
    assert not robot_obstacle_contacts(m, d, scene), "the start is free"
    for i, ob in enumerate(sc.workspace.obstacles):
        uv = ob.center if isinstance(ob, Disc) else ob.shapely.representative_point().coords[0]
        place(m, d, uv)
        assert scene.robot_obstacle_contacts(d), f"robot overlapping obstacle {i} at {uv}"
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    cu, cv = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    walls = set(scene.obstacle_geom_ids[-4:].tolist())
    # 0.1 m inside the bounds, either robot reaches across the wall.
    for uv in ((xmin + 0.1, cv), (xmax - 0.1, cv), (cu, ymin + 0.1), (cu, ymax - 0.1)):
        place(m, d, uv)
        assert robot_obstacle_contacts(m, d, scene), f"robot across the wall at {uv}"
        touched = set(d.contact.geom[: d.ncon].ravel().tolist())
        assert touched & walls, f"no wall contact at {uv}"


def test_floor_contacts_are_not_obstacle_contacts():
    sc = scenarios.load("open-field")
    spec = puck_spec()
    radius, half_height = spec.body("base").first_geom().size[:2]
    spec.body("base").pos = [0.0, 0.0, 0.99 * half_height]  # let it rub on the floor
    scene = build_scene(sc, spec)
    m, d = scene.model, mujoco.MjData(scene.model)
    place(m, d, sc.start[:2])
    assert d.ncon > 0
    assert not robot_obstacle_contacts(m, d, scene)
    place(m, d, (10.0, 8.0 + 1.0 + 0.5 * radius))  # half into the tree at (10, 8)
    assert robot_obstacle_contacts(m, d, scene)


def test_rotated_box_is_placed_with_its_yaw():
    sc = scenarios.load("open-field")
    scene = build_scene(sc, puck_spec())
    (i, shed) = next((i, o) for i, o in enumerate(sc.workspace.obstacles) if isinstance(o, Box))
    m, d = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_kinematics(m, d)
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"obstacle_{i}")
    x_axis = d.geom_xmat[g].reshape(3, 3)[:, 0]
    np.testing.assert_allclose(x_axis, [np.cos(shed.angle), np.sin(shed.angle), 0.0], atol=1e-12)
    np.testing.assert_allclose(m.geom_size[g][:2], np.array(shed.size) / 2)


def test_plan_path_is_drawn_as_visual_capsules():
    sc = scenarios.load("bug-trap")
    path = np.array([[10.0, 10.0], [12.0, 10.0], [12.0, 10.0], [15.0, 12.0], [3.0, 10.0]])
    scene = build_scene(sc, puck_spec(), plan_path=path)
    m = scene.model
    assert len(scene.path_geom_ids) == 3  # the repeated point adds no segment
    ids = scene.path_geom_ids
    assert (m.geom_type[ids] == mujoco.mjtGeom.mjGEOM_CAPSULE).all()
    assert (m.geom_contype[ids] == 0).all() and (m.geom_conaffinity[ids] == 0).all()
    assert (m.geom_group[ids] == VISUAL_GROUP).all()
    long_path = np.linspace([1.0, 1.0], [19.0, 19.0], 5000)
    assert len(build_scene(sc, puck_spec(), plan_path=long_path).path_geom_ids) <= 400
    with pytest.raises(InvalidStateError, match=r"\(T, 2\)"):
        build_scene(sc, puck_spec(), plan_path=np.zeros((4, 3)))


def test_robot_is_not_modified():
    spec = puck_spec()
    before = spec.to_xml()
    sc = scenarios.load("bug-trap")
    build_scene(sc, spec)
    build_scene(sc, spec)  # a second scene from the same robot: no repeated names
    assert spec.to_xml() == before


def test_mjcf_failures_are_one_line_config_errors():
    sc = scenarios.load("bug-trap")
    broken = mujoco.MjSpec.from_string(
        '<mujoco model="broken"><worldbody><body name="base">'
        '<geom type="mesh" mesh="no_such_mesh"/></body></worldbody></mujoco>'
    )
    with pytest.raises(ConfigError) as err:
        build_scene(sc, broken)
    msg = str(err.value)
    assert "\n" not in msg and "no_such_mesh" in msg and "bug-trap" in msg and "broken" in msg

    clash = puck_spec()
    clash.worldbody.add_geom(name="obstacle_0_0", size=[0.1, 0, 0])
    with pytest.raises(ConfigError, match="repeated name") as err:
        build_scene(sc, clash)
    assert "\n" not in str(err.value)

    nameless = puck_spec()
    nameless.body("base").name = "chassis"
    with pytest.raises(ConfigError, match=r"no body named 'base'.*chassis"):
        build_scene(sc, nameless)


def test_bad_arguments():
    sc = scenarios.load("bug-trap")
    with pytest.raises(ConfigError, match="plane"):
        build_scene(sc, puck_spec(), plane="yz")
    with pytest.raises(ConfigError, match="height"):
        build_scene(sc, puck_spec(), height=0.0)
    scene = build_scene(sc, puck_spec())
    other = build_scene(sc, puck_spec(), plan_path=np.array([[1.0, 1.0], [2.0, 2.0]]))
    with pytest.raises(ConfigError, match="geoms"):
        robot_obstacle_contacts(other.model, mujoco.MjData(other.model), scene)


def test_obstacle_bits_follow_the_robot_convention():
    assert OBSTACLE_BITS == robots.OBSTACLE_BIT


@pytest.mark.parametrize("name", scenarios.names())
def test_scenes_of_the_real_robots(name):
    """Each scenario with its system's own MuJoCo robot: compiles, starts free, can collide."""
    sc = scenarios.load(name)
    scene = build_scene(sc, robots.robot_spec(sc.system, sc.footprint))
    m, d = scene.model, mujoco.MjData(scene.model)
    adapter = robots.adapter_for(sc.system)
    adapter.bind(m)
    adapter.set_state(d.qpos[None], d.qvel[None], sc.start[None])
    mujoco.mj_forward(m, d)
    assert not robot_obstacle_contacts(m, d, scene)
    assert m.nlight == 1  # the scene's sun replaces the asset's
    ob = sc.workspace.obstacles[0]
    x = np.array(sc.start, dtype=float)
    uv = ob.center if isinstance(ob, Disc) else ob.shapely.representative_point().coords[0]
    x[list(sc.system.config_indices[:2])] = uv
    adapter.set_state(d.qpos[None], d.qvel[None], x[None])
    mujoco.mj_forward(m, d)
    assert robot_obstacle_contacts(m, d, scene), f"robot on obstacle 0 at {uv}"
