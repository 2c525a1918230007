"""A suite's scenarios: built-in names, scenario files and inline ``[scenario.NAME]``
tables, each as a :class:`~wf_mujoco.scenarios.bundle.ScenarioBundle` with its cell name.

Read once when the suite is loaded; a worker, or a suite rebuilt from its results
database, gets the bundles instead and reads nothing.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from wf_mujoco import scenarios as scenario_lib
from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.evaluation.records import SuiteScenario
from wf_mujoco.scenarios import Scenario, ScenarioBundle
from wf_mujoco.scenarios.toml_tools import TomlSource, as_names, as_table, require, to_toml

__all__ = ["is_scenario_path", "scenario_sources"]


def is_scenario_path(ref: str) -> bool:
    """Whether a ``scenarios`` entry names a file (ends in ``.toml`` or holds a separator)."""
    return ref.endswith(".toml") or "/" in ref or os.sep in ref


def scenario_sources(
    doc: dict,
    src: TomlSource,
    base_dir: str | os.PathLike[str] | None,
    bundles: Mapping[str, ScenarioBundle] | None,
) -> tuple[tuple[SuiteScenario, ...], dict[str, Scenario]]:
    """Each ``scenarios`` entry as a bundle with its cell name, and the loaded scenarios."""
    refs = as_names(require(doc, "scenarios", src, None), src, "scenarios")
    inline = as_table(doc.get("scenario", {}), src, "scenario")
    # With bundles (a worker, a stored suite) nothing is read, not even the library's
    # list: the names were checked when the suite was first loaded.
    known = scenario_lib.names() if bundles is None else None
    for key, table in inline.items():
        as_table(table, src, f"scenario.{key}")
        if key not in refs:
            raise src.error(
                f"scenario.{key}",
                f"inline scenario {key!r} is not listed in scenarios; add it there or "
                "remove the table",
            )
        if known is not None and key in known:
            raise src.error(
                f"scenario.{key}",
                f"inline scenario {key!r} has the name of a built-in scenario; give the "
                "table another name",
            )
    sources: list[SuiteScenario] = []
    loaded: dict[str, Scenario] = {}
    ref_of: dict[str, str] = {}
    for i, ref in enumerate(refs):
        if ref in inline:
            kind = "inline"
        elif is_scenario_path(ref):
            kind = "file"
        else:
            kind = "built-in"
            if known is not None and ref not in known:
                raise UnknownNameError(
                    "scenario", ref, known, source=src.where("scenarios"), key=f"scenarios.{i}"
                )
        if ref in ref_of:
            raise src.error(
                "scenarios", f"scenario {ref!r} is listed twice; list each scenario once"
            )
        if bundles is not None:
            if ref not in bundles:
                raise src.error(
                    "scenarios",
                    f"no stored text of scenario {ref!r}: the suite was shipped without it; "
                    "load the suite from its file or its results database",
                )
            bundle = bundles[ref]
        else:
            bundle = _bundle(ref, kind, inline, src, base_dir)
        scenario = _load_bundle(bundle, ref, kind, src)
        name = ref if kind != "file" else scenario.name
        if "|" in name:
            raise src.error(
                "scenarios",
                f"scenario name {name!r} holds '|', which separates a cell's fields; rename it",
            )
        if name in ref_of:
            raise src.error(
                "scenarios",
                f"scenarios {ref_of[name]!r} and {ref!r} are both named {name!r}, and cells are "
                "named by their scenario: give one of them another name (its 'name' key)",
            )
        ref_of[name] = ref
        sources.append(SuiteScenario(ref, name, kind, bundle))
        loaded[name] = scenario
    return tuple(sources), loaded


def _bundle(
    ref: str,
    kind: str,
    inline: Mapping[str, Any],
    src: TomlSource,
    base_dir: str | os.PathLike[str] | None,
) -> ScenarioBundle:
    """The bundle of one ``scenarios`` entry, read from the package, a file or the spec."""
    from wf_mujoco.scenarios.bundle import bundle_builtin, bundle_file, bundle_text

    base = Path(base_dir).resolve() if base_dir is not None else Path.cwd()
    if kind == "built-in":
        return bundle_builtin(ref)
    if kind == "file":
        path = Path(ref).expanduser()
        path = (path if path.is_absolute() else base / path).resolve()
        if not path.is_file():
            raise src.error(
                "scenarios",
                f"no scenario file {str(path)!r} (scenarios entry {ref!r}); give a path "
                f"relative to the spec's directory ({base}) or an absolute one",
            )
        return bundle_file(path)
    table = dict(inline[ref])
    if table.get("name", ref) != ref:
        raise src.error(
            f"scenario.{ref}.name",
            f"an inline scenario is named by its table: leave 'name' out or make it {ref!r}",
        )
    table["name"] = ref
    try:
        origin = f"{src.origin} [scenario.{ref}]"
        return bundle_text(to_toml(table), origin=origin, base_dir=base)
    except ConfigError as exc:
        raise _inline_error(exc, ref, src) from None


def _load_bundle(bundle: ScenarioBundle, ref: str, kind: str, src: TomlSource) -> Scenario:
    """The bundle's scenario; an inline scenario's error is located in the spec's text."""
    try:
        return bundle.load()
    except ConfigError as exc:
        if kind == "inline":
            raise _inline_error(exc, ref, src) from None
        raise


def _inline_error(exc: ConfigError, ref: str, src: TomlSource) -> ConfigError:
    key = f"scenario.{ref}" + (f".{exc.key}" if exc.key else "")
    return ConfigError(exc.detail, source=src.where(key), key=key)
