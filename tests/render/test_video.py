"""Offscreen video: frames show the scene and follow the robot; mp4 and gif files read back.

These tests need offscreen OpenGL (EGL through Mesa on CI: libegl1 libegl-mesa0
libgl1-mesa-dri libgbm1). Without it they fail with the renderer's message saying what
to install; they never skip.
"""

from __future__ import annotations

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.render.video import iter_frames, render_frames, render_rollout, write_video
from wf_mujoco.resources import asset_xml
from wf_mujoco.sim.scene import build_scene

W, H, T = 160, 120, 10


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_string(asset_xml("puck"))
    if spec.body("base") is None:
        spec.body("puck").name = "base"
    sc = scenarios.load("bug-trap")
    return build_scene(sc, spec, plan_path=np.array([[10.0, 10.0], [3.0, 10.0]])).model


@pytest.fixture(scope="module")
def qpos(model) -> np.ndarray:
    """The puck crossing the workspace diagonally, (T, nq)."""
    q = np.zeros((T, model.nq))
    q[:, :2] = np.linspace([2.0, 2.0], [18.0, 18.0], T)
    return q


@pytest.fixture(scope="module")
def frames(model, qpos) -> np.ndarray:
    return render_frames(model, qpos, camera="top", width=W, height=H)


def mean_abs_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a.astype(int) - b.astype(int)).mean())


def test_top_frames_show_the_scene_and_the_moving_robot(frames, model):
    assert frames.shape == (T, H, W, 3) and frames.dtype == np.uint8
    assert (frames.reshape(T, -1).std(axis=1) > 10.0).all(), "blank frames"
    for k in range(T - 1):
        assert mean_abs_diff(frames[k], frames[k + 1]) > 0.0, f"frames {k}, {k + 1} equal"
    # Rendering is deterministic: the same state gives the same image.
    still = render_frames(model, np.zeros((2, model.nq)), camera="top", width=W, height=H)
    assert mean_abs_diff(still[0], still[1]) == 0.0


def test_track_camera_follows_the_robot(model, qpos):
    frames = render_frames(model, qpos[:3], camera="track", width=W, height=H, fast=False)
    assert (frames.reshape(3, -1).std(axis=1) > 10.0).all()
    # The camera moves with the puck: the puck stays in the middle while the floor slides.
    assert mean_abs_diff(frames[0], frames[1]) > 1.0
    centre = frames[:, H // 2 - 4 : H // 2 + 4, W // 2 - 4 : W // 2 + 4].astype(int)
    assert (centre[..., 2] > centre[..., 0] + 40).all(), "the blue puck is not at the centre"


def test_stepping_simulation_renders_from_mjdata(model):
    data = mujoco.MjData(model)
    data.qpos[:2] = [4.0, 4.0]
    data.qvel[:2] = [3.0, 0.0]

    def rollout():
        for _ in range(3):
            for _ in range(25):
                mujoco.mj_step(model, data)
            yield data

    frames = render_frames(model, rollout(), camera="top", width=W, height=H)
    assert frames.shape == (3, H, W, 3)
    assert mean_abs_diff(frames[0], frames[2]) > 0.0


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_videos_read_back(frames, tmp_path, suffix):
    path = write_video(frames, tmp_path / "out" / f"clip{suffix}", fps=10)
    assert path.is_file() and path.stat().st_size > 500
    back = iio.imread(path, index=None)
    assert back.shape[0] == T and back.shape[1:3] == (H, W)
    # Lossy, but the same pictures.
    assert mean_abs_diff(back[..., :3], frames) < 12.0


def test_odd_sizes_are_padded_for_mp4(frames, tmp_path):
    path = write_video(frames[:, : H - 1, : W - 1], tmp_path / "odd.mp4", fps=10)
    assert iio.imread(path, index=0).shape == (H, W, 3)


def test_render_rollout_writes_one_frame_per_state(model, qpos, tmp_path):
    out = tmp_path / "rollout.mp4"
    path = render_rollout(model, qpos, out, camera="top", fps=10, width=W, height=H, progress=False)
    assert iio.imread(path, index=None).shape[0] == T


def test_errors_say_what_to_use(model, qpos, tmp_path):
    with pytest.raises(ConfigError, match=r"\.mp4, \.gif"):
        write_video(np.zeros((1, 8, 8, 3), np.uint8), tmp_path / "clip.avi", fps=10)
    with pytest.raises(ConfigError, match=r"\.mp4, \.gif"):
        render_rollout(model, qpos, tmp_path / "clip.webm", progress=False)
    with pytest.raises(ConfigError, match=r"no camera 'side'.*cameras: top, track"):
        iter_frames(model, qpos, camera="side")
    with pytest.raises(ConfigError, match="offwidth"):
        iter_frames(model, qpos, width=4000, height=100)
    with pytest.raises(InvalidStateError, match="nq"):
        iter_frames(model, qpos[:, :1])
    with pytest.raises(InvalidStateError, match="no frames"):
        write_video([], tmp_path / "empty.gif", fps=10)
    with pytest.raises(ConfigError, match="fps"):
        write_video(np.zeros((1, 8, 8, 3), np.uint8), tmp_path / "clip.gif", fps=0)
