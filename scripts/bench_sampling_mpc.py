"""Benchmark the ``sampling-mpc`` plan (predictive sampling on the planner's MuJoCo model).

Two measurements per scenario, in one process, with the plan's ``nthread`` threads:

1. ``rate``: the share of the raw engine's throughput the plan's rollouts achieve. A
   closed loop (:func:`~wf_mujoco.sim.executor.execute` on ``TrueWorld(seed)``, the
   ``perfect`` filter) runs ``--periods`` control periods; each period, the plan's whole
   :meth:`action` call is timed (state from η, candidates, the rollout, scoring,
   bookkeeping), then the very rollouts it ran (the same initial states and controls, K
   candidates × ``steps`` physics steps) are replayed by a bare
   ``mujoco.rollout.Rollout.rollout`` call with preallocated outputs, timed too. Both
   figures are physics steps per second; their ratio (plan / raw) is 1.0 when the plan
   costs nothing beyond physics. Timing each period's replay right after the plan's
   call keeps the two under the same machine load.
2. ``closed_loop``: a whole rollout (``--rollout-horizon`` seconds, default the
   scenario's horizon) with the plan's defaults or the given parameters: wall time per
   control period (mean; the plan's median and 95th percentile, and its CPU time) and
   per rollout, the share of it in the plan, the rollout's status.

Both rates are also given in process CPU time (``cpu_ratio``): beside other work on the
machine wall time inflates, CPU time much less. The load average is recorded before and
after.

    PYTHONPATH=. python scripts/bench_sampling_mpc.py
    PYTHONPATH=. python scripts/bench_sampling_mpc.py --scenarios bug-trap --periods 20 --json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_filter
from wf_mujoco.feedback.sampling_mpc import SamplingMPC
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.world import TrueWorld

SCENARIOS = ("open-field", "bug-trap", "canyon-landing", "diff-drive-maze", "dubins-corridor")


def bench_sampling(
    names: Sequence[str] = SCENARIOS,
    *,
    periods: int = 40,
    rollout_horizon: float | None = None,
    closed_loop: bool = True,
    seed: int = 0,
    **params: Any,
) -> dict[str, Any]:
    """The two measurements of the module's docstring for each scenario in ``names``.

    Args:
        names: scenario names.
        periods: control periods of the rate measurement.
        rollout_horizon: [s] of the closed-loop rollout (default the scenario's).
        closed_loop: run measurement 2.
        seed: the TrueWorld's seed.
        params: the plan's parameters (``samples``, ``horizon``, ``knots``, ``nthread``, ...).

    Returns:
        ``{"params": ..., "scenarios": {name: {"rate": ..., "closed_loop": ...}}}``.
    """
    out: dict[str, Any] = {"params": dict(params), "load_before": os.getloadavg()[0]}
    out["scenarios"] = {}
    for name in names:
        sc = scenarios.load(name)
        row: dict[str, Any] = {"rate": _rate(sc, periods, seed, params)}
        if closed_loop:
            row["closed_loop"] = _closed_loop(sc, rollout_horizon, seed, params)
        out["scenarios"][name] = row
    ratios = [r["rate"]["ratio"] for r in out["scenarios"].values()]
    out["min_ratio"] = min(ratios) if ratios else None
    out["load_after"] = os.getloadavg()[0]
    return out


def _rate(sc, periods: int, seed: int, params: dict[str, Any]) -> dict[str, Any]:
    plan = SamplingMPC(sc, **params)
    model = plan.model
    nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    raw = mujoco.rollout.Rollout(nthread=0 if plan.nthread == 1 else plan.nthread)
    datas = [mujoco.MjData(model) for _ in range(plan.nthread)]
    calls: list[tuple[np.ndarray, np.ndarray]] = []
    predict, action = plan.predict, plan.action

    def recording_predict(initial, actions):
        states, sensordata = predict(initial, actions)
        calls.append((np.array(initial), np.array(actions)))
        return states, sensordata

    timings = {"plan_s": 0.0, "raw_s": 0.0, "plan_cpu": 0.0, "raw_cpu": 0.0, "steps": 0}

    def timed_action(eta, t):
        calls.clear()
        t0, c0 = time.perf_counter(), time.process_time()
        u = action(eta, t)
        timings["plan_s"] += time.perf_counter() - t0
        timings["plan_cpu"] += time.process_time() - c0
        for initial, actions in calls:
            r, p, m = actions.shape
            ctrl = plan.adapter.ctrl(actions.reshape(r * p, m)).reshape(r, p, 1, -1)
            control = np.ascontiguousarray(np.repeat(ctrl, plan.substeps, axis=2))
            control = control.reshape(r, p * plan.substeps, -1)
            state = np.empty((r, plan.steps, nstate))
            sensordata = np.empty((r, plan.steps, model.nsensordata))
            t0, c0 = time.perf_counter(), time.process_time()
            raw.rollout(model, datas, initial, control, state=state, sensordata=sensordata)
            timings["raw_s"] += time.perf_counter() - t0
            timings["raw_cpu"] += time.process_time() - c0
            timings["steps"] += r * plan.steps
        return u

    plan.predict, plan.action = recording_predict, timed_action
    world = TrueWorld(sc, seed=seed)
    horizon = periods * world.control_period
    rollout = execute(world, plan, make_filter("perfect", world), horizon=horizon)
    raw.close()
    plan.close()
    steps = timings["steps"]
    plan_rate, raw_rate = steps / timings["plan_s"], steps / timings["raw_s"]
    return {
        "periods": rollout.steps,
        "samples": plan.samples,
        "steps_per_candidate": plan.steps,
        "physics_steps": steps,
        "plan_steps_per_s": plan_rate,
        "raw_steps_per_s": raw_rate,
        "ratio": plan_rate / raw_rate,
        "cpu_ratio": timings["raw_cpu"] / timings["plan_cpu"],
        "plan_ms_per_period": 1e3 * timings["plan_s"] / max(1, rollout.steps),
        "raw_ms_per_period": 1e3 * timings["raw_s"] / max(1, rollout.steps),
    }


def _closed_loop(sc, horizon: float | None, seed: int, params: dict[str, Any]) -> dict[str, Any]:
    plan = SamplingMPC(sc, **params)
    action = plan.action
    wall_s: list[float] = []
    cpu_s: list[float] = []

    def timed_action(eta, t):
        t0, c0 = time.perf_counter(), time.process_time()
        u = action(eta, t)
        wall_s.append(time.perf_counter() - t0)
        cpu_s.append(time.process_time() - c0)
        return u

    plan.action = timed_action
    world = TrueWorld(sc, seed=seed)
    filt = make_filter("perfect", world)
    t0 = time.perf_counter()
    rollout = execute(world, plan, filt, horizon=horizon)
    wall = time.perf_counter() - t0
    plan.close()
    info = rollout.info["plan_info"]
    return {
        "status": rollout.status,
        "sim_s": float(rollout.times[-1]),
        "periods": rollout.steps,
        "wall_s": wall,
        "ms_per_period": 1e3 * wall / max(1, rollout.steps),
        "plan_median_ms": 1e3 * float(np.median(wall_s)) if wall_s else float("nan"),
        "plan_p95_ms": 1e3 * float(np.percentile(wall_s, 95)) if wall_s else float("nan"),
        "plan_cpu_ms": 1e3 * float(np.mean(cpu_s)) if cpu_s else float("nan"),
        "plan_share": sum(wall_s) / wall,
        "physics_steps": info["physics_steps"],
        "status_counts": info["status_counts"],
        "final_error": rollout.metrics(sc)["final_error"],
    }


def _table(result: dict[str, Any]) -> str:
    lines = [f"sampling-mpc {result['params'] or '(defaults)'}"]
    head = f"{'scenario':17s} {'plan/raw':>8s} {'cpu':>5s} {'plan ms':>8s} {'raw ms':>7s}"
    lines.append(head + f"  {'status':9s} {'sim s':>6s} {'wall s':>7s} {'ms/period':>9s}")
    for name, row in result["scenarios"].items():
        r = row["rate"]
        line = (
            f"{name:17s} {r['ratio']:8.2f} {r['cpu_ratio']:5.2f} {r['plan_ms_per_period']:8.2f} "
            f"{r['raw_ms_per_period']:7.2f}"
        )
        c = row.get("closed_loop")
        if c:
            line += (
                f"  {c['status']:9s} {c['sim_s']:6.1f} {c['wall_s']:7.1f} {c['ms_per_period']:9.2f}"
            )
        lines.append(line)
    lines.append(f"lowest plan/raw ratio: {result['min_ratio']:.2f} (target >= 0.7)")
    load = result["load_before"], result["load_after"]
    lines.append(f"load average {load[0]:.2f} before, {load[1]:.2f} after")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated")
    parser.add_argument("--periods", type=int, default=40, help="periods of the rate run")
    parser.add_argument("--rollout-horizon", type=float, default=None, help="[s]")
    parser.add_argument("--no-closed-loop", action="store_true", help="rates only")
    parser.add_argument("--samples", type=int, default=None, help="K")
    parser.add_argument("--plan-horizon", type=int, default=None, help="N intervals")
    parser.add_argument("--knots", type=int, default=None, help="P")
    parser.add_argument("--threads", type=int, default=None, help="the plan's nthread")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    given = {
        "samples": args.samples,
        "horizon": args.plan_horizon,
        "knots": args.knots,
        "nthread": args.threads,
    }
    params = {k: v for k, v in given.items() if v is not None}
    result = bench_sampling(
        [n.strip() for n in args.scenarios.split(",") if n.strip()],
        periods=args.periods,
        rollout_horizon=args.rollout_horizon,
        closed_loop=not args.no_closed_loop,
        seed=args.seed,
        **params,
    )
    print(json.dumps(result, indent=2) if args.json else _table(result))
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
