"""The demo: every built-in scenario's model driven by random actions among its obstacles.

Each rollout holds a random action from the system's finite action set U_d (uniform in
the action bounds where U_d is absent) for a random duration, integrates the discrete-time
model ``system.step`` once per control period, and checks each segment for collision at
a stated resolution. It stops at the first collision, on reaching the goal, or at the
scenario's horizon. This is what exists before planners do: it shows each model moving
in its world and that the collision checks stop it at the walls.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from wf_mujoco import scenarios
from wf_mujoco.render import draw_scenario, draw_trajectory, save_figure
from wf_mujoco.scenarios import Scenario
from wf_mujoco.textable import format_table


@dataclass(frozen=True)
class RandomRollout:
    """One random-action rollout of a scenario's model.

    Attributes:
        states: (T, n) states, one per control period; after a collision the last one is
            the first colliding state found along the final segment.
        actions: (T - 1, m) actions applied.
        collided: whether it stopped in collision (found at the checker's resolution).
        reached_goal: whether it stopped in the goal region.
        checks: collision checks done.
    """

    states: np.ndarray
    actions: np.ndarray
    collided: bool
    reached_goal: bool
    checks: int

    @property
    def duration(self) -> int:
        """Number of control periods simulated."""
        return len(self.actions)


def random_rollout(
    scenario: Scenario,
    rng: np.random.Generator,
    *,
    hold: tuple[float, float] = (0.5, 3.0),
    resolution: float = 0.05,
    horizon: float | None = None,
) -> RandomRollout:
    """Drive the scenario's model with random held actions until collision, goal or horizon.

    Args:
        rng: the source of every random choice.
        hold: range [s] of the random time each action is held.
        resolution: collision-check resolution along each segment [m].
        horizon: the longest rollout [s]; the scenario's true-world horizon by default.
    """
    system, dt = scenario.system, scenario.true_world.control_period
    steps = math.ceil((horizon or scenario.true_world.horizon) / dt)
    states, actions = [scenario.start.copy()], []
    collided = reached = False
    checks, u, left = 0, None, 0
    for _ in range(steps):
        if left == 0:
            u = _random_action(system, rng)
            left = max(1, round(rng.uniform(*hold) / dt))
        x = states[-1]
        x_next = system.step(x, u, dt)
        segment = scenario.checker.check_trajectory(np.stack([x, x_next]), resolution)
        checks += segment.checks
        actions.append(u)
        left -= 1
        if not segment.free:
            states.append(segment.state)
            collided = True
            break
        states.append(x_next)
        if scenario.in_goal(x_next):
            reached = True
            break
    return RandomRollout(
        states=np.array(states),
        actions=np.array(actions).reshape(-1, system.action_dim),
        collided=collided,
        reached_goal=reached,
        checks=checks,
    )


def _random_action(system, rng: np.random.Generator) -> np.ndarray:
    if system.action_set is not None:
        return system.action_set[rng.integers(len(system.action_set))]
    return rng.uniform(system.action_lower, system.action_upper)


def run_demo(
    out: str | Path,
    *,
    rollouts: int = 8,
    seed: int = 0,
    names: list[str] | None = None,
    progress: bool = True,
) -> tuple[Path, list[dict]]:
    """Random rollouts of every scenario, a figure of them all, and a table of statistics.

    Args:
        out: directory for ``demo.png``.
        rollouts: rollouts per scenario.
        seed: the seed; the same seed gives the same figure and table.
        names: scenarios to run (all built-in ones by default).

    Returns:
        (path of the figure, one statistics row per scenario).
    """
    from tqdm import tqdm

    names = names or scenarios.names()
    loaded = [scenarios.load(n) for n in names]
    seeds = np.random.SeedSequence(seed).spawn(len(loaded))
    cols = min(4, len(loaded))
    rows_n = math.ceil(len(loaded) / cols)
    fig = Figure(figsize=(4.2 * cols, 3.8 * rows_n), layout="constrained")
    table = []
    bar = tqdm(total=len(loaded) * rollouts, desc="demo rollouts", disable=not progress)
    for k, (scenario, ss) in enumerate(zip(loaded, seeds, strict=True)):
        rng = np.random.default_rng(ss)
        ax = fig.add_subplot(rows_n, cols, k + 1)
        draw_scenario(ax, scenario)
        t0 = time.perf_counter()
        results = []
        for i in range(rollouts):
            r = random_rollout(scenario, rng)
            results.append(r)
            color = f"C{(i + 1) % 10}"
            draw_trajectory(ax, scenario, r.states, color=color, footprints=3, collided=r.collided)
            bar.update()
        elapsed = time.perf_counter() - t0
        steps = sum(r.duration for r in results)
        table.append(
            {
                "scenario": scenario.name,
                "system": scenario.system.name,
                "rollouts": rollouts,
                "collided": sum(r.collided for r in results),
                "reached_goal": sum(r.reached_goal for r in results),
                "mean_time_s": steps * scenario.true_world.control_period / rollouts,
                "steps_per_s": steps / elapsed if elapsed > 0 else float("nan"),
                "checks": sum(r.checks for r in results),
            }
        )
    bar.close()
    fig.suptitle(f"Random actions from U_d among each scenario's obstacles (seed {seed})")
    path = save_figure(fig, Path(out) / "demo.png")
    return path, table


def format_demo_table(rows: list[dict]) -> str:
    """The demo's statistics as an aligned text table."""
    header = ["scenario", "system", "rollouts", "collided", "reached_goal", "mean_time_s"]
    header += ["steps_per_s", "checks"]
    return format_table(header, [[r[h] for h in header] for r in rows])
