"""The receding-horizon plans and the identified model in a suite: the same rows with one
worker, two and Dask, and what each plan recorded kept with its row."""

from __future__ import annotations

from wf_mujoco.evaluation.runner import rows_equal, run_suite
from wf_mujoco.evaluation.spec import load_suite_text
from wf_mujoco.evaluation.store import ResultStore

SUITE = """\
name = "mpc-tiny"
seed = 3
rollouts = 2
batch = 2
horizon = 1.0
scenarios = ["bug-trap", "open-field"]
filters = ["auto"]

[[plans]]
name = "mpc"
params = { horizon = 10 }

[[plans]]
name = "sampling-mpc"
params = { samples = 4, horizon = 5 }

[[plans]]
name = "tracker"
label = "tracker/identified"
params = { model = "identified", identification = { rollouts = 1, duration = 3.0 } }

[[plans]]
name = "trajopt"
label = "trajopt/open-loop"
params = { execution = "open-loop", intervals = 40 }

[[sweeps]]
mismatch = "mass_scale"
distribution = "uniform"
magnitudes = [0.3]
"""


def test_receding_horizon_and_identified_plans_give_the_same_rows_everywhere(tmp_path):
    spec = load_suite_text(SUITE, origin="mpc-tiny.toml")
    assert spec.total == 16
    run_suite(spec, tmp_path / "w1.db", workers=1, progress=False)
    run_suite(spec, tmp_path / "w2.db", workers=2, progress=False)
    run_suite(spec, tmp_path / "dask.db", dask_local=2, progress=False, dashboard=None)
    with (
        ResultStore(tmp_path / "w1.db", readonly=True) as a,
        ResultStore(tmp_path / "w2.db", readonly=True) as b,
        ResultStore(tmp_path / "dask.db", readonly=True) as c,
    ):
        rows = a.rows()
        assert rows_equal(rows, b.rows()) and rows_equal(rows, c.rows())
    assert {r["status"] for r in rows} <= {"ok", "failed"}, {r["reason"] for r in rows}
    by_plan = {}
    for r in rows:
        by_plan.setdefault(r["plan"], []).append(r)
    for r in by_plan["mpc"] + by_plan["sampling-mpc"]:
        info = r["plan_info"]
        assert info["solves"] == r["steps"] == 20, info  # one solve per period
        assert sum(info["status_counts"].values()) == info["solves"]
        assert "statuses" not in info  # per-period lists stay in the trajectory file
    for r in by_plan["tracker/identified"]:
        fitted = r["plan_info"]["identified"][
            "accel_gain" if "bug" in r["scenario"] else "speed_gain"
        ]
        assert fitted["low"] <= fitted["estimate"] <= fitted["high"]
        # a heavier puck accelerates less: the gain is 1 / mass (within its noise)
        if "bug" in r["scenario"]:
            truth = 1.0 / r["mismatch_values"]["mass_scale"]
            assert abs(fitted["estimate"] - truth) < 0.1, (fitted, truth)
    assert all(r["plan_info"] is None for r in by_plan["trajopt/open-loop"])
