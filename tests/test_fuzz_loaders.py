"""Random TOML fed to the scenario and suite loaders: a valid object or a WfError, nothing else.

The documents are the built-in scenarios and suites, mutated (a subtree replaced by a
random value, a key dropped, a junk or a real key added, a list resized), and wholly
random documents from the loaders' key vocabulary mixed with junk. The values take
every TOML type: huge and negative integers, nan, ±inf, tiny and huge floats, long
and odd strings, dates and times, empty and deep arrays and tables. Any exception
other than a :class:`~wf_mujoco.errors.WfError` fails the test with the document.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import tomllib
from importlib.resources import files
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wf_mujoco import scenarios
from wf_mujoco.errors import WfError
from wf_mujoco.evaluation.spec import SuiteSpec, load_suite_text, suite_names, suite_text
from wf_mujoco.scenarios import Scenario, load_text
from wf_mujoco.scenarios.loader import (
    ACTUATOR_KEYS,
    ADAPTER_KEYS,
    FOOTPRINT_KEYS,
    OBSTACLE_KEYS,
    TOP_KEYS,
    TRUE_WORLD_KEYS,
)

SETTINGS = settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=True,  # the same documents on every run: a failure is reproducible
    database=None,
)

LIBRARY = files("wf_mujoco.scenarios").joinpath("library")
SCENARIO_DOCS = [
    tomllib.loads(LIBRARY.joinpath(f"{n}.toml").read_text(encoding="utf-8"))
    for n in scenarios.names()
]
SUITE_DOCS = [tomllib.loads(suite_text(n)[0]) for n in suite_names()]
_inline = {k: v for k, v in SCENARIO_DOCS[0].items() if k != "name"}
SUITE_DOCS.append(SUITE_DOCS[0] | {"scenarios": ["my-room"], "scenario": {"my-room": _inline}})

VOCABULARY = sorted(
    {*TOP_KEYS, *TRUE_WORLD_KEYS, *ADAPTER_KEYS, *ACTUATOR_KEYS}
    | {k for keys in (*FOOTPRINT_KEYS.values(), *OBSTACLE_KEYS.values()) for k in keys}
    | {"state", "tolerance", "bounds", "wheelbase", "phi_max", "gps", "compass"}
    | {"rangefinders", "range_max", "rollouts", "seed", "batch", "plans", "sweeps"}
    | {"filters", "background", "scenario", "mismatch", "distribution", "magnitudes"}
    | {"params", "label", "keep_trajectories", "metrics", "time_limit", "x", "y", "theta"}
)
WORDS = sorted(
    {"simple-car", "dubins", "reeds-shepp", "double-integrator", "lander", "diff-drive"}
    | {"disc", "box", "polygon", "rectangle", "rectangle-chain", "tracker", "auto", "perfect"}
    | {"kalman", "uniform", "normal", "fixed", "mass_scale", "friction_scale", "open-field"}
    | {"bug-trap", "qpos:root[0]", "yaw:root", "model.xml", "../x.xml", "/etc/passwd"}
    | {"a:b", "x.toml", "", " ", "none", "all", "failed", "success"}
)

keys = st.one_of(
    st.sampled_from(VOCABULARY),
    st.text(min_size=0, max_size=12),
    st.text(alphabet="ab.-_ ", min_size=1, max_size=200),
)
HUGE = 1e300
"""The largest finite magnitude drawn (the geometry refuses coordinates beyond ±1e6 m:
test_huge_coordinates_are_one_line)."""
floats = st.one_of(
    st.floats(min_value=-HUGE, max_value=HUGE),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-320, 5e-324, HUGE, -HUGE]),
    st.sampled_from([0.5, 1.0, 2.0, 1e9]),
)
ints = st.one_of(
    st.integers(-10, 100),
    st.integers(-(2**63), 2**63 - 1),
    st.sampled_from([0, 1, 2, 10**6, 10**9, 10**18, 2**63 - 1, -(2**63), 10**400, -(10**400)]),
)
strings = st.one_of(
    st.sampled_from(WORDS),
    st.text(max_size=30),
    st.integers(100, 6000).map(lambda n: "a" * n),
)
datetimes = st.one_of(
    st.datetimes(timezones=st.sampled_from([None, dt.UTC])),
    st.dates(),
    st.times(),
)
scalars = st.one_of(st.booleans(), ints, floats, strings, datetimes)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=6),
        st.lists(floats, min_size=0, max_size=8),
        st.dictionaries(keys, inner, max_size=5),
    ),
    max_leaves=25,
)
deep = st.integers(1, 60).map(lambda n: _nest(n))


def _nest(n: int):
    v: object = 1.0
    for i in range(n):
        v = [v] if i % 2 else {"a": v}
    return v


# ------------------------------------------------------------------ TOML writing


def _string(s: str) -> str:
    """A TOML basic string (JSON's escapes, with what TOML needs escaped besides)."""
    out = json.dumps(s, ensure_ascii=False)
    return "".join(
        f"\\u{ord(c):04x}" if c == "\x7f" or 0xD800 <= ord(c) <= 0xDFFF else c for c in out
    )


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, dt.datetime | dt.date | dt.time):
        return v.isoformat().replace("+00:00", "Z")
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_string(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_text(doc: dict) -> str:
    return "".join(f"{_string(str(k))} = {toml_value(v)}\n" for k, v in doc.items())


# ------------------------------------------------------------------ mutations


def _paths(doc, prefix=()):
    """Every (container path, key) in ``doc``."""
    items = doc.items() if isinstance(doc, dict) else enumerate(doc)
    for k, v in items:
        yield (*prefix, k)
        if isinstance(v, dict | list):
            yield from _paths(v, (*prefix, k))


def _at(doc, path):
    for k in path:
        doc = doc[k]
    return doc


def mutate(data, doc: dict) -> dict:
    doc = json.loads(json.dumps(doc))  # a deep copy (library documents hold JSON types only)
    for _ in range(data.draw(st.integers(1, 4), label="mutations")):
        paths = list(_paths(doc))
        if not paths:
            break
        path = data.draw(st.sampled_from(paths), label="path")
        parent, key = _at(doc, path[:-1]), path[-1]
        action = data.draw(
            st.sampled_from(["like"] * 4 + ["replace", "drop", "add", "resize", "deep"]),
            label="do",
        )
        if action == "like":  # a value of the same kind: the checks past the type ones
            parent[key] = data.draw(_like(parent[key]), label="like")
        elif action == "replace":
            parent[key] = data.draw(values, label="value")
        elif action == "deep":
            parent[key] = data.draw(deep, label="deep")
        elif action == "drop":
            del parent[key]
        elif action == "add" and isinstance(parent, dict):
            parent[data.draw(keys, label="key")] = data.draw(values, label="value")
        elif action == "resize" and isinstance(parent[key], list):
            n = data.draw(st.integers(0, 12), label="length")
            old = parent[key] or [0.0]
            parent[key] = [old[i % len(old)] for i in range(n)]
    return doc


def _like(v) -> st.SearchStrategy:
    """Values of the kind of ``v``: numbers for a number, strings for a string, lists of
    such for a list, tables with some of its keys for a table."""
    if isinstance(v, bool):
        return st.booleans()
    if isinstance(v, int | float):
        return st.one_of(floats, ints)
    if isinstance(v, str):
        return strings
    if isinstance(v, list):
        item = _like(v[0]) if v else values
        return st.lists(item, max_size=max(8, 2 * len(v)))
    if isinstance(v, dict):
        return st.fixed_dictionaries({}, optional={k: _like(x) for k, x in v.items()})
    return values


def documents(data, bases: list[dict]) -> str:
    kind = data.draw(st.sampled_from(["mutated"] * 6 + ["random", "garbage"]), label="kind")
    if kind == "mutated":
        return toml_text(mutate(data, data.draw(st.sampled_from(bases), label="base")))
    if kind == "random":
        return toml_text(data.draw(st.dictionaries(keys, values, max_size=8), label="doc"))
    return data.draw(st.text(max_size=200), label="garbage")  # often not TOML at all


def _accepts(load, text: str, expected_type) -> None:
    try:
        result = load(text)
    except WfError as exc:
        message = str(exc)
        assert message and "\n" not in message.strip(), message
        return
    except Exception as exc:  # any other exception is a bug of the loader
        pytest.fail(f"{type(exc).__name__}: {exc}\n--- document ---\n{text[:3000]}")
    assert isinstance(result, expected_type)


@pytest.fixture(scope="module")
def empty_dir(tmp_path_factory) -> Path:
    """The loaders' base directory: nothing to read there (model files are not found)."""
    return tmp_path_factory.mktemp("fuzz")


@SETTINGS
@given(data=st.data())
def test_scenario_loader_gives_a_scenario_or_a_wf_error(data, empty_dir):
    text = documents(data, SCENARIO_DOCS)
    _accepts(lambda t: load_text(t, origin="fuzz.toml", base_dir=empty_dir), text, Scenario)


@SETTINGS
@given(data=st.data())
def test_suite_loader_gives_a_suite_or_a_wf_error(data, empty_dir):
    text = documents(data, SUITE_DOCS)
    _accepts(lambda t: load_suite_text(t, origin="fuzz.toml", base_dir=empty_dir), text, SuiteSpec)


def test_the_writer_round_trips_the_library():
    for doc in (*SCENARIO_DOCS, *SUITE_DOCS):
        assert tomllib.loads(toml_text(doc)) == doc
    odd = {"k": ["\x7f", "\x00", 'é\n"\\', 10**18, -0.0, math.inf, dt.date(2000, 1, 1)]}
    back = tomllib.loads(toml_text(odd))
    assert back["k"][:4] == odd["k"][:4] and back["k"][5:] == odd["k"][5:]


@pytest.mark.parametrize(
    "obstacle",
    [
        {"kind": "disc", "center": [5.0, 5.0], "radius": 1e200},
        {"kind": "box", "center": [5.0, 5.0], "size": [1e200, 1.0]},
        {"kind": "polygon", "vertices": [[0.0, 0.0], [1e7, 0.0], [0.0, 1.0]]},
    ],
    ids=["disc", "box", "polygon"],
)
def test_huge_coordinates_are_one_line(obstacle, empty_dir):
    """Beyond ±1e6 m the geometry's squares could overflow: a stated range instead."""
    doc = json.loads(json.dumps(SCENARIO_DOCS[0]))
    doc["obstacles"].append(obstacle)
    with pytest.raises(WfError, match=r"beyond the geometry's range of ±1e\+06 m"):
        load_text(toml_text(doc), origin="fuzz.toml", base_dir=empty_dir)


def test_integers_beyond_64_bits_are_one_line():
    """tomllib keeps 10**400; TOML says refuse it, and float(10**400) would overflow."""
    doc = json.loads(json.dumps(SCENARIO_DOCS[0]))
    doc["system"]["accel_max"] = 10**400
    with pytest.raises(WfError, match=r"\[system.accel_max\]: an integer beyond 64 bits"):
        load_text(toml_text(doc), origin="fuzz.toml")
    from wf_mujoco.systems.base import real_param

    with pytest.raises(WfError, match="accel_max"):
        real_param("accel_max", 10**400, low=0.0)
