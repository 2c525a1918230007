"""Benchmark receding-horizon feedback: what one control period of it costs.

One function per section, each returning a dict; :func:`main` runs the sections asked
for and prints them (or one JSON object).

``nmpc``: nonlinear MPC on f (:class:`wf_mujoco.trajectory.mpc.NonlinearMPC`, N = 20
intervals of Δt = 0.1 s by default) in closed loop in MuJoCo: per scenario one nominal
``TrueWorld`` (seed 0, no mismatch) with perfect state feedback, for ``--periods``
control periods or until the rollout ends (goal, collision, the scenario's horizon).
Every period is one ipopt solve, warm-started from the previous one. Reported per
scenario: the median, 95th percentile and largest solve wall time and their ratios to
the control period (targets, on open-field and bug-trap: median ≤ 0.5, p95 ≤ 1.0), the
same percentiles in process CPU time (a loaded machine inflates wall time more), mean
and largest ipopt iterations, fallbacks (failed solves), the rollout's status and time,
and the plan's build time. The machine's load average is recorded before and after:
wall times measured beside other work are not the solver's.

    PYTHONPATH=. python scripts/bench_mpc.py
    PYTHONPATH=. python scripts/bench_mpc.py --scenarios open-field bug-trap --periods 400
    PYTHONPATH=. python scripts/bench_mpc.py --json

``sampling``: ``sampling-mpc``'s rollouts against raw ``mujoco.rollout`` on the same
calls (target ≥ 0.7) and its closed-loop cost per period and rollout, from
``scripts/bench_sampling_mpc.py`` (which runs alone too, with the plan's parameters).

``identify``: the cost of one identification (``wf_mujoco.sim.identify.identify``, its
defaults) in five worlds that f is wrong about, and what it fits.

    PYTHONPATH=. python scripts/bench_mpc.py --sections identify

``nmpc-options`` (``--sections nmpc-options``): the same loops on open-field and
bug-trap for ``--periods`` (default 300) periods under solver variants (cold every
period, tol 1e-6, monotone μ, μ_0 = 1e-3, a limited-memory Hessian, β = 20): CPU
time and ipopt iterations per solve, the figures behind the MPC's defaults.

    PYTHONPATH=. python scripts/bench_mpc.py --sections nmpc-options
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from wf_mujoco import scenarios
from wf_mujoco.sensing.base import PerfectState
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.world import TrueWorld
from wf_mujoco.trajectory.mpc import NonlinearMPC

NMPC_SCENARIOS = ("open-field", "bug-trap", "dubins-corridor", "diff-drive-maze", "canyon-landing")
TARGETS = {"open-field", "bug-trap"}
"""The scenarios the solve-time targets are stated for."""
MEDIAN_TARGET, P95_TARGET = 0.5, 1.0
"""Targets as fractions of the control period."""


def _percentiles(seconds: Sequence[float]) -> dict[str, float]:
    ms = 1e3 * np.asarray(seconds, dtype=float)
    if not len(ms):
        return {"median_ms": float("nan"), "p95_ms": float("nan"), "max_ms": float("nan")}
    return {
        "median_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "max_ms": float(ms.max()),
    }


def _status(rollout, seconds: float | None, sc) -> str:
    """The rollout's status, "cut" when it was stopped by ``--periods``."""
    if rollout.status == "timeout" and seconds is not None and seconds < sc.true_world.horizon:
        return "cut"
    return rollout.status


