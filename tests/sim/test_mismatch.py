"""Mismatch kinds: parsing, sampling, and their effect on hand-built MJCF models."""

from __future__ import annotations

import copy
import math

import mujoco
import mujoco.batch
import numpy as np
import pytest

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.sim.mismatch import (
    DISTRIBUTIONS,
    MAX_LATENCY,
    MISMATCH_KINDS,
    SCALE_RANGE,
    Distribution,
    MismatchSample,
    MismatchSpec,
    MismatchTargets,
    apply_to_batch,
    apply_to_model,
    geometry_overrides,
    initial_state_offset,
    latency_periods,
    prepare_spec,
    sensor_noise,
)
from wf_mujoco.sim.sensors import (
    Bias,
    GaussianNoise,
    ObservationLayout,
    SensorNoise,
    SensorSuite,
    add_sensors,
)

# A two-wheeled robot with a steered caster (position servo), wheel velocity servos, and
# a crate that is not part of the robot.
CAR = """
<mujoco>
  <option timestep="0.002" integrator="implicitfast"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1" friction="0.8 0.005 0.0001"/>
    <body name="crate" pos="1 1 0.1">
      <freejoint/>
      <geom type="box" size="0.1 0.1 0.1" mass="3"/>
    </body>
    <body name="base" pos="0 0 0.1">
      <freejoint/>
      <geom type="box" size="0.2 0.1 0.03" mass="2"/>
      <site name="imu"/>
      <body name="caster" pos="0.2 0 -0.02">
        <joint name="steer_f" type="hinge" axis="0 0 1" range="-0.5 0.5"/>
        <geom type="sphere" size="0.05" mass="0.05" friction="0.1 0.005 0.0001"/>
      </body>
      <body name="wl" pos="-0.1 0.15 0">
        <joint name="wheel_l" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.08 0.02" zaxis="0 1 0" mass="0.2" friction="1 0.005 0.0001"/>
      </body>
      <body name="wr" pos="-0.1 -0.15 0">
        <joint name="wheel_r" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.08 0.02" zaxis="0 1 0" mass="0.2" friction="1 0.005 0.0001"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="steer_f" joint="steer_f" kp="20" kv="1" ctrlrange="-0.5 0.5"/>
    <velocity name="drive_l" joint="wheel_l" kv="2" ctrlrange="-10 10" forcerange="-3 3"/>
    <velocity name="drive_r" joint="wheel_r" kv="2" ctrlrange="-10 10" forcerange="-3 3"/>
  </actuator>
</mujoco>
"""

# A lander on slide joints in x–z with three filtered thrusters acting along site z.
LANDER = """
<mujoco>
  <option timestep="0.01" gravity="0 0 -1.62"/>
  <worldbody>
    <body name="base" pos="0 0 1">
      <joint name="q1" type="slide" axis="1 0 0"/>
      <joint name="q2" type="slide" axis="0 0 1"/>
      <geom type="box" size="0.2 0.2 0.2" mass="1" contype="0" conaffinity="0"/>
      <site name="imu"/>
      <site name="thr_l" pos="-0.2 0 0" zaxis="1 0 0"/>
      <site name="thr_r" pos="0.2 0 0" zaxis="-1 0 0"/>
      <site name="thr_u" pos="0 0 -0.2"/>
    </body>
  </worldbody>
  <actuator>
    <general name="thruster_left" site="thr_l" gear="0 0 1 0 0 0" gainprm="1"
             dyntype="filter" dynprm="0.05" ctrlrange="0 1"/>
    <general name="thruster_right" site="thr_r" gear="0 0 1 0 0 0" gainprm="1"
             dyntype="filter" dynprm="0.05" ctrlrange="0 1"/>
    <general name="thruster_up" site="thr_u" gear="0 0 1 0 0 0" gainprm="3"
             dyntype="filter" dynprm="0.05" ctrlrange="0 1"/>
  </actuator>
</mujoco>
"""

