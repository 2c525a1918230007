"""Gymnasium interface: the API checker passes for every scenario, seeds reproduce
episodes, and each ending (goal, collision, timeout) terminates with its reward."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_plan
from wf_mujoco.errors import InvalidStateError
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
    np.testing.assert_array_equal(a["y"], ys)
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


def test_shaping_adds_the_decrease_of_goal_distance():
    sparse, shaped = WfEnv("bug-trap"), WfEnv("bug-trap", shaping=0.5)
    _, info = shaped.reset(seed=0)
    sparse.reset(seed=0)
    d = info["goal_distance"]
    for _ in range(5):
        u = np.array([-1.0, 0.0])
        _, r0, *_ = sparse.step(u)
        _, r1, _, _, info = shaped.step(u)
        assert r1 - r0 == pytest.approx(0.5 * (d - info["goal_distance"]))
        d = info["goal_distance"]
    assert d < 14.0  # from 7 m / 0.5 m away, toward the goal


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
