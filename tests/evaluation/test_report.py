"""Suite reports: curves, box plots, Markdown/HTML summaries and OMPL benchmark logs."""

from __future__ import annotations

import base64
import math
import re
import sqlite3
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from wf_mujoco.evaluation.records import CELL_KEYS, METRICS, ROW_KEYS, STATUSES, cell_key
from wf_mujoco.evaluation.report import (
    OMPL_RUN_PROPERTIES,
    TABLE_HEADER,
    box_plots,
    robustness_curves,
    write_ompl_benchmark_log,
    write_report,
)
from wf_mujoco.evaluation.stats import summarize
from wf_mujoco.planning.ompl_log import read_with_ompl

PLANS = ("tracker", "open-loop")
MAGNITUDES = (0.0, 0.2, 0.4)
PER_CELL = 7


def synthetic_rows(scenarios=("open-field",), seed: int = 0) -> list[dict]:
    """PER_CELL rollouts of each (scenario, plan, ε): success falls with ε; one error row."""
    rng = np.random.default_rng(seed)
    rows = []
    for scenario in scenarios:
        for plan in PLANS:
            for eps in MAGNITUDES:
                cell = {
                    "scenario": scenario,
                    "plan": plan,
                    "filter": "perfect",
                    "mismatch": "mass_scale",
                    "distribution": "uniform",
                    "magnitude": eps,
                }
                for i in range(PER_CELL):
                    ok = rng.random() > eps * (2.0 if plan == "open-loop" else 1.0)
                    collided = not ok and rng.random() < 0.5
                    row = dict.fromkeys(ROW_KEYS) | cell
                    row |= {m: math.nan for m in METRICS}
                    row |= {
                        "cell": cell_key(cell),
                        "index": i,
                        "seed": 1000 + i,
                        "status": "ok" if ok else "failed",
                        "outcome": "goal" if ok else ("collision" if collided else "timeout"),
                        "reason": "",
                        "steps": int(rng.integers(20, 60)),
                        "wall_time": 0.01,
                        "success": float(ok),
                        "collided": float(collided),
                        "time_to_goal": float(rng.uniform(2, 4)) if ok else math.nan,
                        "final_error": float(rng.uniform(0, 1) if ok else rng.uniform(1, 5)),
                        "path_length": float(rng.uniform(3, 5)),
                        "control_effort": float(rng.uniform(0, 2)),
                        "tracking_error": float(rng.uniform(0, 0.3))
                        if plan == "tracker"
                        else math.nan,
                    }
                    rows.append(row)
    # a rollout that raised: no metric, counted in n and listed with its reason
    rows[-1] |= {m: math.nan for m in METRICS} | {
        "status": "error",
        "outcome": "error",
        "reason": "solver <failed> & gave up",
    }
    return rows


@pytest.fixture
def rows():
    return synthetic_rows()


def test_robustness_curves(rows):
    (fig,) = robustness_curves(summarize(rows))
    (ax,) = fig.axes
    assert ax.get_xlabel() == "mismatch magnitude ε (mass_scale, uniform)"
    assert ax.get_ylabel() == "success rate"
    assert "open-field" in ax.get_title()
    assert ax.get_ylim() == (0.0, 1.0)
    assert sorted(t.get_text() for t in ax.get_legend().get_texts()) == sorted(PLANS)
    assert len(ax.lines) == len(PLANS) and len(ax.collections) == len(PLANS)  # bands
    for line in ax.lines:
        np.testing.assert_array_equal(line.get_xdata(), MAGNITUDES)
        assert np.all((0 <= line.get_ydata()) & (line.get_ydata() <= 1))


def test_robustness_curves_label_filters_when_several(rows):
    rows += [r | {"filter": "ekf"} for r in rows if r["plan"] == "tracker"]
    (fig,) = robustness_curves(summarize(rows))
    labels = {t.get_text() for t in fig.axes[0].get_legend().get_texts()}
    assert labels == {"tracker/perfect", "tracker/ekf", "open-loop/perfect"}


def test_robustness_curves_of_another_metric(rows):
    (fig,) = robustness_curves(summarize(rows), metric="final_error")
    assert "final error" in fig.axes[0].get_ylabel()
    (fig,) = robustness_curves(summarize(rows), metric="collided")
    assert fig.axes[0].get_ylabel() == "collision rate"
    with pytest.raises(ValueError, match="known metrics"):
        robustness_curves(summarize(rows), metric="speed")


