"""Suite specs (TOML): scenarios × plans × filters × mismatch sweeps × N rollouts.

The format, with every key::

    name = "quick"
    description = "..."
    seed = 0                      # the suite seed; rollout seeds derive from it
    rollouts = 8                  # N per cell
    horizon = 30.0                # s; optional, each scenario's own by default
    batch = 8                     # worlds run together in one mujoco.batch (a task)
    time_limit = 300.0            # s of wall time per task before it is stopped
    keep_trajectories = "failed"  # none | failed | all: .npz files beside the db
    metrics = ["success", "final_error"]  # optional: the metrics to record (default all)
    scenarios = ["bug-trap", "my_field.toml", "/data/yard.toml", "my-room"]
                                  # each a built-in scenario, a scenario file (a path
                                  # ending in .toml or holding a "/", relative to this
                                  # file's directory, or absolute), or the name of a
                                  # [scenario.NAME] table of this file
    filters = ["auto"]            # names, or "auto": kalman where it applies, else perfect;
                                  # "estimate": kalman where it applies, else ukf

    [[plans]]                     # any number
    name = "tracker"
    label = "tracker"             # optional; how reports call it
    params = {}                   # optional; passed to the plan's constructor

    [[sweeps]]                    # any number; none means one nominal cell
    mismatch = "mass_scale"
    distribution = "uniform"      # fixed | uniform | normal
    magnitudes = [0.0, 0.2, 0.4]  # ε

    [background]                  # optional mismatch in every cell (KEY = "dist:ε" or value)
    sensor_noise_scale = 1.0

    [scenario.my-room]            # any number: a whole scenario inline, named my-room
    description = "..."           # the keys of a scenario file (wf_mujoco.scenarios.loader):
    tags = ["room"]               # description, tags, and the tables below; `name` may be
                                  # left out (it is the table's name) or must equal it
    [scenario.my-room.system]     # the model f; other keys are its parameters
    name = "double-integrator"
    [scenario.my-room.robot]      # the footprint: shape = "disc" | "rectangle" | ...
    shape = "disc"
    radius = 0.3
    [scenario.my-room.workspace]
    bounds = [0.0, 0.0, 10.0, 10.0]
    [[scenario.my-room.obstacles]]  # any number; kind = "box" | "polygon" | "disc"
    kind = "disc"
    center = [5.0, 5.0]
    radius = 1.0
    [scenario.my-room.start]
    state = [1.0, 1.0, 0.0, 0.0]
    [scenario.my-room.goal]
    center = [9.0, 9.0, 0.0, 0.0]
    tolerance = [0.5, 0.5, 0.5, 0.5]
    [scenario.my-room.true_world] # optional: physics_dt, control_period, horizon, model
    horizon = 30.0                # (an MJCF file inside this file's directory, relative
    model = "room_puck.xml"       # to it) and [scenario.my-room.true_world.adapter]
    [scenario.my-room.sensors]    # optional: gps, compass, rangefinders, range_max, ...
    gps = true

Plugins: a plan's ``name``, a filter, a sweep's ``mismatch`` and a ``[background]`` key may
each be a reference ``"package.module:attribute"`` or an entry-point name (see
:mod:`wf_mujoco.registry`); every worker imports it, so it must be importable there too.

Cells are named by their scenario: a built-in one by its name, a file's by the scenario's
own ``name`` (default: the file stem), an inline one by its table's name; two scenarios
of a suite with one name are refused, and so is an inline table that is not listed in
``scenarios`` or is named like a built-in scenario. The suite keeps every scenario's
whole text (:class:`~wf_mujoco.scenarios.bundle.ScenarioBundle`: the TOML and each file
it references, its MJCF, includes and assets): the results database stores it, workers
get it with their tasks and never read a scenario file, and a rerun on a database whose
scenario files (or built-in scenarios, from another wf_mujoco) have changed since is
refused, naming the file. :func:`load_suite_text` with ``bundles`` parses a suite from
those texts alone.

Each cell is (scenario, plan, filter, sweep mismatch, distribution, ε); a sweep skips the
scenarios whose robot it cannot act on (thrusters on a car, wheels on the lander), and a
sweep that acts on none of them is refused. Its rollout i runs in a world seeded by
(suite seed, cell, i), so results do not depend on how the rollouts are spread over
workers.

A suite must be able to finish, so what would make two cells one is refused when it
loads, with a line naming it: a magnitude listed twice, two sweeps of one mismatch and
distribution sharing an ε, a filter listed twice or two that resolve to one filter on a
scenario (``auto`` and ``kalman`` on a linear system), two plans with one name and the
same parameters. Every plan's and filter's parameters are checked against its factory
for every scenario, and ``rollouts`` per cell and the suite's total are bounded
(:data:`MAX_ROLLOUTS`), as is ``batch`` (:data:`MAX_BATCH`).

A suite's identity (:attr:`SuiteSpec.hash`, what a results database compares on resume)
is the digest of its parsed, normalised form (:func:`canonical_spec`), not of its text: a
comment, a blank line, key order or ``batch = 8`` written out where it is the default do
not make another suite; :func:`spec_difference` names what does.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import tomllib
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from wf_mujoco import scenarios as scenario_lib
from wf_mujoco.assembly import (
    FILTERS,
    PLANS,
    PSEUDO_FILTERS,
    check_filter,
    check_plan,
    filter_names,
    plan_names,
    resolve_filter,
)
from wf_mujoco.assembly.cells import mismatch_applies
from wf_mujoco.errors import ConfigError, UnknownNameError, read_text_file
from wf_mujoco.evaluation.records import METRICS, SuiteScenario, cell_key
from wf_mujoco.evaluation.suite_scenarios import is_scenario_path, scenario_sources
from wf_mujoco.scenarios.loader import check_horizon
from wf_mujoco.scenarios.toml_tools import (
    TomlSource,
    as_float,
    as_names,
    as_str,
    as_table,
    check_keys,
    require,
)
from wf_mujoco.sim.mismatch import DISTRIBUTIONS, MISMATCH_KINDS, MismatchSpec, mismatch_kind

if TYPE_CHECKING:
    from wf_mujoco.scenarios import Scenario
    from wf_mujoco.scenarios.bundle import ScenarioBundle

TOP_KEYS = [
    "name",
    "description",
    "seed",
    "rollouts",
    "horizon",
    "batch",
    "time_limit",
    "keep_trajectories",
    "metrics",
    "scenarios",
    "filters",
    "plans",
    "sweeps",
    "background",
    "scenario",
]
KEEP = ("none", "failed", "all")

MAX_ROLLOUTS = 1_000_000
"""The most rollouts a suite may hold, per cell (``rollouts``) and in all its cells: more
would take the store and a report beyond what one SQLite file and one machine serve."""

MAX_BATCH = 4096
"""The most worlds one task runs together (``batch``): each holds its own MuJoCo data."""

_DEFAULTS: dict[str, Any] = {
    "description": "",
    "seed": 0,
    "batch": 8,
    "time_limit": 600.0,
    "keep_trajectories": "none",
    "metrics": list(METRICS),
    "filters": ["auto"],
    "sweeps": [],
    "background": {},
    "scenario": {},
}
_FLOAT_KEYS = ("horizon", "time_limit")


@dataclass(frozen=True)
class PlanEntry:
    """A plan of the suite: registry name, constructor parameters, report label."""

    name: str
    params: dict[str, Any] = field(default_factory=dict)
    label: str = ""


@dataclass(frozen=True)
class Sweep:
    """A mismatch swept over magnitudes ε with one distribution."""

    mismatch: str
    distribution: str
    magnitudes: tuple[float, ...]


@dataclass(frozen=True)
class Cell:
    """One cell of the grid: what is run, N times.

    Attributes:
        scenario, plan (label), filter: names.
        plan_entry: the plan's registry name and parameters.
        mismatch, distribution, magnitude: the sweep (``none``, ``fixed``, 0 if none).
        spec: the whole mismatch of the cell (background plus the sweep).
    """

    scenario: str
    plan: str
    filter: str
    mismatch: str
    distribution: str
    magnitude: float
    plan_entry: PlanEntry
    spec: MismatchSpec

    @property
    def fields(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "plan": self.plan,
            "filter": self.filter,
            "mismatch": self.mismatch,
            "distribution": self.distribution,
            "magnitude": self.magnitude,
        }

    @property
    def key(self) -> str:
        return cell_key(self.fields)


@dataclass(frozen=True)
class SuiteSpec:
    """A validated suite; see the module docstring for the file format."""

    name: str
    text: str
    source: str
    seed: int
    rollouts: int
    horizon: float | None
    batch: int
    time_limit: float
    keep_trajectories: str
    scenarios: tuple[str, ...]
    plans: tuple[PlanEntry, ...]
    filters: tuple[str, ...]
    sweeps: tuple[Sweep, ...]
    background: dict[str, Any]
    description: str = ""
    metrics: tuple[str, ...] = METRICS
    sources: tuple[SuiteScenario, ...] = ()
    _loaded: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def hash(self) -> str:
        """SHA-256 of the parsed spec (:func:`spec_digest`): a comment or layout change is
        the same suite, a changed value another (the scenarios' own texts are compared one
        by one, by their bundles' digests)."""
        return spec_digest(self.text)

    @property
    def bundles(self) -> dict[str, ScenarioBundle]:
        """Cell scenario name → its bundle (the whole text; no file is read again)."""
        return {s.name: s.bundle for s in self.sources}

    def scenario(self, name: str) -> Scenario:
        """The scenario of the cells named ``name``, from its bundle (loaded once)."""
        if name not in self._loaded:
            source = next((s for s in self.sources if s.name == name), None)
            if source is None:
                if self.sources or name not in self.scenarios:
                    raise ConfigError(
                        f"suite {self.name!r} has no scenario {name!r}; its scenarios: "
                        f"{', '.join(self.scenarios)}"
                    )
                self._loaded[name] = scenario_lib.load(name)  # a spec built without sources
            else:
                self._loaded[name] = source.bundle.load()
        return self._loaded[name]

    def cells(self) -> list[Cell]:
        """Every cell, in a fixed order; a sweep skips the systems it cannot act on."""
        return list(self._cells)

    @cached_property
    def _cells(self) -> tuple[Cell, ...]:
        sweeps = self.sweeps or (Sweep("none", "fixed", (0.0,)),)
        out = []
        for sc_name, plan, filt, sweep in itertools.product(
            self.scenarios, self.plans, self.filters, sweeps
        ):
            system = self.scenario(sc_name).system
            filt_name = resolve_filter(filt, system)
            if not mismatch_applies(sweep.mismatch, system):
                continue
            for eps in sweep.magnitudes:
                table = dict(self.background)
                if sweep.mismatch != "none":
                    table[sweep.mismatch] = f"{sweep.distribution}:{eps!r}"
                out.append(
                    Cell(
                        sc_name,
                        plan.label or plan.name,
                        filt_name,
                        sweep.mismatch,
                        sweep.distribution,
                        float(eps),
                        plan,
                        MismatchSpec.from_mapping(table),
                    )
                )
        return tuple(out)

    def seed_of(self, cell: Cell, index: int) -> int:
        """The world seed of rollout ``index`` of ``cell``: from (suite seed, cell, index)."""
        ss = np.random.SeedSequence([self.seed, zlib.crc32(cell.key.encode()), index])
        return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))

    @property
    def total(self) -> int:
        return len(self.cells()) * self.rollouts


