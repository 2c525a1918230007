"""scripts/ppo_gym.py: the evaluation and verdict without stable-baselines3, and a tiny
PPO run through ``main`` when it is installed (the ``rl`` extra, never the tests')."""

from __future__ import annotations

import builtins
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "ppo_gym.py"


@pytest.fixture(scope="module")
def ppo_gym():
    spec = importlib.util.spec_from_file_location("ppo_gym", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["ppo_gym"] = module  # its dataclass looks its module up there
    spec.loader.exec_module(module)
    yield module
    del sys.modules["ppo_gym"]


def test_the_training_env_has_unit_actions_and_the_learners_gamma(ppo_gym):
    env = ppo_gym.make_env("bug-trap", shaping=0.5, gamma=0.9, horizon=0.5)
    assert env.unwrapped.gamma == 0.9 and env.unwrapped.shaping == 0.5
    assert env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)


def test_evaluation_is_seeded_and_counts_each_ending(ppo_gym):
    """Standing still on bug-trap for 0.5 s times out (return −1, 10 steps); pushing
    into the trap's back wall (2.7 m away) for 10 s crashes."""
    env = ppo_gym.make_env("bug-trap", shaping=0.0, gamma=0.99, horizon=0.5)
    seeds = np.random.default_rng(0).integers(2**31, size=3)
    still = ppo_gym.evaluate(lambda y: np.zeros(2, dtype=np.float32), env, seeds)
    assert (still.success, still.crash, still.mean_length) == (0.0, 0.0, 10.0)
    assert still.mean_return == pytest.approx(-1.0)
    env = ppo_gym.make_env("bug-trap", shaping=0.0, gamma=0.99, horizon=10.0)
    wall = ppo_gym.evaluate(lambda y: np.array([-1.0, 0.0], dtype=np.float32), env, seeds)
    assert wall.crash == 1.0 and wall.success == 0.0 and wall.mean_return < -1.0

    def random_figures():
        rng = np.random.default_rng(1)
        return ppo_gym.evaluate(lambda y: rng.uniform(-1.0, 1.0, 2), env, seeds[:2])

    assert random_figures() == random_figures()


def test_verdict_needs_better_endings_and_a_higher_return(ppo_gym):
    S = ppo_gym.Summary
    assert ppo_gym.beats(S(0.0, 0.0, -1.0, 1200.0), S(0.0, 1.0, -1.2, 250.0))  # no crashes
    assert ppo_gym.beats(S(0.5, 0.5, -0.5, 600.0), S(0.0, 1.0, -1.2, 250.0))
    assert not ppo_gym.beats(S(0.0, 0.0, -1.0, 1200.0), S(0.05, 0.9, -1.1, 250.0))
    assert not ppo_gym.beats(S(0.5, 0.0, -1.0, 100.0), S(0.5, 0.0, -1.0, 100.0))
    # crashing sooner than random has the higher return, and is no win
    assert not ppo_gym.beats(S(0.0, 1.0, -1.04, 49.0), S(0.0, 1.0, -1.21, 257.0))
    assert not ppo_gym.beats(S(0.2, 0.0, -1.3, 900.0), S(0.0, 0.5, -1.2, 600.0))
    table = ppo_gym.table({"PPO": S(0.5, 0.25, 0.1, 30.0)}, 4)
    assert "PPO" in table and "50%" in table and "25%" in table and "0.100" in table


def test_main_says_how_to_install_without_stable_baselines3(ppo_gym, monkeypatch, capsys):
    real_import = builtins.__import__

    def no_sb3(name, *args, **kwargs):
        if name.startswith("stable_baselines3"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_sb3)
    assert ppo_gym.main(["--timesteps", "64"]) == 2
    assert '.[rl]"' in capsys.readouterr().err


def test_a_tiny_ppo_run_prints_the_table_and_a_verdict(ppo_gym, capsys):
    pytest.importorskip("stable_baselines3", reason="stable-baselines3 is the rl extra's")
    args = ["--timesteps", "128", "--episodes", "2", "--horizon", "0.5", "--n-envs", "2"]
    code = ppo_gym.main(args)
    out = capsys.readouterr().out
    assert code in (0, 1)  # 128 steps teach nothing; the figures are what is checked
    assert "PPO" in out and "random" in out and "verdict:" in out
    assert "(2 episodes each, the same seeds)" in out
