"""Benchmark our kinodynamic planners against OMPL's control planners on the same f.

Problems: a simple car in the serpentine maze (``diff-drive-maze`` with its robot
replaced by a small simple car), the Dubins car in ``dubins-corridor``, the double
integrator in ``bug-trap``, and a second-order car (speed and steering as states, driven
by acceleration and steering rate) in ``open-field``. Ours: ``rrt``, ``birrt``, ``sst``
from :mod:`wf_mujoco.planning.registry`. OMPL 2 (``ompl.control``): RRT, KPIECE1 and
EST on a Python state propagator that calls the same ``system.step`` and a validity
checker that calls the same collision checker; OMPL checks states every propagation
step, which is set to the spacing our incremental simulator checks at, and its longest
control duration equals ours. Both stop at the first solution.

For each problem and planner: success within the budget, median time to the first
solution (an unsolved run counts as the whole budget, as in Planner Arena), median cost
(duration [s]) of the solved runs, and the ratio of our best median time to OMPL's best
(the goal of issue 6: ≤ 0.5 with a success rate at least OMPL's).

    python scripts/bench_planning.py --seeds 30 --budget 10
    python scripts/bench_planning.py --seeds 5 --budget 5 --json --ompl-log logs/
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from wf_mujoco import scenarios, systems
from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import GoalRegion
from wf_mujoco.planning.base import Budget, PlanningProblem, replay
from wf_mujoco.planning.ompl_log import cpu_info, run_record, write_planning_log
from wf_mujoco.planning.registry import make_planner
from wf_mujoco.planning.rrt import StateSampler
from wf_mujoco.systems.base import Ops, System

PROBLEMS = ("car-maze", "dubins-corridor", "bug-trap", "second-order-car")
OURS = ("rrt", "birrt", "sst")
OMPL_PLANNERS = ("RRT", "KPIECE1", "EST")


class SecondOrderCar(System):
    """Second-order car: x = (x, y, θ, v, φ) (m, m, rad, m/s, rad), u = (a, ω) (m/s², rad/s).

    ẋ = v cos θ, ẏ = v sin θ, θ̇ = (v / L) tan φ, v̇ = a, φ̇ = ω, with v and φ bounded as
    states. RK4 step. U_d = {−a_max, 0, a_max} × {−ω_max, 0, ω_max}.
    """

    name = "second-order-car"
    max_rk4_step = 0.05

    def __init__(
        self,
        wheelbase: float = 1.0,
        phi_max: float = 0.6,
        speed_min: float = -0.5,
        speed_max: float = 2.0,
        accel_max: float = 1.0,
        steer_rate_max: float = 1.0,
    ):
        self.wheelbase, self.phi_max = wheelbase, phi_max
        a, w = accel_max, steer_rate_max
        super().__init__(
            state_names=("x", "y", "theta", "v", "phi"),
            action_names=("a", "omega"),
            state_lower=(-np.inf, -np.inf, -np.pi, speed_min, -phi_max),
            state_upper=(np.inf, np.inf, np.pi, speed_max, phi_max),
            action_lower=(-a, -w),
            action_upper=(a, w),
            config_indices=(0, 1, 2),
            angle_indices=(2,),
            heading_index=2,
            action_set=[(p, q) for p in (-a, 0.0, a) for q in (-w, 0.0, w)],
            params={"wheelbase": wheelbase, "phi_max": phi_max, "accel_max": a},
        )

    @property
    def turning_radius(self) -> float:
        """Minimum turning radius L / tan φmax [m]."""
        return self.wheelbase / math.tan(self.phi_max)

    def _dynamics(self, x: list[Any], u: list[Any], ops: Ops) -> list[Any]:
        _, _, theta, v, phi = x
        return [v * ops.cos(theta), v * ops.sin(theta), v / self.wheelbase * ops.tan(phi), *u]


def scenario(name: str):
    """The benchmark problem ``name`` as a Scenario."""
    if name == "car-maze":
        sc = scenarios.load("diff-drive-maze")
        car = systems.make("simple-car", wheelbase=0.2, phi_max=0.6, speed_min=-0.5, speed_max=0.5)
        return dataclasses.replace(sc, name="car-maze", system=car)
    if name == "second-order-car":
        sc = scenarios.load("open-field")
        goal = GoalRegion(
            np.array([26.0, 26.0, math.pi / 2, 0.0, 0.0]),
            np.array([1.0, 1.0, 0.5, np.inf, np.inf]),
            (2,),
        )
        return dataclasses.replace(
            sc,
            name="second-order-car",
            system=SecondOrderCar(),
            start=np.array([3.0, 3.0, 0.0, 0.0, 0.0]),
            goal=goal,
        )
    return scenarios.load(name)


# --- ours ------------------------------------------------------------------------------


def run_ours(sc, planner: str, seed: int, budget: float) -> dict:
    """One run of our planner; the solution is replayed and checked."""
    problem = PlanningProblem.from_scenario(sc)
    t = time.perf_counter()
    sol = make_planner(planner).solve(problem, Budget(time=budget), np.random.default_rng(seed))
    wall = time.perf_counter() - t
    if sol.solved:
        again = sol.resimulate(sc.system)
        assert np.abs(again - sol.states).max() <= 1e-9 and sc.goal.contains(again[-1])
    rec = run_record(sol, time=wall)
    rec["time to first solution"] = sol.stats.time_to_first
    return rec


# --- OMPL ------------------------------------------------------------------------------


class _OmplSetup:
    """OMPL's control space information for a problem, calling our step and checker."""

    def __init__(self, sc, problem: PlanningProblem, steps: int, rng: np.random.Generator):
        from ompl import base as ob
        from ompl import control as oc

        self.ob, self.oc = ob, oc
        sys_, model = sc.system, problem.model
        n = sys_.state_dim
        box = StateSampler(problem)
        b = sc.workspace.bounds
        if sys_.angle_indices == (2,) and sys_.config_indices[:3] == (0, 1, 2):
            se2 = ob.SE2StateSpace()
            rb = ob.RealVectorBounds(2)
            for i in range(2):
                rb.setLow(i, b[i])
                rb.setHigh(i, b[i + 2])
            se2.setBounds(rb)
            if n == 3:
                space = se2
                self.get = lambda s: np.array([s.getX(), s.getY(), s.getYaw()])
                self.put = _put_se2
            else:
                rest = ob.RealVectorStateSpace(n - 3)
                rest.setBounds(_bounds(ob, box.lower[3:], box.upper[3:]))
                space = ob.CompoundStateSpace()
                space.addSubspace(se2, 1.0)
                space.addSubspace(rest, 1.0)
                space.registerDefaultProjection(ob.SubspaceProjectionEvaluator(space, 0))
                k = n - 3
                self.get = lambda s: np.array(
                    [s[0].getX(), s[0].getY(), s[0].getYaw(), *(s[1][i] for i in range(k))]
                )
                self.put = lambda s, x: _put_compound(s, x, k)
        elif not sys_.angle_indices:
            space = ob.RealVectorStateSpace(n)
            space.setBounds(_bounds(ob, box.lower, box.upper))
            self.get = lambda s: np.array([s[i] for i in range(n)])
            self.put = lambda s, x: _put_vector(s, x, n)
        else:
            raise ConfigError(
                f"the OMPL side of the bench has no state space for {sys_.name!r} (angles "
                "only as the heading of an (x, y, θ, ...) state); pass --no-ompl"
            )
        m = sys_.action_dim
        controls = oc.RealVectorControlSpace(space, m)
        controls.setBounds(_bounds(ob, sys_.action_lower, sys_.action_upper))
        si = oc.SpaceInformation(space, controls)
        get, put = self.get, self.put

        def propagate(s, c, duration, result):
            u = np.array([c[j] for j in range(m)])
            put(result, sys_.step(get(s), u, duration))

        si.setStatePropagator(propagate)
        si.setStateValidityChecker(lambda s: bool(model.valid(get(s))))
        # check states at the spacing our incremental simulator checks at
        probe = model.propagate(
            np.repeat(problem.start[None], 64, axis=0), sys_.sample_actions(rng, 64)
        )
        pieces = probe.samples.shape[1] - 1
        si.setPropagationStepSize(model.dt / pieces)
        si.setMinMaxControlDuration(1, steps * pieces)
        si.setup()
        self.si, self.space, self.model, self.system = si, space, model, sys_
        self.problem, self.box = problem, box

    def goal(self, rng: np.random.Generator):
        ob, goal, box = self.ob, self.problem.goal, self.box
        get, put = self.get, self.put

        class Goal(ob.GoalSampleableRegion):
            def __init__(self, si):
                super().__init__(si)
                self.setThreshold(1e-12)

            def distanceGoal(self, s):
                return max(0.0, float(goal.distance(get(s))) - 1.0)

            def sampleGoal(self, s):
                put(s, box.sample_goal(rng, 1)[0])

            def maxSampleCount(self):
                return 1 << 30

        return Goal(self.si)


