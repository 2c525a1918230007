"""The stated ranges of a scenario's [true_world] timing: physics_dt, control_period, horizon."""

from __future__ import annotations

import math

import pytest

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError
from wf_mujoco.scenarios.loader import (
    MAX_HORIZON,
    MAX_PHYSICS_STEPS,
    MAX_STEPS,
    MAX_SUBSTEPS,
    PHYSICS_DT_RANGE,
    check_horizon,
    check_timing,
    load_text,
)

BASE = """name = "t"
[system]
name = "dubins"
[robot]
shape = "disc"
radius = 0.3
[workspace]
bounds = [0.0, 0.0, 10.0, 10.0]
[start]
state = [1.0, 1.0, 0.0]
[goal]
center = [9.0, 9.0, 0.0]
tolerance = [0.5, 0.5, 0.5]
[true_world]
"""


def load(true_world: str):
    return load_text(BASE + true_world, origin="t.toml")


def test_the_stated_ranges():
    assert MAX_HORIZON == 86_400.0 and MAX_STEPS == 1_000_000
    assert PHYSICS_DT_RANGE == (1e-5, 0.1) and MAX_SUBSTEPS == 10_000
    assert MAX_PHYSICS_STEPS == 100_000_000


def test_the_ends_of_the_ranges_load():
    tw = load("physics_dt = 1e-5\ncontrol_period = 0.1\nhorizon = 1000.0").true_world
    assert tw.substeps == MAX_SUBSTEPS and tw.horizon == 1000.0
    tw = load("physics_dt = 0.1\ncontrol_period = 0.1\nhorizon = 86400.0").true_world
    assert tw.substeps == 1 and tw.horizon == MAX_HORIZON
    assert load("control_period = 0.05\nhorizon = 0.05").true_world.horizon == 0.05


@pytest.mark.parametrize(
    ("true_world", "line", "key", "match"),
    [
        ("horizon = 1e9", 15, "horizon", r"horizon = 1e\+09 s is outside \(0, 86400\] s"),
        ("horizon = 86400.5", 15, "horizon", "outside"),
        ("horizon = nan", 15, "horizon", "NaN"),
        ("horizon = inf", 15, "horizon", "finite number of seconds, got inf"),
        ("horizon = -inf", 15, "horizon", "positive"),
        ("horizon = 0", 15, "horizon", "positive"),
        ("horizon = -1", 15, "horizon", "positive"),
        ("horizon = 0.01", 15, "horizon", "longer than the horizon of 0.01 s"),
        (
            "control_period = 100\nhorizon = 60",
            15,
            "control_period",
            "control_period = 100 s is longer than the horizon of 60 s",
        ),
        ("physics_dt = 1e-7", 15, "physics_dt", r"physics_dt = 1e-07 s is outside \[1e-05, 0.1\]"),
        ("physics_dt = 0.2\ncontrol_period = 0.2", 15, "physics_dt", "outside"),
        ("physics_dt = nan", 15, "physics_dt", "NaN"),
        ("control_period = inf", 15, "control_period", "finite"),
        ("control_period = 40.0", 15, "control_period", "20000 physics steps .* 1 to 10000"),
        (
            "physics_dt = 1e-5\ncontrol_period = 1e-5\nhorizon = 100",
            17,
            "horizon",
            "10000000 control periods, more than 1000000",
        ),
        (
            "physics_dt = 1e-5\ncontrol_period = 0.1\nhorizon = 1001",
            17,
            "horizon",
            r"1\.001e\+08 physics steps, more than 1e\+08",
        ),
        ('horizon = "60"', 15, "horizon", "expected a number"),
    ],
)
def test_out_of_range_timing_is_one_located_line(true_world, line, key, match):
    with pytest.raises(ConfigError, match=match) as err:
        load(true_world)
    assert err.value.key == f"true_world.{key}"
    assert err.value.source == f"t.toml:{line}"
    assert "\n" not in str(err.value)


def test_check_horizon_counts_whole_periods_within_the_horizon():
    assert check_horizon(60.0, 0.05) == 1200
    assert check_horizon(60.02, 0.05) == 1200  # never past the horizon
    assert check_horizon(0.3, 0.1) == 3  # 0.3 / 0.1 = 2.9999999999999996
    assert check_horizon(0.05, 0.05) == 1
    for bad, match in [
        (math.nan, "finite"),
        (math.inf, "finite"),
        (0.0, "outside"),
        (-1.0, "outside"),
        (1e9, "outside"),
        (0.01, "longer than the --horizon"),
        (True, "finite"),
        ("60", "finite"),
    ]:
        with pytest.raises(ConfigError, match=match):
            check_horizon(bad, 0.05, name="--horizon")
    with pytest.raises(ConfigError, match="more than 1000000"):
        check_horizon(60.0, 1e-5)


def test_check_timing_names_the_key():
    check_timing(0.002, 0.05, 60.0)
    for args, key in [
        ((1e-7, 0.05, 60.0), "physics_dt"),
        ((0.002, 100.0, 60.0), "control_period"),
        ((0.002, 0.05, 1e9), "horizon"),
        ((0.002, 0.05, math.nan), "horizon"),
    ]:
        with pytest.raises(ConfigError) as err:
            check_timing(*args)
        assert err.value.key == f"true_world.{key}"


def test_every_library_scenario_is_in_range():
    for name in scenarios.names():
        tw = scenarios.load(name).true_world
        check_timing(tw.physics_dt, tw.control_period, tw.horizon)
