"""Sensors read the true values of hand-built MJCF models; noise has the stated statistics."""

from __future__ import annotations

import math

import mujoco
import mujoco.batch
import numpy as np
import pytest

from wf_mujoco.errors import ConfigError, InvalidStateError, UnknownNameError
from wf_mujoco.sim.sensors import (
    Bias,
    Dropout,
    GaussianNoise,
    ObservationLayout,
    SensorNoise,
    SensorSuite,
    add_sensors,
)

# A two-wheeled robot on a free joint, imu 0.1 m ahead of the body origin, walls whose
# faces are at x = 2 and y = 1.5.
ROBOT = """
<mujoco>
  <option gravity="0 0 0"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <geom name="wall_x" type="box" pos="2.1 0 0.5" size="0.1 3 0.5"/>
    <geom name="wall_y" type="box" pos="0 1.6 0.5" size="3 0.1 0.5"/>
    <body name="base" pos="0 0 0.1">
      <freejoint name="root"/>
      <geom type="box" size="0.2 0.1 0.03" mass="2"/>
      <site name="imu" pos="0.1 0 0"/>
      <body name="wl" pos="0 0.15 0">
        <joint name="wheel_l" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.08 0.02" zaxis="0 1 0" mass="0.2"/>
      </body>
      <body name="wr" pos="0 -0.15 0">
        <joint name="wheel_r" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.08 0.02" zaxis="0 1 0" mass="0.2"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

# A puck on two slide joints (x–y) or a lander (x–z), pushed by motors.
SLIDER = """
<mujoco>
  <option gravity="0 0 {g}"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="base" pos="0 0 0.5">
      <joint name="slide_a" type="slide" axis="1 0 0"/>
      <joint name="slide_b" type="slide" axis="{axis}"/>
      <geom type="sphere" size="0.1" mass="2" contype="0" conaffinity="0"/>
      <site name="imu"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="fa" joint="slide_a"/>
    <motor name="fb" joint="slide_b"/>
  </actuator>