def test_box_plots(rows):
    fig = box_plots(rows, "final_error")
    (ax,) = fig.axes
    assert "open-field" in ax.get_title()
    assert [t.get_text() for t in ax.get_xticklabels()] == [f"ε={e:g}" for e in MAGNITUDES]
    assert sorted(t.get_text() for t in ax.get_legend().get_texts()) == sorted(PLANS)
    boxes = [p for p in ax.patches if p.get_label() == ""]  # the legend's patches are proxies
    assert len(boxes) == len(PLANS) * len(MAGNITUDES)


def test_box_plots_needs_a_scenario_among_several():
    rows = synthetic_rows(("open-field", "corridor"))
    with pytest.raises(ValueError, match="scenario="):
        box_plots(rows, "final_error")
    assert "corridor" in box_plots(rows, "final_error", scenario="corridor").axes[0].get_title()


class _Page(HTMLParser):
    """The tags, table cells and text of an HTML page."""

    def __init__(self):
        super().__init__()
        self.tags, self.images, self.text = [], [], []
        self.cells: list[list[str]] = []
        self._in_cell = False

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.images.append(dict(attrs))
        if tag == "tr":
            self.cells.append([])
        self._in_cell = tag in ("td", "th")

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._in_cell = False

    def handle_data(self, data):
        self.text.append(data)
        if self._in_cell:
            self.cells[-1].append(data)


def test_write_report(rows, tmp_path):
    spec = '[suite]\nname = "quick"\n'
    videos = {"tracker ε=0.4 rollout 3": "videos/tracker_0.4_3.mp4"}
    suite = "quick <smoke> & co"
    paths = write_report(rows, tmp_path / "out", suite_name=suite, spec_text=spec, videos=videos)
    expected = {
        "curves_open-field_mass_scale.png",
        "box_final_error_open-field.png",
        "box_time_to_goal_open-field.png",
        "box_tracking_error_open-field.png",
        "summary.md",
        "summary.html",
    }
    assert set(paths) == expected
    for name, path in paths.items():
        assert path == tmp_path / "out" / name and path.stat().st_size > 500

    md = paths["summary.md"].read_text(encoding="utf-8")
    assert md.startswith("# Robustness report: ")
    assert "| " + " | ".join(TABLE_HEADER) + " |" in md
    table = [line for line in md.splitlines() if line.startswith("| open-field |")]
    assert len(table) == len(PLANS) * len(MAGNITUDES)
    for plan in PLANS:
        assert any(f"| {plan} |" in line for line in table)
    assert len(re.findall(r"\d\.\d\d \[\d\.\d\d, \d\.\d\d\]", md)) == len(table)  # rate [CI]
    for name in expected - {"summary.md", "summary.html"}:
        assert f"]({name})" in md
    assert "## Videos" in md and "(videos/tracker_0.4_3.mp4)" in md
    assert 'name = "quick"' in md and "solver &lt;failed&gt; &amp; gave up" in md
    assert "<smoke>" not in md and "<failed>" not in md  # labels are escaped

    page = _Page()
    page.feed(paths["summary.html"].read_text(encoding="utf-8"))
    assert "table" in page.tags and "a" in page.tags
    assert len(page.images) == len(expected) - 2
    for img in page.images:  # the images are inlined, so the page stands alone
        assert base64.b64decode(img["src"].removeprefix("data:image/png;base64,"))[:4] == (
            b"\x89PNG"
        )
    header, *body = page.cells
    assert header == list(TABLE_HEADER)
    assert len(body) == len(table) and {r[1] for r in body} == set(PLANS)
    text = "".join(page.text)
    assert suite in text and "solver <failed> & gave up" in text  # escaped, read back whole
    assert "<smoke>" not in paths["summary.html"].read_text(encoding="utf-8")


def test_write_report_skips_metrics_without_values(rows, tmp_path):
    rows = [r | {"tracking_error": math.nan} for r in rows]
    paths = write_report(rows, tmp_path, suite_name="quick")
    assert "box_tracking_error_open-field.png" not in paths
    assert "box_final_error_open-field.png" in paths
    assert "## Videos" not in paths["summary.md"].read_text(encoding="utf-8")