def load_suite_text(
    text: str,
    *,
    origin: str = "<string>",
    default_name: str = "suite",
    base_dir: str | os.PathLike[str] | None = None,
    bundles: Mapping[str, ScenarioBundle] | None = None,
) -> SuiteSpec:
    """Parse and validate a suite from TOML text; errors name ``origin``, the line, the key.

    Args:
        text, origin: the TOML and where it comes from (for messages).
        default_name: the suite's name if it has no ``name`` key.
        base_dir: the directory relative scenario paths (and the model files of inline
            scenarios) are resolved against; default the directory of ``origin`` when it
            is a path (as for a scenario file's model), else the working directory.
        bundles: each ``scenarios`` entry → its bundle (:attr:`SuiteSpec.sources`): the
            scenarios are taken from them and no file is read (workers, stored suites).
    """
    src = TomlSource(text, origin)
    doc = src.parse()
    check_keys(doc, TOP_KEYS, src, None)
    name = as_str(doc.get("name", default_name), src, "name")
    seed = _int(doc.get("seed", 0), src, "seed", minimum=0)
    rollouts = _int(require(doc, "rollouts", src, None), src, "rollouts", minimum=1)
    if rollouts > MAX_ROLLOUTS:
        raise src.error(
            "rollouts",
            f"rollouts = {rollouts} is more than a suite may hold ({MAX_ROLLOUTS} rollouts in "
            "all its cells): lower it, or split the suite",
        )
    batch = _int(doc.get("batch", 8), src, "batch", minimum=1)
    if batch > MAX_BATCH:
        raise src.error(
            "batch", f"batch = {batch} is more than the {MAX_BATCH} worlds a task may run"
        )
    horizon = doc.get("horizon")
    horizon = None if horizon is None else as_float(horizon, src, "horizon", positive=True)
    time_limit = as_float(doc.get("time_limit", 600.0), src, "time_limit", positive=True)
    keep = as_str(doc.get("keep_trajectories", "none"), src, "keep_trajectories")
    if keep not in KEEP:
        raise src.error("keep_trajectories", f"must be one of {', '.join(KEEP)}, got {keep!r}")

    metrics = tuple(as_names(doc.get("metrics", list(METRICS)), src, "metrics"))
    for m in metrics:
        if m not in METRICS:
            raise src.error("metrics", f"unknown metric {m!r}; known metrics: {', '.join(METRICS)}")
    if base_dir is None:
        base_dir = Path(origin).parent if not origin.startswith("<") else Path.cwd()
    sources, loaded = scenario_sources(doc, src, base_dir, bundles)
    filters = tuple(as_names(doc.get("filters", ["auto"]), src, "filters"))
    _no_repeats(filters, src, "filters", "filter")
    for f in filters:
        if f in PSEUDO_FILTERS:
            continue
        try:
            FILTERS.get(f)
        except UnknownNameError:
            raise UnknownNameError(
                "filter",
                f,
                [*filter_names(), *PSEUDO_FILTERS],
                source=src.where("filters"),
                key="filters",
            ) from None
        except ConfigError as exc:  # a plugin that does not import
            raise src.error("filters", exc.detail) from None

    plans = _plans(doc, src)
    sweeps = _sweeps(doc, src)
    background = as_table(doc.get("background", {}), src, "background")
    try:
        MismatchSpec.from_mapping(background)
    except ConfigError as exc:
        raise ConfigError(exc.detail, source=src.where("background"), key=exc.key) from None
    spec = SuiteSpec(
        name=name,
        text=text,
        source=origin,
        seed=seed,
        rollouts=rollouts,
        horizon=horizon,
        batch=batch,
        time_limit=time_limit,
        keep_trajectories=keep,
        scenarios=tuple(s.name for s in sources),
        plans=plans,
        filters=filters,
        sweeps=sweeps,
        background=dict(background),
        description=as_str(doc.get("description", ""), src, "description"),
        metrics=metrics,
        sources=sources,
        _loaded=loaded,
    )
    _check_combinations(spec, src)
    return spec


