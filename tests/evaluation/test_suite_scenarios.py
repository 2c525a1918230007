"""A suite's own scenarios: files (relative, absolute), inline tables; stored with the suite,
shipped to workers with the tasks, and a changed file refused on resume."""

from __future__ import annotations

import dataclasses
import sqlite3
import tomllib
from importlib.resources import files
from pathlib import Path

import pytest

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError
from wf_mujoco.evaluation.runner import rows_equal, run_suite
from wf_mujoco.evaluation.spec import load_suite, load_suite_text
from wf_mujoco.evaluation.store import ResultStore
from wf_mujoco.scenarios.bundle import ScenarioBundle
from wf_mujoco.scenarios.toml_tools import to_toml

BUG_TRAP = files("wf_mujoco.scenarios").joinpath("library/bug-trap.toml").read_text()

SUITE = """\
name = "mine"
seed = 3
rollouts = 2
batch = 2
horizon = 2.0
scenarios = [{refs}]

[[plans]]
name = "tracker"

[[sweeps]]
mismatch = "mass_scale"
distribution = "uniform"
magnitudes = [0.0, 0.3]
"""


def my_trap(name: str = "my-trap", start: str = "[10.0, 9.5, 0.0, 0.0]") -> str:
    """bug-trap's text with another name and start."""
    text = BUG_TRAP.replace('name = "bug-trap"', f'name = "{name}"')
    return text.replace("state = [10.0, 10.0, 0.0, 0.0]", f"state = {start}")


def inline(text: str, key: str) -> str:
    """A scenario file's text as a suite's ``[scenario.KEY]`` tables."""
    out = [f"[scenario.{key}]"]
    for line in text.splitlines():
        if line.startswith("[["):
            line = f"[[scenario.{key}.{line[2:]}"
        elif line.startswith("["):
            line = f"[scenario.{key}.{line[1:]}"
        out.append(line)
    return "\n".join(out) + "\n"


def suite(*refs: str) -> str:
    return SUITE.format(refs=", ".join(f'"{r}"' for r in refs))


@pytest.fixture
def trap_file(tmp_path) -> Path:
    folder = tmp_path / "scen"
    folder.mkdir()
    path = folder / "my_trap.toml"
    path.write_text(my_trap())
    return path


def run_rows(spec, db, **backend) -> list[dict]:
    stats = run_suite(spec, db, progress=False, **backend)
    assert stats.written == spec.total == 4
    with ResultStore(db) as store:
        return store.rows()


def test_a_file_relative_absolute_and_inline_give_the_same_rows(tmp_path, trap_file):
    specs = tmp_path / "specs"
    specs.mkdir()
    (specs / "rel.toml").write_text(suite("../scen/my_trap.toml"))
    relative = load_suite(specs / "rel.toml")
    absolute = load_suite_text(suite(str(trap_file)), origin="abs.toml")
    inlined = load_suite_text(suite("my-trap") + "\n" + inline(my_trap(), "my-trap"), origin="i")
    for spec in (relative, absolute, inlined):
        assert spec.scenarios == ("my-trap",)
        assert {c.scenario for c in spec.cells()} == {"my-trap"}
        assert spec.scenario("my-trap").start.tolist() == [10.0, 9.5, 0.0, 0.0]
    assert [s.kind for s in (*relative.sources, *inlined.sources)] == ["file", "inline"]
    rows = run_rows(relative, tmp_path / "rel.db")
    assert rows_equal(rows, run_rows(absolute, tmp_path / "abs.db"))
    assert rows_equal(rows, run_rows(inlined, tmp_path / "inline.db"))
    assert {r["scenario"] for r in rows} == {"my-trap"}
    assert all(r["status"] in ("ok", "failed") for r in rows)


def test_a_file_scenario_without_a_name_is_named_by_its_stem(tmp_path):
    path = tmp_path / "stem_only.toml"
    path.write_text(my_trap().replace('name = "my-trap"\n', ""))
    spec = load_suite_text(suite("stem_only.toml"), origin="s.toml", base_dir=tmp_path)
    assert spec.scenarios == ("stem_only",)