def test_write_report_needs_rows(tmp_path):
    with pytest.raises(ValueError, match="no rows"):
        write_report([], tmp_path, suite_name="quick")


# --- OMPL benchmark log ----------------------------------------------------------------


def read_benchmark_log(path) -> dict:
    """``path`` read by OMPL's own parser (``ompl.tools.readBenchmarkLog``, what
    ``ompl_benchmark_statistics.py`` runs) into sqlite, with the views it computes,
    returned as the experiment, the enums and each planner's settings, column types
    and runs."""
    pytest.importorskip("ompl.tools", reason="ompl is not installed (pip install ompl)")
    db = Path(path).with_suffix(".db")
    db.unlink(missing_ok=True)
    read_with_ompl(path, db)  # every view OMPL computes is queried there
    c = sqlite3.connect(db).cursor()
    c.execute("SELECT * FROM experiments")
    experiment = dict(zip([d[0] for d in c.description], c.fetchone(), strict=True))
    enums: dict[str, list[str]] = {}
    for name, _, description in c.execute("SELECT * FROM enums ORDER BY name, value"):
        enums.setdefault(name, []).append(description)
    fixed = {"id", "experimentid", "plannerid"}
    types = {col[1]: col[2] for col in c.execute("PRAGMA table_info(runs)") if col[1] not in fixed}
    planners = []
    for planner_id, name, settings in c.execute("SELECT * FROM plannerConfigs ORDER BY id"):
        planners.append({"id": planner_id, "name": name, "settings": settings, "types": types})
    for planner in planners:
        c.execute("SELECT * FROM runs WHERE plannerid = ? ORDER BY id", (planner["id"],))
        cols = [d[0] for d in c.description]
        planner["runs"] = [dict(zip(cols, r, strict=True)) for r in c.fetchall()]
    return {"experiment": experiment, "enums": enums, "planners": planners}


def test_ompl_benchmark_log_parses_back(rows, tmp_path):
    info = {"suite seed": 7, "horizon": 12.5, "quick": True, "spec-file": "suites/quick.toml"}
    path = write_ompl_benchmark_log(
        rows,
        tmp_path / "logs" / "quick.log",
        suite_name="quick suite",
        experiment_info=info,
        control_period=0.05,
        seed=7,
    )
    log = read_benchmark_log(path)
    exp = log["experiment"]
    assert exp["name"] == "quick_suite" and exp["version"].startswith("wf_mujoco ")
    assert exp["runcount"] == PER_CELL and exp["seed"] == "7"
    assert exp["totaltime"] == pytest.approx(0.01 * len(rows))
    assert (exp["suite_seed"], exp["horizon"], exp["quick"]) == (7, 12.5, 1)
    assert exp["spec_file"] == "suites/quick.toml" and "horizon = 12.5" in exp["setup"]
    assert log["enums"] == {"status": list(STATUSES)}

    planners = log["planners"]
    assert len(planners) == len(PLANS) * len(MAGNITUDES)
    assert {p["name"] for p in planners} == {
        f"{plan}[perfect] eps={eps:g}" for plan in PLANS for eps in MAGNITUDES
    }
    assert all(p["types"] == dict(OMPL_RUN_PROPERTIES) for p in planners)
    assert sum(len(p["runs"]) for p in planners) == len(rows)

    by_cell = {}
    for r in rows:
        by_cell.setdefault(tuple(r[k] for k in CELL_KEYS), []).append(r)
    for planner in planners:
        settings = dict(s.strip().split(" = ") for s in planner["settings"].split(";") if s)
        key = tuple(settings[k] for k in CELL_KEYS)
        cell = next(v for k, v in by_cell.items() if tuple(map(str, k)) == key)
        assert len(planner["runs"]) == len(cell)
        for run, row in zip(planner["runs"], cell, strict=True):
            assert run["success"] == (row["success"] == 1.0)  # an error row: not a success
            assert STATUSES[run["status"]] == row["status"]
            assert run["steps"] == row["steps"]
            for prop in ("final_error", "path_length", "control_effort"):
                expected = None if math.isnan(row[prop]) else row[prop]
                assert run[prop] == expected  # repr round-trips floats exactly
            expected_time = (
                row["time_to_goal"] if row["success"] == 1.0 else pytest.approx(row["steps"] * 0.05)
            )
            assert run["time"] == expected_time
            assert run["collided"] == (None if math.isnan(row["collided"]) else row["collided"])


