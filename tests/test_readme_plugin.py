"""README's "Test your own controller" runs as written: the plan file, the suite spec that
names it by reference with a scenario file of the user's, the run and the report."""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

from wf_mujoco.cli import main
from wf_mujoco.evaluation.store import ResultStore

ROOT = Path(__file__).resolve().parents[1]


def _blocks() -> dict[str, str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    found = re.findall(r"<!-- readme-plugin: (\S+) -->\n```\w*\n(.*?)```", text, re.S)
    return dict(found)


def test_the_readme_controller_runs_in_a_suite_and_reports(tmp_path, monkeypatch, capsys):
    blocks = _blocks()
    assert set(blocks) == {"my_controller.py", "mine.toml"}
    for name, body in blocks.items():
        (tmp_path / name).write_text(body)
    shutil.copy(ROOT / "scripts" / "example_plugin" / "field.toml", tmp_path / "my_field.toml")
    # Fewer rollouts than the README's 8, to keep the test short; nothing else changes.
    spec = tmp_path / "mine.toml"
    spec.write_text(spec.read_text().replace("rollouts = 8", "rollouts = 2"))
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        assert main(["suite", "run", "mine.toml", "--db", "mine.db", "--workers", "1"]) == 0
        assert main(["suite", "report", "mine.db", "--out", "mine-report", "--no-videos"]) == 0
        assert main(["rollout", "my_field.toml", "--plan", "my_controller:GoToGoal",
                     "--plan-param", "kp=1.0", "--filter", "kalman", "--json"]) == 0  # fmt: skip
    finally:
        sys.modules.pop("my_controller", None)
    assert '"success": true' in capsys.readouterr().out.splitlines()[-1]
    with ResultStore(tmp_path / "mine.db") as store:
        rows = store.rows()
    mine = [r for r in rows if r["plan"] == "my_controller:GoToGoal"]
    assert len(rows) == 8 and len(mine) == 4 and all(r["success"] for r in mine)
    assert (tmp_path / "mine-report" / "summary.md").is_file()