def bench_nmpc(
    names: Sequence[str] = NMPC_SCENARIOS,
    *,
    periods: int | None = None,
    horizon: int = 20,
    dt: float = 0.1,
    seed: int = 0,
) -> dict[str, Any]:
    """The ``nmpc`` section: one closed loop per scenario (the module's docstring)."""
    rows = []
    for name in names:
        sc = scenarios.load(name)
        period = sc.true_world.control_period
        plan = NonlinearMPC(sc, horizon=horizon, dt=dt)
        seconds = None if periods is None else min(periods * period, sc.true_world.horizon)
        t0 = time.perf_counter()
        rollout = execute(TrueWorld(sc, seed=seed), plan, PerfectState(), horizon=seconds)
        loop_s = time.perf_counter() - t0
        info = rollout.info["plan_info"]
        wall = _percentiles(plan.solve_times[0])
        cpu = _percentiles(plan.solve_cpu_times[0])
        row = {
            "scenario": name,
            "system": sc.system.name,
            "control_period_s": period,
            "periods": rollout.steps,
            "solves": info["solves"],
            **wall,
            "median_ratio": wall["median_ms"] / (1e3 * period),
            "p95_ratio": wall["p95_ms"] / (1e3 * period),
            "cpu_median_ms": cpu["median_ms"],
            "cpu_p95_ms": cpu["p95_ms"],
            "iterations_mean": info["iterations"] / max(info["solves"], 1),
            "iterations_max": info["max_iterations"],
            "fallbacks": info["fallbacks"],
            "max_slack": info["max_slack"],
            "status": _status(rollout, seconds, sc),
            "goal": rollout.success,
            "time_s": float(rollout.times[-1]),
            "build_s": plan.build_time,
            "loop_s": loop_s,
        }
        if name in TARGETS:
            row["target_met"] = bool(
                row["median_ratio"] <= MEDIAN_TARGET and row["p95_ratio"] <= P95_TARGET
            )
        rows.append(row)
    return {"horizon": horizon, "dt": dt, "seed": seed, "scenarios": rows}


def _print_nmpc(section: dict[str, Any]) -> None:
    print(
        f"nmpc: N = {section['horizon']}, dt = {section['dt']} s, TrueWorld seed {section['seed']}"
    )
    head = (
        f"  {'scenario':<16} {'median':>8} {'p95':>8} {'max':>8} {'med/T':>6} {'p95/T':>6} "
        f"{'cpu med':>8} {'cpu p95':>8} {'iters':>6} {'fb':>4}  result"
    )
    print(head)
    for r in section["scenarios"]:
        target = ""
        if "target_met" in r:
            target = "  target met" if r["target_met"] else "  target NOT met"
        print(
            f"  {r['scenario']:<16} {r['median_ms']:6.1f}ms {r['p95_ms']:6.1f}ms "
            f"{r['max_ms']:6.1f}ms {r['median_ratio']:6.2f} {r['p95_ratio']:6.2f} "
            f"{r['cpu_median_ms']:6.1f}ms {r['cpu_p95_ms']:6.1f}ms "
            f"{r['iterations_mean']:6.1f} {r['fallbacks']:4d}  "
            f"{r['status']} at {r['time_s']:.2f} s ({r['periods']} periods){target}"
        )


class _ColdEveryPeriod(NonlinearMPC):
    """The MPC without its warm start: every period from the rollout of f, cold."""

    def _solve(self, b, x, refs, t):
        self._last[b] = None
        return super()._solve(b, x, refs, t)


NMPC_OPTIONS: dict[str, dict[str, Any]] = {
    "default": {},
    "cold every period": {"cold": True},
    "tol 1e-6": {"tolerance": 1e-6},
    "monotone mu": {"ipopt_options": {"mu_strategy": "monotone"}},
    "mu_init 1e-3": {"ipopt_options": {"mu_init": 1e-3}},
    "limited-memory": {"ipopt_options": {"hessian_approximation": "limited-memory"}},
    "sharpness 20": {"sharpness": 20.0},
}
"""Variants of the ``nmpc-options`` section: NonlinearMPC parameters."""