def _check_combinations(spec: SuiteSpec, src: TomlSource) -> None:
    """Every (scenario, plan, filter) must be buildable, every sweep act on a scenario,
    every cell come once and the rollouts stay bounded: say which is not, and why."""
    cells = 0
    for sc_name in spec.scenarios:
        scenario = spec.scenario(sc_name)
        system = scenario.system
        if spec.horizon is not None:  # whole control periods of this scenario, bounded
            try:
                check_horizon(spec.horizon, scenario.true_world.control_period)
            except ConfigError as exc:
                raise src.error("horizon", f"scenario {sc_name!r}: {exc.detail}") from None
        for i, plan in enumerate(spec.plans):
            try:
                check_plan(plan.name, system, plan.params)  # names, kinds and ranges
            except ConfigError as exc:
                raise src.error(f"plans.{i}", f"scenario {sc_name!r}: {exc.detail}") from None
        resolved: dict[str, str] = {}
        for f in spec.filters:
            name = resolve_filter(f, system)
            try:
                check_filter(name, system)
            except ConfigError as exc:
                raise src.error("filters", f"scenario {sc_name!r}: {exc.detail}") from None
            if name in resolved:
                raise src.error(
                    "filters",
                    f"filters {resolved[name]!r} and {f!r} are both {name!r} on scenario "
                    f"{sc_name!r}, so their cells would be one: list it once",
                )
            resolved[name] = f
        magnitudes = sum(
            len(s.magnitudes) for s in spec.sweeps if mismatch_applies(s.mismatch, system)
        )
        cells += len(spec.plans) * len(spec.filters) * (magnitudes if spec.sweeps else 1)
    for i, sweep in enumerate(spec.sweeps):
        if not any(
            mismatch_applies(sweep.mismatch, spec.scenario(n).system) for n in spec.scenarios
        ):
            raise src.error(
                f"sweeps.{i}.mismatch",
                f"mismatch {sweep.mismatch!r} acts on none of the scenarios "
                f"({', '.join(spec.scenarios)}), so this sweep adds no cell: remove it or add "
                "a scenario it acts on (`wf-mujoco mismatch list` says what each needs)",
            )
    if cells * spec.rollouts > MAX_ROLLOUTS:
        raise src.error(
            "rollouts",
            f"the suite holds {cells * spec.rollouts} rollouts ({cells} cells × "
            f"{spec.rollouts}), more than the {MAX_ROLLOUTS} a suite may: lower rollouts, or "
            "split the suite",
        )
    seen: set[str] = set()
    for cell in spec.cells():
        if cell.key in seen:  # a safety net: the checks above name the usual causes
            raise src.error("scenarios", f"cell {cell.key!r} comes twice; make the cells differ")
        seen.add(cell.key)


