"""Predictive sampling on the planner's MuJoCo model (wf_mujoco.feedback.sampling_mpc)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_filter
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.sampling_mpc import (
    FULLPHYSICS,
    SamplingMPC,
    knot_weights,
    state_slice,
)
from wf_mujoco.scenarios.loader import load_text
from wf_mujoco.sim.batch import BatchedWorlds, execute_batch
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.mismatch import MismatchSpec
from wf_mujoco.sim.world import TrueWorld, build_world_model

FIELDS = ("times", "states", "estimates", "observations", "actions")
STATUSES = {"best:previous", "best:sampled", "all-colliding", "non-finite"}

# A puck 3 m from its goal in an empty field: the small problem of the goal test.
SMALL = """
name = "puck-dash"
[system]
name = "double-integrator"
dim = 2
accel_max = 1.0
speed_max = 2.0
[robot]
shape = "disc"
radius = 0.2
[workspace]
bounds = [0.0, 0.0, 8.0, 5.0]
[start]
state = [2.0, 2.5, 0.0, 0.0]
[goal]
center = [5.0, 2.5, 0.0, 0.0]
tolerance = [0.3, 0.3, 0.3, 0.3]
[true_world]
horizon = 20.0
"""


@pytest.fixture(scope="module")
def small():
    return load_text(SMALL)


def _sequence(system, periods: int) -> np.ndarray:
    """A known action sequence inside the bounds, different in every period."""
    lo, hi = system.action_lower, system.action_upper
    s = np.linspace(0.1, 0.9, periods)[:, None]
    phase = np.arange(system.action_dim)[None] * 0.37
    return lo + (hi - lo) * ((s + phase) % 1.0)


@pytest.mark.parametrize(("name", "samples"), [("open-field", 1), ("canyon-landing", 4)])
def test_without_noise_the_plan_replays_the_given_sequence_shifted(name, samples):
    sc = scenarios.load(name)
    plan = SamplingMPC(sc, samples=samples, noise=0.0, horizon=6, knots=2)
    seq = _sequence(sc.system, plan.periods)
    world = TrueWorld(sc, seed=3)
    plan.reset(1)
    plan.warm_start(seq)
    for k in range(plan.periods + 3):
        u = plan.action(world.state()[None], world.time)[0]
        np.testing.assert_array_equal(u, seq[min(k, plan.periods - 1)])
        world.apply(u)
    assert set(plan.rollout_info(0)["statuses"]) == {"best:previous"}


def test_from_rest_without_noise_the_plan_holds_the_rest_action():
    sc = scenarios.load("bug-trap")
    plan = SamplingMPC(sc, samples=1, horizon=3, knots=1, reference="goal")
    world = TrueWorld(sc, seed=0)
    rollout = execute(world, plan, make_filter("perfect", world), horizon=0.5)
    np.testing.assert_array_equal(rollout.actions, np.zeros((10, 2)))


def _fresh_state(model, adapter, x) -> np.ndarray:
    """TrueWorld.reset's placement of the robot at ``x``, as a full physics state."""
    d = mujoco.MjData(model)
    mujoco.mj_resetData(model, d)
    adapter.set_state(d.qpos[None], d.qvel[None], np.asarray(x, dtype=float)[None])
    out = np.empty(mujoco.mj_stateSize(model, FULLPHYSICS))
    mujoco.mj_getState(model, d, out, FULLPHYSICS)
    return out


@pytest.mark.parametrize(
    "name", ["open-field", "bug-trap", "canyon-landing", "diff-drive-maze", "trailer-yard"]
)
def test_rollout_prediction_equals_an_mj_step_loop(name):
    sc = scenarios.load(name)
    plan = SamplingMPC(sc, samples=3, horizon=3, knots=2, noise=0.5, seed=4, reference="goal")
    wm = build_world_model(sc)  # the loop's own model, built independently
    model, adapter = wm.model, wm.adapter
    x = np.asarray(sc.start, dtype=float)
    init = plan.initial_state(x)
    np.testing.assert_array_equal(init, _fresh_state(model, adapter, x))
    plan.warm_start(_sequence(sc.system, plan.periods))
    actions = plan.candidates(0, x)
    assert not np.array_equal(actions[0], actions[1])
    states, sensordata = plan.predict(np.tile(init, (len(actions), 1)), actions)
    states, sensordata = states.copy(), sensordata.copy()
    got = np.empty(mujoco.mj_stateSize(model, FULLPHYSICS))
    for c, seq in enumerate(actions):
        d = mujoco.MjData(model)
        mujoco.mj_setState(model, d, init, FULLPHYSICS)
        step = 0
        for u in seq:
            d.ctrl[:] = adapter.ctrl(u[None])[0]
            for _ in range(wm.substeps):
                mujoco.mj_step(model, d)
                mujoco.mj_getState(model, d, got, FULLPHYSICS)
                np.testing.assert_allclose(states[c, step], got, rtol=0, atol=1e-12)
                np.testing.assert_allclose(sensordata[c, step], d.sensordata, rtol=0, atol=1e-12)
                step += 1
        assert step == plan.steps


