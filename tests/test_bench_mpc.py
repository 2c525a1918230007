"""Smoke test of scripts/bench_mpc.py on tiny sizes: every section runs and prints."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_mpc.py"


def _module():
    spec = importlib.util.spec_from_file_location("bench_mpc", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_mpc_sections_run_and_print(capsys):
    module = _module()
    args = ["--sections", "nmpc", "--scenarios", "bug-trap", "--periods", "3", "--horizon", "5"]
    assert module.main([*args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    (row,) = out["nmpc"]["scenarios"]
    assert row["scenario"] == "bug-trap" and row["periods"] == row["solves"] == 3
    assert row["median_ms"] > 0 and row["fallbacks"] == 0
    ident = module.bench_identify([("bug-trap", "mass_scale=1.3")], repeats=1)
    (fit,) = ident["rows"]
    assert fit["windows"] > 0 and set(fit["estimates"]) == {"accel_gain"}
    # a heavier puck: the fitted gain is about 1 / 1.3
    assert abs(fit["estimates"]["accel_gain"] - 1 / 1.3) < 5 * fit["std"]["accel_gain"] + 0.05
    module._print_identify(ident)
    assert "identification" in capsys.readouterr().out
