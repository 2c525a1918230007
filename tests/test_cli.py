"""The wf-mujoco command: its subcommands work and bad input gets one line, exit status 2."""

from __future__ import annotations

import numpy as np

from wf_mujoco import cli, scenarios
from wf_mujoco.demo import random_rollout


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


def test_demo_writes_figure_and_table(tmp_path, capsys):
    args = ["demo", "--out", str(tmp_path), "--rollouts", "2", "--no-progress"]
    args += ["--scenario", "open-field", "--scenario", "bug-trap"]
    assert cli.main(args) == 0
    assert (tmp_path / "demo.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "open-field" in out and "bug-trap" in out


def test_random_rollout_reproduces_and_stops_at_collision():
    sc = scenarios.load("diff-drive-maze")
    a = random_rollout(sc, np.random.default_rng(3))
    b = random_rollout(sc, np.random.default_rng(3))
    np.testing.assert_array_equal(a.states, b.states)
    # Every state but a collision's last one is free; the rollout stops at the first hit.
    assert sc.is_free(a.states[:-1]).all()
    if a.collided:
        assert not sc.is_free(a.states[-1]) and not a.reached_goal
