"""The wf-mujoco command: its subcommands work and bad input gets one line, exit status 2."""

from __future__ import annotations

import json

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


def test_demo_writes_figure_video_and_table(tmp_path, capsys):
    args = ["demo", "--out", str(tmp_path), "--rollouts", "2", "--no-progress"]
    args += ["--scenario", "bug-trap", "--scenario", "parallel-parking"]
    assert cli.main(args) == 0
    assert (tmp_path / "demo.png").stat().st_size > 10_000
    assert (tmp_path / "demo.mp4").stat().st_size > 10_000
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[1:3]}
    assert rows["bug-trap"][4] == "2"  # both worlds reached the goal
    assert rows["parallel-parking"][5] == "2"  # the forward tracker cannot park: collisions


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
