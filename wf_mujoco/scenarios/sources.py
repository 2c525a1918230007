"""The files a scenario references, read inside its directory only.

A scenario may name an MJCF file (``[true_world] model``), which may include other files
and reference meshes, textures, height fields and skins. Every such path is resolved
inside the scenario's directory only, as MuJoCo resolves it (from the main MJCF file's
directory, through ``<compiler meshdir texturedir assetdir>``); a path that escapes it
(absolute, or ``..`` above it) is refused. Files come from the disk (:class:`DiskFiles`)
or from memory (:class:`MemoryFiles`, a bundle's); at most :data:`MAX_FILES` files of at
most :data:`MAX_FILE_BYTES` each are read.
"""

from __future__ import annotations

import posixpath
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path, PurePosixPath, PureWindowsPath

from wf_mujoco.errors import ConfigError

__all__ = ["MAX_FILES", "MAX_FILE_BYTES", "DiskFiles", "MemoryFiles", "mjcf_files", "scenario_path"]

MAX_FILE_BYTES = 64 * 2**20
"""The largest referenced file read (64 MiB)."""
MAX_FILES = 1000
"""The most files a scenario may reference (its MJCF, includes and assets)."""

# MJCF elements whose file attributes resolve through meshdir / texturedir (MuJoCo's
# rules: meshes, skins and height fields use meshdir, textures texturedir; assetdir sets
# both unless they are given).
_MESH_DIR_TAGS = frozenset({"mesh", "skin", "hfield", "flexcomp"})
_TEXTURE_ATTRS = ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback")
# What could name a file in MJCF text: file*, meshdir, texturedir, assetdir attributes.
_FILE_ATTR = re.compile(rb"(?:file|dir)[A-Za-z]*\s*=")


def _local(name: str) -> str:
    """An element or attribute name without its XML namespace (``{urn:x}mesh`` → ``mesh``):
    MuJoCo's parser ignores namespaces, so the checks must too."""
    return name.rpartition("}")[2]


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
        each with the file it is in, names without namespaces. A file that is not XML
        is left to MuJoCo, which reports it when the world is built, unless it could
        name a file: MuJoCo's parser accepts some text this one refuses (an unknown
        entity, text after the root), and a file it read would not have been checked."""
        data = self.files[rel]
        try:
            root = ET.fromstring(data)
        except ET.ParseError as exc:
            if _FILE_ATTR.search(data):
                raise ConfigError(
                    f"the MJCF is not well-formed XML ({exc}), so the files it references "
                    "cannot be checked; fix the XML",
                    source=self.source.location(rel),
                ) from None
            return []
        out: list[tuple[ET.Element, str]] = []
        for element in root.iter():
            if not isinstance(element.tag, str):  # a comment or processing instruction
                continue
            element.tag = _local(element.tag)
            for key in [k for k in element.attrib if k.startswith("{")]:
                element.attrib.setdefault(_local(key), element.attrib[key])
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
