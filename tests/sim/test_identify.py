"""Model identification: f's own data give back its parameters, the intervals cover, and a
mismatched MuJoCo world is read the right way."""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest

from wf_mujoco import cli, scenarios, systems
from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.sim.gap import measure_gap
from wf_mujoco.sim.identify import (
    PHI_MAX_CAP,
    IdentificationData,
    IdentifiedModel,
    collect_data,
    default_parameters,
    fit_model,
    identifiable_parameters,
    identified_scenario,
    identify,
)
from wf_mujoco.sim.mismatch import MismatchSample, MismatchSpec
from wf_mujoco.sim.model_world import ModelWorld
from wf_mujoco.sim.world import TrueWorld, build_world_model

DT = 0.05
SIGMA = {3: np.array([0.02, 0.02, 0.01]), 4: np.full(4, 0.02)}

# name: (nominal model, the true f, the true gains, the true parameter values)
CASES = {
    "simple-car": (
        systems.make("simple-car", phi_max=1.0),
        systems.make("simple-car", wheelbase=1.3, phi_max=1.0),
        np.array([0.8, 1.1]),
        {"speed_gain": 0.8, "steering_gain": 1.1, "wheelbase": 1.3},
    ),
    "dubins": (
        systems.make("dubins"),
        systems.make("dubins", wheelbase=1.3),
        np.array([0.8, 1.1]),
        {"speed_gain": 0.8, "steering_gain": 1.1, "wheelbase": 1.3},
    ),
    "diff-drive": (
        systems.make("diff-drive", wheel_radius=0.035, axle_length=0.23),
        systems.make("diff-drive", wheel_radius=0.04, axle_length=0.2),
        np.ones(2),
        {"wheel_radius": 0.04, "axle_length": 0.2},
    ),
    "double-integrator": (
        systems.make("double-integrator"),
        systems.make("double-integrator"),
        np.full(2, 0.7),
        {"accel_gain": 0.7},
    ),
    "lander": (
        systems.make("lander"),
        systems.make("lander", mass=1.3, gravity=1.5),
        np.ones(3),
        {"mass": 1.3, "gravity": 1.5},
    ),
}


