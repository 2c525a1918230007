"""PPO on a scenario's Gymnasium env, against a uniform random policy on the same episodes.

    pip install -e ".[rl]"          # stable-baselines3 (and torch); never in the tests' extra
    python scripts/ppo_gym.py       # puck-reach, 100 000 steps: a few minutes on 2 CPU cores
    python scripts/ppo_gym.py --scenario bug-trap --timesteps 150000 --episodes 50

Trains stable-baselines3's PPO with the discount γ of the env's potential-based shaping
(:class:`wf_mujoco.gym.WfEnv`: ``F = γΦ(x') − Φ(x)``, so the shaping leaves every
policy's ranking unchanged), then runs the deterministic PPO policy and a uniform random
policy on the same seeded episodes (the seeds come from ``numpy.random.default_rng``;
each seed fixes the world's mismatch sample, initial-state error and sensor noise).

It prints, for both, the success rate (goal), the crash rate (collision or divergence),
the mean return of the task's reward (sparse: −1/N per step, ±1 at the end; the shaping
is for training only) and the mean episode length, then a verdict. PPO beats random
when it reaches the goal at least as often and crashes at most as often, strictly better
in one of the two, and has the higher mean return. The return alone would not do: a
crash returns −1 − T/N, so a policy that only crashes sooner than random (what PPO
learnt on bug-trap under the old, undiscounted shaping) has the higher return. Exit
status 0 when PPO beats random, 1 when it does not, 2 when stable-baselines3 is missing.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium
import numpy as np

from wf_mujoco import scenarios
from wf_mujoco.gym import DEFAULT_GAMMA, WfEnv

DEFAULT_SCENARIO = str(Path(__file__).with_name("ppo_reach.toml"))
"""The simplest task: a double integrator (4 states, 2 accelerations, already in
[−1, 1]) in an empty room, its goal 4 m away at any speed (``ppo_reach.toml``)."""
DEFAULT_SHAPING = 0.5


@dataclass(frozen=True)
class Summary:
    """A policy's figures over the evaluation episodes."""

    success: float
    crash: float
    mean_return: float
    mean_length: float


def make_env(scenario: str, *, shaping: float, gamma: float, horizon: float | None):
    """The env PPO sees: actions rescaled to [−1, 1] (the Gaussian policy's natural range)."""
    env = WfEnv(scenario, shaping=shaping, gamma=gamma, horizon=horizon)
    return gymnasium.wrappers.RescaleAction(env, np.float32(-1.0), np.float32(1.0))


def evaluate(policy, env: gymnasium.Env, seeds: np.ndarray) -> Summary:
    """Run ``policy(y) -> u`` on one episode per seed; figures of the task reward."""
    outcomes, returns, lengths = [], [], []
    for seed in seeds:
        y, _ = env.reset(seed=int(seed))
        total, steps = 0.0, 0
        while True:
            y, r, term, trunc, info = env.step(policy(y))
            total, steps = total + r, steps + 1
            if term or trunc:
                break
        outcomes.append(info["status"])
        returns.append(total)
        lengths.append(steps)
    outcomes = np.array(outcomes)
    return Summary(
        success=float(np.mean(outcomes == "goal")),
        crash=float(np.mean(np.isin(outcomes, ["collision", "diverged"]))),
        mean_return=float(np.mean(returns)),
        mean_length=float(np.mean(lengths)),
    )


def beats(a: Summary, b: Summary) -> bool:
    """Whether a beats b: no worse on success and crash rates, better on one, higher return."""
    no_worse = a.success >= b.success and a.crash <= b.crash
    better = a.success > b.success or a.crash < b.crash
    return no_worse and better and a.mean_return > b.mean_return


def table(rows: dict[str, Summary], episodes: int) -> str:
    lines = [
        f"{'policy':<8} {'success':>8} {'crash':>8} {'mean return':>12} {'mean length':>12}",
    ]
    for name, s in rows.items():
        lines.append(
            f"{name:<8} {s.success:>8.0%} {s.crash:>8.0%} {s.mean_return:>12.3f} "
            f"{s.mean_length:>12.1f}"
        )
    lines.append(f"({episodes} episodes each, the same seeds)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--scenario", default=DEFAULT_SCENARIO, help="a built-in name or a scenario file"
    )
    ap.add_argument("--timesteps", type=int, default=100_000, help="PPO training steps")
    ap.add_argument("--episodes", type=int, default=20, help="evaluation episodes per policy")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shaping", type=float, default=DEFAULT_SHAPING, help="potential scale s")
    ap.add_argument("--gamma", type=float, default=DEFAULT_GAMMA, help="PPO's and the shaping's")
    ap.add_argument("--horizon", type=float, default=None, help="episode length [s]")
    ap.add_argument("--n-envs", type=int, default=4, help="environments PPO steps in lockstep")
    args = ap.parse_args(argv)

    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_checker import check_env
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import VecNormalize
    except ImportError:
        print('stable-baselines3 is missing: pip install -e ".[rl]"', file=sys.stderr)
        return 2

    torch.set_num_threads(1)  # a small MLP: threads cost more than they give
    kw = {"shaping": args.shaping, "gamma": args.gamma, "horizon": args.horizon}
    check_env(make_env(args.scenario, **kw), warn=True)

    vec = make_vec_env(lambda: make_env(args.scenario, **kw), n_envs=args.n_envs, seed=args.seed)
    # Observations normalised by running statistics; rewards left as the env gives them.
    vec = VecNormalize(vec, norm_obs=True, norm_reward=False, gamma=args.gamma)
    model = PPO(
        "MlpPolicy",
        vec,
        gamma=args.gamma,  # the shaping is policy-invariant only under the env's own γ
        n_steps=max(32, min(2048, args.timesteps) // args.n_envs),
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    train_s = time.perf_counter() - t0
    vec.training = False

    # Evaluation on the task's own reward (no shaping), the same seeds for both policies.
    env = make_env(args.scenario, shaping=0.0, gamma=args.gamma, horizon=args.horizon)
    seeds = np.random.default_rng(args.seed).integers(2**31, size=args.episodes)
    ppo = evaluate(
        lambda y: model.predict(vec.normalize_obs(y[None]), deterministic=True)[0][0],
        env,
        seeds,
    )
    rng = np.random.default_rng(args.seed + 1)
    random = evaluate(lambda y: rng.uniform(-1.0, 1.0, env.action_space.shape), env, seeds)

    name = scenarios.load(args.scenario).name
    print(
        f"{name}: PPO {args.timesteps} steps in {train_s:.0f} s "
        f"(γ = {args.gamma}, shaping s = {args.shaping}, {args.n_envs} envs)"
    )
    print(table({"PPO": ppo, "random": random}, args.episodes))
    won = beats(ppo, random)
    print(
        "verdict: PPO beats the random policy"
        if won
        else "verdict: PPO does NOT beat the random policy (it needs success and crash "
        "rates no worse, one of them better, and a higher mean return)"
    )
    return 0 if won else 1


if __name__ == "__main__":
    sys.exit(main())
