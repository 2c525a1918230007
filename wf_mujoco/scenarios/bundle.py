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

Bounds on what is read: at most :data:`MAX_FILES` referenced files of at most
:data:`MAX_FILE_BYTES` each.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import json
import posixpath
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath, PureWindowsPath
from types import MappingProxyType
from typing import Any

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.scenarios.base import Scenario

__all__ = [
    "MAX_FILES",
    "MAX_FILE_BYTES",
    "DiskFiles",
    "MemoryFiles",
    "ScenarioBundle",
    "bundle_builtin",
    "bundle_file",
    "bundle_text",
    "mjcf_files",
    "scenario_path",
]

MAX_FILE_BYTES = 64 * 2**20
"""The largest referenced file read (64 MiB)."""
MAX_FILES = 1000
"""The most files a scenario may reference (its MJCF, includes and assets)."""

_FORMAT = "wf_mujoco.scenario-bundle"
_VERSION = 1

# MJCF elements whose file attributes resolve through meshdir / texturedir (MuJoCo's
# rules: meshes, skins and height fields use meshdir, textures texturedir; assetdir sets
# both unless they are given).
_MESH_DIR_TAGS = frozenset({"mesh", "skin", "hfield", "flexcomp"})
_TEXTURE_ATTRS = ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback")


# ------------------------------------------------------------------------------- paths


def scenario_path(path: str, base: str = "", *, what: str, source: str | None) -> str:
    """``base``/``path`` normalised, as a posix path relative to the scenario's directory.

    Raises a one-line ConfigError naming ``what`` when ``path`` is absolute or climbs
    out of the scenario's directory with ``..``.
    """
    text = str(path).replace("\\", "/")
    if (
        PurePosixPath(text).is_absolute()
        or PureWindowsPath(str(path)).is_absolute()
        or PureWindowsPath(str(path)).drive
    ):
        raise ConfigError(
            f"{what} {path!r} is an absolute path; give a path relative to the scenario's "
            "directory (files must stay inside it)",
            source=source,
        )
    if not text:
        raise ConfigError(f"{what} is an empty path; give a file name", source=source)
    joined = posixpath.normpath(posixpath.join(base, text))
    if joined == "." or joined == ".." or joined.startswith("../"):
        raise ConfigError(
            f"{what} {path!r} is outside the scenario's directory; keep the file in that "
            "directory or below it",
            source=source,
        )
    return joined