def test_ompl_benchmark_log_names_cells_of_several_scenarios(tmp_path):
    rows = synthetic_rows(("open-field", "corridor"))
    log = read_benchmark_log(write_ompl_benchmark_log(rows, tmp_path / "b.log", suite_name="q"))
    names = [p["name"] for p in log["planners"]]
    assert len(names) == len(set(names)) == 2 * len(PLANS) * len(MAGNITUDES)
    assert "corridor tracker[perfect] eps=0.2" in names
    # without a control period the time of a rollout that missed the goal is unknown
    runs = [run for p in log["planners"] for run in p["runs"]]
    assert all((run["time"] is None) == (run["success"] == 0) for run in runs)


def test_ompl_benchmark_log_rejects_clashing_properties(rows, tmp_path):
    with pytest.raises(ValueError, match="rename"):
        write_ompl_benchmark_log(
            rows, tmp_path / "b.log", suite_name="q", experiment_info={"seed": 1}
        )


HOSTILE = (
    "<script>alert(1)</script>",
    "<img src=x onerror=alert(1)>",
    "x /../../../../tmp/pwned",
    "a | b",
)
"""Labels as a hostile suite spec or results database gives them."""


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def test_hostile_labels_stay_inside_the_out_dir_and_are_escaped(tmp_path):
    rows = []
    for k, label in enumerate(HOSTILE):
        rows += [
            r | {"scenario": label, "plan": label, "filter": label, "mismatch": label}
            for r in synthetic_rows(seed=k)
        ]
    out = tmp_path / "deep" / "out"
    out.mkdir(parents=True)
    before = _files(tmp_path)
    videos = {label: "videos/v.mp4" for label in HOSTILE} | {"bad": "javascript:alert(1)"}
    paths = write_report(rows, out, suite_name=HOSTILE[0], spec_text=HOSTILE[1], videos=videos)
    new = _files(tmp_path) - before
    assert new and all(p.is_relative_to(out) for p in new), sorted(new)
    assert {p for p in new if p.is_file()} == set(paths.values())
    for name, path in paths.items():
        assert path.parent == out and re.fullmatch(r"[A-Za-z0-9._-]+", name), name
        assert not name.startswith(".")
    # one figure of each kind per hostile scenario: sanitised names stay distinct
    assert sum(n.startswith("box_final_error_") for n in paths) == len(HOSTILE)
    assert sum(n.startswith("curves_") for n in paths) == len(HOSTILE)

    md = paths["summary.md"].read_text(encoding="utf-8")
    page = paths["summary.html"].read_text(encoding="utf-8")
    spec_block = md[md.index("## Suite specification") :]
    for text in (md.replace(spec_block, ""), page):
        assert "<script" not in text.lower() and "<img src=x" not in text.lower()
        assert "](javascript:" not in text and 'href="javascript:' not in text
    assert "bad: javascript:alert(1)" in md  # a link of another scheme is shown as text
    assert spec_block.split("\n")[2] == "```" and HOSTILE[1] in spec_block  # fenced: literal
    rows_md = [line for line in md.splitlines() if line.startswith("| &lt;script&gt;")]
    assert rows_md and all(line.count(" | ") == len(TABLE_HEADER) - 1 for line in rows_md)
    assert r"a \| b" in md  # a | in a label does not split a table cell
    parsed = _Page()
    parsed.feed(page)
    body = parsed.cells[1:]
    assert {r[0] for r in body} == set(HOSTILE)  # escaped, read back whole
    assert all(len(r) == len(TABLE_HEADER) for r in body)


def test_md_escape_and_links():
    from wf_mujoco.evaluation.report import _href, md_escape

    assert md_escape("a\nb  c") == "a b c"
    assert md_escape("[x](javascript:alert(1))") == r"\[x\](javascript:alert(1))"
    assert md_escape("`code` *b* _i_ & <") == r"\`code\` \*b\* \_i\_ &amp; &lt;"
    assert _href("videos/a b.mp4") == "videos/a%20b.mp4"
    assert _href("https://example.org/v.mp4?x=1") == "https://example.org/v.mp4?x=1"
    for bad in ("javascript:alert(1)", "file:///etc/passwd", "/etc/passwd", "../x.mp4"):
        assert _href(bad) == "", bad