def test_the_text_is_in_the_database_and_the_file_is_not_needed_after(tmp_path, trap_file):
    spec_path = tmp_path / "suite.toml"
    spec_path.write_text(suite("scen/my_trap.toml", "open-field"))
    spec = load_suite(spec_path)
    db = tmp_path / "s.db"
    run_suite(spec, db, progress=False)
    trap_file.unlink()
    with ResultStore(db) as store:
        bundles = store.scenario_bundles()
        assert set(bundles) == {"my-trap", "open-field"}
        assert bundles["my-trap"].load().start.tolist() == [10.0, 9.5, 0.0, 0.0]
        assert bundles["open-field"].digest == spec.bundles["open-field"].digest
        stored = store.suite_spec()
        rows = store.rows()
    assert stored.cells() == spec.cells()
    assert stored.scenario("my-trap").name == "my-trap"
    assert {r["scenario"] for r in rows} == {"my-trap", "open-field"}
    # The same suite again on the same database: nothing left to do, nothing read.
    assert run_suite(stored, db, progress=False).written == 0


def test_suite_report_works_after_the_scenario_file_is_deleted(tmp_path, trap_file):
    from wf_mujoco.cli import main

    spec_path = tmp_path / "suite.toml"
    spec_path.write_text(suite("scen/my_trap.toml"))
    db = tmp_path / "s.db"
    run_suite(load_suite(spec_path), db, progress=False)
    trap_file.unlink()
    out = tmp_path / "report"
    assert main(["suite", "report", str(db), "--out", str(out)]) == 0
    assert "my-trap" in (out / "summary.md").read_text()


def test_a_changed_scenario_file_is_refused_on_resume_naming_it(tmp_path, trap_file):
    spec_path = tmp_path / "suite.toml"
    spec_path.write_text(suite("scen/my_trap.toml"))
    db = tmp_path / "c.db"
    run_suite(load_suite(spec_path), db, progress=False)
    assert run_suite(load_suite(spec_path), db, progress=False).written == 0  # unchanged
    trap_file.write_text(my_trap(start="[10.0, 10.5, 0.0, 0.0]"))
    with pytest.raises(ConfigError) as info:
        run_suite(load_suite(spec_path), db, progress=False)
    message = str(info.value)
    assert "\n" not in message
    assert f"scenario file {trap_file} changed since this run started" in message


def test_a_changed_mjcf_of_a_scenario_file_is_refused_naming_it(tmp_path):
    puck = files("wf_mujoco").joinpath("assets/puck.xml").read_text()
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "puck.xml").write_text(puck)
    (tmp_path / "trap.toml").write_text(
        my_trap().replace("horizon = 60.0", 'horizon = 60.0\nmodel = "models/puck.xml"')
    )
    spec_path = tmp_path / "suite.toml"
    spec_path.write_text(suite("trap.toml"))
    spec = load_suite(spec_path)
    assert set(spec.bundles["my-trap"].files) == {"models/puck.xml"}
    db = tmp_path / "m.db"
    run_suite(spec, db, progress=False)
    (tmp_path / "models" / "puck.xml").write_text(puck + "<!-- edited -->\n")
    with pytest.raises(ConfigError) as info:
        run_suite(load_suite(spec_path), db, progress=False)
    message = str(info.value)
    assert "\n" not in message
    assert f"scenario file {tmp_path / 'trap.toml'} changed (its file 'models/puck.xml')" in (
        message
    )


def test_a_changed_builtin_scenario_is_refused_on_resume(tmp_path):
    spec = load_suite_text(suite("bug-trap"), origin="b.toml")
    db = tmp_path / "b.db"
    run_suite(spec, db, progress=False)
    # As if the run had started with another wf_mujoco, whose bug-trap was not this one.
    older = dataclasses.replace(spec.bundles["bug-trap"], text=BUG_TRAP + "# older\n")
    with sqlite3.connect(db) as conn:
        conn.execute("UPDATE scenarios SET bundle = ? WHERE ref = 'bug-trap'", (older.to_json(),))
    conn.close()
    with pytest.raises(ConfigError, match="built-in scenario 'bug-trap' changed since this run"):
        run_suite(spec, db, progress=False)