NAMES = {
    "mass_scale": "model",
    "friction_scale": "model",
    "actuator_gain_scale": "model",
    "actuator_limit_scale": "model",
    "actuator_lag": "model",
    "wheel_radius_scale": "rebuild",
    "wheelbase_scale": "rebuild",
    "track_scale": "rebuild",
    "hitch_length_scale": "rebuild",
    "thrust_scale": "model",
    "thrust_misalignment": "model",
    "gravity_scale": "model",
    "sensor_noise_scale": "sensor",
    "sensor_bias": "sensor",
    "control_latency": "latency",
    "initial_state_error": "initial_state",
}
# Every model field a model-kind perturbation may write.
EDIT_FIELDS = {
    "body_mass",
    "body_inertia",
    "geom_friction",
    "pair_friction",
    "actuator_gainprm",
    "actuator_biasprm",
    "actuator_ctrlrange",
    "actuator_forcerange",
    "actuator_dynprm",
    "site_quat",
}


def car(prepared: bool = True) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_string(CAR)
    if prepared:
        prepare_spec(spec)
    return spec.compile()


def lander() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(LANDER)


def sample(**values: float) -> MismatchSample:
    return MismatchSample(values)


# ----------------------------------------------------------------------------- registry


def test_registry_names_kinds_and_nominals():
    assert {n: k.kind for n, k in MISMATCH_KINDS.items()} == NAMES
    for name, kind in MISMATCH_KINDS.items():
        assert kind.nominal == (1.0 if name.endswith("_scale") else 0.0)
        assert kind.low <= kind.nominal <= kind.high
        assert math.isfinite(kind.low) and math.isfinite(kind.high)
        if name.endswith("_scale") and name != "sensor_noise_scale":
            assert (kind.low, kind.high) == SCALE_RANGE == (0.05, 20.0)
    assert MISMATCH_KINDS["control_latency"].integer


# ----------------------------------------------------------------------------- spec


def test_parse_round_trips():
    items = [
        "mass_scale=uniform:0.2",
        "control_latency=fixed:1",
        "friction_scale=0.7",
        "actuator_lag=normal:0.02",
        "sensor_bias=fixed:-0.01",
    ]
    spec = MismatchSpec.parse(items)
    # A bare number is the value itself: friction ×0.7 is ε = −0.3 of a fixed shift.
    assert spec["friction_scale"].distribution == Distribution("fixed")
    assert spec["friction_scale"].eps == pytest.approx(-0.3)
    assert spec["control_latency"].eps == 1.0
    assert MismatchSpec.parse(spec.to_strings()) == spec
    assert MismatchSpec.from_mapping({"mass_scale": "uniform:0.2", "control_latency": 1}) == (
        MismatchSpec.parse(["mass_scale=uniform:0.2", "control_latency=1"])
    )
    assert len(spec) == 5 and set(spec) == {i.split("=")[0] for i in items}


def test_unknown_name_lists_known_ones():
    with pytest.raises(UnknownNameError) as err:
        MismatchSpec.parse(["mass_scal=0.1"])
    assert err.value.kind == "mismatch"
    assert err.value.known == sorted(MISMATCH_KINDS)
    assert all(name in str(err.value) for name in MISMATCH_KINDS)
    with pytest.raises(UnknownNameError):
        MismatchSpec.from_mapping({"gravity": 0.5})


@pytest.mark.parametrize(
    ("item", "match"),
    [
        ("mass_scale", "KEY=VALUE"),
        ("=0.1", "KEY=VALUE"),
        ("mass_scale=gauss:0.1", "distribution"),
        ("mass_scale=uniform:lots", "not a number"),
        ("mass_scale=uniform:-0.1", "write 0.1"),
        ("mass_scale=nan", "finite"),
        ("control_latency=fixed:1.5", "whole"),
    ],
)
def test_parse_rejects_bad_values_with_a_fix(item, match):
    with pytest.raises(ConfigError, match=match):
        MismatchSpec.parse([item])


def test_parse_rejects_duplicates():
    with pytest.raises(ConfigError, match="twice"):
        MismatchSpec.parse(["mass_scale=0.1", "mass_scale=0.2"])


@pytest.mark.parametrize("dist", DISTRIBUTIONS)
def test_zero_eps_gives_nominal_values(dist):
    spec = MismatchSpec({name: (dist, 0.0) for name in MISMATCH_KINDS})
    drawn = spec.sample(np.random.default_rng(0))
    assert drawn.to_dict() == {n: k.nominal for n, k in MISMATCH_KINDS.items()}


