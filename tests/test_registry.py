"""The one registry pattern: names, capability requirements, parameter checks, plugins."""

from __future__ import annotations

import math
import sys
import textwrap

import pytest

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.registry import (
    REQUIRED,
    Registry,
    is_reference,
    missing_requirements,
    resolve_reference,
    value_problem,
)


class Base:
    def __init__(self, a: float = 1.0, *, b: int = 2):
        self.a, self.b = a, b


class Child(Base):
    def __init__(self, scenario, *, c: str = "x", **params):
        super().__init__(**params)
        self.scenario, self.c = scenario, c


def _needs(scenario, *, size: float, **params):
    return Base(**params)


def test_parameters_follow_kwargs_up_the_bases_and_into_params_from():
    reg = Registry("thing", skip=1)
    reg.register("child", Child)
    reg.register("needs", _needs, params_from=(Base,))
    assert reg.get("child").parameters() == ({"c": "x", "a": 1.0, "b": 2}, False)
    assert reg.get("needs").parameters() == ({"size": REQUIRED, "a": 1.0, "b": 2}, False)
    built = reg.make("child", "sc", c="y", b=5)
    assert (built.scenario, built.c, built.a, built.b) == ("sc", "y", 1.0, 5)


def test_a_bad_parameter_is_one_line_naming_the_accepted_ones():
    reg = Registry("thing", skip=1)
    reg.register("child", Child)
    reg.register("needs", _needs, params_from=(Base,))
    with pytest.raises(ConfigError) as info:
        reg.make("child", "sc", d=1)
    assert str(info.value) == "thing 'child' has no parameter 'd'; accepted parameters: a, b, c"
    with pytest.raises(ConfigError, match="thing 'needs' needs the parameter 'size'"):
        reg.make("needs", "sc")


def test_open_factories_take_any_parameter():
    reg = Registry("thing", skip=1)
    reg.register("open", lambda scenario, **kw: kw)
    assert reg.get("open").parameters() == ({}, True)
    assert reg.make("open", None, anything=1) == {"anything": 1}


@pytest.mark.parametrize(
    ("requires", "tags", "missing"),
    [
        (("wheeled",), {"wheeled", "heading"}, []),
        (("wheeled|point-mass",), {"point-mass"}, []),
        (
            ("car|point-mass", "planar", "!thrusters"),
            {"point-mass", "planar", "thrusters"},
            ["!thrusters"],
        ),
        (("linear",), set(), ["linear"]),
    ],
)
def test_requirements(requires, tags, missing):
    assert missing_requirements(requires, tags) == missing
    reg = Registry("plan")
    reg.register("p", Base, requires=requires)
    assert reg.supports("p", tags) == (not missing)


def test_names_are_unique_unless_replaced():
    reg = Registry("thing")
    reg.register("a", Base)
    with pytest.raises(ConfigError, match="already registered; pass replace=True"):
        reg.register("a", Child)
    reg.register("a", Child, replace=True)
    assert reg.get("a").factory is Child
    with pytest.raises(ConfigError, match="without ':'"):
        reg.register("pkg:attr", Base)
    with pytest.raises(UnknownNameError, match="unknown thing 'b'; known things: a"):
        reg.get("b")


def test_references_import_the_module_and_read_tags_from_the_attribute(tmp_path, monkeypatch):
    (tmp_path / "regplug.py").write_text(
        textwrap.dedent(
            '''
            class Mine:
                """My plan: it goes."""
                requires = ("wheeled",)

                def __init__(self, scenario, *, gain: float = 2.0):
                    self.gain = gain
            '''
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry("plan", skip=1)
    assert is_reference("regplug:Mine") and not is_reference("tracker")
    entry = reg.get("regplug:Mine")
    assert (entry.origin, entry.requires, entry.summary) == (
        "reference",
        ("wheeled",),
        "My plan: it goes.",
    )
    assert reg.make("regplug:Mine", None, gain=3.0).gain == 3.0
    with pytest.raises(ConfigError, match="plan 'regplug:Mine' has no parameter 'gian'"):
        reg.make("regplug:Mine", None, gian=3.0)
    monkeypatch.delitem(sys.modules, "regplug")


def test_a_reference_that_does_not_import_is_one_line():
    with pytest.raises(ConfigError) as info:
        resolve_reference("no_such_pkg_xyz.mod:thing", "plan")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("plan 'no_such_pkg_xyz.mod:thing': cannot import module")
    assert "PYTHONPATH" in message
    with pytest.raises(ConfigError, match=r"module 'wf_mujoco\.registry' has no attribute 'nope'"):
        resolve_reference("wf_mujoco.registry:nope")


def test_entry_points_are_listed_and_loaded(tmp_path, monkeypatch):
    pkg = tmp_path / "epplug.py"
    pkg.write_text(
        "def build(world, *, alpha=0.5):\n    '''An entry-point filter.'''\n    return alpha\n"
    )
    dist = tmp_path / "epplug-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: epplug\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[wf_mujoco.test_filters]\nfrom-ep = epplug:build\nbroken = epplug:missing\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry("filter", group="wf_mujoco.test_filters", skip=1)
    reg.register("builtin", Base)
    assert reg.names() == ["broken", "builtin", "from-ep"]
    assert reg.make("from-ep", None, alpha=0.25) == 0.25
    assert reg.get("from-ep").origin == "entry point of epplug"
    with pytest.raises(ConfigError, match=r"filter 'broken' .*loading it raised AttributeError"):
        reg.get("broken")
    with pytest.warns(UserWarning, match="broken"):
        assert [e.name for e in reg.entries()] == ["builtin", "from-ep"]
    monkeypatch.delitem(sys.modules, "epplug", raising=False)


def test_builtins_are_registered_on_first_use():
    calls = []
    reg = Registry("thing", builtins=lambda: (calls.append(1), reg.register("late", Base)))
    assert calls == []
    assert reg.names() == ["late"] and reg.names() == ["late"]
    assert calls == [1]


@pytest.mark.parametrize(
    ("default", "value", "problem"),
    [
        (1.0, 2, ""),
        (1.0, "far", "must be a number"),
        (1.0, True, "must be a number"),
        (1.0, math.nan, "must be a finite number"),
        (1.0, -math.inf, "must be a finite number"),
        (1.0, math.inf, ""),  # a limit lifted (budget = inf)
        (0.0, math.inf, "must be a finite number"),
        (1.0, 1e300, "must lie within ±1e+06"),
        (1.0, -0.5, "must not be negative"),
        (0.0, -0.5, ""),  # a default of 0 or below says nothing of the sign
        (-1.0, -0.5, ""),
        (8, 8.0, ""),
        (8, 8.5, "must be a whole number"),
        (True, 1, "must be true or false"),
        ("a", 1, "must be a string"),
        (None, "anything", ""),  # no default: the factory checks it
        ([1, 2], "x", ""),
    ],
)
def test_value_problem_states_the_rule(default, value, problem):
    assert value_problem(default, value) == problem


def test_a_negative_length_is_refused_before_building():
    reg = Registry("plan")
    built = []
    reg.register("p", lambda *, lookahead=1.0: built.append(lookahead))
    with pytest.raises(ConfigError, match=r"'lookahead' must not be negative \(default 1.0\)"):
        reg.check("p", {"lookahead": -1.0})
    assert built == []