class DiskFiles:
    """Files of a scenario's directory on the disk, read with the bundle's bounds."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def location(self, rel: str) -> str:
        """Where ``rel`` is, for messages."""
        return str(self.root / rel)

    def exists(self, rel: str) -> bool:
        """Whether ``rel`` is a file."""
        return (self.root / rel).is_file()

    def read(self, rel: str) -> bytes | None:
        """The contents of ``rel`` (a posix path inside the directory), or None if absent."""
        path = self.root / rel
        if not path.is_file():
            return None
        try:
            inside = path.resolve().is_relative_to(self.root.resolve())
        except OSError:
            inside = False
        if not inside:  # a symbolic link out of the directory
            raise ConfigError(
                f"{rel!r} links to a file outside the scenario's directory; copy the file "
                "into the directory",
                source=self.location(rel),
            )
        try:
            size = path.stat().st_size
            if size > MAX_FILE_BYTES:
                raise ConfigError(
                    f"the file is {size / 2**20:.0f} MiB, above the limit of "
                    f"{MAX_FILE_BYTES // 2**20} MiB for a scenario's files; make it smaller",
                    source=str(path),
                )
            return path.read_bytes()
        except OSError as exc:
            raise ConfigError(f"cannot read the file ({exc.strerror})", source=str(path)) from None


class MemoryFiles:
    """Files given in memory (a bundle's), keyed by posix paths relative to the scenario."""

    def __init__(self, files: Mapping[str, bytes], origin: str = "<bundle>"):
        self.files = files
        self.origin = origin

    def location(self, rel: str) -> str:
        """Where ``rel`` would be on the disk, for messages: next to the bundle's origin."""
        if self.origin.startswith("<"):
            return rel
        return str(Path(self.origin).parent / rel)

    def exists(self, rel: str) -> bool:
        """Whether the bundle holds ``rel``."""
        return rel in self.files

    def read(self, rel: str) -> bytes | None:
        """The contents of ``rel``, or None if the bundle lacks it."""
        data = self.files.get(rel)
        return None if data is None else bytes(data)


FileSource = DiskFiles | MemoryFiles


# ------------------------------------------------------------------------------- MJCF


class _Collector:
    """Reads an MJCF model and, recursively, every file it references."""

    def __init__(self, model: str, files: FileSource):
        self.model = model
        self.here = posixpath.dirname(model)
        self.source = files
        self.files: dict[str, bytes] = {}

    def fetch(self, rel: str, what: str, referrer: str) -> bytes:
        if rel in self.files:
            return self.files[rel]
        if len(self.files) >= MAX_FILES:
            raise ConfigError(
                f"the MJCF references more than {MAX_FILES} files; merge some of them",
                source=self.source.location(self.model),
            )
        data = self.source.read(rel)
        if data is None:
            raise ConfigError(
                f"the MJCF references the {what} {rel!r}, which does not exist; add the file "
                "or fix the path (relative to the main MJCF file's directory)",
                source=self.source.location(referrer),
            )
        if len(data) > MAX_FILE_BYTES:
            raise ConfigError(
                f"the file is {len(data) / 2**20:.0f} MiB, above the limit of "
                f"{MAX_FILE_BYTES // 2**20} MiB for a scenario's files; make it smaller",
                source=self.source.location(rel),
            )
        self.files[rel] = data
        return data

    def path(self, value: str, directory: str, what: str, referrer: str) -> str:
        base = posixpath.join(self.here, directory) if directory else self.here
        return scenario_path(value, base, what=what, source=self.source.location(referrer))

    def expand(self, rel: str, stack: tuple[str, ...]) -> list[tuple[ET.Element, str]]:
        """Every element of file ``rel`` in document order with includes spliced in,
        each with the file it is in. A file that is not XML is left to MuJoCo, which
        reports it when the world is built."""
        try:
            root = ET.fromstring(self.files[rel])
        except ET.ParseError:
            return []
        out: list[tuple[ET.Element, str]] = []
        for element in root.iter():
            if element.tag == "include" and element.get("file") is not None:
                name = self.path(element.get("file", ""), "", "included file", rel)
                if name in stack:
                    raise ConfigError(
                        f"the MJCF includes {name!r} inside itself; remove the cycle",
                        source=self.source.location(rel),
                    )
                self.fetch(name, "included file", rel)
                out += self.expand(name, (*stack, name))
            else:
                out.append((element, rel))
        return out

    def collect(self) -> dict[str, bytes]:
        elements = self.expand(self.model, (self.model,))
        settings: dict[str, str] = {}
        for element, rel in elements:
            if element.tag == "compiler":
                for key in ("meshdir", "texturedir", "assetdir", "strippath"):
                    if key in element.attrib:
                        settings[key] = element.attrib[key]
                        if key != "strippath":
                            # A directory that escapes would let every file in it escape:
                            # check it as a file inside it would be.
                            value = element.attrib[key]
                            try:
                                self.path(posixpath.join(value, "_"), "", key, rel)
                            except ConfigError:
                                raise ConfigError(
                                    f"<compiler {key}={value!r}> points outside the "
                                    "scenario's directory (absolute, or '..' above it); "
                                    "keep the files in that directory or below it",
                                    source=self.source.location(rel),
                                ) from None
        asset = settings.get("assetdir", "")
        mesh_dir = settings.get("meshdir", asset)
        texture_dir = settings.get("texturedir", asset)
        strip = settings.get("strippath", "false").strip().lower() == "true"
        for element, rel in elements:
            tag = element.tag
            if tag == "model" and element.get("file") is not None:
                raise ConfigError(
                    f"<model file={element.get('file')!r}> sub-models are not supported in a "
                    "scenario's MJCF; bring its bodies in with <include file=...> instead",
                    source=self.source.location(rel),
                )
            if tag == "texture":
                attrs, directory = _TEXTURE_ATTRS, texture_dir
            elif tag in _MESH_DIR_TAGS:
                attrs, directory = ("file",), mesh_dir
            else:
                attrs, directory = ("file",), ""
            for attr in attrs:
                value = element.get(attr)
                if not value:
                    continue
                if strip:
                    value = posixpath.basename(value.replace("\\", "/"))
                what = f"{tag} {attr}"
                self.fetch(self.path(value, directory, what, rel), what, rel)
        return self.files


def mjcf_files(model: str, files: FileSource) -> dict[str, bytes]:
    """The MJCF file ``model`` (posix, relative to the scenario) and every file it
    references, keyed by posix paths relative to the scenario's directory.

    Raises ConfigError (one line) for a missing or too large file, too many files, or a
    path that leaves the scenario's directory. A file that is not XML is returned as it
    is (MuJoCo's message names the problem when the world is built).
    """
    collector = _Collector(model, files)
    collector.fetch(model, "model", model)
    return collector.collect()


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
        from wf_mujoco.scenarios.loader import load_text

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
    from wf_mujoco.scenarios.loader import load_file, read_text

    path = Path(path)
    text = read_text(path)
    return ScenarioBundle(text, str(path), _files_of(load_file(path)))


def bundle_text(
    text: str, origin: str = "<inline>", base_dir: str | Path | None = None
) -> ScenarioBundle:
    """A bundle of inline scenario TOML; the files it references are read from
    ``base_dir`` (without one, a scenario that references a file is refused)."""
    from wf_mujoco.scenarios.loader import load_text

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