</mujoco>
"""

FULL = SensorSuite(
    gyro=True,
    accelerometer=True,
    velocimeter=True,
    encoders=("wheel_l", "wheel_r"),
    rangefinders=4,
    range_max=5.0,
    range_start=0.3,
)


def build(xml: str, suite: SensorSuite, plane: str = "xy"):
    spec = mujoco.MjSpec.from_string(xml)
    add_sensors(spec, suite, plane=plane)
    model = spec.compile()
    return model, mujoco.MjData(model), ObservationLayout(model, suite, plane=plane)


def observe(model, data, layout, qpos=None, qvel=None, ctrl=None) -> np.ndarray:
    if qpos is not None:
        data.qpos[:] = qpos
    if qvel is not None:
        data.qvel[:] = qvel
    if ctrl is not None:
        data.ctrl[:] = ctrl
    mujoco.mj_forward(model, data)
    return layout.read(data.sensordata[None])[0]


def yaw_quat(psi: float) -> list[float]:
    return [math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)]


def angle_diff(a, b) -> np.ndarray:
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


def test_layout_names_and_slices_xy():
    model, _, layout = build(ROBOT, FULL)
    assert layout.names == (
        "gps_x",
        "gps_y",
        "heading",
        "gyro_z",
        "accel_x",
        "accel_y",
        "vel_x",
        "vel_y",
        "enc_wheel_l",
        "enc_wheel_r",
        "range_0",
        "range_1",
        "range_2",
        "range_3",
    )
    assert layout.dim == 14
    assert dict(layout.slices) == {
        "gps": slice(0, 2),
        "compass": slice(2, 3),
        "gyro": slice(3, 4),
        "accelerometer": slice(4, 6),
        "velocimeter": slice(6, 8),
        "encoders": slice(8, 10),
        "rangefinders": slice(10, 14),
    }
    assert layout.angle_mask.tolist() == [n == "heading" for n in layout.names]
    assert layout.index("enc_wheel_r") == 9
    with pytest.raises(UnknownNameError, match="gps_x"):
        layout.index("gps_q")
    names = {model.sensor(i).name for i in range(model.nsensor)}
    assert names == {
        "wf_gps",
        "wf_compass",
        "wf_gyro",
        "wf_accel",
        "wf_vel",
        "wf_enc_wheel_l",
        "wf_enc_wheel_r",
        "wf_range_0",
        "wf_range_1",
        "wf_range_2",
        "wf_range_3",
    }


def test_layout_names_xz_and_minimal_suite():
    suite = SensorSuite(gyro=True, accelerometer=True, velocimeter=True, rangefinders=2)
    _, _, layout = build(SLIDER.format(g=-9.81, axis="0 0 1"), suite, plane="xz")
    assert layout.names == (
        "gps_x",
        "gps_z",
        "heading",
        "gyro_y",
        "accel_x",
        "accel_z",
        "vel_x",
        "vel_z",
        "range_0",
        "range_1",
    )
    _, _, only_gps = build(ROBOT, SensorSuite(compass=False))
    assert only_gps.names == ("gps_x", "gps_y") and only_gps.angle_mask.tolist() == [0, 0]


@pytest.mark.parametrize("psi", [0.0, 1.0, -2.0, math.pi / 2, math.pi - 1e-9, -math.pi + 1e-9])
def test_gps_heading_from_pose(psi):
    model, data, layout = build(ROBOT, FULL)
    pos = np.array([1.5, -0.7, 0.1])
    qpos = np.concatenate([pos, yaw_quat(psi), [0.0, 0.0]])
    y = observe(model, data, layout, qpos=qpos)
    imu = pos[:2] + 0.1 * np.array([math.cos(psi), math.sin(psi)])
    np.testing.assert_allclose(y[layout.slices["gps"]], imu, atol=1e-12)
    h = y[layout.index("heading")]
    assert -math.pi < h <= math.pi
    assert angle_diff(h, psi) < 1e-9


@pytest.mark.parametrize("psi", [math.pi, -math.pi])
def test_heading_at_pi_is_in_half_open_interval(psi):
    model, data, layout = build(ROBOT, FULL)
    y = observe(model, data, layout, qpos=np.concatenate([[0, 0, 0.1], yaw_quat(psi), [0, 0]]))
    h = y[layout.index("heading")]
    assert -math.pi < h <= math.pi
    assert angle_diff(h, math.pi) < 1e-12


def test_gyro_and_encoders():
    model, data, layout = build(ROBOT, FULL)
    qpos = np.concatenate([[0, 0, 0.1], yaw_quat(0.8), [1.25, -7.5]])
    qvel = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.7, 0.0, 0.0])
    y = observe(model, data, layout, qpos=qpos, qvel=qvel)
    assert y[layout.index("gyro_z")] == pytest.approx(0.7, abs=1e-12)
    np.testing.assert_array_equal(y[layout.slices["encoders"]], [1.25, -7.5])


@pytest.mark.parametrize(
    ("psi", "expected"),
    [
        # rays at 0, π/2, π, 3π/2 from the body x axis; range_start 0.3 clears the wheels
        (0.0, [2.0 - 0.1, 1.5, 5.0, 5.0]),
        (math.pi / 2, [1.5 - 0.1, 5.0, 5.0, 2.0]),
    ],
)
def test_rangefinder_ring_reads_wall_distance_or_max(psi, expected):
    model, data, layout = build(ROBOT, FULL)
    y = observe(model, data, layout, qpos=np.concatenate([[0, 0, 0.1], yaw_quat(psi), [0, 0]]))
    np.testing.assert_allclose(y[layout.slices["rangefinders"]], expected, atol=1e-9)


def test_rangefinder_ring_in_xz_plane_sees_the_floor():
    # xz: ray k points along x rotated by kπ/2 about +y, so ray 1 points down (−z).
    suite = SensorSuite(rangefinders=4, range_max=3.0)
    model, data, layout = build(SLIDER.format(g=0, axis="0 0 1"), suite, plane="xz")
    y = observe(model, data, layout, qpos=[0.3, 0.7])
    np.testing.assert_allclose(y[layout.slices["rangefinders"]], [3.0, 1.2, 3.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(y[layout.slices["gps"]], [0.3, 1.2], atol=1e-12)


def test_accelerometer_and_velocimeter_on_a_pushed_puck():
    suite = SensorSuite(compass=False, accelerometer=True, velocimeter=True)
    model, data, layout = build(SLIDER.format(g=0, axis="0 1 0"), suite)
    y = observe(model, data, layout, qpos=[0.2, -0.4], qvel=[0.5, -1.5], ctrl=[3.0, -1.0])
    np.testing.assert_allclose(y[layout.slices["accelerometer"]], [1.5, -0.5], atol=1e-10)
    np.testing.assert_allclose(y[layout.slices["velocimeter"]], [0.5, -1.5], atol=1e-12)


def test_lander_at_rest_accelerometer_reads_plus_g():
    suite = SensorSuite(compass=False, accelerometer=True)
    model, data, layout = build(SLIDER.format(g=-1.62, axis="0 0 1"), suite, plane="xz")
    # hold it: a motor force equal to its weight
    y = observe(model, data, layout, ctrl=[0.0, 2 * 1.62])
    np.testing.assert_allclose(y[layout.slices["accelerometer"]], [0.0, 1.62], atol=1e-10)


def test_read_is_vectorised_over_a_batch():
    model, data, layout = build(ROBOT, FULL)
    rng = np.random.default_rng(3)
    nsim = 5
    qpos = np.zeros((nsim, model.nq))
    qpos[:, :2] = rng.uniform(-1, 1, (nsim, 2))
    qpos[:, 2] = 0.1
    psi = rng.uniform(-math.pi, math.pi, nsim)
    qpos[:, 3:7] = np.array([yaw_quat(p) for p in psi])
    qpos[:, 7:] = rng.normal(size=(nsim, 2))
    batch = mujoco.batch.Batch(model, nsim, nthread=1)
    sensordata = batch.bind("sensordata")  # bound before the call that fills it
    batch.qpos[:] = qpos
    batch.forward()
    y = layout.read(sensordata)
    assert y.shape == (nsim, layout.dim)
    for i in range(nsim):
        np.testing.assert_array_equal(y[i], observe(model, data, layout, qpos=qpos[i]))


def test_read_checks_shape():
    _, data, layout = build(ROBOT, FULL)
    with pytest.raises(InvalidStateError, match="sensordata"):
        layout.read(data.sensordata)


def test_add_sensors_errors():
    with pytest.raises(ConfigError, match="imu"):
        add_sensors(mujoco.MjSpec.from_string("<mujoco/>"), FULL)
    spec = mujoco.MjSpec.from_string(ROBOT)
    with pytest.raises(UnknownNameError, match="wheel_l"):
        add_sensors(spec, SensorSuite(encoders=("wheel_x",)))
    assert len(spec.sensors) == 0  # nothing added
    spec = mujoco.MjSpec.from_string(ROBOT)
    add_sensors(spec, FULL)
    with pytest.raises(ConfigError, match="once per spec"):
        add_sensors(spec, FULL)
    with pytest.raises(ConfigError, match="plane"):
        add_sensors(mujoco.MjSpec.from_string(ROBOT), FULL, plane="yz")
    bare = mujoco.MjModel.from_xml_string(ROBOT)
    with pytest.raises(ConfigError, match="add_sensors"):
        ObservationLayout(bare, FULL)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"gps": 1}, "gps"),
        ({"encoders": "wheel_l"}, "encoders"),
        ({"encoders": ("a", "a")}, "encoders"),
        ({"rangefinders": -1}, "rangefinders"),
        ({"rangefinders": 2.5}, "rangefinders"),
        ({"range_max": 0.0}, "range_max"),
        ({"range_start": 20.0}, "range_start"),
        ({"range_angle0": math.nan}, "range_angle0"),
    ],
)
def test_suite_validation(kwargs, key):
    with pytest.raises(ConfigError) as err:
        SensorSuite(**kwargs)
    assert err.value.key == f"sensors.{key}"


def test_suite_from_mapping():
    suite = SensorSuite.from_mapping({"gyro": True, "encoders": ["wheel_l"], "rangefinders": 8})
    assert suite.encoders == ("wheel_l",) and suite.rangefinders == 8
    with pytest.raises(ConfigError, match="rangefinder"):
        SensorSuite.from_mapping({"rangefinder": 8})


# ----------------------------------------------------------------------------- noise


@pytest.fixture(scope="module")
def layout() -> ObservationLayout:
    return build(ROBOT, FULL)[2]


def test_gaussian_noise_reproduces_and_has_its_sigma(layout):
    sigma = {"gps": 0.5, "heading": 0.1, "range_2": 0.2, "rangefinders": 0.05}
    noise = SensorNoise.build(layout, GaussianNoise(sigma))
    y = np.zeros((20_000, layout.dim))
    a = noise.apply(y, np.random.default_rng(7))
    b = noise.apply(y, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, noise.apply(y, np.random.default_rng(8)))
    expected = np.zeros(layout.dim)
    expected[layout.slices["gps"]] = 0.5
    expected[layout.index("heading")] = 0.1
    expected[layout.slices["rangefinders"]] = 0.05
    expected[layout.index("range_2")] = 0.2  # a component's own entry wins over its group's
    np.testing.assert_array_equal(noise.sigma, expected)
    np.testing.assert_allclose(a.std(axis=0), expected, rtol=0.03)
    np.testing.assert_allclose(a.mean(axis=0), 0.0, atol=0.02)


def test_gaussian_terms_add_in_quadrature(layout):
    noise = SensorNoise.build(layout, GaussianNoise(0.3), GaussianNoise(0.4))
    np.testing.assert_allclose(noise.sigma, 0.5)


def test_bias_is_exact(layout):
    offset = np.linspace(-1.0, 1.0, layout.dim)
    noise = SensorNoise.build(layout, Bias(list(offset)))
    y = np.full((3, layout.dim), 0.25)
    out = noise.apply(y, np.random.default_rng(0))
    expected = y + offset
    h = layout.index("heading")
    np.testing.assert_array_equal(np.delete(out, h, axis=1), np.delete(expected, h, axis=1))
    np.testing.assert_allclose(out[:, h], expected[:, h])
    np.testing.assert_array_equal(y, 0.25)  # input untouched


def test_dropout_rate_matches_p(layout):
    noise = SensorNoise.build(layout, Dropout(0.1), Dropout({"gps_x": 0.5}))
    out = noise.apply(np.zeros((20_000, layout.dim)), np.random.default_rng(1))
    rate = np.isnan(out).mean(axis=0)
    expected = np.full(layout.dim, 0.1)
    expected[layout.index("gps_x")] = 1 - 0.9 * 0.5
    np.testing.assert_allclose(rate, expected, atol=0.01)
    np.testing.assert_allclose(noise.dropout, expected, rtol=1e-15)


def test_angles_are_wrapped_after_noise(layout):
    h = layout.index("heading")
    y = np.zeros((10_000, layout.dim))
    y[:, h] = math.pi - 0.01
    out = SensorNoise.build(layout, GaussianNoise({"heading": 0.5}), Bias({"heading": 0.3})).apply(
        y, np.random.default_rng(2)
    )
    assert ((out[:, h] > -math.pi) & (out[:, h] <= math.pi)).all()
    assert (out[:, h] < 0).mean() > 0.3  # many crossed π and came back from −π
    others = np.delete(out, h, axis=1)
    np.testing.assert_array_equal(others, 0.0)


def test_no_noise_is_identity(layout):
    y = np.random.default_rng(5).normal(size=(4, layout.dim))
    y[:, layout.index("heading")] = 0.5
    np.testing.assert_array_equal(SensorNoise.none(layout).apply(y, np.random.default_rng(0)), y)


def test_noise_errors(layout):
    with pytest.raises(ConfigError):
        GaussianNoise(-1.0)
    with pytest.raises(ConfigError):
        Dropout(1.5)
    with pytest.raises(ConfigError):
        Bias(math.inf)
    with pytest.raises(UnknownNameError, match="gps_x"):
        SensorNoise.build(layout, GaussianNoise({"gps_w": 1.0}))
    with pytest.raises(ConfigError, match="components"):
        SensorNoise.build(layout, GaussianNoise([0.1, 0.2]))
    noise = SensorNoise.none(layout)
    with pytest.raises(InvalidStateError):
        noise.apply(np.zeros(layout.dim), np.random.default_rng(0))


def test_scaled_noise(layout):
    noise = SensorNoise.build(layout, GaussianNoise(0.2), Bias(0.1), Dropout(0.05))
    s = noise.scaled(2.0, 0.5)
    np.testing.assert_allclose(s.sigma, 0.4)
    np.testing.assert_allclose(s.bias, 0.6)
    np.testing.assert_array_equal(s.dropout, noise.dropout)
