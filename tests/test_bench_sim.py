"""Smoke test of scripts/bench_sim.py on tiny sizes."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_sim.py"


def test_bench_sim_smoke(capsys):
    spec = importlib.util.spec_from_file_location("bench_sim", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    args = ["--worlds", "2", "--loop-worlds", "1", "--horizon", "0.2", "--repeats", "1"]
    result = module.main([*args, "--json"])
    printed = json.loads(capsys.readouterr().out)
    assert printed["ratios"].keys() == result["ratios"].keys()
    steps = 2 * 4 * result["substeps"]  # 2 worlds x 4 periods of 50 ms
    for key in ("batched", "rollout", "rollout_const", "batch_raw"):
        assert result[key]["physics_steps"] == steps
        assert result[key]["steps_per_s"] > 0
    assert result["one_world"]["periods"] == 4
    module.main(args)  # the table
    assert "batched closed loop / raw rollout" in capsys.readouterr().out