@pytest.mark.parametrize("dist", ["uniform", "normal"])
def test_sampled_values_stay_in_range_at_the_largest_spread(dist):
    spec = MismatchSpec({n: (dist, k.max_spread()) for n, k in MISMATCH_KINDS.items()})
    rng = np.random.default_rng(1)
    for _ in range(200):
        for name, v in spec.sample(rng).values.items():
            kind = MISMATCH_KINDS[name]
            assert kind.low <= v <= kind.high
            if kind.integer:
                assert float(v).is_integer()
            if kind.one_sided:
                assert v >= kind.nominal


def test_fixed_values_are_kept_exactly():
    drawn = MismatchSpec.parse(
        ["mass_scale=0.8", "gravity_scale=fixed:-0.5", "control_latency=2", "sensor_bias=-100"]
    ).sample(np.random.default_rng(0))
    assert drawn.get("mass_scale") == pytest.approx(0.8)
    assert drawn.get("gravity_scale") == 0.5
    assert latency_periods(drawn) == 2 and isinstance(latency_periods(drawn), int)
    assert drawn.get("sensor_bias") == -100.0
    assert drawn.get("friction_scale") == 1.0  # not in the spec: nominal


# The stated ranges (the module docstring's table): each end is valid, a step beyond is not.
RANGES = {
    "mass_scale": (0.05, 20.0),
    "friction_scale": (0.05, 20.0),
    "actuator_gain_scale": (0.05, 20.0),
    "actuator_limit_scale": (0.05, 20.0),
    "wheel_radius_scale": (0.05, 20.0),
    "wheelbase_scale": (0.05, 20.0),
    "track_scale": (0.05, 20.0),
    "hitch_length_scale": (0.05, 20.0),
    "thrust_scale": (0.05, 20.0),
    "gravity_scale": (0.05, 20.0),
    "sensor_noise_scale": (0.0, 100.0),
    "actuator_lag": (0.0, 10.0),
    "thrust_misalignment": (-math.pi / 2, math.pi / 2),
    "sensor_bias": (-100.0, 100.0),
    "control_latency": (0.0, 100.0),
    "initial_state_error": (0.0, 100.0),
}


def test_every_kind_states_its_range():
    assert set(RANGES) == set(MISMATCH_KINDS)
    for name, (low, high) in RANGES.items():
        kind = MISMATCH_KINDS[name]
        assert (kind.low, kind.high) == pytest.approx((low, high)), name
    assert MISMATCH_KINDS["control_latency"].high == MAX_LATENCY


@pytest.mark.parametrize("name", sorted(RANGES))
def test_fixed_values_at_the_ends_are_valid_and_beyond_them_errors(name):
    low, high = RANGES[name]
    for v in (low, high):
        assert MismatchSpec.parse([f"{name}={v!r}"]).sample(np.random.default_rng(0)).get(
            name
        ) == pytest.approx(v)
    step = 1.0 if MISMATCH_KINDS[name].integer else 1e-6
    for v in (low - step, high + step, -5.0, 1e12, -1e12):
        if low <= v <= high:
            continue
        with pytest.raises(ConfigError, match=rf"{name} = .* is outside its range \[") as err:
            MismatchSpec.parse([f"{name}={v!r}"])
        assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("item", "match"),
    [
        ("mass_scale=-5", r"mass_scale = -5 is outside its range \[0.05, 20\] \(×\)"),
        ("mass_scale=fixed:-6", r"mass_scale = -5 is outside"),
        ("gravity_scale=0", r"gravity_scale = 0 is outside"),
        ("control_latency=1e12", r"control_latency = 1e\+12 is outside .*whole numbers"),
        ("control_latency=101", r"control_latency = 101 is outside its range \[0, 100\]"),
        ("control_latency=-1", r"control_latency = -1 is outside"),
        ("thrust_misalignment=3", r"thrust_misalignment = 3 is outside"),
        ("actuator_lag=11", r"actuator_lag = 11 is outside its range \[0, 10\] \(s\)"),
        ("mass_scale=uniform:0.96", r"largest uniform spread is 0.95"),
        ("mass_scale=normal:1", r"largest normal spread is 0.95"),
        (
            "control_latency=uniform:1e12",
            r"spreads above its range .*largest uniform spread is 100",
        ),
        ("sensor_bias=normal:101", r"largest normal spread is 100"),
    ],
)
def test_out_of_range_is_an_error_never_a_clip(item, match):
    with pytest.raises(ConfigError, match=match) as err:
        MismatchSpec.parse([item], source="--mismatch")
    assert str(err.value).startswith("--mismatch: [mismatch.")
    with pytest.raises(ConfigError, match=match):
        name, value = item.split("=")
        MismatchSpec.from_mapping({name: value if ":" in value else float(value)})


