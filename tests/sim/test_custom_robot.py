"""A robot of the user's own: any MJCF plus an adapter table as the true world of a system.

Two inline robots:

- a slider: a 2 kg box on slide joints x, y and a vertical hinge, pushed by motors of
  gear 1, as the true world of the double integrator. With ``scale = m`` the force is
  m·u, so MuJoCo's box accelerates by exactly u, and with MuJoCo's RK4 integrator (exact
  for a constant acceleration) its trajectory is the double integrator's exact step to
  rounding: the analytic oracle.
- a rover: a free-floating chassis on two driven wheels and a frictionless caster, as
  the true world of the differential drive; its pose is read from the free joint
  (``yaw:root``), and it follows the kinematic model within the servo lag.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from mujoco.batch import Batch

from wf_mujoco import scenarios, systems
from wf_mujoco.angles import wrap_angle
from wf_mujoco.assembly import make_filter, make_plan
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback import Plan
from wf_mujoco.sensing import PerfectState
from wf_mujoco.sim import BatchedWorlds, TrueWorld, execute, execute_batch, robots
from wf_mujoco.sim.mismatch import MismatchSample, MismatchSpec

MASS = 2.0

SLIDER = f"""<mujoco model="slider">
  <option integrator="RK4"/>
  <worldbody>
    <body name="cart" pos="0 0 0.1">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <joint name="slide_y" type="slide" axis="0 1 0"/>
      <joint name="turn" type="hinge" axis="0 0 1"/>
      <geom name="box" type="box" size="0.2 0.2 0.05" mass="{MASS}"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="push_x" joint="slide_x"/>
    <motor name="push_y" joint="slide_y"/>
    <velocity name="spin" joint="turn" kv="1"/>
  </actuator>
  <sensor>
    <framepos name="cart_pos" objtype="body" objname="cart"/>
  </sensor>
</mujoco>"""

SLIDER_TOML = f"""
[system]
name = "double-integrator"
accel_max = 1.0
speed_max = 2.0

[robot]
shape = "disc"
radius = 0.3

[workspace]
bounds = [0.0, 0.0, 10.0, 10.0]

[[obstacles]]
kind = "box"
center = [8.0, 2.0]
size = [1.0, 1.0]

[start]
state = [2.0, 2.0, 0.0, 0.0]

[goal]
center = [7.0, 7.0, 0.0, 0.0]
tolerance = [0.5, 0.5, 0.5, 0.5]

[true_world]
model = "slider.xml"
horizon = 30.0

[true_world.adapter]
base = "cart"

[true_world.adapter.state]
q1 = "qpos:slide_x"
q2 = "qpos:slide_y"
v1 = "qvel:slide_x"
v2 = "qvel:slide_y"

[[true_world.adapter.actuators]]
name = "push_x"
action = "u1"
scale = {MASS}

[[true_world.adapter.actuators]]
name = "push_y"
action = "u2"
scale = {MASS}
"""

ROVER = """<mujoco model="rover">
  <option integrator="implicitfast"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" contype="5" conaffinity="5"/>
    <body name="chassis" pos="0 0 0.05">
      <freejoint name="root"/>
      <geom name="hull" type="box" size="0.15 0.1 0.03" pos="0.05 0 0.03" mass="2"/>
      <geom name="caster" type="sphere" size="0.02" pos="0.12 0 -0.03" mass="0.01"
            contype="4" conaffinity="4" priority="1" condim="1" friction="0 0 0"/>
      <body name="wheel_l" pos="0 0.12 0">
        <joint name="left" type="hinge" axis="0 1 0" armature="0.002"/>
        <geom type="cylinder" size="0.05 0.01" zaxis="0 1 0" mass="0.1"
              contype="4" conaffinity="4"/>
      </body>
      <body name="wheel_r" pos="0 -0.12 0">
        <joint name="right" type="hinge" axis="0 1 0" armature="0.002"/>
        <geom type="cylinder" size="0.05 0.01" zaxis="0 1 0" mass="0.1"
              contype="4" conaffinity="4"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="left_motor" joint="left" kv="10"/>
    <velocity name="right_motor" joint="right" kv="10"/>
  </actuator>
