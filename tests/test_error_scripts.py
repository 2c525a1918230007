"""Smoke tests of scripts/vi_error_tables.py and scripts/bench_resampling.py on tiny sizes."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_vi_error_tables_show_the_strict_rule_creeping(capsys):
    tables = _script("vi_error_tables").main(["--sizes", "21", "41", "--dubins", "15", "--json"])
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(tables))
    rows = {(r["grid"], r["rule"]): r for r in tables["double_integrator"]}
    for grid in ("21x21", "41x41"):
        strict, reach = rows[grid, "strict"], rows[grid, "reach"]
        assert reach["wrong_inf"] < strict["wrong_inf"]  # the creep the reach rule removes
        assert strict["wrong_finite"] == reach["wrong_finite"] == 0.0
    assert rows["41x41", "reach"]["wrong_inf"] < rows["21x21", "reach"]["wrong_inf"]
    for row in tables["dubins"]:  # G* is at least the exact shortest length into the box
        assert row["G"] >= row["into_box"] - 0.5


def test_bench_resampling_runs_every_scheme(capsys):
    pytest.importorskip("filterpy")
    table = _script("bench_resampling").main(["-N", "500", "--steps", "10", "--seeds", "1"])
    assert {"systematic", "stratified", "residual", "multinomial"} <= set(table)
    assert "filterpy residual" in capsys.readouterr().out
    for row in table.values():
        assert row["mean_abs_err_sd"] >= 0.0 and row["variance_ratio"] > 0.0
