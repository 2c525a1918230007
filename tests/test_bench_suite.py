"""Smoke test of scripts/bench_suite.py on a tiny suite with a tiny horizon."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_suite.py"

SUITE = """\
name = "bench-tiny"
seed = 3
rollouts = 2
batch = 2
horizon = 0.3
keep_trajectories = "failed"
scenarios = ["open-field"]
filters = ["auto"]

[[plans]]
name = "tracker"
"""


def test_bench_suite_smoke(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("bench_suite", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    suite = tmp_path / "tiny.toml"
    suite.write_text(SUITE, encoding="utf-8")
    result = module.main(["--suite", str(suite), "--skip-dask", "--json"])
    printed = json.loads(capsys.readouterr().out)
    assert printed["ratios"] == result["ratios"]
    assert result["rollouts"] == 2 and result["same_results"]
    assert set(result["runs"]) == {"baseline", "local_1", "local_2"}
    steps = 2 * 6 * result["substeps"]["open-field"]  # 2 rollouts x 6 periods of 50 ms
    for run in result["runs"].values():
        assert run["rollouts"] == 2 and run["physics_steps"] == steps
        assert run["rollouts_per_s"] > 0 and run["steps_per_s"] > 0
    assert 0 <= result["runs"]["local_1"]["storage_share"] < 1
    assert result["ratios"]["dask_2_over_local_2"] is None
    assert result["report"]["no_videos"]["wall_s"] > 0
    module.main(["--suite", str(suite), "--skip-dask", "--skip-report"])  # the table
    out = capsys.readouterr().out
    assert "1 local worker / baseline" in out and "report_suite" not in out
