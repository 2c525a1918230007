"""Benchmark MuJoCo throughput: the batched closed loop against the raw engine.

All four measurements use one scenario's compiled true-world model
(``build_world_model(scenario).model``), in one process, with ``--threads`` threads
wherever threads apply:

1. ``batched``: :func:`wf_mujoco.sim.batch.execute_batch` on ``--worlds`` nominal
   worlds (``BatchedWorlds``), the ``tracker`` plan and the ``perfect`` filter, for
   ``--horizon`` seconds. This is the production closed loop: per control period, a
   plan and a filter call on the batch, ``substeps`` ``Batch.step`` calls with the
   contact sensors read after each, one ``Batch.forward``, observations and records.
2. ``one-world``: :func:`wf_mujoco.sim.executor.execute` on ``TrueWorld`` worlds, one
   after another (``--loop-worlds`` of them), same plan, filter and horizon; one
   thread, ``mj_step`` from Python.
3. ``rollout``: ``mujoco.rollout.rollout`` (open loop, C++ thread pool, persistent
   pool, output arrays preallocated) from the worlds' start states (``TrueWorld.data``
   as a full physics state, ``mj_getState(..., mjSTATE_FULLPHYSICS)``), replaying the
   controls the batched run applied, each held for ``substeps`` physics steps, for the
   same number of physics steps per world. ``rollout-const`` holds each world's first
   control instead.
4. ``batch-raw``: ``mujoco.batch.Batch`` with ``--worlds`` copies from the same start
   states and constant controls (each world's first control), stepped by
   ``batch.step(nstep=substeps)`` once per control period; no fields bound, no Python
   work between periods.

Figures: physics steps per second (``mj_step`` calls across all worlds / wall time)
and, for the closed loops, control periods per second (periods executed across all
worlds / wall time; steps = periods x substeps). Each figure is the best of
``--repeats`` timings; setup (compiling models, building worlds and plans, allocating
outputs) is not timed.

Reading the ratios (all of physics steps per second):

* ``batched / rollout``: the share of the raw engine's open-loop throughput the
  production closed loop achieves at the same thread count. 1.0 means the closed loop
  costs nothing beyond physics; 0.25 means three quarters of the wall time goes to
  Python (plan, filter, bookkeeping, per-substep calls and sensor reads).
* ``batched / one-world``: the speed-up of batching over looping one world at a time
  (threads plus amortised Python work).
* ``batch-raw / rollout``: the cost of ``Batch``'s per-call dispatch and state-row
  load/save against ``rollout``'s single call, both doing only physics; near 1.0 means
  ``Batch`` itself is not the bottleneck.

    PYTHONPATH=. python scripts/bench_sim.py
    PYTHONPATH=. python scripts/bench_sim.py --worlds 128 --horizon 5 --json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import mujoco.batch
import mujoco.rollout
import numpy as np

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_filter, make_plan
from wf_mujoco.sim.batch import BatchedWorlds, execute_batch
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.world import TrueWorld, build_world_model

FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS


def best_time(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """The shortest wall time of ``repeats`` calls of ``fn`` and the last result."""
    best, out = math.inf, None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def figures(wall: float, steps: int, periods: int | None = None) -> dict[str, float | int]:
    out: dict[str, float | int] = {"wall_s": wall, "physics_steps": steps}
    out["steps_per_s"] = steps / wall
    if periods is not None:
        out["periods"] = periods
        out["periods_per_s"] = periods / wall
    return out


def bench_batched(scenario, worlds: int, horizon: float, threads: int, repeats: int):
    """Batched closed loop; returns its figures and the rollouts of the last run."""
    bw = BatchedWorlds(scenario, list(range(worlds)), nthread=threads)
    substeps = bw.world.substeps

    def run():
        plan = make_plan("tracker", scenario)
        filt = make_filter("perfect", bw)
        return execute_batch(bw, plan, filt, horizon=horizon)

    wall, rollouts = best_time(run, repeats)
    periods = sum(r.steps for r in rollouts)
    fig = figures(wall, periods * substeps, periods)
    fig["statuses"] = sorted({r.status for r in rollouts})
    return fig, rollouts, bw


def bench_one_world(scenario, worlds: int, horizon: float, repeats: int, substeps: int):
    """One world at a time through :func:`execute`; figures over all ``worlds``."""
    tws = [TrueWorld(scenario, seed=s) for s in range(worlds)]

    def run():
        total, periods = 0.0, 0
        for tw in tws:
            plan, filt = make_plan("tracker", scenario), make_filter("perfect", tw)
            t0 = time.perf_counter()
            r = execute(tw, plan, filt, horizon=horizon)
            total += time.perf_counter() - t0
            periods += r.steps
        return total, periods

    best, periods = math.inf, 0
    for _ in range(max(1, repeats)):
        wall, periods = run()
        best = min(best, wall)
    return figures(best, periods * substeps, periods)


def start_states(scenario, world_model, worlds: int) -> np.ndarray:
    """``(worlds, nstate)`` full physics states of ``TrueWorld(seed=i)`` after reset."""
    model = world_model.model
    out = np.empty((worlds, mujoco.mj_stateSize(model, FULLPHYSICS)))
    for i in range(worlds):
        tw = TrueWorld(scenario, seed=i, world_model=world_model)
        mujoco.mj_getState(tw.model, tw.data, out[i], FULLPHYSICS)
    return out


def recorded_controls(bw: BatchedWorlds, rollouts, periods: int) -> np.ndarray:
    """``(B, periods, nu)`` MuJoCo controls the batched run applied, the last held."""
    m = bw.scenario.system.action_dim
    actions = np.empty((len(rollouts), periods, m))
    for i, r in enumerate(rollouts):
        a = r.actions if r.steps else np.zeros((1, m))
        actions[i, : len(a)] = a[:periods]
        actions[i, len(a) :] = a[-1]
    ctrl = bw.adapter.ctrl(actions.reshape(-1, m))
    return ctrl.reshape(len(rollouts), periods, -1)


def bench_rollout(model, x0: np.ndarray, ctrl: np.ndarray, threads: int, repeats: int):
    """Open-loop ``mujoco.rollout.rollout``; ``ctrl`` is ``(B, nstep, nu)``."""
    nbatch, nstep = ctrl.shape[:2]
    datas = [mujoco.MjData(model) for _ in range(max(1, threads))]
    state = np.empty((nbatch, nstep, x0.shape[1]))
    sensordata = np.empty((nbatch, nstep, model.nsensordata))
    ctrl = np.ascontiguousarray(ctrl)

    def run():
        return mujoco.rollout.rollout(
            model, datas, x0, ctrl, state=state, sensordata=sensordata, persistent_pool=True
        )

    # Warm-up: starts the persistent pool outside the timing.
    mujoco.rollout.rollout(model, datas, x0[:1], ctrl[:1, :1], persistent_pool=True)
    wall, _ = best_time(run, repeats)
    return figures(wall, nbatch * nstep)


def bench_batch_raw(
    model, x0: np.ndarray, ctrl: np.ndarray, periods: int, substeps: int, threads: int, repeats: int
):
    """``Batch.step(nstep=substeps)`` per period, constant ``ctrl`` ``(B, nu)``."""
    nsim = len(x0)
    batch = mujoco.batch.Batch(model, nsim, nthread=threads)
    data = mujoco.MjData(model)

    def run():
        batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        qpos, qvel, bctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
        for i in range(nsim):
            mujoco.mj_setState(model, data, x0[i], FULLPHYSICS)
            qpos[i], qvel[i] = data.qpos, data.qvel
        bctrl[:] = ctrl
        t0 = time.perf_counter()
        for _ in range(periods):
            batch.step(nstep=substeps)
        return time.perf_counter() - t0

    best = min(run() for _ in range(max(1, repeats)))
    return figures(best, nsim * periods * substeps)


def measure(args: argparse.Namespace) -> dict[str, Any]:
    scenario = scenarios.load(args.scenario)
    wm = build_world_model(scenario)
    model, substeps = wm.model, wm.substeps
    period = scenario.true_world.control_period
    periods = max(1, math.ceil(args.horizon / period - 1e-9))
    result: dict[str, Any] = {
        "scenario": args.scenario,
        "worlds": args.worlds,
        "loop_worlds": args.loop_worlds,
        "horizon_s": args.horizon,
        "threads": args.threads,
        "repeats": args.repeats,
        "substeps": substeps,
        "control_period_s": period,
        "periods_per_world": periods,
        "model": {"nq": model.nq, "nv": model.nv, "nu": model.nu, "ngeom": model.ngeom},
        "cpus": os.cpu_count(),
        "mujoco": mujoco.__version__,
    }
    batched, rollouts, bw = bench_batched(
        scenario, args.worlds, args.horizon, args.threads, args.repeats
    )
    result["batched"] = batched
    result["one_world"] = bench_one_world(
        scenario, args.loop_worlds, args.horizon, args.repeats, substeps
    )

    x0 = start_states(scenario, wm, args.worlds)
    ctrl = recorded_controls(bw, rollouts, periods)  # (B, periods, nu)
    # Same physics steps per world as the batched run's longest world.
    ran = max(1, max(r.steps for r in rollouts))
    per_step = np.repeat(ctrl[:, :ran], substeps, axis=1)
    result["rollout"] = bench_rollout(model, x0, per_step, args.threads, args.repeats)
    const = np.repeat(ctrl[:, :1], ran * substeps, axis=1)
    result["rollout_const"] = bench_rollout(model, x0, const, args.threads, args.repeats)
    result["batch_raw"] = bench_batch_raw(
        model, x0, ctrl[:, 0], ran, substeps, args.threads, args.repeats
    )
    mujoco.rollout.shutdown_persistent_pool()

    rate = {k: result[k]["steps_per_s"] for k in ("batched", "one_world", "rollout", "batch_raw")}
    result["ratios"] = {
        "batched_over_rollout": rate["batched"] / rate["rollout"],
        "batched_over_one_world": rate["batched"] / rate["one_world"],
        "batch_raw_over_rollout": rate["batch_raw"] / rate["rollout"],
        "batch_raw_over_rollout_const": rate["batch_raw"] / result["rollout_const"]["steps_per_s"],
    }
    return result


def print_table(r: dict[str, Any]) -> None:
    m = r["model"]
    print(
        f"scenario {r['scenario']}: nq={m['nq']} nv={m['nv']} nu={m['nu']} ngeom={m['ngeom']}, "
        f"{r['substeps']} substeps of {r['control_period_s'] / r['substeps'] * 1e3:g} ms per "
        f"{r['control_period_s'] * 1e3:g} ms period, horizon {r['horizon_s']:g} s "
        f"({r['periods_per_world']} periods), threads {r['threads']}, best of {r['repeats']}"
    )
    rows = [
        ("batched closed loop", "batched", f"{r['worlds']} worlds"),
        ("one-world loop", "one_world", f"{r['loop_worlds']} worlds"),
        ("rollout (recorded u)", "rollout", f"{r['worlds']} states"),
        ("rollout (constant u)", "rollout_const", f"{r['worlds']} states"),
        ("Batch.step raw", "batch_raw", f"{r['worlds']} sims"),
    ]
    head = f"{'measurement':<22} {'size':>10} {'wall s':>8} {'steps':>10} {'steps/s':>12}"
    print(head + f" {'periods/s':>11}")
    print("-" * (len(head) + 12))
    for label, key, size in rows:
        f = r[key]
        per = f"{f['periods_per_s']:11,.0f}" if "periods_per_s" in f else f"{'':>11}"
        print(
            f"{label:<22} {size:>10} {f['wall_s']:8.3f} {f['physics_steps']:10,d} "
            f"{f['steps_per_s']:12,.0f} {per}"
        )
    q = r["ratios"]
    print(f"batched closed loop / raw rollout : {q['batched_over_rollout']:6.3f}")
    print(f"batched / one-world loop          : {q['batched_over_one_world']:6.3f}")
    print(f"Batch.step raw / raw rollout      : {q['batch_raw_over_rollout']:6.3f}")
    print(f"Batch.step raw / rollout (const u): {q['batch_raw_over_rollout_const']:6.3f}")
    print(f"batched statuses: {', '.join(r['batched']['statuses'])}")


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="open-field", help="scenario name or .toml path")
    parser.add_argument("--worlds", type=int, default=64, help="worlds of the batched runs")
    parser.add_argument("--loop-worlds", type=int, default=4, help="worlds of the one-world loop")
    parser.add_argument("--horizon", type=float, default=10.0, help="closed-loop horizon [s]")
    parser.add_argument("--threads", type=int, default=2, help="threads (batch and rollout)")
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats (best kept)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    args = parser.parse_args(argv)
    if args.worlds < 1 or args.loop_worlds < 1 or args.threads < 1 or args.horizon <= 0:
        parser.error("--worlds, --loop-worlds and --threads must be >= 1, --horizon > 0")
    result = measure(args)
    if args.json:
        json.dump(result, sys.stdout)
        sys.stdout.write("\n")
    else:
        print_table(result)
    return result


if __name__ == "__main__":
    main()
