"""Plugins and scenario files reach every worker (spawned processes, Dask); a worker that
cannot import a plugin, has other versions, or a cluster without workers: one line."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from importlib.resources import files
from pathlib import Path

import pytest

from wf_mujoco.assembly import PLANS, make_plan
from wf_mujoco.errors import ConfigError, WfError
from wf_mujoco.evaluation import workers
from wf_mujoco.evaluation.runner import rows_equal, run_suite
from wf_mujoco.evaluation.spec import load_suite, load_suite_text
from wf_mujoco.evaluation.store import ResultStore

BUG_TRAP = files("wf_mujoco.scenarios").joinpath("library/bug-trap.toml").read_text()

SUITE = """\
name = "plugged"
seed = 4
rollouts = 2
batch = 1
horizon = 2.0
scenarios = ["scen/field.toml"]

[[plans]]
name = "tracker"

[[plans]]
name = "{plugin}"
label = "plug"

[[sweeps]]
mismatch = "mass_scale"
distribution = "uniform"
magnitudes = [0.2]
"""

PLUGIN = '''\
"""A plugin plan for the tests: the built-in tracker."""
import os

if os.environ.get("WF_TEST_PLUGIN_PID") not in (None, str(os.getpid())):
    raise ImportError("this test plugin imports only in the test's own process")


def make(scenario, **params):
    """The built-in tracker, by reference."""
    from wf_mujoco.assembly import make_plan

    if os.environ.get("WF_TEST_PLUGIN_DIE") and "distributed" in __import__("sys").modules:
        os.kill(os.getpid(), 9)  # a Dask worker that vanishes mid-run
    return make_plan("tracker", scenario, **params)
'''


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """``myplug:make`` importable here, in spawned workers and in Dask workers; a suite
    of a scenario file next to it."""
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "myplug.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(folder))
    path = os.pathsep.join([str(folder), *filter(None, [os.environ.get("PYTHONPATH")])])
    monkeypatch.setenv("PYTHONPATH", path)
    importlib.invalidate_caches()
    (tmp_path / "scen").mkdir()
    (tmp_path / "scen" / "field.toml").write_text(
        BUG_TRAP.replace('name = "bug-trap"', 'name = "field"')
    )
    yield folder
    sys.modules.pop("myplug", None)
    PLANS.unregister("myplug:make")


def spec_of(tmp_path, plugin_ref: str = "myplug:make"):
    path = tmp_path / "suite.toml"
    path.write_text(SUITE.format(plugin=plugin_ref))
    return load_suite(path)


def rows_of(db) -> list[dict]:
    with ResultStore(db) as store:
        return store.rows()


def test_a_plugin_plan_and_a_scenario_file_run_the_same_everywhere(tmp_path, plugin):
    spec = spec_of(tmp_path)
    (tmp_path / "scen" / "field.toml").unlink()  # no worker may need it: the text travels
    run_suite(spec, tmp_path / "w1.db", progress=False)
    run_suite(spec, tmp_path / "w2.db", workers=2, progress=False)
    run_suite(spec, tmp_path / "dask.db", dask_local=2, progress=False)
    rows = rows_of(tmp_path / "w1.db")
    assert len(rows) == spec.total == 4
    assert {r["plan"] for r in rows} == {"tracker", "plug"}
    assert {r["scenario"] for r in rows} == {"field"}
    assert all(r["status"] in ("ok", "failed") for r in rows), rows
    assert rows_equal(rows, rows_of(tmp_path / "w2.db"))
    assert rows_equal(rows, rows_of(tmp_path / "dask.db"))


def test_a_plugin_module_that_does_not_exist_is_one_line_naming_it(tmp_path, plugin):
    for backend in ({}, {"workers": 2}):
        with pytest.raises(ConfigError) as info:
            run_suite(spec_of(tmp_path, "nosuchplug:make"), tmp_path / "n.db", **backend)
        message = str(info.value)
        assert "\n" not in message
        assert "plan 'nosuchplug:make': cannot import module 'nosuchplug'" in message


@pytest.mark.parametrize("backend", [{"workers": 2}, {"dask_local": 2}])
def test_a_worker_that_cannot_import_a_plugin_ends_the_run_naming_both(
    tmp_path, plugin, monkeypatch, backend
):
    monkeypatch.setenv("WF_TEST_PLUGIN_PID", str(os.getpid()))  # imports here, not there
    spec = spec_of(tmp_path)
    with pytest.raises(WfError) as info:
        run_suite(spec, tmp_path / "p.db", progress=False, **backend)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("worker ")
    assert "cannot import plugin plan 'myplug:make': cannot import module 'myplug'" in message
    if "dask_local" in backend:
        assert "tcp://" in message
    else:
        assert " pid " in message
    with ResultStore(tmp_path / "p.db") as store:
        assert all(r["status"] != "error" for r in store.rows())


@pytest.mark.parametrize("backend", [{"workers": 2}, {"dask_local": 2}])
def test_a_worker_with_other_versions_is_one_line(tmp_path, plugin, monkeypatch, backend):
    real = workers.runtime_versions()
    monkeypatch.setattr(workers, "runtime_versions", lambda: real | {"numpy": "0.0.1"})
    with pytest.raises(WfError) as info:
        run_suite(spec_of(tmp_path), tmp_path / "v.db", progress=False, **backend)
    message = str(info.value)
    assert "\n" not in message and message.startswith("worker ")
    assert f"has numpy {real['numpy']} where the suite's process has 0.0.1" in message


def _runtime_plan(scenario, **params):
    """A plan registered at run time, in this process only."""
    return make_plan("tracker", scenario, **params)


@pytest.mark.parametrize("backend", [{"workers": 2}, {"dask_local": 2}])
def test_a_name_registered_only_in_this_process_is_refused_for_workers(tmp_path, backend):
    PLANS.register("test-runtime-plan", _runtime_plan)
    try:
        text = SUITE.format(plugin="test-runtime-plan").replace("scen/field.toml", "bug-trap")
        spec = load_suite_text(text, origin="r.toml")
        with pytest.raises(ConfigError) as info:
            run_suite(spec, tmp_path / "r.db", progress=False, **backend)
        message = str(info.value)
        assert "\n" not in message
        assert "plan 'test-runtime-plan' is registered only in this process" in message
        assert "'module:attr'" in message or f"'{__name__}:_runtime_plan'" in message
        assert run_suite(spec, tmp_path / "local.db", progress=False).written == spec.total
    finally:
        PLANS.unregister("test-runtime-plan")


def test_a_scheduler_without_workers_fails_after_the_timeout(tmp_path):
    from dask.distributed import LocalCluster

    spec = load_suite_text(
        SUITE.format(plugin="tracker")
        .replace("scen/field.toml", "bug-trap")
        .replace('label = "plug"', 'label = "slower"\nparams = { speed = 0.3 }'),
        origin="t.toml",
    )
    with LocalCluster(n_workers=0, processes=True) as cluster:
        with pytest.raises(WfError) as info:
            run_suite(
                spec,
                tmp_path / "t.db",
                scheduler=cluster.scheduler_address,
                worker_timeout=0.5,
                progress=False,
            )
    message = str(info.value)
    assert "\n" not in message
    assert "no Dask worker joined the scheduler tcp://" in message and "0.5 s" in message


def test_a_run_whose_workers_all_vanish_fails_after_the_timeout(tmp_path, plugin, monkeypatch):
    from dask.distributed import Client, LocalCluster

    monkeypatch.setenv("WF_TEST_PLUGIN_DIE", "1")
    spec = spec_of(tmp_path)
    with LocalCluster(n_workers=0, processes=True) as cluster:
        # One worker without a nanny: when it dies, nothing starts another.
        worker = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_worker",
                cluster.scheduler_address,
                "--no-nanny",
                "--nthreads",
                "1",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            with Client(cluster) as client:
                client.wait_for_workers(1, timeout=120)
            with pytest.raises(WfError) as info:
                run_suite(
                    spec,
                    tmp_path / "v.db",
                    scheduler=cluster.scheduler_address,
                    worker_timeout=2.0,
                    progress=False,
                )
        finally:
            worker.kill()
            worker.wait(timeout=60)
    message = str(info.value)
    assert "\n" not in message
    assert "no Dask worker left on the scheduler tcp://" in message and "2 s" in message
    assert "run the same command again" in message
    assert Path(tmp_path / "v.db").exists()