def test_normal_is_truncated_to_the_range_not_clipped():
    # ε = 0.95 puts a sixth of N(1, ε²) below 0.05: those draws are drawn again, so no
    # value sits at the end of the range (a clip would put ~16% exactly there).
    spec = MismatchSpec.parse(["mass_scale=normal:0.95", "initial_state_error=normal:100"])
    rng = np.random.default_rng(3)
    mass = np.array([spec.sample(rng).get("mass_scale") for _ in range(3000)])
    assert mass.min() > 0.05 and mass.max() <= 20.0
    assert np.count_nonzero(mass == 0.05) == 0
    # a truncated normal's mean rises above the nominal: (φ(a)) / (1 − Φ(a)) · σ, a = −1
    expected = 1.0 + 0.95 * (math.exp(-0.5) / math.sqrt(2 * math.pi)) / (
        0.5 * (1 + math.erf(1 / math.sqrt(2)))
    )
    assert abs(mass.mean() - expected) < 0.05
    errs = [spec.sample(rng).get("initial_state_error") for _ in range(500)]
    assert 0.0 <= min(errs) and max(errs) <= 100.0


def test_a_sample_out_of_range_is_an_error():
    with pytest.raises(ConfigError, match="outside the range"):
        MismatchSample({"mass_scale": 0.01})
    with pytest.raises(ConfigError, match="outside the whole number range"):
        MismatchSample({"control_latency": 1e12})


def test_uniform_spread():
    spec = MismatchSpec.parse(["mass_scale=uniform:0.2", "control_latency=uniform:2"])
    rng = np.random.default_rng(2)
    draws = [spec.sample(rng) for _ in range(2000)]
    mass = np.array([d.get("mass_scale") for d in draws])
    assert 0.8 <= mass.min() < 0.81 and 1.19 < mass.max() <= 1.2
    assert abs(mass.mean() - 1.0) < 0.01
    assert {latency_periods(d) for d in draws} == {0, 1, 2}


def test_same_seed_same_sample_and_names_do_not_interact():
    spec = MismatchSpec.parse(["mass_scale=normal:0.1", "friction_scale=uniform:0.5"])
    a = spec.sample(np.random.default_rng(42))
    assert a == spec.sample(np.random.default_rng(42))
    assert a != spec.sample(np.random.default_rng(43))
    alone = MismatchSpec.parse(["mass_scale=normal:0.1"]).sample(np.random.default_rng(42))
    assert alone.get("mass_scale") == a.get("mass_scale")


def test_sample_record_round_trips_and_validates():
    a = MismatchSpec.parse(["mass_scale=uniform:0.2", "control_latency=1"]).sample(
        np.random.default_rng(0)
    )
    assert MismatchSample.from_dict(a.to_dict()) == a
    assert hash(MismatchSample.from_dict(a.to_dict())) == hash(a)
    with pytest.raises(ConfigError, match="range"):
        sample(mass_scale=0.0)
    with pytest.raises(ConfigError, match="whole"):
        sample(control_latency=0.5)
    with pytest.raises(UnknownNameError):
        sample(mass=1.0)


