"""Scenarios: a system, a workspace with obstacles, a start and a goal region, from TOML.

>>> from wf_mujoco import scenarios
>>> scenarios.names()[:2]
['bug-trap', 'canyon-landing']
>>> sc = scenarios.load("parallel-parking")
>>> bool(sc.is_free(sc.start))
True

The built-in library is package data (``wf_mujoco/scenarios/library/*.toml``); the file
format is documented in :mod:`wf_mujoco.scenarios.loader`. A :class:`ScenarioBundle`
(:mod:`wf_mujoco.scenarios.bundle`) holds a scenario with every file it references, so it
loads without the disk.
"""

from __future__ import annotations

import functools
from importlib.resources import files
from pathlib import Path

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.registry import Registry
from wf_mujoco.scenarios.base import AdapterSpec, MjcfSource, Scenario, TrueWorldSettings
from wf_mujoco.scenarios.bundle import ScenarioBundle, bundle_builtin, bundle_file, bundle_text
from wf_mujoco.scenarios.loader import load_file, load_text

__all__ = [
    "SCENARIOS",
    "AdapterSpec",
    "MjcfSource",
    "Scenario",
    "ScenarioBundle",
    "TrueWorldSettings",
    "bundle_builtin",
    "bundle_file",
    "bundle_text",
    "load",
    "load_file",
    "load_text",
    "names",
]


def _library():
    return files("wf_mujoco.scenarios").joinpath("library")


def _load_builtin(name: str) -> Scenario:
    library = _library()
    return load_text(
        library.joinpath(f"{name}.toml").read_text(encoding="utf-8"),
        origin=f"{name}.toml",
        default_name=name,
        base_dir=library if isinstance(library, Path) else None,
    )


def _register_library() -> None:
    for p in sorted(_library().iterdir(), key=lambda p: p.name):
        if p.name.endswith(".toml"):
            name = p.name[:-5]
            SCENARIOS.register(name, functools.partial(_load_builtin, name))


SCENARIOS = Registry("scenario", builtins=_register_library)
"""The built-in scenario library by name (each entry loads its file); scenario files of
your own are loaded by path."""


def names(tag: str | None = None) -> list[str]:
    """Names of the built-in scenarios (optionally only those with ``tag``), sorted."""
    found = SCENARIOS.names(plugins=False)
    if tag is None:
        return found
    return [n for n in found if tag in load(n).tags]


def load(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name, or a scenario file by path.

    A string ending in ``.toml`` or containing a path separator is a path; anything else
    is looked up in the built-in library.
    """
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or text.endswith(".toml") or "/" in text:
        path = Path(name_or_path)
        if not path.is_file():
            raise ConfigError(
                "no such scenario file; check the path, or give a built-in name "
                f"({', '.join(names())})",
                source=str(path),
            )
        return load_file(path)
    if text not in names():
        raise UnknownNameError("scenario", text, names())
    return SCENARIOS.get(text).factory()
