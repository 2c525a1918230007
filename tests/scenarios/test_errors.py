"""Every bad scenario file gets one clear line naming the file, the key and the fix."""

from __future__ import annotations

import pytest

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError, UnknownNameError

GOOD = """\
name = "t"
description = "a test scenario"
tags = ["test"]

[system]
name = "simple-car"
wheelbase = 1.0

[robot]
shape = "rectangle"
length = 1.2
width = 0.6
offset = 0.4

[workspace]
bounds = [0.0, 0.0, 10.0, 10.0]

[[obstacles]]
kind = "disc"
center = [5.0, 5.0]
radius = 1.0

[[obstacles]]
kind = "box"
center = [8.0, 2.0]
size = [1.0, 1.0]

[start]
state = [1.0, 1.0, 0.0]

[goal]
center = [8.0, 8.5, 0.0]
tolerance = [0.5, 0.5, inf]

[true_world]
control_period = 0.05
"""


def load(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return scenarios.load(path)


def expect_error(tmp_path, text, *fragments, cls=ConfigError):
    with pytest.raises(cls) as info:
        load(tmp_path, text)
    message = str(info.value)
    assert "\n" not in message, "errors are one line"
    assert "bad.toml" in message, "errors name the file"
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


def test_good_file_loads(tmp_path):
    sc = load(tmp_path, GOOD)
    assert sc.name == "t" and len(sc.workspace.obstacles) == 2


def test_malformed_toml(tmp_path):
    expect_error(tmp_path, GOOD.replace('name = "t"', 'name = "t'), "malformed TOML", "line 1")


def test_unknown_top_level_key(tmp_path):
    msg = expect_error(tmp_path, "colour = 3\n" + GOOD, "unknown key 'colour'", "workspace")
    assert "bad.toml:1" in msg


def test_unknown_key_in_section_has_line_and_allowed_keys(tmp_path):
    text = GOOD.replace("width = 0.6", "widht = 0.6")
    msg = expect_error(tmp_path, text, "robot.widht", "allowed keys here", "width")
    assert "bad.toml:12" in msg


def test_unknown_key_in_array_of_tables(tmp_path):
    text = GOOD.replace("size = [1.0, 1.0]", "size = [1.0, 1.0]\ncolor = 'red'")
    expect_error(tmp_path, text, "obstacles.1.color", "allowed keys here")


def test_wrong_type(tmp_path):
    expect_error(
        tmp_path, GOOD.replace("length = 1.2", 'length = "long"'), "robot.length", "number"
    )


def test_wrong_state_length(tmp_path):
    text = GOOD.replace("state = [1.0, 1.0, 0.0]", "state = [1.0, 1.0]")
    expect_error(tmp_path, text, "start.state", "expected 3 values", "theta")


def test_nan_in_state(tmp_path):
    text = GOOD.replace("state = [1.0, 1.0, 0.0]", "state = [nan, 1.0, 0.0]")
    expect_error(tmp_path, text, "start.state", "NaN")


def test_start_in_collision(tmp_path):
    text = GOOD.replace("state = [1.0, 1.0, 0.0]", "state = [5.0, 5.0, 0.0]")
    expect_error(tmp_path, text, "start.state", "collision", "move it")


def test_start_outside_workspace(tmp_path):
    text = GOOD.replace("state = [1.0, 1.0, 0.0]", "state = [-3.0, 1.0, 0.0]")
    expect_error(tmp_path, text, "start.state", "outside the workspace")


def test_goal_outside_workspace(tmp_path):
    text = GOOD.replace("center = [8.0, 8.5, 0.0]", "center = [19.0, 8.5, 0.0]")
    expect_error(tmp_path, text, "goal.center", "outside the workspace", "move it inside")


def test_goal_tolerance_must_be_positive(tmp_path):
    text = GOOD.replace("tolerance = [0.5, 0.5, inf]", "tolerance = [0.5, 0.0, inf]")
    expect_error(tmp_path, text, "goal.tolerance", "positive")


def test_unknown_system_lists_known(tmp_path):
    text = GOOD.replace('name = "simple-car"', 'name = "hovercraft"')
    msg = expect_error(tmp_path, text, "unknown system 'hovercraft'", "dubins", "reeds-shepp")
    assert "system.name" in msg


def test_unknown_system_parameter(tmp_path):
    text = GOOD.replace("wheelbase = 1.0", "wheel_base = 1.0")
    expect_error(tmp_path, text, "wheel_base", "wheelbase")


def test_bad_system_parameter_value(tmp_path):
    text = GOOD.replace("wheelbase = 1.0", "wheelbase = -1.0")
    expect_error(tmp_path, text, "wheelbase")


def test_unknown_obstacle_kind(tmp_path):
    text = GOOD.replace('kind = "disc"', 'kind = "blob"')
    expect_error(tmp_path, text, "obstacles.0.kind", "box", "polygon")


def test_self_intersecting_polygon(tmp_path):
    text = GOOD.replace(
        'kind = "disc"\ncenter = [5.0, 5.0]\nradius = 1.0',
        'kind = "polygon"\nvertices = [[4.0, 4.0], [6.0, 6.0], [6.0, 4.0], [4.0, 6.0]]',
    )
    expect_error(tmp_path, text, "obstacles.0")


def test_missing_section(tmp_path):
    text = GOOD.replace("[start]\nstate = [1.0, 1.0, 0.0]\n", "")
    expect_error(tmp_path, text, "missing required key 'start'")


def test_control_period_not_whole_physics_steps(tmp_path):
    text = GOOD.replace("control_period = 0.05", "control_period = 0.0053")
    expect_error(tmp_path, text, "whole number of physics steps", "choose")


def test_rectangle_chain_needs_trailers(tmp_path):
    text = GOOD.replace(
        'shape = "rectangle"\nlength = 1.2\nwidth = 0.6\noffset = 0.4',
        'shape = "rectangle-chain"\nlengths = [1.0]\nwidths = [1.0]\noffsets = [0.0]',
    )
    expect_error(tmp_path, text, "car-trailers")


def test_unknown_builtin_name():
    with pytest.raises(UnknownNameError, match="parallel-parking"):
        scenarios.load("no-such-scenario")


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="no such scenario file"):
        scenarios.load(tmp_path / "absent.toml")
