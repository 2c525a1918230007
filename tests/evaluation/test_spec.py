"""Suite specs: the built-in suites load; every bad input gets one located line."""

from __future__ import annotations

import pytest

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.evaluation.spec import load_suite, load_suite_text, suite_names

GOOD = """\
name = "t"
seed = 1
rollouts = 3
scenarios = ["bug-trap", "open-field"]
filters = ["auto"]

[[plans]]
name = "tracker"

[[sweeps]]
mismatch = "mass_scale"
distribution = "uniform"
magnitudes = [0.0, 0.2]

[background]
sensor_noise_scale = 1.0
"""


def load(text):
    return load_suite_text(text, origin="t.toml")


def test_builtin_suites_load():
    assert {"quick", "full", "feedback", "pipeline"} <= set(suite_names())
    quick, full = load_suite("quick"), load_suite("full")
    assert quick.total <= 300
    systems = {c.scenario for c in full.cells()}
    assert len(systems) == 7
    kinds = {c.mismatch for c in full.cells()}
    from wf_mujoco.sim.mismatch import MISMATCH_KINDS

    assert kinds == set(MISMATCH_KINDS)


def test_cells_seeds_and_skipped_sweeps():
    spec = load(GOOD)
    cells = spec.cells()
    assert len(cells) == 2 * 2  # scenarios × magnitudes
    assert {c.filter for c in cells} == {"kalman", "perfect"}  # auto per system
    seeds = {spec.seed_of(c, i) for c in cells for i in range(3)}
    assert len(seeds) == 12  # distinct
    assert spec.seed_of(cells[0], 0) == load(GOOD).seed_of(cells[0], 0)
    thrust = load(GOOD.replace('"mass_scale"', '"thrust_scale"'))
    assert {c.scenario for c in thrust.cells()} == set()  # neither robot has thrusters
    assert cells[1].spec.to_strings() == ["mass_scale=uniform:0.2", "sensor_noise_scale=fixed:0.0"]


@pytest.mark.parametrize(
    ("change", "fragments"),
    [
        (("rollouts = 3", "rollouts = 0"), ["t.toml:3", "rollouts", "≥ 1"]),
        (("seed = 1", "seed = 1\ncolour = 2"), ["unknown key 'colour'", "allowed keys"]),
        (('name = "tracker"', 'name = "rrt"'), ["unknown plan 'rrt'", "tracker"]),
        (('"open-field"]', '"open-fild"]'), ["unknown scenario 'open-fild'", "open-field"]),
        (('filters = ["auto"]', 'filters = ["bogus"]'), ["unknown filter 'bogus'", "kalman"]),
        (('filters = ["auto"]', 'filters = ["kalman"]'), ["kalman", "open-field", "'auto'"]),
        (
            ('name = "tracker"', 'name = "pd"'),
            ["scenario 'open-field'", "plan 'pd' cannot drive 'simple-car'", "point-mass"],
        ),
        (('"mass_scale"', '"mass"'), ["unknown mismatch 'mass'", "mass_scale"]),
        (('"uniform"', '"gauss"'), ["unknown distribution 'gauss'"]),
        (("[0.0, 0.2]", "[0.0, -0.2]"), ["sweeps.0.magnitudes"]),
        (("sensor_noise_scale = 1.0", "noise = 1.0"), ["unknown mismatch 'noise'"]),
        (("seed = 1", 'seed = "one"'), ["seed", "whole number"]),
        (("[[plans]]", "[[plan]]"), ["unknown key 'plan'"]),
        (("seed = 1", 'seed = 1\nmetrics = ["succes"]'), ["unknown metric 'succes'", "success"]),
        (("rollouts = 3", "rollouts = 3\nscenarios = ["), ["malformed TOML"]),
    ],
)
def test_bad_specs_get_one_located_line(change, fragments):
    old, new = change
    assert old in GOOD
    with pytest.raises(ConfigError) as info:
        load(GOOD.replace(old, new, 1))
    message = str(info.value)
    assert "\n" not in message and "t.toml" in message
    for fragment in fragments:
        assert fragment in message, message


def test_unknown_builtin_suite_lists_known():
    with pytest.raises(UnknownNameError, match="quick"):
        load_suite("slow")


def test_a_plan_parameter_is_checked_against_the_factory_before_anything_runs():
    text = GOOD.replace('name = "tracker"', 'name = "pd"\nparams = { kp = 1.0, bogus = 1 }', 1)
    text = text.replace('["bug-trap", "open-field"]', '["bug-trap"]')
    with pytest.raises(ConfigError) as info:
        load(text)
    message = str(info.value)
    assert "\n" not in message
    assert "plan 'pd' has no parameter 'bogus'; accepted parameters: kd, kp, lookahead, speed" in (
        message
    )
