"""The report of a stored suite: the worst rollouts re-simulate exactly from their seeds,
and its OMPL benchmark log is read by OMPL's own parser (``ompl.tools.readBenchmarkLog``)
with every view it makes working."""

from __future__ import annotations

import math
import re
import sqlite3
from pathlib import Path

import pytest

from wf_mujoco.evaluation.records import STATUSES
from wf_mujoco.evaluation.report import OMPL_RUN_PROPERTIES, write_ompl_benchmark_log
from wf_mujoco.evaluation.reporting import pick_videos, report_suite
from wf_mujoco.evaluation.resim import resimulate
from wf_mujoco.evaluation.runner import run_suite
from wf_mujoco.evaluation.spec import load_suite_text
from wf_mujoco.evaluation.store import ResultStore
from wf_mujoco.planning.ompl_log import read_with_ompl

SUITE = """\
name = "rep"
seed = 2
rollouts = 3
batch = 3
horizon = 25.0
scenarios = ["bug-trap"]
filters = ["auto"]
[[plans]]
name = "tracker"
[[plans]]
name = "open-loop"
[[sweeps]]
mismatch = "mass_scale"
distribution = "uniform"
magnitudes = [0.5]
"""


@pytest.fixture(scope="module")
def suite_db(tmp_path_factory):
    db = tmp_path_factory.mktemp("suite") / "r.db"
    run_suite(load_suite_text(SUITE, origin="rep.toml"), db, progress=False)
    return db


def planner_arena(log: Path) -> tuple[sqlite3.Connection, dict[str, list[sqlite3.Row]]]:
    """``log`` read by OMPL's own parser, with the views it computes (skip without ompl)."""
    pytest.importorskip("ompl.tools", reason="ompl is not installed (pip install ompl)")
    conn, got = read_with_ompl(log)
    views = {n for (n,) in conn.execute("SELECT name FROM sqlite_master WHERE type = 'view'")}
    assert views == {"bestPlannerConfigsPerExperiment", "bestPlannerConfigs"}
    return conn, got


def test_worst_rollouts_reproduce_and_the_report_is_written(suite_db, tmp_path):
    spec = load_suite_text(SUITE, origin="rep.toml")
    with ResultStore(suite_db) as store:
        rows = store.rows()
        chosen = pick_videos(rows)
        assert set(chosen) == {
            f"bug-trap {p} {k}" for p in ("tracker", "open-loop") for k in ("worst", "typical")
        }
        worst = chosen["bug-trap open-loop worst"]
        assert worst["final_error"] == max(
            r["final_error"] for r in rows if r["plan"] == "open-loop"
        )
        run, same = resimulate(spec, worst)
        assert same and run.rollout.status == worst["outcome"]
        files = report_suite(store, tmp_path / "report", videos=False, ompl=tmp_path / "b.log")
    assert (tmp_path / "report" / "summary.md").read_text().count("bug-trap") >= 2
    assert files["ompl"].read_text().startswith("wf_mujoco version")


def test_suite_ompl_log_works_in_every_planner_arena_view(suite_db, tmp_path):
    spec = load_suite_text(SUITE, origin="rep.toml")
    dt = spec.scenario("bug-trap").true_world.control_period
    with ResultStore(suite_db) as store:
        rows, info = store.rows(), store.suite_info()
        log = report_suite(store, tmp_path / "report", videos=False, ompl=tmp_path / "b.log")
    conn, got = planner_arena(log["ompl"])

    (exp,) = got["experiments"]
    assert exp["timelimit"] == spec.horizon == 25.0  # the budget, not the slowest success
    assert exp["seed"] == str(spec.seed) and exp["runcount"] == spec.rollouts
    assert exp["setup"] == info["spec_text"] and exp["version"].startswith("wf_mujoco ")
    assert exp["hostname"] == info["machine"]["hostname"]
    assert f"cpu_count = {info['machine']['cpu_count']}" in exp["cpuinfo"]
    assert exp["date"] == info["created"][:19].replace("T", " ")
    assert exp["totaltime"] == pytest.approx(sum(r["wall_time"] for r in rows))
    assert [(e["value"], e["description"]) for e in got["enums"]] == list(enumerate(STATUSES))
    assert got["progress"] == []  # a rollout has no progress properties

    columns = {c["name"]: c["type"] for c in conn.execute("PRAGMA table_info(runs)")}
    assert {k: v for k, v in columns.items() if k not in ("id", "experimentid", "plannerid")} == {
        p: t for p, t in OMPL_RUN_PROPERTIES
    }
    planners = {p["id"]: dict(s.split(" = ") for s in p["settings"].split("\n;") if s)
                for p in got["plannerConfigs"]}  # fmt: skip
    assert sorted(p["plan"] for p in planners.values()) == ["open-loop", "tracker"]
    cells = {}
    for row in rows:
        cells.setdefault(row["plan"], []).append(row)
    runs = {}
    for run in got["runs"]:
        runs.setdefault(planners[run["plannerid"]]["plan"], []).append(run)
    assert sum(not r["success"] for r in rows) > 0  # a failure, whose time is charged
    for plan, cell in cells.items():
        cell = sorted(cell, key=lambda r: r["index"])
        got_runs = runs[plan]
        assert sum(r["solved"] for r in got_runs) == sum(r["success"] == 1.0 for r in cell)
        assert [r["seed"] for r in got_runs] == [r["seed"] for r in cell]
        for run, row in zip(got_runs, cell, strict=True):
            cell_of = next(c for c in spec.cells() if c.key == row["cell"])
            assert run["seed"] == spec.seed_of(cell_of, row["index"])
            assert run["time"] is not None and STATUSES[run["status"]] == row["status"]
            if row["success"] == 1.0:
                assert run["solved"] == 1 and run["time"] == row["time_to_goal"]
            else:  # the time it ran, as OMPL records a failed run's time
                assert run["solved"] == 0 and run["time"] == pytest.approx(row["steps"] * dt)
                assert run["time"] <= spec.horizon + dt

    for view in ("bestPlannerConfigs", "bestPlannerConfigsPerExperiment"):
        assert len(got[view]) == len(cells)
        for r in got[view]:
            plan = planners[r["plannerid"]]["plan"]
            ok = [row["success"] == 1.0 for row in cells[plan]]
            assert r["avg_solved"] == pytest.approx(sum(ok) / len(ok))
            times = [run["time"] for run in runs[plan]]
            assert r["avg_total_time"] == pytest.approx(sum(times) / len(times))