def _bounds(ob, lo, hi):
    rb = ob.RealVectorBounds(len(lo))
    for i, (a, b) in enumerate(zip(lo, hi, strict=True)):
        rb.setLow(i, float(a))
        rb.setHigh(i, float(b))
    return rb


def _put_se2(s, x):
    s.setX(float(x[0]))
    s.setY(float(x[1]))
    s.setYaw(float(x[2]))


def _put_compound(s, x, k):
    _put_se2(s[0], x)
    for i in range(k):
        s[1][i] = float(x[3 + i])


def _put_vector(s, x, n):
    for i in range(n):
        s[i] = float(x[i])


def run_ompl(sc, planner: str, seed: int, budget: float, steps: int = 4) -> dict:
    """One run of OMPL's ``planner``; its path is replayed through ``system.step``."""
    rng = np.random.default_rng(seed)
    problem = PlanningProblem.from_scenario(sc)
    setup = _OmplSetup(sc, problem, steps, rng)
    ob, oc, si = setup.ob, setup.oc, setup.si
    pdef = ob.ProblemDefinition(si)
    start = si.allocState()
    setup.put(start, problem.start)
    pdef.addStartState(start)
    goal = setup.goal(rng)
    pdef.setGoal(goal)
    p = getattr(oc, planner)(si)
    p.setProblemDefinition(pdef)
    p.setup()
    checks0 = problem.model.collision_checks
    t = time.perf_counter()
    status = p.solve(ob.timedPlannerTerminationCondition(float(budget)))
    wall = time.perf_counter() - t
    solved = bool(pdef.hasExactSolution())
    cost = segments = None
    if solved:
        path = pdef.getSolutionPath()
        k = path.getControlCount()
        m = sc.system.action_dim
        u = np.array([[path.getControl(i)[j] for j in range(m)] for i in range(k)])
        d = np.array([path.getControlDuration(i) for i in range(k)])
        end = replay(sc.system, problem.start, u, d)[-1]
        solved = bool(sc.goal.contains(end))
        cost, segments = float(d.sum()), k
    data = ob.PlannerData(si)
    p.getPlannerData(data)
    return {
        "time": wall,
        "solved": solved,
        "status": "solved" if solved else "budget-exhausted",
        "ompl status": str(status),
        "time to first solution": wall if solved else None,
        "solution cost": cost,
        "solution segments": segments,
        "graph states": data.numVertices(),
        "iterations": None,
        "collision checks": problem.model.collision_checks - checks0,
    }