def bench_nmpc_options(
    names: Sequence[str] = ("open-field", "bug-trap"),
    *,
    periods: int | None = 300,
    seed: int = 0,
    variants: Sequence[str] = tuple(NMPC_OPTIONS),
) -> dict[str, Any]:
    """The ``nmpc-options`` section: the same closed loops as ``nmpc`` for ``periods``
    periods under each solver variant; iterations are the machine-independent figure."""
    rows = []
    for variant in variants:
        params = dict(NMPC_OPTIONS[variant])
        make = _ColdEveryPeriod if params.pop("cold", False) else NonlinearMPC
        for name in names:
            sc = scenarios.load(name)
            plan = make(sc, **params)
            seconds = (
                None
                if periods is None
                else min(periods * sc.true_world.control_period, sc.true_world.horizon)
            )
            rollout = execute(TrueWorld(sc, seed=seed), plan, PerfectState(), horizon=seconds)
            info = rollout.info["plan_info"]
            iters = np.array(plan._iterations[0]) if plan._iterations[0] else np.zeros(1)
            cpu = _percentiles(plan.solve_cpu_times[0])
            rows.append(
                {
                    "variant": variant,
                    "scenario": name,
                    "periods": rollout.steps,
                    "cpu_median_ms": cpu["median_ms"],
                    "cpu_p95_ms": cpu["p95_ms"],
                    "iterations_mean": float(iters.mean()),
                    "iterations_p95": float(np.percentile(iters, 95)),
                    "iterations_max": int(iters.max()),
                    "fallbacks": info["fallbacks"],
                    "status": _status(rollout, seconds, sc),
                }
            )
    return {"periods": periods, "seed": seed, "rows": rows}


def _print_nmpc_options(section: dict[str, Any]) -> None:
    print(f"nmpc-options: {section['periods']} periods, TrueWorld seed {section['seed']}")
    print(
        f"  {'variant':<18} {'scenario':<11} {'cpu med':>8} {'cpu p95':>8} "
        f"{'iters':>6} {'p95':>5} {'max':>5} {'fb':>4}"
    )
    for r in section["rows"]:
        print(
            f"  {r['variant']:<18} {r['scenario']:<11} {r['cpu_median_ms']:6.1f}ms "
            f"{r['cpu_p95_ms']:6.1f}ms {r['iterations_mean']:6.1f} {r['iterations_p95']:5.0f} "
            f"{r['iterations_max']:5d} {r['fallbacks']:4d}  {r['status']}"
        )


IDENTIFY_CASES = (
    ("open-field", "wheel_radius_scale=0.8"),
    ("bug-trap", "mass_scale=1.3"),
    ("dubins-corridor", "wheel_radius_scale=0.8"),
    ("diff-drive-maze", "wheel_radius_scale=1.2"),
    ("canyon-landing", "mass_scale=1.3"),
)
"""(scenario, mismatch) of the identification section: a world f is wrong about."""


def bench_identify(
    cases: Sequence[tuple[str, str]] = IDENTIFY_CASES, *, repeats: int = 3, seed: int = 0
) -> dict[str, Any]:
    """The cost of one identification (:func:`wf_mujoco.sim.identify.identify` with its
    defaults: 3 exploratory rollouts of 8 s, then the fit) per (scenario, mismatch): the
    median over ``repeats`` of the wall time collecting and fitting, and the fitted
    values, against the cost of one control period of the MuJoCo world (the data's
    simulated seconds per wall second)."""
    from wf_mujoco.sim.identify import identify
    from wf_mujoco.sim.mismatch import MismatchSpec

    rows = []
    for name, mismatch in cases:
        sc = scenarios.load(name)
        spec = MismatchSpec.parse([mismatch])
        collect, fit = [], []
        for r in range(repeats):
            model = identify(sc, spec, rng=np.random.default_rng([seed, r]))
            collect.append(model.collect_seconds)
            fit.append(model.fit_seconds)
        rows.append(
            {
                "scenario": name,
                "mismatch": mismatch,
                "collect_s": float(np.median(collect)),
                "fit_s": float(np.median(fit)),
                "windows": int(model.samples),
                "residual_rms": float(model.residual_rms),
                "estimates": {k: float(v) for k, v in model.estimates.items()},
                "std": {k: float(v) for k, v in model.std.items()},
            }
        )
    return {"repeats": repeats, "rows": rows}


