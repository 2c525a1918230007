"""Gymnasium interface: the API checker passes for every scenario, seeds reproduce
episodes, each ending (goal, collision, timeout) terminates with its reward, and the
shaping is potential-based: it telescopes to γ^T Φ(x_T) − Φ(x_0)."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_plan
from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.gym import WfEnv, env_id, register_envs
from wf_mujoco.sim.mismatch import MismatchSpec
from wf_mujoco.sim.world import TrueWorld

MISMATCH = ["mass_scale=uniform:0.2", "friction_scale=uniform:0.3", "initial_state_error=0.5"]


@pytest.mark.parametrize("name", scenarios.names())
def test_check_env_passes_without_warnings(name):
    """Through gymnasium.make, so that check_env also renders the rgb_array mode."""
    env = gymnasium.make(env_id(name), horizon=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # y is unbounded on purpose: positions and speeds have no guaranteed range.
        warnings.filterwarnings("ignore", message=r".*Box observation space (min|max)imum")
        # u is in the system's units (the diff drive's wheel speeds span ±10 rad/s).
        warnings.filterwarnings("ignore", message=r".*symmetric and normalized space")
        check_env(env.unwrapped)
    env.close()


def test_every_scenario_is_registered_once():
    ids = register_envs()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # re-registering would warn "Overriding environment"
        assert register_envs() == ids
    assert ids == [f"wf_mujoco/{n}-v0" for n in scenarios.names()]
    env = gymnasium.make("wf_mujoco/open-field-v0")
    y, info = env.reset(seed=0)
    assert y.shape == (4,) and env.unwrapped.observation_names[0] == "gps_x"
    np.testing.assert_allclose(info["state"], [3.0, 3.0, 0.0], atol=1e-9)
    env.close()


def rollout(env: gymnasium.Env, actions: np.ndarray, seed: int | None) -> dict[str, np.ndarray]:
    y, info = env.reset(seed=seed)
    ys, xs, rs = [y], [info["state"]], []
    for u in actions:
        y, r, term, trunc, info = env.step(u)
        ys.append(y), xs.append(info["state"]), rs.append(r)
        assert not (term or trunc)
    return {"y": np.array(ys), "x": np.array(xs), "r": np.array(rs)}


@pytest.mark.parametrize(
    "mismatch",
    [MISMATCH, [*MISMATCH, "wheelbase_scale=uniform:0.1"]],
    ids=["shared-model", "rebuilt-model"],
)
def test_same_seed_same_episode_and_it_is_the_true_world_of_that_seed(mismatch):
    """Worlds share one compiled model unless the mismatch changes the robot's geometry."""
    env = WfEnv("open-field", mismatch=mismatch)
    actions = np.random.default_rng(0).uniform(env.action_space.low, env.action_space.high, (40, 2))
    a = rollout(env, actions, seed=7)
    sample = env.unwrapped.world.sample
    rollout(env, actions, seed=None)  # a seedless episode in between changes nothing
    b = rollout(env, actions, seed=7)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    # The episode is TrueWorld(seed=7) driven by the same actions, bit for bit.
    world = TrueWorld(env.scenario, mismatch=MismatchSpec.parse(mismatch), seed=7)
    assert world.sample == sample
    ys, xs = [world.observe()], [world.state()]
    for u in actions:
        world.apply(u)
        ys.append(world.observe()), xs.append(world.state())
    np.testing.assert_array_equal(a["y"], np.asarray(ys, dtype=np.float32))
    np.testing.assert_array_equal(a["x"], xs)


def test_seeds_draw_new_worlds():
    env = WfEnv("bug-trap", mismatch=MISMATCH)
    infos = [env.reset(seed=s)[1] for s in (1, 2)] + [env.reset()[1]]
    masses = {info["mismatch"]["mass_scale"] for info in infos}
    assert len(masses) == 3
    starts = np.array([info["state"] for info in infos])
    assert len(np.unique(starts[:, 0])) == 3  # initial-state error differs too


def test_reversing_into_the_wall_is_a_collision():
    """Open field: start (3, 3) facing +x; the car's rear (0.2 m behind the reference
    point) reaches the wall x = 0 after about 2.8 m of reversing at 1 m/s."""
    env = WfEnv("open-field")
    env.reset(seed=0)
    for _ in range(env.max_steps):
        _, r, term, trunc, info = env.step(np.array([-1.0, 0.0]))
        if term or trunc:
            break
    assert term and not trunc
    assert info["status"] == "collision" and "obstacle or a wall" in info["reason"]
    assert r == pytest.approx(-1.0 - 1.0 / env.max_steps)
    rear = info["state"][0] - 0.2
    assert abs(rear) < 0.05
    assert 2.8 <= info["time"] <= 3.3  # no faster than 1 m/s; the drive's lag costs a little