</mujoco>"""

ROVER_TOML = """
[system]
name = "diff-drive"
wheel_radius = 0.05
axle_length = 0.24
wheel_speed_max = 10.0

[robot]
shape = "disc"
radius = 0.2

[workspace]
bounds = [0.0, 0.0, 4.0, 4.0]

[start]
state = [1.0, 1.0, 0.0]

[goal]
center = [3.0, 3.0, 0.0]
tolerance = [0.3, 0.3, inf]

[true_world]
model = "rover.xml"

[true_world.adapter]
base = "chassis"

[true_world.adapter.state]
x = "qpos:root[0]"
y = "qpos:root[1]"
theta = "yaw:root"

[[true_world.adapter.actuators]]
name = "left_motor"
action = "omega_l"

[[true_world.adapter.actuators]]
name = "right_motor"
action = "omega_r"
"""


class Constant(Plan):
    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def action(self, eta, t):
        return np.tile(self.u, (len(eta), 1))


def write(tmp_path, toml: str, xml: str, model: str):
    (tmp_path / model).write_text(xml)
    path = tmp_path / "scenario.toml"
    path.write_text(toml)
    return path


def slider(tmp_path, xml: str = SLIDER, toml: str = SLIDER_TOML):
    return scenarios.load(write(tmp_path, toml, xml, "slider.xml"))


def rover(tmp_path):
    return scenarios.load(write(tmp_path, ROVER_TOML, ROVER, "rover.xml"))


def one_line_error(call, *fragments):
    with pytest.raises(ConfigError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


# ------------------------------------------------------------------------- adapter


@pytest.mark.parametrize("make", [slider, rover])
def test_state_round_trips_through_the_adapter(tmp_path, make):
    sc = make(tmp_path)
    world = TrueWorld(sc)
    model, adapter = world.model, world.adapter
    assert robots.asset_name(sc.system, sc.true_world.adapter) == adapter.asset == "custom"
    assert adapter.plane == "xy"
    x = sc.system.sample_states(np.random.default_rng(0), 8, lower=-3.0, upper=3.0)
    batch = Batch(model, 8, nthread=1)
    qpos, qvel = batch.bind("qpos"), batch.bind("qvel")
    adapter.set_state(qpos, qvel, x)
    batch.forward()
    diff = adapter.get_state(qpos, qvel) - x
    diff[:, sc.system.angle_indices] = wrap_angle(diff[:, sc.system.angle_indices])
    np.testing.assert_allclose(diff, 0.0, atol=1e-12)
    # Unmapped joints rest at qpos0: the rover's height and wheels, the slider's hinge.
    placed = np.array(qpos)
    untouched = np.setdiff1d(
        np.arange(model.nq), np.concatenate(list(adapter.indices.qpos.values()))
    )
    np.testing.assert_array_equal(placed[:, untouched], np.tile(model.qpos0[untouched], (8, 1)))
    if sc.system.heading_index is not None:  # the base's x axis points along θ
        data = world.data
        adapter.set_state(data.qpos[None], data.qvel[None], x[:1])
        mujoco.mj_forward(model, data)
        heading = data.body("base").xmat.reshape(3, 3)[:2, 0]
        assert np.arctan2(heading[1], heading[0]) == pytest.approx(wrap_angle(x[0, 2]))
        np.testing.assert_allclose(data.site("imu").xpos[:2], x[0, :2], atol=1e-12)
        assert data.qpos[2] == pytest.approx(0.05)  # the chassis' height in the MJCF


def test_ctrl_is_scale_times_the_clipped_action_plus_offset(tmp_path):
    toml = SLIDER_TOML.replace('name = "push_y"', 'name = "push_y"\noffset = 0.25')
    world = TrueWorld(slider(tmp_path, toml=toml))
    ids = [world.model.actuator(n).id for n in ("push_x", "push_y", "spin")]
    out = world.adapter.ctrl(np.array([[0.5, -3.0], [2.0, 0.1]]))
    np.testing.assert_allclose(out[:, ids], [[1.0, -1.75, 0.0], [2.0, 0.45, 0.0]])


# ------------------------------------------------------------------------- physics


def test_slider_is_the_double_integrator_exactly(tmp_path):
    """Force m·u on a mass m: MuJoCo's RK4 trajectory is the exact step to rounding."""
    sc = slider(tmp_path)
    world = TrueWorld(sc)
    system, x = sc.system, sc.start.copy()
    rng = np.random.default_rng(1)
    for _ in range(20):
        u = rng.uniform(-1.0, 1.0, 2)
        world.apply(u)
        x = system.step(x, u, world.control_period)
        np.testing.assert_allclose(world.state(), x, rtol=0.0, atol=1e-12)
    # The sensors see the box: GPS at its origin, the velocimeter its speed.
    np.testing.assert_allclose(world.world.layout.read(world.data.sensordata[None])[0], x)


