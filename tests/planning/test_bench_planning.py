"""Smoke test of scripts/bench_planning.py: one seed, a tiny budget; OMPL parts skipped
when ompl is not installed. Also the OMPL benchmark log of planner runs."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.planning.base import STATUSES, Budget, PlanningProblem
from wf_mujoco.planning.ompl_log import (
    RUN_PROPERTIES,
    experiment_properties,
    ompl_value,
    planner_block,
    property_value,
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


@pytest.fixture(scope="module")
def read_log():
    """The parser of ``ompl_benchmark_statistics.py`` kept in the report tests."""
    return _load(
        ROOT / "tests" / "evaluation" / "test_report.py", "_report_tests"
    ).read_benchmark_log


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
    assert (tmp_path / "dubins-corridor.log").exists()
    bench.main(args)
    assert "dubins-corridor (dubins)" in capsys.readouterr().out


def test_bench_with_ompl(bench, capsys, tmp_path, read_log):
    pytest.importorskip("ompl")
    args = ["--seeds", "1", "--budget", "0.5", "--problems", "bug-trap", "--planners", "rrt"]
    out = bench.main([*args, "--ompl-planners", "RRT", "--ompl-log", str(tmp_path), "--json"])
    capsys.readouterr()
    p = out["problems"]["bug-trap"]
    assert set(p["planners"]) == {"rrt", "ompl-RRT"} and p["ompl_best"] == "ompl-RRT"
    log = read_log(tmp_path / "bug-trap.log")
    names = {q["name"] for q in log["planners"]}
    assert names == {"wf_mujoco-rrt", "ompl-RRT"}
    for planner in log["planners"]:
        assert len(planner["runs"]) == 1 and planner["runs"][0]["time"] > 0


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


def test_planning_log_parses_back(read_log, tmp_path):
    sc = _load(ROOT / "scripts" / "bench_planning.py", "bench_planning_2").scenario(
        "dubins-corridor"
    )
    sol = make_planner("rrt").solve(
        PlanningProblem.from_scenario(sc), Budget(time=10), np.random.default_rng(0)
    )
    failed = make_planner("rrt").solve(
        PlanningProblem.from_scenario(sc), Budget(time=10, iterations=1), np.random.default_rng(0)
    )
    runs = {"wf_mujoco rrt": [run_record(sol), run_record(failed, time=0.25)]}
    path = write_planning_log(
        tmp_path / "x.log", "dubins corridor", runs, time_limit=10.0, seed=3,
        experiment_info={"problem": "dubins-corridor", "runs": 2},
    )  # fmt: skip
    log = read_log(path)
    assert log["experiment"]["name"] == "dubins_corridor" and log["experiment"]["seed"] == "3"
    assert log["experiment"]["timelimit"] == 10.0 and log["enums"] == {"status": list(STATUSES)}
    (planner,) = log["planners"]
    assert planner["name"] == "wf_mujoco rrt"
    assert planner["types"] == {p.replace(" ", "_"): t for p, t in RUN_PROPERTIES}
    ok, bad = planner["runs"]
    assert ok["solved"] == 1 and STATUSES[ok["status"]] == "solved"
    assert ok["solution_cost"] == pytest.approx(sol.cost) and ok["graph_states"] == sol.stats.nodes
    assert bad["solved"] == 0 and bad["solution_cost"] is None and bad["time"] == 0.25
    assert math.isclose(ok["time"], sol.stats.time)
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
        PlanningProblem.from_scenario(sc), Budget(time=10, iterations=64), np.random.default_rng(0)
    )
    tree = sol.stats.extra["tree"]
    curves = fig08.edge_curves(sc.system, tree, tree.size)
    assert curves.shape[0] == tree.size - 1
    np.testing.assert_allclose(curves[:, 0], tree.states[tree.parent[1:]])
    np.testing.assert_allclose(curves[:, -1], tree.states[1:], atol=1e-9)
