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
    landing = load(GOOD.replace('"open-field"]', '"canyon-landing"]').replace("mass", "thrust"))
    assert {c.scenario for c in landing.cells()} == {"canyon-landing"}  # bug-trap: no thrusters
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
        (("rollouts = 3", "rollouts = 1000000000"), ["t.toml:3", "1000000000", "1000000"]),
        (("rollouts = 3", "rollouts = 300000"), ["1200000 rollouts", "4 cells × 300000"]),
        (("seed = 1", "seed = 1\nbatch = 100000"), ["batch = 100000", "4096"]),
        (("[0.0, 0.2]", "[0.2, 0.0, 0.2]"), ["t.toml:13", "magnitude 0.2 is listed twice"]),
        (("[0.0, 0.2]", "[0.0, -0.0]"), ["magnitude -0.0 is listed twice"]),
        (('filters = ["auto"]', 'filters = ["perfect", "perfect"]'), ["'perfect' is listed twice"]),
        (
            ('filters = ["auto"]', 'filters = ["auto", "perfect"]'),
            ["t.toml:5", "'auto' and 'perfect' are both 'perfect' on scenario 'open-field'"],
        ),
        (('"open-field"]', '"open-field", "bug-trap"]'), ["'bug-trap' is listed twice"]),
        (
            ('"mass_scale"', '"thrust_scale"'),
            ["t.toml:11", "'thrust_scale' acts on none of the scenarios (bug-trap, open-field)"],
        ),
        (
            (
                "[background]",
                '[[sweeps]]\nmismatch = "mass_scale"\nmagnitudes = [0.4, 0.2]\n[background]',
            ),
            ["sweeps.1", "sweeps 0 and 1 both run mass_scale uniform at ε = 0.2"],
        ),
        (
            ('name = "tracker"\n', 'name = "tracker"\n[[plans]]\nname = "tracker"\nlabel = "b"\n'),
            ["plans.1", "'tracker' and 'b' are both 'tracker' with the same params"],
        ),
        (
            ('name = "tracker"\n', 'name = "tracker"\nparams = { lookahed = 1.0 }\n'),
            ["plans.0", "has no parameter 'lookahed'", "lookahead"],
        ),
        (
            ('name = "tracker"\n', 'name = "tracker"\nparams = { lookahead = "far" }\n'),
            ["plans.0", "'lookahead' must be a number (default 1.0), got 'far'"],
        ),
        (
            ('name = "tracker"\n', 'name = "tracker"\nparams = { speed = nan }\n'),
            ["'speed' must be a finite number (default 0.5), got nan"],
        ),
        (
            ('name = "tracker"\n', 'name = "tracker"\nparams = { lookahead = -1.0 }\n'),
            ["plans.0", "'lookahead' must not be negative (default 1.0), got -1.0"],
        ),
        (
            ('name = "tracker"\n', 'name = "tracker"\nparams = { speed = 1e300 }\n'),
            ["plans.0", "'speed' must lie within ±1e+06 (default 0.5), got 1e+300"],
        ),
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


def test_plans_with_one_name_and_other_params_are_two_cells():
    text = GOOD.replace(
        'name = "tracker"\n',
        'name = "tracker"\n[[plans]]\nname = "tracker"\nlabel = "slow"\nparams = { speed = 0.2 }\n',
    )
    assert {c.plan for c in load(text).cells()} == {"tracker", "slow"}


def test_sweeps_of_one_mismatch_at_other_magnitudes_are_allowed():
    text = GOOD.replace(
        "[background]", '[[sweeps]]\nmismatch = "mass_scale"\nmagnitudes = [0.4]\n[background]'
    )
    assert len(load(text).cells()) == 2 * 3


def test_identity_is_the_parsed_spec_not_its_text():
    from wf_mujoco.evaluation.spec import spec_difference, spec_digest

    layout = "# a comment\n" + GOOD.replace("seed = 1", "seed   =   1  # the seed\n\nbatch = 8")
    assert load(layout).hash == load(GOOD).hash != spec_digest(GOOD + "rollouts2 = 1")
    assert spec_difference(GOOD, layout) is None
    assert load(GOOD.replace("rollouts = 3", "rollouts = 4")).hash != load(GOOD).hash
    assert spec_difference(GOOD, GOOD.replace("rollouts = 3", "rollouts = 4")) == "rollouts (3 → 4)"
    assert spec_difference(GOOD, GOOD.replace("0.2]", "0.3]")) == "sweeps"
    assert spec_difference(GOOD, GOOD.replace("seed = 1\n", "")) == "seed (1 → 0)"
    # defaults written out, ints for floats: still one suite
    same = GOOD.replace("[0.0, 0.2]", "[0, 0.2]").replace('"uniform"\n', '"uniform"\n', 1)
    assert spec_digest(same) == spec_digest(GOOD)
    assert spec_digest(GOOD.replace('distribution = "uniform"\n', "")) == spec_digest(GOOD)