def test_tracker_with_kalman_filter_reaches_the_goal_on_the_slider(tmp_path):
    sc = slider(tmp_path)
    world = TrueWorld(sc, seed=0)
    r = execute(world, make_plan("tracker", sc), make_filter("kalman", world))
    assert r.status == "goal", r.reason
    assert sc.in_goal(r.states[-1])


@pytest.mark.parametrize("u", [(4.0, 4.0), (2.0, 6.0), (-3.0, -3.0)])
def test_rover_follows_the_kinematic_diff_drive(tmp_path, u):
    """Straight, turning and reversing for 2 s: within the velocity servos' lag."""
    sc = rover(tmp_path)
    world = TrueWorld(sc)
    r = execute(world, Constant(u), PerfectState(), horizon=2.0)
    assert r.status == "timeout", r.reason
    x = sc.start
    for _ in range(len(r.states) - 1):
        x = sc.system.step(x, np.asarray(u), world.control_period)
    assert np.linalg.norm(r.states[-1, :2] - x[:2]) < 0.02
    assert abs(wrap_angle(r.states[-1, 2] - x[2])) < 0.06


def test_a_collision_with_an_obstacle_is_detected(tmp_path):
    sc = slider(tmp_path)  # the obstacle's face is at x = 7.5, the box reaches 0.2 m
    r = execute(TrueWorld(sc), Constant([1.0, 0.0]), PerfectState(), horizon=10.0)
    assert r.status == "collision", r.reason
    assert 7.2 < r.states[-1, 0] < 7.35


def test_mass_scale_acts_on_the_robots_bodies(tmp_path):
    sc = slider(tmp_path)
    heavy = TrueWorld(sc, mismatch=MismatchSample({"mass_scale": 2.0}))
    nominal = heavy.world.model
    robot = nominal.body("base").id
    assert heavy.model.body_mass[robot] == pytest.approx(2.0 * MASS)
    assert nominal.body_mass[robot] == pytest.approx(MASS)
    # Twice the mass, the same force: half the acceleration, exactly.
    x, u = sc.start.copy(), np.array([1.0, -0.6])
    for _ in range(10):
        heavy.apply(u)
        x = sc.system.step(x, 0.5 * u, heavy.control_period)
    np.testing.assert_allclose(heavy.state(), x, atol=1e-12)


def test_batched_worlds_run_the_custom_robot_as_the_one_world_loop(tmp_path):
    sc = slider(tmp_path)
    spec = MismatchSpec.parse(["mass_scale=uniform:0.3", "initial_state_error=0.1"])
    seeds = [3, 4]
    loop = [
        execute(TrueWorld(sc, mismatch=spec, seed=s), Constant([0.5, 0.5]), PerfectState(),
                horizon=1.0)
        for s in seeds
    ]  # fmt: skip
    worlds = BatchedWorlds(sc, seeds, mismatch=spec, nthread=1)
    batched = execute_batch(worlds, Constant([0.5, 0.5]), PerfectState(), horizon=1.0)
    for a, b in zip(loop, batched, strict=True):
        np.testing.assert_array_equal(a.states, b.states)