def test_two_scenarios_with_one_name_are_refused(tmp_path):
    (tmp_path / "copy.toml").write_text(BUG_TRAP)
    with pytest.raises(ConfigError) as info:
        load_suite_text(suite("bug-trap", "copy.toml"), origin="t.toml", base_dir=tmp_path)
    message = str(info.value)
    assert "\n" not in message
    assert "scenarios 'bug-trap' and 'copy.toml' are both named 'bug-trap'" in message


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        (suite("nowhere.toml"), ["no scenario file", "nowhere.toml", "spec's directory"]),
        (suite("bug-trap", "bug-trap"), ["'bug-trap' is listed twice"]),
        (
            suite("bug-trap") + inline(my_trap(), "extra"),
            ["t.toml:", "inline scenario 'extra' is not listed in scenarios"],
        ),
        (
            suite("open-field") + inline(my_trap(), "open-field"),
            ["has the name of a built-in scenario"],
        ),
        (
            suite("trap") + inline(my_trap("trap", start="[10.0, 10.0]"), "trap"),
            ["t.toml:", "scenario.trap.start.state", "expected 4 values"],
        ),
        (
            suite("trap") + inline(my_trap("other"), "trap"),
            ["scenario.trap.name", "leave 'name' out"],
        ),
    ],
    ids=["no-file", "twice", "not-listed", "builtin-name", "bad-start", "other-name"],
)
def test_bad_scenario_entries_get_one_located_line(tmp_path, text, fragments):
    with pytest.raises(ConfigError) as info:
        load_suite_text(text, origin="t.toml", base_dir=tmp_path)
    message = str(info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, message


def test_an_inline_scenario_error_points_at_its_line_in_the_spec():
    text = suite("trap") + inline(my_trap("trap", start="[10.0, 10.0]"), "trap")
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.startswith("state ="))
    with pytest.raises(ConfigError, match=rf"^t\.toml:{line}: "):
        load_suite_text(text, origin="t.toml")


def test_workers_reparse_from_the_bundles_alone(tmp_path, trap_file):
    spec = load_suite_text(suite(str(trap_file)), origin="w.toml")
    trap_file.unlink()
    again = load_suite_text(
        spec.text, origin=spec.source, bundles={s.ref: s.bundle for s in spec.sources}
    )
    assert again.cells() == spec.cells()
    with pytest.raises(ConfigError, match="no stored text of scenario"):
        load_suite_text(spec.text, origin=spec.source, bundles={})


@pytest.mark.parametrize("name", scenarios.names())
def test_the_toml_writer_round_trips_every_builtin_scenario(name):
    doc = tomllib.loads(files("wf_mujoco.scenarios").joinpath(f"library/{name}.toml").read_text())
    assert tomllib.loads(to_toml(doc)) == doc


def test_the_toml_writer_round_trips_odd_values():
    doc = {
        "s": 'a "quoted"\nline\t\\ é',
        "odd key": [1, -2.5, float("inf"), True],
        "t": {"u": {"v": [[1, 2], []]}, "inline": [{"a": 1}, {"b": {"c": "d"}}]},
        "arr": [{"x": 1, "sub": {"y": 2}}, {"x": 3}],
    }
    assert tomllib.loads(to_toml(doc)) == doc


def test_a_database_from_before_scenarios_were_stored_still_opens(tmp_path):
    spec = load_suite_text(suite("bug-trap"), origin="old.toml")
    db = tmp_path / "old.db"
    run_suite(spec, db, progress=False)
    with sqlite3.connect(db) as conn:
        conn.execute("DROP TABLE scenarios")
    conn.close()
    with ResultStore(db) as store:
        assert store.scenario_bundles() == {}
        assert store.suite_spec().cells() == spec.cells()
    assert run_suite(spec, db, progress=False).written == 0  # resumes, and stores them now
    with ResultStore(db) as store:
        assert isinstance(store.scenario_bundles()["bug-trap"], ScenarioBundle)
