"""The demo: closed-loop rollouts of every built-in scenario in MuJoCo, a figure, a video.

For each scenario, ``rollouts`` perturbed MuJoCo worlds run in lockstep
(:class:`~wf_mujoco.sim.batch.BatchedWorlds`) with the system's baseline tracker of a grid
reference path (pure pursuit or PD) and, for the linear systems, a Kalman filter on GPS
and velocimeter readings (perfect state feedback otherwise). Each world draws its own
mismatch (mass and actuator gain ±20 %, a small initial-state error). The demo prints a
table of outcomes, draws every true trajectory over its scenario, and re-simulates one
world from its seed alone into a video, checking that it reproduces.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from wf_mujoco import scenarios
from wf_mujoco.feedback import make_plan
from wf_mujoco.render import draw_scenario, draw_trajectory, save_figure
from wf_mujoco.sensing import make_filter
from wf_mujoco.sensing.kalman import LINEAR_SYSTEMS
from wf_mujoco.sim.batch import BatchedWorlds, execute_batch
from wf_mujoco.sim.mismatch import MismatchSpec
from wf_mujoco.textable import format_table

DEMO_MISMATCH = (
    "mass_scale=uniform:0.2",
    "actuator_gain_scale=uniform:0.2",
    "initial_state_error=0.05",
)


def demo_filter(system) -> str:
    """The filter the demo uses: Kalman for the linear systems, perfect state otherwise."""
    return "kalman" if system.name in LINEAR_SYSTEMS else "perfect"


def world_seeds(seed: int, index: int, count: int) -> list[int]:
    """The seeds of scenario ``index``'s worlds, derived from the demo's ``seed``."""
    return [int(s) for s in np.random.SeedSequence([seed, index]).generate_state(count)]


def run_demo(
    out: str | Path,
    *,
    rollouts: int = 8,
    seed: int = 0,
    names: list[str] | None = None,
    video: bool = True,
    progress: bool = True,
) -> tuple[dict[str, Path], list[dict]]:
    """Closed-loop MuJoCo rollouts of every scenario, a figure, and a video of one.

    Args:
        out: directory for ``demo.png`` and ``demo.mp4``.
        rollouts: perturbed worlds per scenario.
        seed: the seed; the same seed gives the same figure, table and video.
        names: scenarios to run (all built-in ones by default).
        video: render the video.

    Returns:
        (the files written, one statistics row per scenario).
    """
    from tqdm import tqdm

    names = names or scenarios.names()
    loaded = [scenarios.load(n) for n in names]
    spec = MismatchSpec.parse(DEMO_MISMATCH)
    cols = min(4, len(loaded))
    fig = Figure(figsize=(4.2 * cols, 3.8 * math.ceil(len(loaded) / cols)), layout="constrained")
    table, first_success = [], None
    bar = tqdm(loaded, desc="demo", unit="scenario", disable=not progress)
    for k, sc in enumerate(bar):
        bar.set_postfix_str(sc.name)
        seeds = world_seeds(seed, k, rollouts)
        filt = demo_filter(sc.system)
        t0 = time.perf_counter()
        worlds = BatchedWorlds(sc, seeds, mismatch=spec)
        results = execute_batch(worlds, make_plan("tracker", sc), make_filter(filt, worlds))
        elapsed = time.perf_counter() - t0
        ax = fig.add_subplot(math.ceil(len(loaded) / cols), cols, k + 1)
        draw_scenario(ax, sc)
        for i, r in enumerate(results):
            draw_trajectory(ax, sc, r.states, color=f"C{(i + 1) % 10}", footprints=2,
                            collided=r.collided)  # fmt: skip
        periods = sum(r.steps for r in results)
        ok = [r.success for r in results]
        if first_success is None and any(ok):
            first_success = (sc, seeds[ok.index(True)], results[ok.index(True)], filt)
        table.append(
            {
                "scenario": sc.name,
                "system": sc.system.name,
                "filter": filt,
                "rollouts": rollouts,
                "success": sum(ok),
                "collision": sum(r.collided for r in results),
                "diverged": sum(r.status == "diverged" for r in results),
                "mean_time_s": float(np.mean([r.times[-1] for r in results])),
                "mean_final_error": float(np.mean([r.metrics(sc)["final_error"] for r in results])),
                "steps_per_s": periods * worlds.world.substeps / elapsed,
            }
        )
    bar.close()
    fig.suptitle(
        f"Tracker of a grid path in MuJoCo, {rollouts} perturbed worlds each "
        f"({', '.join(DEMO_MISMATCH)}; seed {seed})"
    )
    files = {"figure": save_figure(fig, Path(out) / "demo.png")}
    if video and first_success is not None:
        files["video"] = _video(first_success, spec, Path(out) / "demo.mp4", progress)
    return files, table


def _video(found, spec: MismatchSpec, path: Path, progress: bool) -> Path:
    """Re-simulate one world from its seed alone, check it reproduces, and render it."""
    from wf_mujoco.sim.run import render_run, run_rollout

    sc, world_seed, batched, filt = found
    run = run_rollout(sc, filter=filt, mismatch=spec, seed=world_seed)
    if not np.array_equal(run.rollout.states, batched.states):
        raise RuntimeError(f"{sc.name}: the re-simulated rollout differs from the batched one")
    return render_run(run, path, camera="top", progress=progress)


def format_demo_table(rows: list[dict]) -> str:
    """The demo's statistics as an aligned text table."""
    header = ["scenario", "system", "filter", "rollouts", "success", "collision", "diverged"]
    header += ["mean_time_s", "mean_final_error", "steps_per_s"]
    return format_table(header, [[r[h] for h in header] for r in rows])
