"""The example plugin package (scripts/example_plugin) through a suite, as a user runs it.

The package is put on the path the way pip would install it: its module beside a
``.dist-info`` whose ``entry_points.txt`` is made from the package's own pyproject.toml,
so the entry-point names resolve here, in spawned workers and in Dask workers (through
PYTHONPATH). The suite is a user's scenario file × the plugin plan by entry point and by
``module:attr`` × the plugin filter × a built-in mismatch.
"""

from __future__ import annotations

import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from wf_mujoco.assembly import FILTERS, PLANS
from wf_mujoco.cli import main
from wf_mujoco.evaluation.runner import rows_equal, run_suite
from wf_mujoco.evaluation.spec import load_suite
from wf_mujoco.evaluation.store import ResultStore

EXAMPLE = Path(__file__).resolve().parents[1] / "scripts" / "example_plugin"

SUITE = """\
name = "plugin-e2e"
seed = 3
rollouts = 4
batch = 2
horizon = 25.0
scenarios = ["my/field.toml"]
filters = ["alpha-beta"]

[[plans]]
name = "potential-field"

[[plans]]
name = "wf_example_plugin:PotentialField"
label = "pf-by-reference"
params = { repulsion = 0.5 }

[[sweeps]]
mismatch = "mass_scale"
distribution = "uniform"
magnitudes = [0.0, 0.5]
"""


def _install(site: Path) -> None:
    """The package and its metadata in ``site``, as an installed distribution."""
    shutil.copytree(EXAMPLE / "wf_example_plugin", site / "wf_example_plugin")
    project = tomllib.loads((EXAMPLE / "pyproject.toml").read_text())["project"]
    dist = site / f"wf_example_plugin-{project['version']}.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n"
    )
    groups = project["entry-points"]
    (dist / "entry_points.txt").write_text(
        "".join(
            f"[{group}]\n" + "".join(f"{k} = {v}\n" for k, v in points.items()) + "\n"
            for group, points in groups.items()
        )
    )


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    _install(site)
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    for registry in (PLANS, FILTERS):
        registry.refresh()
    work = tmp_path / "work"
    (work / "my").mkdir(parents=True)
    shutil.copy(EXAMPLE / "field.toml", work / "my" / "field.toml")
    (work / "suite.toml").write_text(SUITE)
    yield work
    for registry in (PLANS, FILTERS):
        registry.refresh()
    sys.modules.pop("wf_example_plugin", None)


def test_the_plugin_names_appear_next_to_the_built_in_ones(plugin, capsys):
    assert "potential-field" in PLANS.names() and "alpha-beta" in FILTERS.names()
    assert PLANS.get("potential-field").origin == "entry point of wf-example-plugin"
    assert main(["plans", "list"]) == 0
    out = capsys.readouterr().out
    assert "potential-field  [entry point of wf-example-plugin]" in out
    assert "needs: point-mass and planar and !thrusters" in out
    assert "kp=0.8, kd=1.5, speed=1.2, repulsion=1.0, influence=1.0" in out


def test_the_same_rows_with_one_worker_two_workers_and_dask(plugin):
    spec = load_suite(plugin / "suite.toml")
    assert spec.total == 16
    dbs = {}
    for label, backend in (("w1", {}), ("w2", {"workers": 2}), ("dask", {"dask_local": 2})):
        dbs[label] = plugin / f"{label}.db"
        run_suite(spec, dbs[label], progress=False, **backend)
    with ResultStore(dbs["w1"]) as a, ResultStore(dbs["w2"]) as b, ResultStore(dbs["dask"]) as c:
        rows = a.rows()
        assert len(rows) == 16 and rows_equal(rows, b.rows()) and rows_equal(rows, c.rows())
    assert {r["plan"] for r in rows} == {"potential-field", "pf-by-reference"}
    assert {r["filter"] for r in rows} == {"alpha-beta"}
    assert {r["status"] for r in rows} <= {"ok", "failed"}
    assert sum(r["success"] for r in rows) >= 12  # the controller works, mismatch or not
    # The report is made from the database alone, even with the scenario file gone.
    (plugin / "my" / "field.toml").unlink()
    out = plugin / "report"
    assert main(["suite", "report", str(dbs["w1"]), "--out", str(out), "--no-videos"]) == 0
    assert "potential-field" in (out / "summary.md").read_text()


def _count(db: Path) -> int:
    try:
        with sqlite3.connect(db, timeout=5) as conn:
            return conn.execute("SELECT COUNT(*) FROM rollouts").fetchone()[0]
    except sqlite3.Error:
        return 0


def test_a_killed_run_resumes_with_every_rollout_once(plugin):
    text = (plugin / "suite.toml").read_text().replace("batch = 2", "batch = 1")
    (plugin / "suite.toml").write_text(text)
    db = plugin / "k.db"
    cmd = [sys.executable, "-m", "wf_mujoco.cli", "suite", "run", "suite.toml", "--db", str(db)]
    cmd += ["--workers", "2", "--no-progress"]
    # Its own process group, so that the kill takes the workers too, as a crash would.
    proc = subprocess.Popen(
        cmd,
        cwd=plugin,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.time() + 180
    while _count(db) < 3 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    assert 3 <= _count(db) < 16
    subprocess.run(cmd, cwd=plugin, check=True, capture_output=True, timeout=300)
    reference = plugin / "ref.db"
    run_suite(load_suite(plugin / "suite.toml"), reference, progress=False)
    with ResultStore(db) as store, ResultStore(reference) as ref:
        rows = store.rows()
        assert len({(r["cell"], r["index"]) for r in rows}) == len(rows) == 16
        assert rows_equal(rows, ref.rows())
