"""Where a video may go: a file with a video suffix, never a directory or under a file."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco.errors import ConfigError
from wf_mujoco.render.video import write_video

FRAMES = [np.zeros((4, 4, 3), dtype=np.uint8)] * 2


@pytest.mark.parametrize(
    ("make", "name", "fragment"),
    [
        (None, "clip.avi", "unsupported video file suffix '.avi'"),
        ("dir", "clip.mp4", "is a directory"),
        ("file", "clip.gif/inner.gif", "is a file, not a directory"),
    ],
)
def test_a_video_path_that_cannot_be_a_video_file_is_one_line(tmp_path, make, name, fragment):
    first = tmp_path / name.split("/")[0]
    if make == "dir":
        first.mkdir()
    elif make == "file":
        first.write_bytes(b"mine")
    before = sorted(tmp_path.rglob("*"))
    with pytest.raises(ConfigError) as info:
        write_video(FRAMES, tmp_path / name, fps=5)
    assert "\n" not in str(info.value) and fragment in str(info.value)
    assert sorted(tmp_path.rglob("*")) == before