def rollouts_of_f(
    nominal, true, gains, rng, *, rows=2, periods=60, hold=10, noisy=False
) -> IdentificationData:
    """Rollouts of the true f (exact step) under random commands held ``hold`` periods,
    read with Gaussian noise of known σ when ``noisy``."""
    n, m = nominal.state_dim, nominal.action_dim
    x = np.zeros((rows, n))
    x[:, :2] = rng.uniform(-5.0, 5.0, (rows, 2))
    if nominal.heading_index is not None:
        x[:, nominal.heading_index] = rng.uniform(-np.pi, np.pi, rows)
    segments = -(-periods // hold)
    if "thrusters" in nominal.tags:
        u = nominal.action_set[rng.integers(len(nominal.action_set), size=(rows, segments))]
    else:
        u = rng.uniform(nominal.action_lower, nominal.action_upper, (rows, segments, m))
    u = np.repeat(u, hold, axis=1)[:, :periods]
    states = [x]
    for k in range(periods):
        states.append(true.step(states[-1], u[:, k] * gains, DT))
    states = np.stack(states, axis=1)
    sigma = SIGMA[n]
    if noisy:
        states = states + sigma * rng.standard_normal(states.shape)
        angles = list(nominal.angle_indices)
        states[..., angles] = wrap_angle(states[..., angles])
    return IdentificationData(states, u, DT, sigma)


# ----------------------------------------------------------------------------- oracles


@pytest.mark.parametrize("name", list(CASES))
def test_noise_free_data_of_f_give_back_its_parameters(name):
    nominal, true, gains, truth = CASES[name]
    data = rollouts_of_f(nominal, true, gains, np.random.default_rng(0))
    model = fit_model(nominal, data, params=tuple(truth))
    assert model.names == identifiable_parameters(nominal) == tuple(truth)
    for key, value in truth.items():
        assert model.estimates[key] == pytest.approx(value, abs=1e-6), key
        assert model.nominal[key] == (1.0 if key.endswith("_gain") else nominal.params[key])
    np.testing.assert_allclose(model.gains, gains, atol=1e-6)
    assert model.residual_rms < 1e-6
    # the identified f is the true one, in commands
    rng = np.random.default_rng(1)
    x = rollouts_of_f(nominal, true, gains, rng, rows=8, periods=1).states[:, 0]
    u = nominal.sample_actions(rng, 8)
    np.testing.assert_allclose(model.step(x, u, 0.3), true.step(x, gains * u, 0.3), atol=1e-6)
    np.testing.assert_allclose(model.f(x, u), true.f(x, gains * u), atol=1e-6)
    assert type(model.system) is type(nominal)


def test_the_identified_car_has_the_effective_bounds_and_inverts_them():
    nominal, true, gains, truth = CASES["simple-car"]
    data = rollouts_of_f(nominal, true, gains, np.random.default_rng(0))
    model = fit_model(nominal, data, params=tuple(truth))
    car = model.system
    assert car.wheelbase == pytest.approx(1.3)
    assert (car.speed_min, car.speed_max) == pytest.approx((-0.8, 0.8))
    assert car.phi_max == pytest.approx(1.1)  # 1.1 × 1.0 rad, below the cap
    u_eff = np.array([[0.4, 0.55], [0.8, -1.1], [2.0, 1.5]])
    cmd = model.command(u_eff)
    np.testing.assert_allclose(cmd[:2], [[0.5, 0.5], [1.0, -1.0]], atol=1e-6)
    np.testing.assert_allclose(cmd[2], [1.0, 1.0])  # beyond the command bounds: clipped
    np.testing.assert_allclose(model.effective(cmd[:2]), u_eff[:2], atol=1e-6)


def test_a_steering_gain_never_makes_phi_max_reach_a_right_angle():
    # The true wheels steer 1.4 × 1.12 = 1.568 rad, beyond the cap: the gain stops at its
    # bound, which says so, and φmax stays below π/2.
    nominal = systems.make("simple-car", phi_max=1.4)
    data = rollouts_of_f(nominal, nominal, np.array([1.0, 1.12]), np.random.default_rng(2))
    model = fit_model(nominal, data, params=("steering_gain",))
    assert model.at_bound == ("steering_gain",)
    assert model.estimates["steering_gain"] == pytest.approx(PHI_MAX_CAP / 1.4)
    assert model.system.phi_max == pytest.approx(PHI_MAX_CAP) and PHI_MAX_CAP < math.pi / 2
    assert model.system.phi_max <= PHI_MAX_CAP


def test_a_car_fits_its_gains_unless_the_wheelbase_is_named():
    """The wheelbase trades off with the steering gain; it is fitted on request only."""
    car = systems.make("simple-car")
    assert default_parameters(car) == ("speed_gain", "steering_gain")
    assert identifiable_parameters(car) == ("speed_gain", "steering_gain", "wheelbase")
    assert default_parameters(systems.make("lander")) == ("mass", "gravity")


def test_the_double_integrator_bound_scales_with_its_gain():
    nominal, true, gains, _ = CASES["double-integrator"]
    model = fit_model(nominal, rollouts_of_f(nominal, true, gains, np.random.default_rng(0)))
    assert model.system.accel_max == pytest.approx(0.7)
    assert model.system.speed_max == nominal.speed_max


COVERAGE_CASES = ["simple-car", "diff-drive", "double-integrator", "lander"]


@pytest.mark.parametrize("name", COVERAGE_CASES)
def test_95_percent_intervals_cover_the_truth(name):
    # 50 data sets of 20 windows each, read with known Gaussian noise.
    nominal, true, gains, truth = CASES[name]
    hits = dict.fromkeys(truth, 0)
    for seed in range(50):
        data = rollouts_of_f(nominal, true, gains, np.random.default_rng(seed), noisy=True)
        model = fit_model(nominal, data, params=tuple(truth))
        assert model.samples == 20
        for key, value in truth.items():
            low, high = model.intervals[key]
            hits[key] += low <= value <= high
    assert min(hits.values()) >= 45, hits


def test_restricting_the_fit_keeps_the_others_nominal():
    nominal = CASES["simple-car"][0]
    data = rollouts_of_f(
        nominal,
        systems.make("simple-car", wheelbase=1.3, phi_max=1.0),
        np.ones(2),
        np.random.default_rng(0),
    )
    model = fit_model(nominal, data, params=("wheelbase",))
    assert model.names == ("wheelbase",)
    assert model.estimates["wheelbase"] == pytest.approx(1.3, abs=1e-6)
    np.testing.assert_array_equal(model.gains, np.ones(2))
    assert model.trade_off == 0.0


def test_windows_are_disjoint_and_wait_for_a_settled_command():
    states = np.arange(21.0)[None, :, None].repeat(3, axis=2)
    commands = np.zeros((1, 20, 2))
    commands[0, 8:] = 1.0  # a change at period 8
    data = IdentificationData(states, commands, DT, np.ones(3))
    start, u, end = data.windows(5)
    np.testing.assert_array_equal(start[:, 0], [0, 6, 12])  # one reading between windows
    np.testing.assert_array_equal(end[:, 0], [5, 11, 17])
    assert u.shape == (3, 5, 2)
    start, _, _ = data.windows(5, settle=3)
    # 3 periods after the start (a change from rest) and after the change at 8
    np.testing.assert_array_equal(start[:, 0], [3, 11])


def test_missing_readings_and_short_rollouts_drop_windows():
    states = np.arange(21.0)[None, :, None].repeat(3, axis=2).repeat(2, axis=0)
    states[0, 6] = np.nan  # a dropout at the start of the second window
    data = IdentificationData(states, np.zeros((2, 20, 2)), DT, np.ones(3), lengths=[20, 7])
    start, _, _ = data.windows(5)
    np.testing.assert_array_equal(start[:, 0], [0, 7, 13, 0])


def test_the_model_pickles_and_records_to_json():
    nominal, true, gains, _ = CASES["lander"]
    model = fit_model(
        nominal, rollouts_of_f(nominal, true, gains, np.random.default_rng(0), noisy=True)
    )
    again = pickle.loads(pickle.dumps(model))
    assert isinstance(again, IdentifiedModel) and dict(again.estimates) == dict(model.estimates)
    record = json.loads(json.dumps(model.to_dict()))
    assert set(record["params"]) == {"mass", "gravity"}
    assert record["params"]["mass"]["low"] < 1.3 < record["params"]["mass"]["high"]
    assert record["system_params"]["mass"] == pytest.approx(model.estimates["mass"])


# ----------------------------------------------------------------------------- bad input


def test_trailers_are_not_identified():
    with pytest.raises(ConfigError, match=r"identification supports .*'car-trailers'") as err:
        fit_model(
            systems.make("car-trailers"),
            rollouts_of_f(*CASES["simple-car"][:3], np.random.default_rng(0)),
        )
    assert "\n" not in str(err.value)
    sc = scenarios.load("trailer-yard")
    with pytest.raises(ConfigError, match="car-trailers"):
        identify(sc, rng=np.random.default_rng(0))


@pytest.mark.parametrize("params", [("wheelbase", "mass"), (), ("wheelbase", "wheelbase")])
def test_a_bad_parameter_list_names_the_allowed_ones(params):
    nominal, true, gains, _ = CASES["simple-car"]
    data = rollouts_of_f(nominal, true, gains, np.random.default_rng(0))
    with pytest.raises(ConfigError, match="speed_gain, steering_gain, wheelbase") as err:
        fit_model(nominal, data, params=params)
    assert "\n" not in str(err.value)


def test_too_little_data_is_an_error():
    nominal, true, gains, _ = CASES["simple-car"]
    data = rollouts_of_f(nominal, true, gains, np.random.default_rng(0), rows=1, periods=5)
    fit_model(nominal, data, params=("speed_gain",))  # one window, 3 residuals: enough for 1
    with pytest.raises(ConfigError, match="too little data to fit 3 parameters"):
        fit_model(nominal, data, params=("speed_gain", "steering_gain", "wheelbase"))
    with pytest.raises(ConfigError, match="too little data"):
        fit_model(nominal, data, window=6)
    with pytest.raises(ConfigError, match="too little data"):
        fit_model(nominal, data, settle=1)


@pytest.mark.parametrize(
    "change, match",
    [
        ({"commands": np.full((1, 4, 2), np.nan)}, "commands of rollout 0 hold NaN"),
        ({"states": np.zeros((1, 4, 3))}, "disagree"),
        ({"sigma": np.array([0.02, 0.0, 0.01])}, "sigma must be 3 finite values > 0"),
        ({"lengths": [5]}, r"lengths must lie in \[0, 4\]"),
        ({"dt": 0.0}, "dt=0.0 is invalid"),
        ({"states": np.full((1, 5, 3), np.inf)}, "hold inf"),
    ],
)
def test_bad_data_is_a_one_line_error(change, match):
    given = {
        "states": np.zeros((1, 5, 3)),
        "commands": np.zeros((1, 4, 2)),
        "dt": DT,
        "sigma": np.full(3, 0.02),
    } | change
    with pytest.raises(ConfigError, match=match) as err:
        IdentificationData(**given)
    assert "\n" not in str(err.value)


def test_data_of_another_system_is_an_error():
    data = rollouts_of_f(*CASES["lander"][:3], np.random.default_rng(0))
    with pytest.raises(ConfigError, match="4 state and 3 action components"):
        fit_model(systems.make("simple-car"), data)


# ----------------------------------------------------------------------------- MuJoCo


def _gaps(sc, sample, model, *, samples=8, horizon=10, seed=1):
    """The H-step gap rows of the nominal f and of ``model``: same states, actions, worlds."""
    world_model = build_world_model(sc)

    def make(rng):
        return TrueWorld(
            sc, mismatch=sample, seed=int(rng.integers(2**31)), world_model=world_model
        )

    rows = {}
    for label, predictor in (("nominal", None), ("identified", model)):
        rng = np.random.default_rng(seed)
        rows[label] = measure_gap(
            make, sc, samples=samples, horizon=horizon, rng=rng, model=predictor
        )
    return rows


def test_a_heavier_lander_is_identified_and_its_gap_shrinks():
    sc = scenarios.load("canyon-landing")
    sample = MismatchSpec.parse(["mass_scale=fixed:0.3"]).sample(np.random.default_rng(0))
    assert sample.get("mass_scale") == pytest.approx(1.3)
    model = identify(sc, sample, rng=np.random.default_rng(0), rollouts=2, duration=4.0)
    assert model.intervals["mass"][0] > 1.1  # nominal 1.0, the true world's 1.3
    assert model.estimates["mass"] == pytest.approx(1.3, abs=0.1)
    assert model.estimates["gravity"] == pytest.approx(1.62, abs=0.15)
    assert model.collect_seconds > 0 and model.fit_seconds > 0
    rows = _gaps(sc, sample, model)
    nominal, identified = rows["nominal"][1], rows["identified"][1]
    assert nominal.samples == identified.samples > 0
    assert identified.position[0] < 0.5 * nominal.position[0]
    assert identified.velocity[0] < 0.5 * nominal.velocity[0]


def test_smaller_car_wheels_read_as_a_smaller_speed_gain():
    sc = scenarios.load("open-field")
    sample = MismatchSample({"wheel_radius_scale": 0.8})
    model = identify(sc, sample, rng=np.random.default_rng(0), rollouts=2, duration=4.0)
    assert model.estimates["speed_gain"] == pytest.approx(0.8, abs=0.08)
    assert model.intervals["speed_gain"][1] < 0.95


def test_a_weaker_servo_lowers_the_car_s_speed_gain():
    # A velocity servo of a third of the gain reaches the same speed, later: the lag shows
    # as a lower speed gain once the windows right after a command change count (settle=0).
    sc = scenarios.load("open-field")
    gains = {}
    for label, values in (("nominal", {}), ("weak", {"actuator_gain_scale": 0.3})):
        model = identify(
            sc,
            MismatchSample(values),
            rng=np.random.default_rng(0),
            rollouts=2,
            duration=4.0,
            settle=0,
        )
        gains[label] = model.estimates["speed_gain"]
    assert gains["weak"] < gains["nominal"] - 0.05


def test_the_same_seed_gives_the_same_identification():
    sc = scenarios.load("bug-trap")
    spec = MismatchSpec.parse(["mass_scale=uniform:0.3"])
    runs = [
        identify(sc, spec, rng=np.random.default_rng(seed), rollouts=1, duration=3.0)
        for seed in (7, 7, 8)
    ]
    assert dict(runs[0].estimates) == dict(runs[1].estimates)
    assert dict(runs[0].std) == dict(runs[1].std)
    assert dict(runs[0].estimates) != dict(runs[2].estimates)


def test_collected_data_are_the_sensors_readings_of_the_state():
    sc = scenarios.load("diff-drive-maze")
    data = collect_data(sc, None, rng=np.random.default_rng(3), rollouts=2, duration=2.0)
    assert data.states.shape[2] == 3 and data.commands.shape[2] == 2
    np.testing.assert_allclose(data.sigma, [0.02, 0.02, 0.01])  # GPS, GPS, compass
    assert data.periods <= 2 * 40
    assert np.isfinite(data.states[0, : data.lengths[0] + 1]).all()
    w = sc.system.wheel_speed_max
    assert (np.abs(data.commands) <= w).all()
    assert (np.abs(data.commands[0, : data.lengths[0]]) >= 0.5 * w).all()  # away from 0


def test_the_identified_scenario_is_what_a_planner_believes():
    sc = scenarios.load("bug-trap")
    gains = CASES["double-integrator"][2]
    model = fit_model(
        sc.system, rollouts_of_f(sc.system, sc.system, gains, np.random.default_rng(0))
    )
    believed = identified_scenario(sc, model)
    assert believed.system is model.system and believed.system.accel_max == pytest.approx(0.7)
    np.testing.assert_array_equal(believed.start, sc.start)
    assert believed.name == sc.name and believed.workspace is sc.workspace
    with pytest.raises(ConfigError, match="identify this scenario's system"):
        identified_scenario(scenarios.load("open-field"), model)


def test_measure_gap_with_the_system_itself_as_model_changes_nothing():
    sc = scenarios.load("open-field")
    other = systems.make("simple-car", wheelbase=1.5, phi_max=0.6)
    runs = [
        measure_gap(
            lambda rng: ModelWorld(sc),
            sc,
            samples=4,
            horizon=3,
            rng=np.random.default_rng(2),
            model=m,
        )
        for m in (None, sc.system, other)
    ]
    np.testing.assert_equal([r.as_dict() for r in runs[0]], [r.as_dict() for r in runs[1]])
    assert runs[2][1].heading[0] > 0.0  # another model predicts otherwise


# ----------------------------------------------------------------------------- CLI


def test_cli_identify_prints_params_and_paired_gaps(capsys):
    args = ["identify", "bug-trap", "--mismatch", "mass_scale=1.3", "--rollouts", "1"]
    args += ["--duration", "8", "--samples", "4", "--horizon", "5", "--json"]
    assert cli.main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenario"] == "bug-trap" and out["seed"] == 0
    assert out["mismatch"] == {"mass_scale": 1.3}
    gain = out["params"]["accel_gain"]
    assert set(gain) == {"nominal", "estimate", "std", "low", "high"}
    # force / mass: 1 / 1.3 = 0.77 of the commanded acceleration
    assert gain["nominal"] == 1.0 and gain["low"] < gain["estimate"] < gain["high"] < 1.0
    for label in ("nominal", "identified"):
        rows = out["gap"][label]
        assert [r["horizon"] for r in rows] == [1, 5]
    assert [r["samples"] for r in out["gap"]["nominal"]] == [
        r["samples"] for r in out["gap"]["identified"]
    ]
    assert out["gap"]["identified"][1]["position_mean"] < out["gap"]["nominal"][1]["position_mean"]
    assert set(out["seconds"]) == {"collect", "fit", "gap"}


def test_cli_identify_text_and_one_line_errors(capsys):
    args = ["identify", "canyon-landing", "--rollouts", "1", "--duration", "3"]
    assert cli.main([*args, "--samples", "2", "--horizon", "2", "--params", "mass"]) == 0
    text = capsys.readouterr().out
    assert "mass" in text and "gravity" not in text.split("model gap")[0]
    assert "identified f" in text and "nominal f" in text
    assert cli.main(["identify", "open-field", "--params", "wheelbase,mass"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wf-mujoco: error: unknown parameter 'mass'") and "\n" not in err