def test_geometry_latency_initial_state_and_sensor_routes():
    s = sample(wheel_radius_scale=1.1, mass_scale=1.2, control_latency=3, initial_state_error=0.5)
    assert geometry_overrides(s) == {"wheel_radius_scale": 1.1}
    assert geometry_overrides(sample()) == {}
    assert latency_periods(s) == 3 and latency_periods(sample()) == 0
    scale = np.array([1.0, 1.0, 0.1])
    offsets = np.array(
        [initial_state_offset(s, np.random.default_rng(i), 3, scale) for i in range(4000)]
    )
    np.testing.assert_allclose(offsets.std(axis=0), 0.5 * scale, rtol=0.05)
    np.testing.assert_array_equal(
        initial_state_offset(sample(), np.random.default_rng(0), 3, scale), 0
    )
    np.testing.assert_array_equal(
        initial_state_offset(s, np.random.default_rng(9), 3, scale),
        initial_state_offset(s, np.random.default_rng(9), 3, scale),
    )
    spec = mujoco.MjSpec.from_string(CAR)
    suite = SensorSuite(gyro=True)
    add_sensors(spec, suite)
    layout = ObservationLayout(spec.compile(), suite)
    base = SensorNoise.build(layout, GaussianNoise({"gps": 0.1, "heading": 0.02}), Bias(0.5))
    noisy = sensor_noise(sample(sensor_noise_scale=2.0, sensor_bias=0.25), base)
    np.testing.assert_allclose(noisy.sigma, 2.0 * base.sigma)
    np.testing.assert_allclose(noisy.bias, 0.75)
    nominal = sensor_noise(sample(), base)
    np.testing.assert_array_equal(nominal.sigma, base.sigma)
    np.testing.assert_array_equal(nominal.bias, base.bias)


# ----------------------------------------------------------------------------- model


def fields(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    out = {}
    for name in dir(model):
        value = getattr(model, name, None)
        if not name.startswith("_") and isinstance(value, np.ndarray):
            out[name] = value.copy()
    out["opt.gravity"] = model.opt.gravity.copy()
    return out


def changed(before: dict, model: mujoco.MjModel) -> set[str]:
    after = fields(model)
    return {n for n in before if not np.array_equal(before[n], after[n], equal_nan=True)}


def expected_edit(model, name, value):
    """The hand-written effect of each model kind on the test models: field → array."""
    if name == "mass_scale":
        robot = [model.body(n).id for n in ("base", "caster", "wl", "wr")]
        mass, inertia = model.body_mass.copy(), model.body_inertia.copy()
        mass[robot] *= value
        inertia[robot] *= value
        return {"body_mass": mass, "body_inertia": inertia}
    if name == "friction_scale":
        f = model.geom_friction.copy()
        f[:, 0] *= value
        return {"geom_friction": f}
    if name == "actuator_gain_scale":
        return {
            "actuator_gainprm": _scaled(model.actuator_gainprm, value),
            "actuator_biasprm": _scaled(model.actuator_biasprm, value),
        }
    if name == "actuator_limit_scale":
        return {
            "actuator_ctrlrange": model.actuator_ctrlrange * value,
            "actuator_forcerange": model.actuator_forcerange * value,
        }
    if name == "actuator_lag":
        d = model.actuator_dynprm.copy()
        d[:, 0] += value
        return {"actuator_dynprm": d}
    if name == "gravity_scale":
        return {"opt.gravity": model.opt.gravity * value}
    raise AssertionError(name)


def _scaled(prm, value):
    out = prm.copy()
    out[:, :3] *= value
    return out


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("mass_scale", 1.2),
        ("friction_scale", 0.6),
        ("actuator_gain_scale", 0.7),
        ("actuator_limit_scale", 0.5),
        ("actuator_lag", 0.03),
        ("gravity_scale", 0.5),
    ],
)
def test_apply_to_model_changes_exactly_the_intended_fields(name, value):
    model = car()
    before = fields(model)
    expected = expected_edit(model, name, value)
    apply_to_model(model, sample(**{name: value}))
    after = fields(model)
    for field, arr in expected.items():
        np.testing.assert_array_equal(after[field], arr, err_msg=field)
    # other changes are only the constants mj_setConst derives (subtree masses, ...)
    inputs = EDIT_FIELDS | set(mujoco.MjModel._setconst_inputs) | {"opt.gravity"}
    assert changed(before, model) & inputs == set(expected)


def test_thruster_kinds_change_only_the_thrusters():
    model = lander()
    before = fields(model)
    apply_to_model(model, sample(thrust_scale=0.9, thrust_misalignment=-0.1))
    gain = before["actuator_gainprm"].copy()
    gain[:, 0] *= 0.9
    np.testing.assert_array_equal(model.actuator_gainprm, gain)
    sites = [model.site(n).id for n in ("thr_l", "thr_r", "thr_u")]
    imu = model.site("imu").id
    np.testing.assert_array_equal(model.site_quat[imu], before["site_quat"][imu])
    for s in sites:
        # each thruster frame turned by −0.1 rad about the body y axis
        rel = np.zeros(4)
        mujoco.mju_mulQuat(rel, model.site_quat[s], before["site_quat"][s] * [1, -1, -1, -1])
        np.testing.assert_allclose(rel, [math.cos(-0.05), 0, math.sin(-0.05), 0], atol=1e-15)
    inputs = EDIT_FIELDS | set(mujoco.MjModel._setconst_inputs) | {"opt.gravity"}
    assert changed(before, model) & inputs == {"actuator_gainprm", "site_quat"}