def _print_identify(section: dict[str, Any]) -> None:
    print(f"\nidentification (median of {section['repeats']}; 3 rollouts × 8 s, then the fit)")
    print(f"{'scenario':<16} {'world':<24} {'collect s':>9} {'fit s':>7} {'windows':>7}  fitted")
    for r in section["rows"]:
        fitted = ", ".join(f"{k} {v:.3f} ± {r['std'][k]:.3f}" for k, v in r["estimates"].items())
        print(
            f"{r['scenario']:<16} {r['mismatch']:<24} {r['collect_s']:>9.3f} "
            f"{r['fit_s']:>7.3f} {r['windows']:>7}  {fitted}"
        )


def bench_sampling(**kwargs: Any) -> dict[str, Any]:
    """``sampling``: :func:`bench_sampling_mpc.bench_sampling` (the plan's rollouts against
    raw ``mujoco.rollout`` on the same calls, and its closed-loop cost), the defaults."""
    return _sampling_script().bench_sampling(**kwargs)


def _print_sampling(section: dict[str, Any]) -> None:
    print("\nsampling-mpc (rollout rate against raw mujoco.rollout; closed-loop cost)")
    print(_sampling_script()._table(section))


def _sampling_script():
    # the sibling script, so that it still runs alone (python scripts/bench_sampling_mpc.py)
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().with_name("bench_sampling_mpc.py")
    spec = importlib.util.spec_from_file_location("bench_sampling_mpc", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SECTIONS = {
    "nmpc": (bench_nmpc, _print_nmpc),
    "sampling": (bench_sampling, _print_sampling),
    "nmpc-options": (bench_nmpc_options, _print_nmpc_options),
    "identify": (bench_identify, _print_identify),
}
"""Section name → (measure, print)."""

DEFAULT_SECTIONS = ("nmpc", "sampling", "identify")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--sections",
        nargs="+",
        default=list(DEFAULT_SECTIONS),
        choices=list(SECTIONS),
        help="sections (nmpc-options: solver variants, slower)",
    )
    parser.add_argument(
        "--scenarios", nargs="+", default=list(NMPC_SCENARIOS), help="scenario names (nmpc)"
    )
    parser.add_argument(
        "--periods", type=int, default=None, help="control periods at most (default: to the end)"
    )
    parser.add_argument("--horizon", type=int, default=20, help="N intervals (nmpc)")
    parser.add_argument("--dt", type=float, default=0.1, help="interval Δt [s] (nmpc)")
    parser.add_argument("--seed", type=int, default=0, help="the true worlds' seed")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.periods is not None and args.periods < 1:
        parser.error("--periods must be a whole number >= 1")
    out: dict[str, Any] = {"cpus": os.cpu_count(), "load_before": list(os.getloadavg())}
    if "nmpc" in args.sections:
        out["nmpc"] = bench_nmpc(
            args.scenarios, periods=args.periods, horizon=args.horizon, dt=args.dt, seed=args.seed
        )
    if "nmpc-options" in args.sections:
        out["nmpc-options"] = bench_nmpc_options(
            [n for n in args.scenarios if n in TARGETS] or args.scenarios[:1],
            periods=300 if args.periods is None else args.periods,
            seed=args.seed,
        )
    if "sampling" in args.sections:
        out["sampling"] = bench_sampling(seed=args.seed)
    if "identify" in args.sections:
        out["identify"] = bench_identify(seed=args.seed)
    out["load_after"] = list(os.getloadavg())
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(
        f"{out['cpus']} CPUs, load average {out['load_before'][0]:.2f} before, "
        f"{out['load_after'][0]:.2f} after"
    )
    for name in args.sections:
        SECTIONS[name][1](out[name])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
