"""Self-contained scenarios: the TOML text and every file it references, in one object.

A scenario may name an MJCF file (``[true_world] model``), which may include other files
and reference meshes, textures, height fields and skins. Every such path is resolved
inside the scenario's directory only, as MuJoCo resolves it (from the main MJCF file's
directory, through ``<compiler meshdir texturedir assetdir>``); a path that escapes it
(absolute, or ``..`` above it) is refused. :func:`bundle_file` reads the scenario and
those files once; a :class:`ScenarioBundle` then loads without the disk — for Dask
workers and results databases — and its :attr:`~ScenarioBundle.digest` tells whether any
file changed::

    bundle = bundle_file("my/scenario.toml")
    text = bundle.to_json()                      # ship or store it
    sc = ScenarioBundle.from_json(text).load()   # reads nothing from the disk

What is read, and how paths are confined to the scenario's directory, is
:mod:`wf_mujoco.scenarios.sources`'s.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from types import MappingProxyType
from typing import Any

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.scenarios.base import Scenario
from wf_mujoco.scenarios.loader import load_file, load_text, read_text
from wf_mujoco.scenarios.sources import MAX_FILE_BYTES, MAX_FILES, scenario_path

__all__ = ["ScenarioBundle", "bundle_builtin", "bundle_file", "bundle_text"]

_FORMAT = "wf_mujoco.scenario-bundle"
_VERSION = 1

# ------------------------------------------------------------------------------- bundles


def _default_name(origin: str) -> str:
    name = PurePosixPath(origin.replace("\\", "/")).name
    return name[:-5] if name.endswith(".toml") and len(name) > 5 else "scenario"


@dataclass(frozen=True)
class ScenarioBundle:
    """A scenario's TOML text and every file it references (MJCF, its includes and
    assets), so it loads without the disk (shipped to Dask workers, stored in results
    databases).

    Attributes:
        text: the scenario's TOML.
        origin: the file name it came from, for messages (its stem names the scenario
            when the TOML has no ``name``).
        files: posix paths relative to the scenario's directory → contents.
    """

    text: str
    origin: str
    files: Mapping[str, bytes]

    def __post_init__(self) -> None:
        if not isinstance(self.text, str) or not isinstance(self.origin, str):
            raise ConfigError("a ScenarioBundle's text and origin are strings")
        files = dict(self.files)
        if len(files) > MAX_FILES:
            raise ConfigError(
                f"the bundle holds {len(files)} files, more than {MAX_FILES}; merge some",
                source=self.origin,
            )
        for name, data in files.items():
            if not isinstance(name, str) or not isinstance(data, bytes | bytearray):
                raise ConfigError(
                    f"bundle file {name!r}: files map posix path strings to bytes",
                    source=self.origin,
                )
            if scenario_path(name, what="bundle file", source=self.origin) != name:
                raise ConfigError(
                    f"bundle file {name!r} is not a normalised posix path inside the "
                    "scenario's directory (no '.', '..', '//' or '\\\\')",
                    source=self.origin,
                )
            if len(data) > MAX_FILE_BYTES:
                raise ConfigError(
                    f"bundle file {name!r} is above the limit of {MAX_FILE_BYTES // 2**20} MiB",
                    source=self.origin,
                )
        frozen = {name: bytes(files[name]) for name in sorted(files)}
        object.__setattr__(self, "files", MappingProxyType(frozen))

    def __hash__(self) -> int:
        return hash(self.digest)

    def __reduce__(self):
        # A mapping proxy does not pickle; bundles are pickled for Dask workers.
        return (type(self), (self.text, self.origin, dict(self.files)))

    def load(self) -> Scenario:
        """The scenario, its MJCF and assets taken from :attr:`files` (never the disk)."""
        return load_text(
            self.text,
            origin=self.origin,
            default_name=_default_name(self.origin),
            files=self.files,
        )

    @property
    def digest(self) -> str:
        """sha256 (hex) over the text and the files (sorted by path), to detect a change."""
        h = hashlib.sha256(f"{_FORMAT}/{_VERSION}\0".encode())
        text = self.text.encode("utf-8")
        h.update(f"text:{len(text)}:".encode())
        h.update(text)
        for name, data in self.files.items():
            h.update(f"file:{len(name)}:{name}:{len(data)}:".encode())
            h.update(data)
        return h.hexdigest()

    def to_json(self) -> str:
        """JSON text of the bundle (file contents in base64); :meth:`from_json` reads it."""
        return json.dumps(
            {
                "format": _FORMAT,
                "version": _VERSION,
                "origin": self.origin,
                "text": self.text,
                "files": {n: base64.b64encode(d).decode("ascii") for n, d in self.files.items()},
                "digest": self.digest,
            },
            sort_keys=True,
        )

    @classmethod
    def from_json(cls, text: str) -> ScenarioBundle:
        """The bundle :meth:`to_json` wrote; ConfigError if it is not one or was altered."""
        try:
            doc: Any = json.loads(text)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"not a scenario bundle: invalid JSON ({exc})") from None
        if not isinstance(doc, dict) or doc.get("format") != _FORMAT:
            raise ConfigError(f"not a scenario bundle: the JSON has no format {_FORMAT!r}")
        if doc.get("version") != _VERSION:
            raise ConfigError(
                f"scenario bundle version {doc.get('version')!r} is not supported (this is "
                f"version {_VERSION}); write it again with this wf_mujoco"
            )
        files = doc.get("files")
        if not isinstance(files, dict) or not all(isinstance(v, str) for v in files.values()):
            raise ConfigError("not a scenario bundle: 'files' maps paths to base64 strings")
        try:
            decoded = {n: base64.b64decode(v, validate=True) for n, v in files.items()}
        except (binascii.Error, ValueError) as exc:
            raise ConfigError(f"scenario bundle: a file is not valid base64 ({exc})") from None
        bundle = cls(doc.get("text"), doc.get("origin"), decoded)
        if "digest" in doc and doc["digest"] != bundle.digest:
            raise ConfigError(
                "scenario bundle: the contents do not match the digest it was written with; "
                "it was altered or truncated",
                source=bundle.origin,
            )
        return bundle


def _files_of(scenario: Scenario) -> dict[str, bytes]:
    mjcf = scenario.true_world.mjcf
    return {} if mjcf is None else dict(mjcf.files)


def bundle_file(path: str | Path) -> ScenarioBundle:
    """The scenario file at ``path`` and every file it references, read once."""
    path = Path(path)
    text = read_text(path)
    return ScenarioBundle(text, str(path), _files_of(load_file(path)))


def bundle_text(
    text: str, origin: str = "<inline>", base_dir: str | Path | None = None
) -> ScenarioBundle:
    """A bundle of inline scenario TOML; the files it references are read from
    ``base_dir`` (without one, a scenario that references a file is refused)."""
    scenario = load_text(
        text,
        origin=origin,
        default_name=_default_name(origin),
        files=None if base_dir is not None else {},
        base_dir=base_dir,
    )
    return ScenarioBundle(text, origin, _files_of(scenario))


def bundle_builtin(name: str) -> ScenarioBundle:
    """The built-in scenario ``name`` as a bundle."""
    from wf_mujoco.scenarios import _library, load, names

    if name not in names():
        raise UnknownNameError("scenario", str(name), names())
    scenario = load(name)
    text = _library().joinpath(f"{name}.toml").read_text(encoding="utf-8")
    return ScenarioBundle(text, f"{name}.toml", _files_of(scenario))