# --- summary ---------------------------------------------------------------------------


def summarise(runs: list[dict], budget: float) -> dict:
    """Success rate, median time to first solution and median cost of the solved runs.

    An unsolved run counts as the whole budget (as in Planner Arena), so a median over
    failures is a lower bound on the true time and a ratio against it an upper bound.
    """
    times = [r["time to first solution"] if r["solved"] else budget for r in runs]
    costs = [r["solution cost"] for r in runs if r["solved"]]
    return {
        "runs": len(runs),
        "success": sum(r["solved"] for r in runs) / max(1, len(runs)),
        "median_time": float(np.median(times)) if times else None,
        "median_time_solved": float(
            np.median([r["time to first solution"] for r in runs if r["solved"]])
        )
        if costs
        else None,
        "median_cost": float(np.median(costs)) if costs else None,
    }


def _best(stats: dict[str, dict]) -> tuple[str | None, dict | None]:
    """The planner with the least median time (then the highest success)."""
    if not stats:
        return None, None
    key = min(
        stats,
        key=lambda k: (
            stats[k]["median_time"] if stats[k]["median_time"] is not None else math.inf,
            -stats[k]["success"],
        ),
    )
    return key, stats[key]


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=30, help="runs per problem and planner")
    parser.add_argument("--budget", type=float, default=10.0, help="seconds per run")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    parser.add_argument("--problems", nargs="+", default=list(PROBLEMS), choices=PROBLEMS)
    parser.add_argument("--planners", nargs="+", default=list(OURS), help="our planners")
    parser.add_argument("--ompl-planners", nargs="+", default=list(OMPL_PLANNERS))
    parser.add_argument("--no-ompl", action="store_true", help="skip OMPL")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--ompl-log", metavar="DIR", help="write OMPL benchmark logs here")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)

    use_ompl = not args.no_ompl and bool(args.ompl_planners)
    if use_ompl:
        try:
            from ompl import util as ou
        except ImportError:
            print("ompl is not installed; skipping OMPL (pip install ompl)", file=sys.stderr)
            use_ompl = False
        else:
            ou.setLogLevel(ou.LOG_ERROR)
            ou.RNG.setSeed(args.seed + 1)
    seeds = range(args.seed, args.seed + args.seeds)
    out: dict[str, Any] = {"seeds": args.seeds, "budget": args.budget, "problems": {}}
    for name in args.problems:
        sc = scenario(name)
        ompl_names = [f"ompl-{p}" for p in args.ompl_planners] if use_ompl else []
        runs: dict[str, list[dict]] = {k: [] for k in (*args.planners, *ompl_names)}
        todo = [(s, p) for s in seeds for p in runs]  # interleaved: load changes hit all
        for s, label in tqdm(todo, desc=name, file=sys.stderr, disable=args.quiet):
            if label in args.planners:
                runs[label].append(run_ours(sc, label, s, args.budget))
            else:
                runs[label].append(run_ompl(sc, label.removeprefix("ompl-"), s, args.budget))
        stats = {k: summarise(v, args.budget) for k, v in runs.items()}
        ours_best, ours = _best({k: stats[k] for k in args.planners})
        ompl_best, theirs = _best({k: stats[k] for k in ompl_names})
        ratio = None
        if ours and theirs:
            ratio = ours["median_time"] / theirs["median_time"]
        out["problems"][name] = {
            "system": sc.system.name,
            "planners": stats,
            "ours_best": ours_best,
            "ompl_best": ompl_best,
            "ratio": ratio,
            "goal_met": None
            if ratio is None or theirs is None
            else bool(ratio <= 0.5 and ours["success"] >= theirs["success"]),
        }
        if args.ompl_log:
            # a planner's runs are in seed order; OMPL's own sampler has one global seed
            write_planning_log(
                Path(args.ompl_log) / f"{name}.log",
                name,
                {
                    f"wf_mujoco-{k}" if k in args.planners else k: [
                        {**r, "seed": s} for r, s in zip(v, seeds, strict=True)
                    ]
                    for k, v in runs.items()
                },
                time_limit=args.budget,
                seed=args.seed,
                experiment_info={
                    "problem": name,
                    "system": sc.system.name,
                    "runs": args.seeds,
                    **({"ompl_rng_seed": args.seed + 1} if use_ompl else {}),
                },
                cpu=cpu_info(),
            )
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        _table(out)
    return out


def _table(out: dict) -> None:
    f = _fmt
    print(
        f"{out['seeds']} seeds, {out['budget']:g} s budget; time = median to first solution "
        "(unsolved = budget); cost = median duration of solved runs"
    )
    for name, p in out["problems"].items():
        print(f"\n{name} ({p['system']})")
        print(f"  {'planner':14s} {'success':>8s} {'time [s]':>9s} {'cost [s]':>9s}")
        for k, s in p["planners"].items():
            line = f"{f(s['success'], '.0%'):>8s} {f(s['median_time']):>9s}"
            print(f"  {k:14s} {line} {f(s['median_cost']):>9s}")
        if p["ratio"] is not None:
            print(
                f"  ours best {p['ours_best']} / OMPL best {p['ompl_best']}: "
                f"time ratio {p['ratio']:.3f}, goal (≤ 0.5, success ≥) "
                f"{'met' if p['goal_met'] else 'NOT met'}"
            )


def _fmt(v, spec: str = ".3g") -> str:
    return "∞" if v is None else format(v, spec)


if __name__ == "__main__":
    main()
    if "ompl" in sys.modules:  # OMPL's nanobind bindings list "leaked" objects at exit
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