def _no_repeats(values: Any, src: TomlSource, key: str, what: str) -> None:
    """ConfigError naming the first value listed twice: its cells would be one cell."""
    seen = []
    for value in values:
        if value in seen:
            raise src.error(
                key, f"{what} {value!r} is listed twice, so its cells would be one: list it once"
            )
        seen.append(value)


def _plans(doc: dict, src: TomlSource) -> tuple[PlanEntry, ...]:
    raw = require(doc, "plans", src, None)
    if not isinstance(raw, list) or not raw:
        raise src.error("plans", "plans must be a non-empty array of tables: [[plans]]")
    out, labels = [], set()
    for i, table in enumerate(raw):
        section = f"plans.{i}"
        table = as_table(table, src, section)
        check_keys(table, ["name", "params", "label"], src, section)
        name = as_str(require(table, "name", src, section), src, f"{section}.name")
        try:
            PLANS.get(name)
        except UnknownNameError:
            raise UnknownNameError(
                "plan",
                name,
                plan_names(),
                source=src.where(f"{section}.name"),
                key=f"{section}.name",
            ) from None
        except ConfigError as exc:  # a plugin that does not import
            raise src.error(f"{section}.name", exc.detail) from None
        params = as_table(table.get("params", {}), src, f"{section}.params")
        label = as_str(table.get("label", name), src, f"{section}.label")
        if label in labels:
            raise src.error(
                f"{section}.label", f"label {label!r} is used twice; give each plan its own"
            )
        labels.add(label)
        for other in out:
            if other.name == name and other.params == params:
                raise src.error(
                    section,
                    f"plans {other.label!r} and {label!r} are both {name!r} with the same "
                    "params, so they would run the same rollouts twice: list it once",
                )
        out.append(PlanEntry(name, dict(params), label))
    return tuple(out)


