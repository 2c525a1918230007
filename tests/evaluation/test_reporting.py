"""The report of a stored suite: the worst rollouts re-simulate exactly from their seeds."""

from __future__ import annotations

from wf_mujoco.evaluation.reporting import pick_videos, report_suite
from wf_mujoco.evaluation.resim import resimulate
from wf_mujoco.evaluation.runner import run_suite
from wf_mujoco.evaluation.spec import load_suite_text
from wf_mujoco.evaluation.store import ResultStore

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


def test_worst_rollouts_reproduce_and_the_report_is_written(tmp_path):
    spec = load_suite_text(SUITE, origin="rep.toml")
    run_suite(spec, tmp_path / "r.db", progress=False)
    with ResultStore(tmp_path / "r.db") as store:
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
