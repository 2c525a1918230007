"""A saved rollout (.npz) is checked on load: fields that disagree are one line naming the
file and the field, never a record that loads and reports success."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.errors import FileFormatError, WfError
from wf_mujoco.sim.executor import Rollout
from wf_mujoco.sim.rollout_file import ARRAYS, MAX_ELEMENTS, read_rollout_file


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """The fields of a real, short rollout (2 control periods) as the .npz holds them."""
    r = Rollout(
        times=np.array([0.0, 0.05, 0.1]),
        states=np.zeros((3, 4)),
        estimates=np.zeros((3, 4)),
        observations=np.zeros((3, 2)),
        actions=np.zeros((2, 2)),
        status="goal",
        reason="reached the goal region",
        events=[{"time": 0.1, "kind": "goal", "reason": "reached the goal region"}],
        info={"seed": 3},
    )
    path = r.save(tmp_path_factory.mktemp("saved") / "r.npz")
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def write(tmp_path, fields, **changes):
    fields = dict(fields) | changes
    fields = {k: v for k, v in fields.items() if v is not None}
    path = tmp_path / "r.npz"
    np.savez(path, **fields)
    return path


def meta(fields, **changes):
    m = json.loads(str(fields["meta"])) | changes
    return np.array(json.dumps(m))


def test_a_good_file_loads(tmp_path, saved):
    r = Rollout.load(write(tmp_path, saved))
    assert r.success and r.steps == 2 and r.info == {"seed": 3}


def test_a_real_rollout_round_trips(tmp_path):
    from wf_mujoco.feedback import OpenLoop, rest_action
    from wf_mujoco.sensing.base import PerfectState
    from wf_mujoco.sim.executor import execute
    from wf_mujoco.sim.model_world import ModelWorld

    sc = scenarios.load("bug-trap")
    plan = OpenLoop(np.ones((5, 2)) * 0.5, 0.05, final_action=rest_action(sc.system))
    r = execute(ModelWorld(sc), plan, PerfectState(), horizon=0.5)
    back = Rollout.load(r.save(tmp_path / "r.npz"))
    np.testing.assert_array_equal(back.states, r.states)
    assert (back.status, back.steps) == (r.status, r.steps)


def one_line(path, match):
    with pytest.raises(FileFormatError, match=match) as info:
        Rollout.load(path)
    text = str(info.value)
    assert "\n" not in text and str(path) in text
    return text


def test_fifty_states_for_two_time_steps(tmp_path, saved):
    path = write(tmp_path, saved, states=np.zeros((50, 4)))
    one_line(path, r"\[states\]: shape \(50, 4\) disagrees with 3 times")


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("times", np.zeros((3, 1)), r"\[times\]: expected shape"),
        ("times", np.zeros(0), r"\[times\]: expected shape"),
        ("times", np.array([0.0, np.nan, 0.1]), r"\[times\]: holds NaN"),
        ("times", np.array([0.0, 0.1, 0.05]), r"\[times\]: not non-decreasing"),
        ("estimates", np.zeros((3, 3)), r"\[estimates\]: .*4 components"),
        ("observations", np.zeros(3), r"\[observations\]: shape \(3,\) disagrees"),
        ("actions", np.zeros((3, 2)), r"\[actions\]: shape \(3, 2\) disagrees with 3 times"),
        ("actions", np.full((2, 2), np.inf), r"\[actions\]: holds NaN"),
        ("states", np.full((3, 4), np.nan), r"\[states\]: non-finite values .*'goal'"),
        ("states", np.array([["a"] * 4] * 3), r"\[states\]: holds <U1 values, not numbers"),
        ("states", None, r"\[states\]: missing"),
    ],
)
def test_a_field_that_disagrees_is_named(tmp_path, saved, field, value, match):
    one_line(write(tmp_path, saved, **{field: value}), match)


def test_a_diverged_rollout_may_end_in_nan(tmp_path, saved):
    states = np.zeros((3, 4))
    states[-1] = np.nan
    m = meta(saved, status="diverged", reason="the state became non-finite")
    r = Rollout.load(write(tmp_path, saved, states=states, meta=m))
    assert r.status == "diverged" and not r.success


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (lambda s: meta(s, status="won"), r"\[meta.status\]: 'won' is not one of goal"),
        (lambda s: meta(s, reason=3), r"\[meta.reason\]"),
        (lambda s: meta(s, events={}), r"\[meta.events\]"),
        (lambda s: meta(s, info=[]), r"\[meta.info\]"),
        (lambda s: meta(s, extra=1), r"\[meta\]: unknown key 'extra'"),
        (lambda s: np.array("{not json"), r"\[meta\]: not JSON"),
        (lambda s: np.array("[1]"), r"\[meta\]: expected a JSON object"),
        (lambda s: np.zeros(3), r"\[meta\]: expected one JSON string"),
    ],
)
def test_bad_metadata_is_named(tmp_path, saved, value, match):
    one_line(write(tmp_path, saved, meta=value(saved)), match)


def test_not_an_npz(tmp_path):
    text = tmp_path / "r.npz"
    text.write_text("hello")
    one_line(text, r"not an \.npz archive")
    np.save(tmp_path / "a.npy", np.zeros(3))
    one_line(tmp_path / "a.npy", r"a single \.npy array")
    empty = tmp_path / "e.npz"
    empty.write_bytes(b"")
    one_line(empty, r"not an \.npz archive")


def test_a_missing_file_is_one_line(tmp_path):
    with pytest.raises(WfError, match=r"cannot read the rollout file .*no such file"):
        Rollout.load(tmp_path / "nowhere.npz")
    with pytest.raises(WfError, match="not a regular file"):
        Rollout.load(tmp_path)


def test_a_huge_array_is_refused_from_its_header(tmp_path, saved):
    """A member claiming more than MAX_ELEMENTS values is refused before it is read: the
    file holds a header for 10**9 values and no data."""
    import io
    import zipfile

    path = write(tmp_path, saved)
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**9 // 4, 4)}
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist() if n != "states.npy"}
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    with zipfile.ZipFile(path, "w") as z:
        for n, data in members.items():
            z.writestr(n, data)
        z.writestr("states.npy", buf.getvalue())
    assert 10**9 > MAX_ELEMENTS
    one_line(path, rf"\[states\]: claims .* more than {MAX_ELEMENTS:,}")


def test_fields_are_exactly_those_rollout_takes(saved):
    assert set(saved) == {*ARRAYS, "meta"}
    assert callable(read_rollout_file)
