"""Smoke test of scripts/bench_history.py on a short history."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_history.py"


def test_bench_history_smoke(capsys):
    spec = importlib.util.spec_from_file_location("bench_history", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rows = module.main(["--stages", "60", "--tail", "10", "--json"])
    assert json.loads(capsys.readouterr().out)["filters"].keys() == rows.keys()
    assert rows["ekf"]["update_over_ekf"] == 1.0
    full = rows["history (window=None)"]
    # m = 2 actions and p = 3 readings per stage: 8 (59 · 2 + 60 · 3) bytes of history.
    assert full["history_bytes"] == 8 * (59 * 2 + 60 * 3)
    # The full-information estimate is at least as accurate as the EKF (to noise).
    assert full["rmse_m"] <= 1.05 * rows["ekf"]["rmse_m"]
