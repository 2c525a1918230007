"""What the writing commands write: where the user asked, and one line saying so.

``rollout --save``/``--video``, ``render --out``, ``scenarios show --out`` and ``suite
report --out`` either write the named file (or a file named after the scenario and seed
inside a named directory) and print ``wrote ...``, or refuse in one line, before any
work, leaving nothing behind.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import wf_mujoco.assembly
from wf_mujoco import cli
from wf_mujoco.evaluation.runner import run_suite
from wf_mujoco.evaluation.spec import load_suite_text

ROLLOUT = ["rollout", "open-field", "--horizon", "0.5", "--seed", "3"]


def files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


@pytest.fixture
def cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def fake_render(monkeypatch):
    """render_run writing a few bytes: where the video goes is the point, not its frames."""
    rendered = []

    def render(run, path, **kwargs):
        rendered.append(Path(path))
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_bytes(b"\0" * 16)
        return Path(path)

    monkeypatch.setattr(wf_mujoco.assembly, "render_run", render)
    return rendered


def test_save_into_a_directory_names_the_file_it_wrote(cwd, capsys):
    (cwd / "runs").mkdir()
    assert cli.main([*ROLLOUT, "--save", "runs"]) == 0
    out = capsys.readouterr().out
    assert "wrote runs/open-field_seed3.npz (the rollout record)" in out.splitlines()
    assert files(cwd) == {cwd / "runs", cwd / "runs/open-field_seed3.npz"}  # no runs.npz
    assert cli.main([*ROLLOUT, "--save", "new/"]) == 0  # a name ending in / is a directory
    assert (cwd / "new/open-field_seed3.npz").is_file()
    assert cli.main([*ROLLOUT, "--save", "r.npz"]) == 0
    assert "wrote r.npz (the rollout record)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("option", "value"),
    [("--save", "runs"), ("--save", "r.NPZ"), ("--save", "r.txt"), ("--video", "v.avi")],
)
def test_a_save_or_video_path_of_another_kind_is_one_line_before_the_rollout(
    cwd, capsys, monkeypatch, option, value
):
    def no_rollout(*args, **kwargs):
        raise AssertionError("the rollout ran before the path was checked")

    monkeypatch.setattr(wf_mujoco.assembly, "run_rollout", no_rollout)
    assert cli.main([*ROLLOUT, option, value]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"{option} '{value}'" in err and "or a directory" in err
    assert files(cwd) == set()


def test_render_into_a_directory(cwd, capsys, fake_render):
    (cwd / "videos").mkdir()
    assert cli.main(["render", "open-field", "--horizon", "0.5", "--out", "videos"]) == 0
    assert fake_render == [Path("videos/open-field_seed0.mp4")]
    assert "wrote videos/open-field_seed0.mp4 (the video)" in capsys.readouterr().out
    assert cli.main([*ROLLOUT, "--video", "a.gif", "--json"]) == 0
    assert fake_render[-1] == Path("a.gif")


def test_scenarios_show_says_what_it_wrote(cwd, capsys):
    assert cli.main(["scenarios", "show", "open-field", "--out", "f.png"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "wrote f.png (the scenario's figure)"
    assert cli.main(["scenarios", "show", "open-field", "--out", "f.xyz"]) == 2
    assert files(cwd) == {cwd / "f.png"}


SUITE = """\
name = "tiny"
seed = 1
rollouts = 1
batch = 1
horizon = 1.0
scenarios = ["open-field"]
filters = ["perfect"]
[[plans]]
name = "open-loop"
[[sweeps]]
mismatch = "mass_scale"
distribution = "uniform"
magnitudes = [0.0]
"""


@pytest.fixture(scope="module")
def tiny_db(tmp_path_factory):
    db = tmp_path_factory.mktemp("tiny") / "tiny.db"
    run_suite(load_suite_text(SUITE, origin="tiny.toml"), db, progress=False)
    return db


def test_suite_report_says_what_it_wrote_in_one_line(cwd, capsys, tiny_db, fake_render):
    assert cli.main(["suite", "report", str(tiny_db), "--out", "rep"]) == 0
    (line,) = capsys.readouterr().out.splitlines()
    written = sorted(p.relative_to(cwd / "rep").as_posix() for p in files(cwd / "rep"))
    figures = [n for n in written if n.endswith(".png")]
    videos = [n for n in written if n.startswith("videos/") and n.endswith(".mp4")]
    assert figures and len(videos) == 2
    assert line == f"wrote summary.md, summary.html, {len(figures)} figures, 2 videos into rep/"
    assert all(p.is_relative_to(cwd / "rep") for p in files(cwd))


def test_suite_report_into_a_file_is_one_line(cwd, capsys, tiny_db):
    (cwd / "taken").write_text("mine")
    assert cli.main(["suite", "report", str(tiny_db), "--out", "taken", "--no-videos"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "is a file" in err
    assert (cwd / "taken").read_text() == "mine" and files(cwd) == {cwd / "taken"}
