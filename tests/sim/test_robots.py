"""Robot MJCF templates, the MjSpec builders and the adapters (wf_mujoco.sim.robots).

Fidelity bounds measured with no mismatch, physics dt = 0.002 s, control period 0.05 s,
from rest, against the simplified model's own ``step``:

- car (open-field, L = 1 m), u = (0.3 m/s, 0.2 rad) for 10 s (3 m): final position error
  0.045 m, heading error 0.011 rad; reversing (−0.3, −0.4) with the 2.6 m car of
  parallel-parking: 0.044 m, 0.009 rad. Bounds 0.06 m, 0.02 rad.
- diff drive (Roomba), u = (4, 6) rad/s for 10 s: 0.060 m, 0.087 rad (a 2 % lower turn
  rate: the servos' finite gain against the centring force at the axle). Bounds 0.08 m,
  0.12 rad.
- trailer (trailer-yard), u = (0.5, 0.2) for 60 s (30 m): hitch angle 0.3300 rad against
  the kinematic steady state asin(d tan φ / L) = 0.3303 rad, tractor position error
  0.18 m. Bounds 0.01 rad, 0.25 m.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from mujoco.batch import Batch

from wf_mujoco import resources, scenarios, systems
from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError, InvalidStateError, UnknownNameError
from wf_mujoco.geometry import DiscFootprint, RectangleChainFootprint, RectangleFootprint
from wf_mujoco.sim import robots
from wf_mujoco.sim.base import Adapter
from wf_mujoco.systems.registry import SYSTEMS

SCENARIOS = scenarios.names()
# One scenario per registered system that has a MuJoCo model.
SCENARIO_OF = {scenarios.load(n).system.name: n for n in reversed(SCENARIOS)}
# The scenario (or system) each template's numbers describe.
TEMPLATE_OF = {
    "car": "open-field",
    "trailer": "trailer-yard",
    "diff_drive": "diff-drive-maze",
    "lander": "canyon-landing",
}
NAMED_KINDS = (
    (mujoco.mjtObj.mjOBJ_BODY, "nbody"),
    (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"),
    (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
    (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
    (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor"),
)


def build(system, footprint=None, geometry=None) -> tuple[mujoco.MjModel, Adapter]:
    model = robots.robot_spec(system, footprint, geometry=geometry).compile()
    adapter = robots.adapter_for(system)
    adapter.bind(model)
    return model, adapter


def placed(model, adapter, x) -> mujoco.MjData:
    data = mujoco.MjData(model)
    adapter.set_state(data.qpos, data.qvel, np.asarray(x, dtype=float))
    mujoco.mj_forward(model, data)
    return data


def follow(name: str, u, duration: float, *, geometry=None):
    """Hold ``u`` from the start of scenario ``name``: (kinematic x, MuJoCo x) per period."""
    sc = scenarios.load(name)
    model, adapter = build(sc.system, sc.footprint, geometry)
    model.opt.timestep = sc.true_world.physics_dt
    data = placed(model, adapter, sc.start)
    u = np.asarray(u, dtype=float)
    data.ctrl[:] = adapter.ctrl(u)
    x, xs, ys = sc.start.copy(), [sc.start], [adapter.get_state(data.qpos, data.qvel)]
    for _ in range(round(duration / sc.true_world.control_period)):
        mujoco.mj_step(model, data, nstep=sc.true_world.substeps)
        x = sc.system.step(x, u, sc.true_world.control_period)
        xs.append(x)
        ys.append(adapter.get_state(data.qpos, data.qvel))
    return sc.system, np.array(xs), np.array(ys)


# ------------------------------------------------------------------------ templates


@pytest.mark.parametrize("name", resources.asset_names())
def test_asset_loads_steps_and_names_everything(name):
    path = resources.assets_dir().joinpath(f"{name}.xml")
    model = mujoco.MjModel.from_xml_path(str(path))
    for objtype, count in NAMED_KINDS:
        first = 1 if objtype == mujoco.mjtObj.mjOBJ_BODY else 0  # body 0 is the world
        for i in range(first, getattr(model, count)):
            assert mujoco.mj_id2name(model, objtype, i), f"unnamed {objtype.name} {i}"
    assert model.body("base").id == 1
    assert model.site("imu").bodyid[0] == model.body("base").id
    assert model.geom("floor").bodyid[0] == 0
    robot = model.geom_bodyid != 0
    assert np.all(model.geom_group[robot] <= 2)
    data = mujoco.MjData(model)
    lo, hi = model.actuator_ctrlrange.T
    data.ctrl[:] = np.where(model.actuator_ctrllimited, 0.5 * (lo + hi) + 0.25 * (hi - lo), 1.0)
    mujoco.mj_step(model, data, nstep=100)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
    assert not data.warning.number.any()


def _same_numbers(built: mujoco.MjModel, template: mujoco.MjModel) -> None:
    for field in (
        "body_pos",
        "body_mass",
        "body_inertia",
        "body_ipos",
        "geom_size",
        "geom_pos",
        "site_pos",
        "jnt_range",
        "dof_damping",
        "dof_armature",
        "actuator_gainprm",
        "actuator_biasprm",
        "actuator_dynprm",
        "actuator_ctrlrange",
        "actuator_forcerange",
    ):
        np.testing.assert_allclose(getattr(built, field), getattr(template, field), err_msg=field)
    np.testing.assert_allclose(built.opt.gravity, template.opt.gravity)


@pytest.mark.parametrize("asset", sorted(TEMPLATE_OF))
def test_template_numbers_are_the_builders_for_its_scenario(asset):
    """The standalone asset is exactly what robot_spec builds for the scenario it names."""
    sc = scenarios.load(TEMPLATE_OF[asset])
    built = robots.robot_spec(sc.system, sc.footprint).compile()
    _same_numbers(built, mujoco.MjModel.from_xml_string(resources.asset_xml(asset)))


def test_puck_template_is_the_default_puck():
    built = robots.robot_spec(systems.make("double-integrator")).compile()
    _same_numbers(built, mujoco.MjModel.from_xml_string(resources.asset_xml("puck")))


# ------------------------------------------------------------------------- builders


@pytest.mark.parametrize("name", SCENARIOS)
def test_robot_spec_compiles_for_every_scenario_and_rests_at_the_start(name):
    sc = scenarios.load(name)
    model, adapter = build(sc.system, sc.footprint)
    assert robots.asset_name(sc.system) == adapter.asset
    assert adapter.system_name == sc.system.name
    assert adapter.plane == ("xz" if sc.system.name == "lander" else "xy")
    data = placed(model, adapter, sc.start)
    if sc.system.name == "lander":  # hover: cancel gravity exactly with the up thruster
        model.opt.gravity[:] = 0.0
    mujoco.mj_step(model, data, nstep=100)
    x = adapter.get_state(data.qpos, data.qvel)
    np.testing.assert_allclose(x, sc.start, atol=1e-3)


def test_every_built_in_system_declares_a_registered_template():
    """Systems find their robot by their own ``robot`` declaration, not by name."""
    templates = set(robots.names())
    assert templates == {"car", "trailer", "diff_drive", "lander", "puck"}
    used = set()
    built_in = SYSTEMS.names(plugins=False)
    for name in built_in:
        system = systems.make(name)
        assert system.robot in templates, name
        assert robots.template(system) is robots.ROBOTS.get(system.robot).factory
        assert robots.asset_name(system) == system.robot
        used.add(system.robot)
    assert used == templates  # every template models some system
    # ... and every system with a model has a library scenario.
    assert set(SCENARIO_OF) == set(built_in)


def test_a_system_without_a_template_is_told_to_give_an_adapter_table():
    class Plugin(systems.DoubleIntegrator):
        robot = None

    system = Plugin()
    for call in (robots.adapter_for, robots.robot_spec, robots.default_footprint):
        with pytest.raises(ConfigError, match=r"model = .*\[true_world\.adapter\]") as info:
            call(system)
        assert "\n" not in str(info.value)
    assert robots.geometry_keys(system) == ()


def test_a_declared_template_needs_its_tags():
    class Plugin(systems.DoubleIntegrator):
        robot = "car"

    with pytest.raises(ConfigError, match=r"robot = 'car'.*tags car"):
        robots.adapter_for(Plugin())

    class Tank(systems.DoubleIntegrator):
        robot = "tank"

    with pytest.raises(UnknownNameError, match=r"unknown robot 'tank'.*diff_drive"):
        robots.robot_spec(Tank())


def test_chassis_matches_the_footprint():
    sc = scenarios.load("parallel-parking")
    model, adapter = build(sc.system, sc.footprint)
    data = placed(model, adapter, [2.0, 3.0, 0.7])
    box = model.geom("chassis")
    np.testing.assert_allclose(2 * box.size[:2], [sc.footprint.length, sc.footprint.width])
    centre = np.array([2.0, 3.0]) + sc.footprint.offset * np.array([np.cos(0.7), np.sin(0.7)])
    np.testing.assert_allclose(data.geom("chassis").xpos[:2], centre, atol=1e-12)
    np.testing.assert_allclose(data.site("imu").xpos[:2], [2.0, 3.0], atol=1e-12)
    axle = 0.5 * (data.body("knuckle_fl").xpos + data.body("knuckle_fr").xpos)
    assert np.linalg.norm(axle[:2] - [2.0, 3.0]) == pytest.approx(sc.system.wheelbase)


def test_trailers_are_replicated_and_hitched_at_the_axles():
    system = systems.make(
        "car-trailers", num_trailers=3, hitch_lengths=[1.0, 1.5, 2.0], wheelbase=1.2
    )
    model, adapter = build(system)
    for i in (1, 2, 3):
        assert model.joint(f"hitch_{i}").type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert model.sensor(f"hitch_{i}_angle").objid[0] == model.joint(f"hitch_{i}").id
        assert model.body(f"trailer_{i}_wheel_l").id > 0
    x = np.array([1.0, 2.0, 0.3, 0.5, -0.2, 1.0])
    data = placed(model, adapter, x)
    poses = system.body_poses(x)
    for i in (1, 2, 3):
        np.testing.assert_allclose(data.site(f"trailer_{i}_axle").xpos[:2], poses[i, :2])
    np.testing.assert_allclose(adapter.get_state(data.qpos, data.qvel), x, atol=1e-12)
    mujoco.mj_step(model, data, nstep=200)
    assert np.isfinite(data.qpos).all()


def test_footprint_type_and_trailer_count_are_checked():
    car = systems.make("simple-car")
    with pytest.raises(ConfigError, match="RectangleFootprint"):
        robots.robot_spec(car, DiscFootprint(0.5))
    trailers = systems.make("car-trailers", num_trailers=2)
    one = RectangleChainFootprint(hitch_lengths=(1.0,), lengths=(1.2, 1.2), widths=(0.6, 0.6))
    with pytest.raises(ConfigError, match="num_trailers=2"):
        robots.robot_spec(trailers, one)
    with pytest.raises(ConfigError, match="dim=2"):
        robots.robot_spec(systems.make("double-integrator", dim=3))


def test_unknown_system_lists_the_known_ones():
    with pytest.raises(UnknownNameError, match="simple-car"):
        robots.adapter_for("simple-car")  # a name, not a System instance


def test_geometry_keys_are_checked():
    car = systems.make("simple-car")
    assert robots.geometry_keys(car) == (
        "wheel_radius_scale",
        "wheelbase_scale",
        "track_scale",
        "mass_scale",
    )
    with pytest.raises(ConfigError, match=r"'tyre_scale'.*mass_scale, track_scale"):
        robots.robot_spec(car, geometry={"tyre_scale": 1.1})
    lander = systems.make("lander")
    with pytest.raises(ConfigError, match=r"wheel_radius_scale.*allowed keys here: mass_scale"):
        robots.robot_spec(lander, geometry={"wheel_radius_scale": 1.1})
    for bad in (0.0, -1.0, float("nan"), "big"):
        with pytest.raises(ConfigError, match="mass_scale"):
            robots.robot_spec(car, geometry={"mass_scale": bad})


def test_geometry_scales_change_the_model_only():
    car = systems.make("simple-car", wheelbase=2.0)
    nominal, _ = build(car)
    scales = {"wheel_radius_scale": 1.2, "wheelbase_scale": 0.9, "track_scale": 1.1}
    model, adapter = build(car, geometry={**scales, "mass_scale": 1.5})
    r = nominal.geom("wheel_fl").size[0]
    assert model.geom("wheel_fl").size[0] == pytest.approx(1.2 * r)
    assert model.body("knuckle_fl").pos[0] == pytest.approx(0.9 * 2.0)
    assert model.body("wheel_rl").pos[1] == pytest.approx(1.1 * nominal.body("wheel_rl").pos[1])
    assert model.body_subtreemass[1] == pytest.approx(1.5 * nominal.body_subtreemass[1])
    np.testing.assert_array_equal(model.actuator_gainprm, nominal.actuator_gainprm)
    assert (model.nq, model.nv, model.ngeom) == (nominal.nq, nominal.nv, nominal.ngeom)
    assert adapter.wheel_radius == pytest.approx(r)  # the adapter commands the nominal car
    data = placed(model, adapter, [0.0, 0.0, 0.0])  # still rests on its (larger) wheels
    z = data.qpos[2]
    mujoco.mj_step(model, data, nstep=200)
    assert abs(data.qpos[2] - z) < 1e-3


def test_larger_wheels_drive_faster_for_the_same_command():
    _, xs, ys = follow("open-field", (0.3, 0.0), 5.0, geometry={"wheel_radius_scale": 1.1})
    # Over the last 2 s (40 periods), once the drive has settled.
    assert np.linalg.norm(ys[-1, :2] - ys[-41, :2]) == pytest.approx(
        1.1 * np.linalg.norm(xs[-1, :2] - xs[-41, :2]), rel=0.01
    )


# ------------------------------------------------------------------------- adapters


def _random_states(system, rng, count):
    x = system.sample_states(rng, count, lower=-5.0, upper=5.0)
    if system.name == "lander":
        x[:, 1] += 6.0
    return x


@pytest.mark.parametrize("system_name", sorted(SCENARIO_OF))
def test_state_round_trips_through_mujoco(system_name):
    sc = scenarios.load(SCENARIO_OF[system_name])
    model, adapter = build(sc.system, sc.footprint)
    x = _random_states(sc.system, np.random.default_rng(1), 16)
    qpos = np.tile(model.qpos0, (16, 1))
    qvel = np.zeros((16, model.nv))
    adapter.set_state(qpos, qvel, x)
    data = mujoco.MjData(model)
    back = np.empty_like(x)
    for b in range(16):
        data.qpos[:], data.qvel[:] = qpos[b], qvel[b]
        mujoco.mj_forward(model, data)
        back[b] = adapter.get_state(data.qpos, data.qvel)
    diff = back - x
    diff[:, sc.system.angle_indices] = wrap_angle(diff[:, sc.system.angle_indices])
    np.testing.assert_allclose(diff, 0.0, atol=1e-9)
    if sc.system.heading_index is not None:  # the body's x axis points along θ
        heading = data.body("base").xmat.reshape(3, 3)[:2, 0]
        np.testing.assert_allclose(
            np.arctan2(heading[1], heading[0]), wrap_angle(x[-1, 2]), atol=1e-9
        )


@pytest.mark.parametrize("system_name", sorted(SCENARIO_OF))
def test_adapter_works_on_batch_bound_arrays(system_name):
    sc = scenarios.load(SCENARIO_OF[system_name])
    model, adapter = build(sc.system, sc.footprint)
    batch = Batch(model, 3, nthread=1)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    x = _random_states(sc.system, np.random.default_rng(2), 3)
    adapter.set_state(qpos, qvel, x)
    batch.forward()
    back = adapter.get_state(qpos, qvel)
    diff = back - x
    diff[:, sc.system.angle_indices] = wrap_angle(diff[:, sc.system.angle_indices])
    np.testing.assert_allclose(diff, 0.0, atol=1e-9)
    ctrl[:] = adapter.ctrl(sc.system.sample_actions(np.random.default_rng(3), 3))
    batch.step(nstep=25)
    assert np.isfinite(qpos).all()


@pytest.mark.parametrize("system_name", sorted(SCENARIO_OF))
def test_ctrl_clips_to_the_action_bounds(system_name):
    sc = scenarios.load(SCENARIO_OF[system_name])
    model, adapter = build(sc.system, sc.footprint)
    system = sc.system
    rng = np.random.default_rng(4)
    span = system.action_upper - system.action_lower
    wild = system.action_lower + span * rng.uniform(-2.0, 3.0, size=(7, system.action_dim))
    out = adapter.ctrl(wild)
    assert out.shape == (7, model.nu)
    clipped = np.clip(wild, system.action_lower, system.action_upper)
    np.testing.assert_array_equal(out, adapter.ctrl(clipped))
    assert adapter.ctrl(wild[0]).shape == (model.nu,)
    lo, hi = model.actuator_ctrlrange.T
    limited = model.actuator_ctrllimited.astype(bool)
    assert np.all((out[:, limited] >= lo[limited] - 1e-12) & (out[:, limited] <= hi[limited]))
    with pytest.raises(InvalidStateError):
        adapter.ctrl(np.full((2, system.action_dim + 1), 0.1))


def test_car_ctrl_is_ackermann_with_a_differential():
    system = systems.make("simple-car", wheelbase=2.0, phi_max=0.6)
    model, adapter = build(system)
    r, t, L = adapter.wheel_radius, adapter.track, system.wheelbase
    out = adapter.ctrl(np.array([[0.8, 0.0], [0.8, 0.4], [-0.5, -0.5]]))
    ids = [model.actuator(n).id for n in ("steer_fl", "steer_fr", "drive_rl", "drive_rr")]
    np.testing.assert_allclose(out[0, ids], [0.0, 0.0, 0.8 / r, 0.8 / r])
    for row, (speed, phi) in zip(out[1:], [(0.8, 0.4), (-0.5, -0.5)], strict=True):
        radius = L / np.tan(phi)  # turning centre at (0, radius) in the rear-axle frame
        np.testing.assert_allclose(np.tan(row[ids[0]]), L / (radius - t / 2))
        np.testing.assert_allclose(np.tan(row[ids[1]]), L / (radius + t / 2))
        np.testing.assert_allclose(r * row[ids[2]], speed * (radius - t / 2) / radius)
        np.testing.assert_allclose(r * row[ids[3]], speed * (radius + t / 2) / radius)


def test_point_robot_ctrl():
    puck = systems.make("double-integrator", accel_max=2.0)
    _, adapter = build(puck)
    np.testing.assert_allclose(adapter.ctrl(np.array([3.0, -0.5])), [2.0, -0.5])  # m = 1 kg
    lander = systems.make("lander")
    _, adapter = build(lander)
    np.testing.assert_allclose(adapter.ctrl(np.array([[2.0, -1.0, 0.5]])), [[1.0, 0.0, 0.5]])


def test_adapter_needs_bind():
    adapter = robots.adapter_for(systems.make("diff-drive"))
    with pytest.raises(RuntimeError, match="bind"):
        adapter.ctrl(np.zeros(2))


# ------------------------------------------------------------------------- fidelity


@pytest.mark.parametrize(
    ("name", "u"), [("open-field", (0.3, 0.2)), ("parallel-parking", (-0.3, -0.4))]
)
def test_car_follows_the_kinematic_model_under_gentle_commands(name, u):
    _, xs, ys = follow(name, u, 10.0)
    assert np.linalg.norm(ys[-1, :2] - xs[-1, :2]) < 0.06
    assert abs(wrap_angle(ys[-1, 2] - xs[-1, 2])) < 0.02


def test_car_skids_under_aggressive_commands():
    sc = scenarios.load("open-field")
    model, adapter = build(sc.system, sc.footprint)
    data = placed(model, adapter, [0.0, 0.0, 0.0])
    wheel = model.joint("wheel_rl").dofadr[0]
    r = adapter.wheel_radius

    def worst_slip(u, steps, after=0.0):
        data.ctrl[:] = adapter.ctrl(np.array(u))
        slip, start = 0.0, data.time
        for _ in range(steps):
            mujoco.mj_step(model, data)
            if data.time - start > after:
                slip = max(slip, abs(r * data.qvel[wheel] - data.qvel[0]))
        return slip

    # From rest to 0.3 m/s: after the servo's first kick on the light wheel (< 0.05 s),
    # the tyres roll without slipping.
    assert worst_slip((0.3, 0.0), 1000, after=0.05) < 0.02
    worst_slip((1.0, 0.0), 1000)
    speed = data.qvel[0]
    # Full reverse at 1 m/s: the wheels spin backwards, and friction (μ = 1) bounds the
    # deceleration of the car by g.
    assert worst_slip((-1.0, 0.0), 50) > 1.0
    assert speed - data.qvel[0] < 9.81 * 50 * model.opt.timestep


def test_diff_drive_follows_the_kinematic_model():
    _, xs, ys = follow("diff-drive-maze", (4.0, 6.0), 10.0)
    assert np.linalg.norm(ys[-1, :2] - xs[-1, :2]) < 0.08
    assert abs(wrap_angle(ys[-1, 2] - xs[-1, 2])) < 0.12


def test_trailer_hitch_settles_at_the_kinematic_steady_state():
    system, xs, ys = follow("trailer-yard", (0.5, 0.2), 60.0)
    steady = np.arcsin(system.hitch_lengths[0] * np.tan(0.2) / system.wheelbase)
    assert system.hitch_angles(xs)[-1, 0] == pytest.approx(steady, abs=1e-3)
    assert system.hitch_angles(ys)[-1, 0] == pytest.approx(steady, abs=0.01)
    assert np.linalg.norm(ys[-1, :2] - xs[-1, :2]) < 0.25


def test_lander_falls_at_lunar_gravity_and_thrust_lags():
    lander = systems.make("lander")
    model, adapter = build(lander)
    data = placed(model, adapter, [5.0, 20.0, 0.0, 0.0])
    dt = model.opt.timestep
    data.ctrl[:] = adapter.ctrl(np.zeros(3))
    t, z = [], []
    for _ in range(500):
        mujoco.mj_step(model, data)
        t.append(data.time)
        z.append(data.qpos[1])
    assert 2 * np.polyfit(t, z, 2)[0] == pytest.approx(-1.62, rel=1e-9)
    assert data.qvel[1] == pytest.approx(-1.62 * data.time, rel=1e-9)
    assert z[-1] > 15.0  # still in the air

    data = placed(model, adapter, [5.0, 20.0, 0.0, 0.0])
    data.ctrl[:] = adapter.ctrl(np.array([0.0, 0.0, 1.0]))
    accel = []
    for _ in range(250):
        mujoco.mj_step(model, data)
        accel.append(data.qacc[1])
    # The force of step k uses the thrust state before that step's lag update.
    t = dt * np.arange(250)
    expected = lander.thrust_up * (1 - np.exp(-t / 0.05)) / lander.mass - lander.gravity
    np.testing.assert_allclose(accel, expected, atol=1e-9)
    assert accel[-1] == pytest.approx(lander.thrust_up / lander.mass - lander.gravity, rel=1e-3)

    for u, sign in (([1.0, 0.0, 0.0], 1.0), ([0.0, 1.0, 0.0], -1.0)):
        data = placed(model, adapter, [5.0, 20.0, 0.0, 0.0])
        data.ctrl[:] = adapter.ctrl(np.array(u))
        mujoco.mj_step(model, data, nstep=500)
        assert np.sign(data.qvel[0]) == sign


def test_lander_rests_on_its_legs():
    model, adapter = build(systems.make("lander"), RectangleFootprint(1.0, 0.8))
    data = placed(model, adapter, [0.0, 1.0, 0.0, 0.0])
    mujoco.mj_step(model, data, nstep=2000)
    assert data.qpos[1] == pytest.approx(0.4, abs=1e-3)  # legs reach the rectangle's bottom
    assert abs(data.qvel[1]) < 1e-6


def test_puck_is_a_double_integrator():
    system = systems.make("double-integrator", accel_max=1.0)
    model, adapter = build(system, DiscFootprint(0.3))
    x0 = np.array([1.0, 2.0, 0.1, -0.2])
    data = placed(model, adapter, x0)
    u = np.array([0.5, -0.25])
    data.ctrl[:] = adapter.ctrl(u)
    steps, dt = 500, model.opt.timestep
    mujoco.mj_step(model, data, nstep=steps)
    x = adapter.get_state(data.qpos, data.qvel)
    np.testing.assert_allclose(x[2:], x0[2:] + u * steps * dt, rtol=1e-12)
    exact = system.step(x0, u, steps * dt)
    # Semi-implicit Euler adds ½ u t dt to the exact parabola.
    np.testing.assert_allclose(x[:2], exact[:2] + 0.5 * u * steps * dt * dt, atol=1e-12)
    assert data.ncon == 0

    heavy, heavy_adapter = build(system, DiscFootprint(0.3), {"mass_scale": 2.0})
    data = placed(heavy, heavy_adapter, x0)
    data.ctrl[:] = heavy_adapter.ctrl(u)
    mujoco.mj_step(heavy, data, nstep=steps)
    np.testing.assert_allclose(data.qvel, x0[2:] + 0.5 * u * steps * dt, rtol=1e-12)


def test_random_aggressive_actions_stay_stable():
    rng = np.random.default_rng(5)
    for system_name in sorted(SCENARIO_OF):
        sc = scenarios.load(SCENARIO_OF[system_name])
        model, adapter = build(sc.system, sc.footprint)
        data = placed(model, adapter, sc.start)
        for _ in range(100):
            data.ctrl[:] = adapter.ctrl(sc.system.sample_actions(rng))
            mujoco.mj_step(model, data, nstep=sc.true_world.substeps)
        assert np.isfinite(data.qpos).all(), system_name
        assert not data.warning.number.any(), system_name
        assert np.isfinite(adapter.get_state(data.qpos, data.qvel)).all()