def test_tracker_reaches_the_goal_with_positive_reward():
    env = WfEnv("bug-trap")
    plan = make_plan("tracker", env.scenario)
    plan.reset(1)
    _, info = env.reset(seed=0)
    total, steps = 0.0, 0
    while True:
        u = plan.action(info["state"][None], info["time"])[0]
        _, r, term, trunc, info = env.step(u)
        total, steps = total + r, steps + 1
        if term or trunc:
            break
    assert term and info["status"] == "goal"
    assert env.scenario.in_goal(info["state"])
    assert r > 0 and total == pytest.approx(1.0 - steps / env.max_steps)


def test_timeout_truncates_with_return_minus_one():
    env = WfEnv("bug-trap", horizon=0.5)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2))[2:4] for _ in range(env.max_steps)]
    assert env.max_steps == 10
    assert flags[:-1] == [(False, False)] * 9 and flags[-1] == (False, True)
    env.reset(seed=0)
    rewards = [env.step(np.zeros(2)) for _ in range(10)]
    assert sum(r for _, r, *_ in rewards) == pytest.approx(-1.0)
    assert rewards[-1][4]["status"] == "timeout"


def shaped_episode(name, policy, *, scale, gamma, seed=0, **kw):
    """One episode with and without shaping, the same seed and actions.

    Returns the per-step shaping F_k (shaped − sparse reward), the goal distances
    d(x_0) … d(x_T), the sparse rewards and the last step's flags and info.
    """
    sparse = WfEnv(name, **kw)
    shaped = WfEnv(name, shaping=scale, gamma=gamma, **kw)
    _, info0 = sparse.reset(seed=seed)
    _, info = shaped.reset(seed=seed)
    assert info["goal_distance"] == info0["goal_distance"]
    d, F, r0s = [info["goal_distance"]], [], []
    while True:
        u = policy(info)
        _, r0, *_ = sparse.step(u)
        _, r, term, trunc, info = shaped.step(u)
        F.append(r - r0), r0s.append(r0), d.append(info["goal_distance"])
        if term or trunc:
            return np.array(F), np.array(d), np.array(r0s), term, info


def telescoped(F, gamma):
    return float(np.sum(gamma ** np.arange(len(F)) * F))


@pytest.mark.parametrize("gamma", [0.9, 0.99, 1.0])
@pytest.mark.parametrize(
    ("u", "status"),
    [([-1.0, 0.0], "collision"), ([1.0, 0.0], "collision"), ([0.0, 0.0], "timeout")],
    ids=["into-the-trap-wall", "out-of-the-mouth-into-the-wall", "standing-still"],
)
def test_shaping_telescopes_to_the_potential_difference(gamma, u, status):
    """Oracle (Ng, Harada & Russell 1999): Σ γ^k F_k = γ^T Φ(x_T) − Φ(x_0), with
    Φ = −s·d/d₀, d₀ = 14 (bug-trap's start is 7 m from the goal, tolerance 0.5 m) and
    Φ(x_T) = 0 when the episode terminates."""
    scale = 0.5
    F, d, r0, term, info = shaped_episode(
        "bug-trap", lambda _: np.array(u), scale=scale, gamma=gamma, horizon=10.0
    )
    assert info["status"] == status and term == (status != "timeout")
    T = len(F)
    phi = -scale * d / 14.0
    phi_T = 0.0 if term else phi[-1]
    assert telescoped(F, gamma) == pytest.approx(gamma**T * phi_T - phi[0], abs=1e-12)
    # step by step too: F_k = γΦ(x_{k+1}) − Φ(x_k), with the absorbing end at Φ = 0
    phi_next = np.append(phi[1:-1], phi_T)
    np.testing.assert_allclose(F, gamma * phi_next - phi[:-1], rtol=0, atol=1e-14)
    if term:  # Φ(x_0) = −s at the start: every terminated episode collects exactly s
        assert telescoped(F, gamma) == pytest.approx(scale, abs=1e-12)
        # the ending's reward is the sparse one, plus only the refund −Φ(x_{T−1}) ≥ 0
        assert r0[-1] == pytest.approx(-1.0 - 1.0 / 200)
        assert F[-1] == pytest.approx(scale * d[-2] / 14.0, abs=1e-14)
    else:
        assert abs(telescoped(F, gamma)) <= scale
    np.testing.assert_array_equal(r0[:-1], -1.0 / 200)


def test_reaching_the_goal_collects_the_start_potential_and_the_goal_reward():
    env = WfEnv("bug-trap")
    plan = make_plan("tracker", env.scenario)
    plan.reset(1)
    F, d, r0, term, info = shaped_episode(
        "bug-trap",
        lambda info: plan.action(info["state"][None], info["time"])[0],
        scale=0.5,
        gamma=0.99,
    )
    assert term and info["status"] == "goal"
    assert telescoped(F, 0.99) == pytest.approx(0.5, abs=1e-12)
    assert r0[-1] == pytest.approx(1.0 - 1.0 / 1200)  # the goal reward is unchanged
    assert 0.0 < F[-1] <= 0.5 / 14.0 * d[-2] + 1e-15