def test_a_rollout_that_raised_is_charged_its_scenarios_horizon(suite_db, tmp_path):
    with ResultStore(suite_db) as store:
        rows = store.rows()
    rows[0] |= {m: math.nan for m in ("success", "time_to_goal", "final_error")}
    rows[0] |= {"status": "error", "outcome": "error", "steps": 0}
    other = {**rows[1], "scenario": "corridor", "cell": "corridor|x", "success": 0.0}
    log = write_ompl_benchmark_log(
        [*rows, other],
        tmp_path / "b.log",
        suite_name="rep",
        control_period={"bug-trap": 0.05, "corridor": 0.1},
        horizon={"bug-trap": 25.0, "corridor": 40.0},
        seed=2,
    )
    _, got = planner_arena(log)
    (exp,) = got["experiments"]
    assert exp["timelimit"] == 40.0 and exp["cpuinfo"] is None  # no machine given
    by_seed = {(r["seed"], r["plannerid"]): r for r in got["runs"]}
    names = {p["id"]: p["name"] for p in got["plannerConfigs"]}
    raised = next(r for (s, _), r in by_seed.items() if s == rows[0]["seed"])
    assert STATUSES[raised["status"]] == "error" and raised["time"] == 25.0
    (moved,) = [r for r in got["runs"] if names[r["plannerid"]].startswith("corridor ")]
    assert moved["solved"] == 0 and moved["time"] == pytest.approx(other["steps"] * 0.1)
    assert all(r["time"] is not None for r in got["runs"])
    assert len(got["bestPlannerConfigs"]) == len(names) == 3


HOSTILE_SUITE = """\
name = "hostile"
seed = 1
rollouts = 1
batch = 1
horizon = 1.0
scenarios = ["open-field"]
filters = ["perfect"]
[[plans]]
name = "open-loop"
label = "x /../../../../{escape}/pwned"
[[plans]]
name = "tracker"
label = "<script>alert(1)</script>"
[[sweeps]]
mismatch = "mass_scale"
distribution = "uniform"
magnitudes = [0.0]
"""
"""A suite whose plan labels climb out of the report and carry HTML; ``{escape}`` makes
the climb land inside the test's directory, where the test can see it."""


def test_a_hostile_database_writes_only_inside_the_report(tmp_path, monkeypatch):
    import wf_mujoco.assembly

    work = tmp_path / "a" / "b" / "c"
    work.mkdir(parents=True)
    db = work / "hostile.db"
    # From out/videos, ../../../../ is tmp_path/a: the old name wrote tmp_path/a/x/pwned_*.
    text = HOSTILE_SUITE.replace("{escape}", "x")
    run_suite(load_suite_text(text, origin="hostile.toml"), db, progress=False)
    rendered = []

    def fake_render(run, path, **kwargs):  # the name is the point, not the frames
        rendered.append(Path(path))
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_bytes(b"\0" * 16)
        return Path(path)

    monkeypatch.setattr(wf_mujoco.assembly, "render_run", fake_render)
    out = work / "report"
    before = {p for p in tmp_path.rglob("*")}
    with ResultStore(db) as store:
        files = report_suite(store, out)
    new = {p for p in tmp_path.rglob("*")} - before
    assert new and all(p.is_relative_to(out) for p in new), sorted(new)
    assert len(rendered) == 4 and all(p.parent == out / "videos" for p in rendered)
    for p in rendered:
        assert p.suffix == ".mp4" and re.fullmatch(r"[A-Za-z0-9._-]+", p.name), p.name
    assert {p for p in new if p.is_file()} == set(files.values())
    md = (out / "summary.md").read_text(encoding="utf-8")
    page = (out / "summary.html").read_text(encoding="utf-8")
    for text in (md[: md.index("## Suite specification")], page):
        assert "<script" not in text
    assert all(f"]({name})" in md for name in files if name.startswith("videos/"))


def test_video_names_are_one_safe_component():
    from wf_mujoco.evaluation.reporting import video_name

    assert video_name("bug-trap open-loop worst") == "videos/bug-trap_open-loop_worst.mp4"
    for label in ("x /../../../../tmp/pwned worst", "/etc/passwd typical", ".. ..", ""):
        name = video_name(label)
        assert re.fullmatch(r"videos/[A-Za-z0-9_-][A-Za-z0-9._-]*\.mp4", name), name
    assert video_name("a b worst") != video_name("a_b worst")