def _sweeps(doc: dict, src: TomlSource) -> tuple[Sweep, ...]:
    raw = doc.get("sweeps", [])
    if not isinstance(raw, list):
        raise src.error("sweeps", "sweeps must be an array of tables: [[sweeps]]")
    out = []
    for i, table in enumerate(raw):
        section = f"sweeps.{i}"
        table = as_table(table, src, section)
        check_keys(table, ["mismatch", "distribution", "magnitudes"], src, section)
        name = as_str(require(table, "mismatch", src, section), src, f"{section}.mismatch")
        try:
            mismatch_kind(name)
        except UnknownNameError:
            raise UnknownNameError(
                "mismatch",
                name,
                MISMATCH_KINDS,
                source=src.where(f"{section}.mismatch"),
                key=f"{section}.mismatch",
            ) from None
        except ConfigError as exc:  # a plugin that does not import
            raise src.error(f"{section}.mismatch", exc.detail) from None
        dist = as_str(table.get("distribution", "uniform"), src, f"{section}.distribution")
        if dist not in DISTRIBUTIONS:
            raise src.error(
                f"{section}.distribution",
                f"unknown distribution {dist!r}; use {', '.join(DISTRIBUTIONS)}",
            )
        mags = require(table, "magnitudes", src, section)
        if not isinstance(mags, list) or not mags:
            raise src.error(
                f"{section}.magnitudes", "magnitudes must be a non-empty list of ε values"
            )
        values = tuple(as_float(m, src, f"{section}.magnitudes") for m in mags)
        _no_repeats(values, src, f"{section}.magnitudes", f"{name} magnitude")
        for j, other in enumerate(out):
            shared = [eps for eps in values if eps in other.magnitudes]
            if (other.mismatch, other.distribution) == (name, dist) and shared:
                raise src.error(
                    section,
                    f"sweeps {j} and {i} both run {name} {dist} at ε = {shared[0]!r}, so "
                    "their cells would be one: list each magnitude in one sweep",
                )
        try:
            for eps in values:
                MismatchSpec.from_mapping({name: f"{dist}:{eps!r}"})
        except ConfigError as exc:
            raise ConfigError(
                exc.detail, source=src.where(f"{section}.magnitudes"), key=f"{section}.magnitudes"
            ) from None
        out.append(Sweep(name, dist, values))
    return tuple(out)


