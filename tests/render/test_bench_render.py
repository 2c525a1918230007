"""Smoke test of scripts/bench_render.py on a few frames."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_render.py"


def test_bench_render_smoke(capsys):
    spec = importlib.util.spec_from_file_location("bench_render", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    args = ["--frames", "3", "--width", "64", "--height", "48"]
    result = module.main([*args, "--json"])
    assert json.loads(capsys.readouterr().out) == result
    for key in ("raw_fps", "fast_fps", "full_fps"):
        assert result[key] > 0
    module.main(args)
    assert "fast preset" in capsys.readouterr().out