@pytest.mark.parametrize("name", scenarios.names())
def test_shaping_telescopes_on_every_scenario(name):
    """Random actions from a seeded Generator, 2 s: whatever ends the episode, the
    discounted shaping is γ^T Φ(x_T) − Φ(x_0), and bounded by s at this scale."""
    scale, gamma = 0.5, 0.99
    env = WfEnv(name)
    rng = np.random.default_rng(3)
    F, d, _, term, _ = shaped_episode(
        name,
        lambda _: rng.uniform(env.action_space.low, env.action_space.high),
        scale=scale,
        gamma=gamma,
        horizon=2.0,
    )
    sc = env.scenario
    d0 = max(sc.goal.distance(sc.start), 1.0)
    assert env.potential_scale == d0
    phi = -scale * d / d0
    phi_T = 0.0 if term else phi[-1]
    assert telescoped(F, gamma) == pytest.approx(gamma ** len(F) * phi_T - phi[0], abs=1e-12)
    assert abs(telescoped(F, gamma)) <= scale * max(d[0], d[-1]) / d0 + 1e-12


def test_shaping_and_gamma_are_checked():
    with pytest.raises(ConfigError, match="gamma"):
        WfEnv("bug-trap", shaping=0.5, gamma=0.0)
    with pytest.raises(ConfigError, match="gamma"):
        WfEnv("bug-trap", gamma=1.5)
    with pytest.raises(ConfigError, match="shaping"):
        WfEnv("bug-trap", shaping=-1.0)
    assert WfEnv("bug-trap").gamma == 0.99


@pytest.mark.parametrize("name", scenarios.names())
def test_spaces_and_observations_are_float32_and_the_spec_has_the_horizon(name):
    env = gymnasium.make(env_id(name))
    inner = env.unwrapped
    assert env.spec.max_episode_steps == inner.max_steps
    tw = inner.scenario.true_world
    assert inner.max_steps == round(tw.horizon / tw.control_period)
    assert inner.observation_space.dtype == np.float32
    assert inner.action_space.dtype == np.float32
    y, _ = env.reset(seed=0)
    assert y.dtype == np.float32
    y, *_ = env.step(env.action_space.sample())
    assert y.dtype == np.float32
    env.close()


def test_time_limit_and_env_truncate_on_the_same_step():
    """The registered TimeLimit (1200 steps) ends bug-trap's 60 s on the env's own timeout."""
    env = gymnasium.make(env_id("bug-trap"))
    env.reset(seed=0)
    u = np.zeros(2, dtype=np.float32)
    flags = [env.step(u)[2:4] for _ in range(1199)]
    assert not any(term or trunc for term, trunc in flags)
    *_, term, trunc, info = env.step(u)
    assert trunc and not term and info["status"] == "timeout"
    env.close()


def test_lander_thrusters_are_on_off_at_one_half():
    def states(action, **kw):
        env = WfEnv("canyon-landing", **kw)
        env.reset(seed=0)
        return np.array([env.step(np.asarray(action))[4]["state"] for _ in range(10)])

    np.testing.assert_array_equal(states([0.4, 0.0, 0.49]), states([0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(states([0.0, 0.6, 0.5]), states([0.0, 1.0, 1.0]))
    throttle = states([0.0, 0.6, 0.5], binary_thrusters=False)
    assert not np.array_equal(throttle, states([0.0, 1.0, 1.0]))


def test_start_option_and_bad_actions():
    env = WfEnv("bug-trap")
    _, info = env.reset(seed=0, options={"x0": [3.0, 4.0, 0.0, 0.0]})
    np.testing.assert_allclose(info["state"], [3.0, 4.0, 0.0, 0.0], atol=1e-9)
    with pytest.raises(InvalidStateError, match="NaN"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(InvalidStateError, match="shape"):
        env.step(np.zeros((1, 2)))
    with pytest.raises(gymnasium.error.ResetNeeded):
        WfEnv("bug-trap").step(np.zeros(2))


def test_rgb_array_frames_follow_the_robot():
    env = WfEnv("open-field", render_mode="rgb_array", camera="top", width=160, height=120)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8
    assert first.std() > 10.0, "blank frame"
    for _ in range(20):
        env.step(np.array([1.0, 0.0]))
    moved = env.render()
    assert np.abs(moved.astype(int) - first.astype(int)).mean() > 0.0
    env.reset(seed=1)  # a new world gets a new renderer
    assert env.render().shape == (120, 160, 3)
    env.close()
    env.close()
    with pytest.warns(UserWarning, match="render_mode"):
        assert WfEnv("open-field").render() is None