@pytest.mark.parametrize("name", ["open-field", "canyon-landing", "trailer-yard"])
def test_the_candidates_start_at_the_estimate_with_the_predicted_rest_of_the_state(name):
    sc = scenarios.load(name)
    plan = SamplingMPC(sc, samples=2, horizon=3, knots=1, noise=0.3, reference="goal")
    world = TrueWorld(sc, seed=0)
    plan.reset(1)
    plan.warm_start(np.tile(_sequence(sc.system, 1), (plan.periods, 1)))
    for _ in range(4):
        world.apply(plan.action(world.state()[None], world.time)[0])
    x = world.state() + 0.01  # an estimate off the prediction
    x = sc.system.wrap(x)
    s = plan.initial_state(x, 0, world.time)
    qs = state_slice(plan.model, mujoco.mjtState.mjSTATE_QPOS)
    vs = state_slice(plan.model, mujoco.mjtState.mjSTATE_QVEL)
    np.testing.assert_allclose(plan.adapter.get_state(s[qs][None], s[vs][None])[0], x, atol=1e-9)
    rest = _fresh_state(plan.model, plan.adapter, x)
    assert np.abs(s[vs]).max() > 0.01 or name == "canyon-landing"  # moving, not at rest
    if name == "canyon-landing":  # the thrusters' lagging force is carried on
        acts = state_slice(plan.model, mujoco.mjtState.mjSTATE_ACT)
        assert np.abs(s[acts]).max() > 0.01 and not np.abs(rest[acts]).any()
    assert np.array_equal(plan.initial_state(x), rest)  # no world: at rest


def test_hidden_rest_starts_every_period_at_rest():
    sc = scenarios.load("open-field")
    plan = SamplingMPC(sc, samples=2, horizon=2, knots=1, hidden="rest", reference="goal")
    plan.reset(1)
    plan.warm_start(np.array([[1.0, 0.3]]))
    x = np.asarray(sc.start, dtype=float)
    for k in range(3):
        plan.action(x[None], 0.05 * k)
    rest = _fresh_state(plan.model, plan.adapter, x)
    rest[state_slice(plan.model, mujoco.mjtState.mjSTATE_TIME)] = 0.15
    np.testing.assert_array_equal(plan.initial_state(x, 0, 0.15), rest)


def test_rollouts_do_not_depend_on_threads():
    sc = scenarios.load("open-field")
    one = SamplingMPC(sc, samples=6, horizon=4, noise=0.5, reference="goal")
    two = SamplingMPC(sc, samples=6, horizon=4, noise=0.5, nthread=2, reference="goal")
    x = np.asarray(sc.start, dtype=float)
    init = np.tile(one.initial_state(x), (6, 1))
    actions = one.candidates(0, x)
    with two:
        a = one.predict(init, actions)[0].copy()
        b = two.predict(init, actions)[0].copy()
    np.testing.assert_array_equal(a, b)


def test_sampling_reaches_the_goal_and_costs_less_than_the_nominal_alone(small):
    periods = 40
    runs = {}
    for k, horizon in ((1, periods * 0.05), (8, 8.0)):
        world = TrueWorld(small, seed=0)
        plan = SamplingMPC(small, samples=k, horizon=8)
        runs[k] = execute(world, plan, make_filter("perfect", world), horizon=horizon)
    assert runs[8].status == "goal"
    np.testing.assert_array_equal(runs[1].states[-1], small.start)  # held at rest
    mean = {k: np.mean(r.info["plan_info"]["costs"][:periods]) for k, r in runs.items()}
    assert mean[8] < 0.9 * mean[1]
    counts = runs[8].info["plan_info"]["status_counts"]
    assert counts.get("best:sampled", 0) > 0


@pytest.mark.parametrize(
    ("name", "filt", "reference", "horizon"),
    [("bug-trap", "kalman", "goal", 1.5), ("open-field", "ukf", "path", 1.0)],
)
def test_batched_equals_one_world_loop(name, filt, reference, horizon):
    sc = scenarios.load(name)
    spec = MismatchSpec.parse(["mass_scale=uniform:0.3", "initial_state_error=0.1"])
    seeds = [11, 12, 13]
    params = {"samples": 4, "horizon": 5, "noise": 0.3, "seed": 7, "reference": reference}
    loop = []
    plan = SamplingMPC(sc, **params)  # execute resets it for every world
    for s in seeds:
        world = TrueWorld(sc, mismatch=spec, seed=s)
        loop.append(execute(world, plan, make_filter(filt, world), horizon=horizon))
    worlds = BatchedWorlds(sc, seeds, mismatch=spec, nthread=1)
    with SamplingMPC(sc, nthread=2, **params) as plan:
        batched = execute_batch(worlds, plan, make_filter(filt, worlds), horizon=horizon)
    for a, b in zip(loop, batched, strict=True):
        assert (a.status, a.reason) == (b.status, b.reason)
        for key in FIELDS:
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
        assert a.info["plan_info"] == b.info["plan_info"]
    assert not np.array_equal(batched[0].actions, batched[1].actions)