def test_a_system_without_a_template_runs_on_a_custom_robot(tmp_path):
    class Plugin(systems.DoubleIntegrator):
        robot = None

    sc = slider(tmp_path)
    system = Plugin(accel_max=1.0, speed_max=2.0)
    table, mjcf = sc.true_world.adapter, sc.true_world.mjcf
    model = robots.robot_spec(system, mjcf=mjcf, adapter_spec=table).compile()
    adapter = robots.adapter_for(system, table)
    adapter.bind(model)
    assert model.body("base").id == 1 and model.site("imu").bodyid[0] == 1
    assert model.sensor("cart_pos").objid[0] == 1  # the user's sensor follows the rename
    assert robots.geometry_keys(system, table) == ()


# ------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("old", "new", "fragments"),
    [
        ('joint name="slide_y"', 'joint name="slide_why"', ["joint named 'slide_y'", "q2"]),
        ('motor name="push_x"', 'motor name="shove_x"', ["actuator named 'push_x'"]),
        ('body name="cart"', 'body name="trolley"', ["body named 'cart'", "base"]),
    ],
)
def test_a_missing_element_is_one_line_naming_it_its_kind_and_the_file(
    tmp_path, old, new, fragments
):
    sc = slider(tmp_path, xml=SLIDER.replace(old, new))
    one_line_error(lambda: TrueWorld(sc), "slider.xml", "the MJCF has no", *fragments)


def test_invalid_mjcf_is_one_line_with_mujocos_message(tmp_path):
    sc = slider(tmp_path, xml="<mujoco><worldbody><body name='cart'></mujoco>")
    message = one_line_error(lambda: TrueWorld(sc), "slider.xml", "invalid MJCF")
    assert "XML_ERROR_MISMATCHED_ELEMENT" in message  # MuJoCo's


@pytest.mark.parametrize(
    ("old", "new", "fragments"),
    [
        ('q1 = "qpos:slide_x"', 'q1 = "pos:slide_x"', ["adapter.state.q1", "state reader"]),
        ('q1 = "qpos:slide_x"\n', "", ["'q1'", "not mapped"]),
        ('q1 = "qpos:slide_x"', 'q1 = "qpos:slide_x"\nq9 = "qpos:turn"', ["unknown key 'q9'"]),
        ('action = "u2"', 'action = "u3"', ["'u3'", "u1, u2"]),
        ('action = "u2"\n', "", ["'u2' drives no actuator"]),
        ('base = "cart"', 'base = "cart"\nplane = "xy"', ["unknown key 'plane'"]),
    ],
)
def test_a_bad_adapter_table_is_one_line_naming_the_key(tmp_path, old, new, fragments):
    assert old in SLIDER_TOML
    path = write(tmp_path, SLIDER_TOML.replace(old, new), SLIDER, "slider.xml")
    one_line_error(lambda: scenarios.load(path), "scenario.toml", *fragments)


def test_a_reader_that_does_not_fit_the_joint_is_one_line(tmp_path):
    toml = SLIDER_TOML.replace('q1 = "qpos:slide_x"', 'q1 = "yaw:slide_x"')
    sc = slider(tmp_path, toml=toml)
    one_line_error(lambda: TrueWorld(sc), "slider.xml", "slide joint", "free or ball")
    toml = SLIDER_TOML.replace('q1 = "qpos:slide_x"', 'q1 = "qpos:slide_x[1]"')
    sc = slider(tmp_path, toml=toml)
    one_line_error(lambda: TrueWorld(sc), "slider.xml", "indices 0..0")