def canonical_spec(doc: Mapping[str, Any]) -> dict[str, Any]:
    """A parsed suite (the TOML as a dict) in normal form, what its identity is made of:
    defaults filled in, a plan's label and params, a sweep's distribution, ``horizon``,
    ``time_limit`` and magnitudes as floats. Comments and layout are gone with parsing."""
    out: dict[str, Any] = {**_DEFAULTS, **doc}
    for key in _FLOAT_KEYS:
        if isinstance(out.get(key), int) and not isinstance(out[key], bool):
            out[key] = float(out[key])
    if isinstance(out.get("plans"), list):
        out["plans"] = [
            {"params": {}, "label": p.get("name"), **p} if isinstance(p, dict) else p
            for p in out["plans"]
        ]
    if isinstance(out["sweeps"], list):
        sweeps = []
        for sweep in out["sweeps"]:
            if isinstance(sweep, dict):
                sweep = {"distribution": "uniform", **sweep}
                mags = sweep.get("magnitudes")
                if isinstance(mags, list):
                    sweep["magnitudes"] = [
                        float(m) if isinstance(m, int) and not isinstance(m, bool) else m
                        for m in mags
                    ]
            sweeps.append(sweep)
        out["sweeps"] = sweeps
    return out


def _canonical_json(text: str) -> str | None:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return None
    return json.dumps(canonical_spec(doc), sort_keys=True, default=str, separators=(",", ":"))


def spec_digest(text: str) -> str:
    """SHA-256 of a suite's canonical form (:func:`canonical_spec`), a suite's identity; of
    the text itself if it is not TOML."""
    canonical = _canonical_json(text)
    return hashlib.sha256((text if canonical is None else canonical).encode()).hexdigest()


def spec_difference(old: str, new: str) -> str | None:
    """What differs between two suite texts once parsed, as a phrase (``"rollouts (8 →
    16), plans"``), or None where they are one suite (a comment or layout change)."""
    try:
        a, b = canonical_spec(tomllib.loads(old)), canonical_spec(tomllib.loads(new))
    except tomllib.TOMLDecodeError:
        return None if old == new else "its text"
    if _canonical_json(old) == _canonical_json(new):
        return None
    missing = object()
    parts = []
    for key in sorted(set(a) | set(b)):
        va, vb = a.get(key, missing), b.get(key, missing)
        if json.dumps(va, sort_keys=True, default=str) == json.dumps(
            vb, sort_keys=True, default=str
        ):
            continue
        short = all(isinstance(v, str | int | float | bool) or v is missing for v in (va, vb))
        if short:
            show = ["(none)" if v is missing else repr(v) for v in (va, vb)]
            parts.append(f"{key} ({show[0]} → {show[1]})")
        else:
            parts.append(key)
    return ", ".join(parts)


def _int(value: Any, src: TomlSource, key: str, *, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise src.error(key, f"must be a whole number ≥ {minimum}, got {value!r}")
    return int(value)


# ------------------------------------------------------------------ built-in suites


def _library() -> Any:
    from importlib.resources import files

    return files("wf_mujoco.evaluation").joinpath("suites")


def suite_names() -> list[str]:
    """Names of the built-in suites."""
    return sorted(p.name[:-5] for p in _library().iterdir() if p.name.endswith(".toml"))


def suite_text(name_or_path: str | Path) -> tuple[str, str, str]:
    """(TOML text, origin, default name) of a built-in suite or a suite file."""
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or text.endswith(".toml") or "/" in text:
        path = Path(name_or_path)
        if not path.is_file():
            raise ConfigError(
                "no such suite file; check the path or use a built-in suite "
                f"({', '.join(suite_names())})",
                source=str(path),
            )
        return read_text_file(path, what="suite file"), str(path), path.stem
    entry = _library().joinpath(f"{text}.toml")
    if not entry.is_file():
        raise UnknownNameError("suite", text, suite_names())
    return entry.read_text(encoding="utf-8"), f"{text}.toml", text


def load_suite(name_or_path: str | Path) -> SuiteSpec:
    """Load a built-in suite by name, or a suite file by path (its scenario paths are
    relative to its directory)."""
    text, origin, default = suite_text(name_or_path)
    is_file = isinstance(name_or_path, Path) or is_scenario_path(str(name_or_path))
    base = Path(origin).resolve().parent if is_file else None
    return load_suite_text(text, origin=origin, default_name=default, base_dir=base)
