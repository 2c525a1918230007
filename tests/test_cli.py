"""The wf-mujoco command: its subcommands work and bad input gets one line, exit status 2."""

from __future__ import annotations

import json

import pytest

from wf_mujoco import cli, scenarios


def test_scenarios_list(capsys):
    assert cli.main(["scenarios", "list"]) == 0
    out = capsys.readouterr().out
    for name in scenarios.names():
        assert name in out


def test_scenarios_show_writes_figure(tmp_path, capsys):
    out = tmp_path / "fig.png"
    assert cli.main(["scenarios", "show", "trailer-yard", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "car-trailers" in text and "goal" in text


def test_systems_list(capsys):
    assert cli.main(["systems", "list"]) == 0
    assert "lander" in capsys.readouterr().out


def test_unknown_scenario_is_one_line_error(capsys):
    assert cli.main(["scenarios", "show", "nowhere"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wf-mujoco: error:") and "\n" not in err
    assert "bug-trap" in err


TINY_SUITE = """\
name = "tiny"
rollouts = 2
batch = 2
horizon = 3.0
scenarios = ["bug-trap"]
filters = ["auto"]
[[plans]]
name = "tracker"
[[sweeps]]
mismatch = "mass_scale"
distribution = "uniform"
magnitudes = [0.0, 0.3]
"""


def test_demo_runs_and_reports_a_suite(tmp_path, capsys):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY_SUITE)
    out = tmp_path / "out"
    args = ["demo", "--out", str(out), "--suite", str(suite), "--workers", "1", "--no-progress"]
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    assert "bug-trap" in text and "ε=0.3" in text
    assert (out / "tiny.db").is_file() and (out / "report" / "summary.html").is_file()
    assert len(list((out / "report" / "videos").glob("*.mp4"))) == 2  # worst and typical
    # suite status, export and a second run that has nothing left to do
    assert cli.main(["suite", "status", str(out / "tiny.db"), "--json"]) == 0
    status = json.loads(capsys.readouterr().out)
    assert (status["total"], status["done"], status["left"]) == (4, 4, 0)
    assert (
        cli.main(["suite", "export", str(out / "tiny.db"), "--csv", str(tmp_path / "r.csv")]) == 0
    )
    assert len((tmp_path / "r.csv").read_text().splitlines()) == 5
    args = ["suite", "run", str(suite), "--db", str(out / "tiny.db"), "--workers", "1"]
    assert cli.main([*args, "--no-progress"]) == 0
    assert "0 rollouts" in capsys.readouterr().out


def test_suite_list_and_show(capsys):
    assert cli.main(["suite", "list"]) == 0
    assert "quick" in capsys.readouterr().out
    assert cli.main(["suite", "show", "quick"]) == 0
    assert 'name = "quick"' in capsys.readouterr().out


def test_suite_status_of_a_missing_db_is_one_line(tmp_path, capsys):
    assert cli.main(["suite", "status", str(tmp_path / "none.db")]) == 2
    assert "no results database" in capsys.readouterr().err


def test_rollout_json(capsys):
    args = ["rollout", "bug-trap", "--filter", "kalman", "--mismatch", "mass_scale=1.2"]
    assert cli.main([*args, "--json", "--seed", "3"]) == 0
    record = json.loads(capsys.readouterr().out)
    for key in ("success", "collided", "reason", "time", "final_error", "steps"):
        assert key in record
    assert record["success"] and record["mismatch"] == {"mass_scale": 1.2}


def test_render_gif(tmp_path, capsys):
    out = tmp_path / "r.gif"
    args = ["render", "open-field", "--out", str(out), "--horizon", "1", "--width", "96"]
    assert cli.main([*args, "--height", "72", "--camera", "top"]) == 0
    assert out.stat().st_size > 1_000


def test_gap_json(capsys):
    assert cli.main(["gap", "bug-trap", "--samples", "3", "--horizon", "4", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["horizon"] for r in rows] == [1, 4, 1, 4]
    assert rows[0]["setting"] == "nominal" and rows[0]["position_mean"] < 0.01


def test_unknown_mismatch_and_plan_are_one_line_errors(capsys):
    assert cli.main(["rollout", "bug-trap", "--mismatch", "mass=1.2"]) == 2
    err = capsys.readouterr().err
    assert "unknown mismatch 'mass'" in err and "mass_scale" in err
    assert cli.main(["rollout", "bug-trap", "--plan", "magic"]) == 2
    assert "tracker" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["plans", "filters", "planners", "systems", "mismatch"])
def test_registry_lists_show_every_name_with_parameters_and_needs(kind, capsys):
    assert cli.main([kind, "list", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    names = {r["name"] for r in rows}
    expected = {
        "plans": {"tracker", "value-iteration", "localize"},
        "filters": {"kalman", "ukf", "particle"},
        "planners": {"rrt", "sst", "lattice"},
        "systems": {"dubins", "lander", "diff-drive"},
        "mismatch": {"mass_scale", "thrust_scale"},
    }[kind]
    assert expected <= names
    by_name = {r["name"]: r for r in rows}
    if kind == "plans":
        assert by_name["pd"]["requires"] == ["point-mass"]
        assert by_name["pd"]["parameters"] == {"kp": 1.0, "kd": 1.8, "speed": 0.8, "lookahead": 0.5}
    if kind == "systems":
        assert (
            "thrusters" in by_name["lander"]["tags"]
            and "reverses" in by_name["reeds-shepp"]["tags"]
        )
    if kind == "mismatch":
        assert by_name["thrust_scale"]["requires"] == ["thrusters"]
    assert cli.main([kind, "list"]) == 0
    text = capsys.readouterr().out
    assert all(name in text for name in expected)


def test_plan_and_filter_parameters_from_the_command_line(capsys):
    args = ["rollout", "bug-trap", "--plan", "pd", "--plan-param", "kp=1.5", "--json"]
    assert (
        cli.main(
            [*args, "--horizon", "2", "--filter", "kalman", "--filter-param", "accel_sigma=0.2"]
        )
        == 0
    )
    assert '"steps": 40' in capsys.readouterr().out
    assert cli.main(["rollout", "bug-trap", "--plan", "pd", "--plan-param", "gain=3"]) == 2
    err = capsys.readouterr().err
    assert "plan 'pd' has no parameter 'gain'; accepted parameters: kd, kp, lookahead, speed" in err
    assert cli.main(["rollout", "bug-trap", "--plan-param", "kp"]) == 2
    assert "write KEY=VALUE" in capsys.readouterr().err


# ------------------------------------------------------------------ ordinary mistakes


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and "\n" not in err, err
    assert err.startswith("wf-mujoco: error:"), err
    return err


def test_a_file_os_error_is_one_line_naming_the_path(monkeypatch, capsys):
    def export(args):
        open("/proc/wf-mujoco-missing/x.csv", "w")

    monkeypatch.setattr(cli, "_suite_export", export)
    assert cli.main(["suite", "export", "r.db", "--csv", "/proc/wf-mujoco-missing/x.csv"]) == 2
    err = _one_error_line(capsys)
    assert "cannot write /proc/wf-mujoco-missing/x.csv: no such directory" in err
    assert "create it or choose another path" in err


def test_a_non_utf8_scenario_is_a_config_error_for_the_api_too(tmp_path):
    from wf_mujoco.errors import ConfigError

    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(ConfigError, match=r"latin1.toml:1: .*byte 0xe9 at position 11"):
        scenarios.load(path)


def test_a_bug_keeps_its_traceback_and_says_so(monkeypatch, capsys):
    def broken(args):
        raise TypeError("a bug")

    monkeypatch.setattr(cli, "_scenarios_list", broken)
    assert cli.main(["scenarios", "list"]) == 70
    err = capsys.readouterr().err
    assert "Traceback" in err and "TypeError: a bug" in err
    assert err.strip().splitlines()[-1].startswith("wf-mujoco: internal error: TypeError")


def test_debug_re_raises(monkeypatch):
    with pytest.raises(Exception, match="unknown scenario"):
        cli.main(["--debug", "scenarios", "show", "nowhere"])
    monkeypatch.setenv("WF_MUJOCO_DEBUG", "1")
    with pytest.raises(Exception, match="unknown scenario"):
        cli.main(["scenarios", "show", "nowhere"])


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["rollout", "open-field", "--seed", "-1"], "a seed is 0 to"),
        (["rollout", "open-field", "--seed", str(2**63)], "a seed is 0 to"),
        (["gap", "open-field", "--seed", "x"], "not a whole number"),
        (["render", "open-field", "--fps", "0", "--out", "v.mp4"], "finite number > 0"),
        (["render", "open-field", "--fps", "nan", "--out", "v.mp4"], "finite number > 0"),
    ],
)
def test_argument_ranges(args, match, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(args)
    assert info.value.code == 2
    assert match in capsys.readouterr().err


def test_seed_bounds():
    assert cli.seed_argument("0") == 0 and cli.seed_argument(str(2**63 - 1)) == 2**63 - 1
    assert cli.positive_float("0.5") == 0.5


def test_scenarios_show_refuses_an_unknown_figure_suffix(tmp_path, capsys):
    assert cli.main(["scenarios", "show", "open-field", "--out", str(tmp_path / "x.xyz")]) == 2
    assert "got '.xyz'" in _one_error_line(capsys)
    assert list(tmp_path.iterdir()) == []


def test_rollout_of_an_mpc_on_an_identified_model_reports_what_the_plan_recorded(capsys):
    args = ["rollout", "canyon-landing", "--plan", "mpc", "--plan-param", "model=identified"]
    args += ["--plan-param", "horizon=10", "--mismatch", "mass_scale=1.3", "--horizon", "1"]
    assert cli.main([*args, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)["plan_info"]
    assert info["solves"] == 20 and info["model"] == "identified" and info["relaxed"]
    mass = info["identified"]["mass"]
    assert mass["low"] <= mass["estimate"] <= mass["high"] and mass["estimate"] > 1.1
    assert "statuses" not in info  # the per-period list is in the saved rollout
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "plan: 20 solves, 0 fallbacks" in out and "identified mass" in out


def test_plans_list_says_every_plan_takes_a_model(capsys):
    assert cli.main(["plans", "list"]) == 0
    assert "every plan also takes model=nominal|identified" in capsys.readouterr().out
