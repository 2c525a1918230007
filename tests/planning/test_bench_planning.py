"""Smoke test of scripts/bench_planning.py: one seed, a tiny budget; OMPL parts skipped
when ompl is not installed. Also the OMPL benchmark log of planner runs, read by OMPL's
own parser (``ompl.tools.readBenchmarkLog``) and queried through every view it makes."""

from __future__ import annotations

import importlib.util
import json
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.planning.base import STATUSES, Budget, PlanningProblem
from wf_mujoco.planning.ompl_log import (
    RUN_PROPERTIES,
    cpu_info,
    experiment_properties,
    ompl_value,
    planner_block,
    property_value,
    read_with_ompl,
    run_record,
    sql_name,
    sql_type,
    token,
    write_planning_log,
)
from wf_mujoco.planning.registry import make_planner
from wf_mujoco.planning.rrt import RRT

ROOT = Path(__file__).resolve().parents[2]


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def bench():
    return _load(ROOT / "scripts" / "bench_planning.py", "bench_planning")


def planner_arena(log: Path) -> tuple[sqlite3.Connection, dict[str, list[sqlite3.Row]]]:
    """``log`` read by OMPL's own parser, with the views it computes (skip without ompl)."""
    pytest.importorskip("ompl.tools", reason="ompl is not installed (pip install ompl)")
    conn, got = read_with_ompl(log)
    views = {n for (n,) in conn.execute("SELECT name FROM sqlite_master WHERE type = 'view'")}
    assert views == {"bestPlannerConfigsPerExperiment", "bestPlannerConfigs"}
    return conn, got


def check_planning_log(
    log: Path, stats: dict[str, dict], *, budget: float, seeds: range
) -> sqlite3.Connection:
    """Every view and table of ``log`` works and agrees with the bench's ``stats``."""
    conn, got = planner_arena(log)
    (exp,) = got["experiments"]
    assert exp["timelimit"] == budget and exp["seed"] == str(seeds[0])
    assert exp["runcount"] == len(seeds) and exp["version"].startswith("wf_mujoco ")
    assert "cpu_count = " in exp["cpuinfo"] and exp["hostname"] and exp["date"]
    names = {p["id"]: p["name"] for p in got["plannerConfigs"]}
    solved = {k: round(s["success"] * s["runs"]) for k, s in stats.items()}
    assert {names[r["plannerid"]] for r in got["bestPlannerConfigs"]} == set(names.values())
    runs = {
        pid: conn.execute("SELECT * FROM runs WHERE plannerid = ? ORDER BY id", (pid,)).fetchall()
        for pid in names
    }
    for pid, name in names.items():
        assert [r["seed"] for r in runs[pid]] == list(seeds)
        assert sum(r["solved"] for r in runs[pid]) == solved[name.removeprefix("wf_mujoco-")]
        assert all(r["time"] is not None and r["time"] > 0 for r in runs[pid])
    for view in ("bestPlannerConfigs", "bestPlannerConfigsPerExperiment"):
        assert len(got[view]) == len(names)
        for r in got[view]:
            label = names[r["plannerid"]].removeprefix("wf_mujoco-")
            assert r["avg_solved"] == pytest.approx(solved[label] / stats[label]["runs"])
            times = [run["time"] for run in runs[r["plannerid"]]]
            assert r["avg_total_time"] == pytest.approx(sum(times) / len(times))
    assert {r["description"] for r in got["enums"]} == set(STATUSES)
    assert got["progress"] == []  # no planner here reports progress
    return conn


def test_bench_without_ompl(bench, capsys, tmp_path):
    args = [
        "--seeds",
        "1",
        "--budget",
        "0.5",
        "--problems",
        "dubins-corridor",
        "--no-ompl",
        "--quiet",
    ]
    out = bench.main([*args, "--json", "--ompl-log", str(tmp_path)])
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(out))
    p = out["problems"]["dubins-corridor"]
    assert set(p["planners"]) == {"rrt", "birrt", "sst"} and p["ratio"] is None
    for s in p["planners"].values():
        assert s["runs"] == 1 and 0.0 <= s["success"] <= 1.0
    check_planning_log(
        tmp_path / "dubins-corridor.log", p["planners"], budget=0.5, seeds=range(0, 1)
    )
    bench.main(args)
    assert "dubins-corridor (dubins)" in capsys.readouterr().out


def test_bench_with_ompl(bench, capsys, tmp_path):
    pytest.importorskip("ompl")
    args = ["--seeds", "2", "--seed", "4", "--budget", "0.5", "--problems", "bug-trap"]
    args += ["--planners", "rrt", "--ompl-planners", "RRT", "--ompl-log", str(tmp_path)]
    out = bench.main([*args, "--json"])
    capsys.readouterr()
    p = out["problems"]["bug-trap"]
    assert set(p["planners"]) == {"rrt", "ompl-RRT"} and p["ompl_best"] == "ompl-RRT"
    conn = check_planning_log(
        tmp_path / "bug-trap.log", p["planners"], budget=0.5, seeds=range(4, 6)
    )
    names = {r["name"] for r in conn.execute("SELECT name FROM plannerConfigs")}
    assert names == {"wf_mujoco-rrt", "ompl-RRT"}
    (ompl_seed,) = conn.execute("SELECT ompl_rng_seed FROM experiments").fetchone()
    assert ompl_seed == 5  # OMPL's global RNG, seeded once with --seed + 1


def test_second_order_car_model(bench):
    sys_ = bench.SecondOrderCar()
    rng = np.random.default_rng(0)
    x = sys_.sample_states(rng, 5, lower=-3, upper=3)
    u = sys_.sample_actions(rng, 5)
    for xi, ui in zip(x, u, strict=True):
        np.testing.assert_allclose(sys_.f_casadi(xi, ui).full().ravel(), sys_.f(xi, ui))
    sc = bench.scenario("second-order-car")
    problem = PlanningProblem.from_scenario(sc)
    assert problem.start.shape == (5,) and sc.checker.is_free(sc.start)