def test_same_seed_same_rollout_and_the_info_reports_statuses():
    sc = scenarios.load("bug-trap")
    runs = []
    plans = {s: SamplingMPC(sc, samples=4, horizon=5, seed=s, reference="goal") for s in (5, 6)}
    for seed in (5, 5, 6):
        world = TrueWorld(sc, seed=1)
        plan = plans[seed]
        runs.append(execute(world, plan, make_filter("perfect", world), horizon=1.0))
    for key in FIELDS:
        np.testing.assert_array_equal(getattr(runs[0], key), getattr(runs[1], key))
    assert not np.array_equal(runs[0].actions, runs[2].actions)
    info = runs[0].info["plan_info"]
    assert info["solves"] == runs[0].steps == len(info["statuses"]) == len(info["costs"])
    assert set(info["statuses"]) <= STATUSES
    assert sum(info["status_counts"].values()) == info["solves"]
    assert info["physics_steps"] == info["solves"] * 4 * 5 * 25
    assert info["fallbacks"] == 0


def test_every_candidate_colliding_falls_back_to_the_shifted_plan():
    sc = scenarios.load("bug-trap")
    plan = SamplingMPC(sc, samples=4, horizon=4, knots=1, reference="goal")
    seq = _sequence(sc.system, plan.periods)
    plan.reset(1)
    plan.warm_start(seq)
    inside_wall = np.array([6.1, 10.0, 0.0, 0.0])  # the puck overlaps the trap's wall
    u = plan.action(inside_wall[None], 0.0)[0]
    np.testing.assert_array_equal(u, seq[0])
    info = plan.rollout_info(0)
    assert info["statuses"] == ["all-colliding"] and info["fallbacks"] == 1


@pytest.mark.parametrize("name", scenarios.names())
def test_every_library_scenario_gets_finite_actions_within_bounds(name):
    sc = scenarios.load(name)
    plan = SamplingMPC(sc, samples=3, horizon=2, knots=1, reference="goal")
    plan.reset(2)
    eta = np.tile(np.asarray(sc.start, dtype=float), (2, 1))
    for k in range(2):
        u = plan.action(eta, 0.05 * k)
        assert np.isfinite(u).all()
        assert (u >= sc.system.action_lower).all() and (u <= sc.system.action_upper).all()
    np.testing.assert_array_equal(u[0], u[1])  # the same estimate: the same draws


def test_knot_weights():
    zero = knot_weights(7, 3, "zero")
    assert zero.sum(axis=1).tolist() == [1.0] * 7
    assert zero.argmax(axis=1).tolist() == [0, 0, 0, 1, 1, 2, 2]
    linear = knot_weights(5, 3, "linear")
    np.testing.assert_allclose(linear @ np.array([0.0, 1.0, 4.0]), [0, 0.5, 1, 2.5, 4])
    np.testing.assert_array_equal(knot_weights(4, 1, "linear"), np.ones((4, 1)))


def test_horizon_of_whole_control_periods():
    sc = scenarios.load("bug-trap")
    plan = SamplingMPC(sc, horizon=3, dt=0.1, knots=2, reference="goal")
    assert (plan.periods, plan.steps, plan.dt) == (6, 150, 0.1)


@pytest.mark.parametrize(
    ("params", "words"),
    [
        ({"dt": 0.07}, "whole number of control periods"),
        ({"knots": 12, "horizon": 10}, "knots <= 10"),
        ({"interpolation": "cubic"}, "interpolation"),
        ({"hidden": "guess"}, "hidden"),
        ({"noise": -0.1}, "noise"),
        ({"samples": 0}, "samples"),
        ({"seed": -1}, "seed"),
        ({"collision_weight": float("nan")}, "collision_weight"),
    ],
)
def test_bad_parameters_are_one_line_config_errors(params, words):
    with pytest.raises(ConfigError, match=words):
        SamplingMPC(scenarios.load("bug-trap"), **params)


def test_bench_script_smoke(capsys):
    import importlib.util
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "bench_sampling_mpc.py"
    spec = importlib.util.spec_from_file_location("bench_sampling_mpc", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    args = ["--scenarios", "canyon-landing", "--periods", "3", "--rollout-horizon", "0.1"]
    result = module.main([*args, "--samples", "2", "--plan-horizon", "2", "--knots", "1", "--json"])
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(result))
    row = result["scenarios"]["canyon-landing"]
    assert row["rate"]["physics_steps"] == 3 * 2 * 2 * 25
    assert row["rate"]["ratio"] > 0 and row["closed_loop"]["periods"] == 2
    assert row["closed_loop"]["physics_steps"] == 2 * 2 * 2 * 25