def test_rebuild_sensor_and_latency_kinds_leave_the_model_alone():
    model = car()
    before = fields(model)
    apply_to_model(
        model,
        sample(
            wheel_radius_scale=1.3,
            wheelbase_scale=0.8,
            sensor_bias=0.1,
            sensor_noise_scale=2.0,
            control_latency=2,
            initial_state_error=0.3,
        ),
    )
    assert changed(before, model) == set()


def test_mass_scale_physics_oracle():
    model = lander()
    apply_to_model(model, sample(mass_scale=1.25))
    np.testing.assert_allclose(model.body_mass[1], 1.25)
    data = mujoco.MjData(model)
    data.act[:] = [0.0, 0.0, 1.0]  # full upward thrust, 3 N
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qacc, [0.0, 3.0 / 1.25 - 1.62], atol=1e-12)


def test_gravity_scale_physics_oracle():
    model = lander()
    apply_to_model(model, sample(gravity_scale=0.5))
    np.testing.assert_array_equal(model.opt.gravity, [0.0, 0.0, -0.81])
    data = mujoco.MjData(model)
    z0, h, n = data.qpos[1], model.opt.timestep, 100
    for _ in range(n):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qacc[1], -0.81, atol=1e-12)
    # semi-implicit Euler under constant acceleration a: z_n = z0 + a h² n(n+1)/2
    np.testing.assert_allclose(data.qpos[1], z0 - 0.81 * h * h * n * (n + 1) / 2, atol=1e-12)


def test_thrust_scale_and_misalignment_physics_oracle():
    delta = 0.2
    model = lander()
    apply_to_model(model, sample(thrust_scale=0.8, thrust_misalignment=delta))
    data = mujoco.MjData(model)
    data.act[:] = [0.0, 0.0, 1.0]
    mujoco.mj_forward(model, data)
    f = 3.0 * 0.8  # rotated about +y: the up thruster's axis tips to (sin δ, 0, cos δ)
    np.testing.assert_allclose(
        data.qfrc_actuator, [f * math.sin(delta), f * math.cos(delta)], atol=1e-12
    )
    data.act[:] = [1.0, 0.0, 0.0]  # left thruster pushes +x, tipped towards −z
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(
        data.qfrc_actuator, [0.8 * math.cos(delta), -0.8 * math.sin(delta)], atol=1e-12
    )


def test_lag_and_limit_physics_oracle():
    model = lander()
    apply_to_model(model, sample(actuator_lag=0.15, actuator_limit_scale=0.5))
    data = mujoco.MjData(model)
    data.ctrl[:] = 1.0  # clamped to the scaled range [0, 0.5]
    mujoco.mj_step(model, data)
    # Euler filter: act₁ = h·(ctrl − 0)/τ with τ = 0.05 + 0.15
    np.testing.assert_allclose(data.act, model.opt.timestep * 0.5 / 0.2, rtol=1e-14)


def test_gain_scale_physics_oracle():
    nominal, scaled = car(prepared=False), car(prepared=False)
    apply_to_model(scaled, sample(actuator_gain_scale=0.5))
    forces = []
    for model in (nominal, scaled):
        data = mujoco.MjData(model)
        data.ctrl[:] = [0.2, 1.0, -0.5]
        data.qvel[-3:] = 0.0
        mujoco.mj_forward(model, data)
        forces.append(data.actuator_force.copy())
    np.testing.assert_allclose(forces[1], 0.5 * forces[0], rtol=1e-14)


def test_prepared_spec_keeps_nominal_physics():
    def run(model):
        data = mujoco.MjData(model)
        for k in range(300):
            data.ctrl[:] = [0.3 * math.sin(0.02 * k), 6.0, 4.0]
            mujoco.mj_step(model, data)
        return data.qpos.copy()

    np.testing.assert_allclose(run(car(prepared=True)), run(car(prepared=False)), atol=1e-12)