def test_planning_log_parses_back(tmp_path):
    sc = _load(ROOT / "scripts" / "bench_planning.py", "bench_planning_2").scenario(
        "dubins-corridor"
    )
    problem = PlanningProblem.from_scenario(sc)
    # iteration budgets, so what is solved does not depend on the machine's speed
    sol = make_planner("rrt").solve(
        problem, Budget(math.inf, iterations=20_000), np.random.default_rng(0)
    )
    failed = make_planner("rrt").solve(
        problem, Budget(math.inf, iterations=1), np.random.default_rng(1)
    )
    assert sol.solved and not failed.solved
    runs = {
        "wf_mujoco rrt": [run_record(sol, seed=0), run_record(failed, time=0.25, seed=1)],
        "other": [{"status": "budget-exhausted", "seed": 2}],  # no time: charged the limit
    }
    path = write_planning_log(
        tmp_path / "x.log", "dubins corridor", runs, time_limit=10.0, seed=3,
        experiment_info={"problem": "dubins-corridor", "runs": 2},
        cpu=cpu_info({"cpu": "a  b", "cpu_count": 2}),
    )  # fmt: skip
    conn, got = planner_arena(path)
    (exp,) = got["experiments"]
    assert exp["name"] == "dubins_corridor" and exp["seed"] == "3" and exp["runcount"] == 2
    assert exp["timelimit"] == 10.0 and exp["cpuinfo"] == "cpu = a b\ncpu_count = 2\n"
    assert (exp["problem"], exp["runs"]) == ("dubins-corridor", 2)
    assert exp["totaltime"] == pytest.approx(sol.stats.time + 0.25 + 10.0)
    assert [(r["name"], r["value"], r["description"]) for r in got["enums"]] == [
        ("status", i, s) for i, s in enumerate(STATUSES)
    ]
    columns = {c["name"]: c["type"] for c in conn.execute("PRAGMA table_info(runs)")}
    assert {k: v for k, v in columns.items() if k not in ("id", "experimentid", "plannerid")} == {
        p.replace(" ", "_"): t for p, t in RUN_PROPERTIES
    }
    names = {r["id"]: r["name"] for r in got["plannerConfigs"]}
    assert sorted(names.values()) == ["other", "wf_mujoco rrt"]
    ok, bad, other = got["runs"]
    assert ok["solved"] == 1 and STATUSES[ok["status"]] == "solved" and ok["seed"] == 0
    assert ok["solution_cost"] == pytest.approx(sol.cost) and ok["graph_states"] == sol.stats.nodes
    assert bad["solved"] == 0 and bad["solution_cost"] is None and bad["time"] == 0.25
    assert math.isclose(ok["time"], sol.stats.time) and bad["seed"] == 1
    assert (other["solved"], other["time"], other["seed"]) == (0, 10.0, 2)
    best = {names[r["plannerid"]]: r for r in got["bestPlannerConfigs"]}
    assert best["wf_mujoco rrt"]["avg_solved"] == 0.5 and best["other"]["avg_solved"] == 0
    assert best["wf_mujoco rrt"]["avg_total_time"] == pytest.approx((sol.stats.time + 0.25) / 2)
    assert best["other"]["avg_total_time"] == 10.0
    assert len(got["bestPlannerConfigsPerExperiment"]) == 2
    with pytest.raises(ValueError, match="no runs"):
        write_planning_log(tmp_path / "y.log", "e", {}, time_limit=1.0)


def test_ompl_log_format_helpers():
    """The value formats both OMPL writers (planner runs and suites) share."""
    assert [ompl_value(v) for v in (None, True, 0.1, math.inf, math.nan, 3)] == [
        "", "1", "0.1", "", "", "3",
    ]  # fmt: skip
    assert sql_name("suite seed") == "suite_seed" and sql_name("9 lives") == "p_9_lives"
    assert [sql_type(v) for v in (True, np.int64(1), 1.5, "x")] == [
        "BOOLEAN", "INTEGER", "REAL", "TEXT",
    ]  # fmt: skip
    assert property_value("a = b\n c") == "a=b c" and property_value("") == "none"
    assert token("my host") == "my_host" and token("") == "NO_NAME"
    assert experiment_properties({"a b": 1}) == {"a_b": 1}
    with pytest.raises(ValueError, match=r"seed clash.*rename them!"):
        experiment_properties({"seed": 1}, hint="!")
    assert planner_block("p", {"k": True}, (("x", "REAL"), ("n", "INTEGER")), [[0.5, None]]) == [
        "p", "1 common properties", "k = 1", "2 properties for each run", "x REAL",
        "n INTEGER", "1 runs", "0.5; ; ", ".",
    ]  # fmt: skip


def test_fig08_edges_end_at_their_vertices():
    fig08 = _load(ROOT / "scripts" / "fig08_rrt.py", "fig08_rrt")
    sc = scenarios.load("dubins-corridor")
    sol = RRT(keep_tree=True).solve(
        PlanningProblem.from_scenario(sc), Budget(math.inf, iterations=64), np.random.default_rng(0)
    )
    tree = sol.stats.extra["tree"]
    curves = fig08.edge_curves(sc.system, tree, tree.size)
    assert curves.shape[0] == tree.size - 1
    np.testing.assert_allclose(curves[:, 0], tree.states[tree.parent[1:]])
    np.testing.assert_allclose(curves[:, -1], tree.states[1:], atol=1e-9)