def test_model_kinds_say_what_is_missing():
    with pytest.raises(ConfigError, match="prepare_spec"):
        apply_to_model(car(prepared=False), sample(actuator_lag=0.1))
    with pytest.raises(ConfigError, match="thruster"):
        apply_to_model(car(), sample(thrust_scale=0.9))
    with pytest.raises(ConfigError, match="base"):
        apply_to_model(mujoco.MjModel.from_xml_string("<mujoco/>"), sample(mass_scale=1.1))
    with pytest.raises(UnknownNameError):
        prepare_spec(mujoco.MjSpec.from_string(CAR), ["drive_x"])


def test_targets_follow_conventions():
    t = MismatchTargets.from_model(lander())
    assert t.thruster_ids == (0, 1, 2) and t.robot_body_ids == (1,)
    # thrusters found by their sites' names too: actuators thrust_*, sites thruster_*
    renamed = LANDER.replace('name="thruster_', 'name="thrust_').replace("thr_", "thruster_")
    t = MismatchTargets.from_model(mujoco.MjModel.from_xml_string(renamed))
    assert t.thruster_ids == (0, 1, 2)
    model = car()
    t = MismatchTargets.from_model(model)
    assert set(t.robot_body_ids) == {model.body(n).id for n in ("base", "caster", "wl", "wr")}
    assert t.thruster_ids == ()
    with pytest.raises(ConfigError, match="outside"):
        MismatchTargets.from_model(model, geom_ids=[99])


# ----------------------------------------------------------------------------- batch


def run_models(models, controls):
    out = []
    for model in models:
        data = mujoco.MjData(model)
        for u in controls:
            data.ctrl[:] = u
            mujoco.mj_step(model, data)
        out.append(data.qpos.copy())
    return np.array(out)


def run_batch(batch, controls):
    for u in controls:
        batch.ctrl[:] = u
        batch.step()
    return batch.qpos.copy()


CAR_MISMATCH = [
    "mass_scale=uniform:0.3",
    "friction_scale=uniform:0.5",
    "actuator_gain_scale=uniform:0.4",
    "actuator_limit_scale=uniform:0.4",
    "actuator_lag=uniform:0.05",
    "gravity_scale=uniform:0.3",
]
CAR_CONTROLS = [[0.3 * math.sin(0.02 * k), 6.0, 4.0 + math.cos(0.01 * k)] for k in range(300)]
LANDER_MISMATCH = [
    "mass_scale=uniform:0.3",
    "thrust_scale=uniform:0.3",
    "thrust_misalignment=uniform:0.2",
    "actuator_lag=uniform:0.1",
    "gravity_scale=uniform:0.3",
]
LANDER_CONTROLS = [[k % 2, (k // 3) % 2, 0.7] for k in range(300)]


@pytest.mark.parametrize(
    ("make", "spec", "controls"),
    [(car, CAR_MISMATCH, CAR_CONTROLS), (lander, LANDER_MISMATCH, LANDER_CONTROLS)],
)
def test_apply_to_batch_matches_one_model_per_simulation(make, spec, controls):
    nominal = make()
    rng = np.random.default_rng(11)
    samples = [MismatchSpec.parse(spec).sample(rng) for _ in range(3)] + [sample()]
    models = []
    for s in samples:
        m = copy.copy(nominal)
        apply_to_model(m, s)
        models.append(m)
    batch = mujoco.batch.Batch(nominal, len(samples), nthread=1)
    apply_to_batch(batch, samples)
    expected = run_models(models, controls)
    np.testing.assert_array_equal(run_batch(batch, controls), expected)
    assert len({tuple(q) for q in expected}) == len(samples)  # the worlds do differ
    # the nominal model is untouched, and a second call replaces rather than compounds
    np.testing.assert_array_equal(nominal.body_mass, make().body_mass)
    again = mujoco.batch.Batch(nominal, len(samples), nthread=1)
    apply_to_batch(again, samples)
    apply_to_batch(again, samples)
    np.testing.assert_array_equal(run_batch(again, controls), expected)


def test_apply_to_batch_checks_sample_count():
    batch = mujoco.batch.Batch(lander(), 2, nthread=1)
    with pytest.raises(ConfigError, match="one MismatchSample per simulation"):
        apply_to_batch(batch, [sample()])
