"""The one error hierarchy of wf_mujoco.

Every error a user can cause carries a one-line message that names the problem and the
fix. Code deep inside MuJoCo, CasADi or shapely is wrapped so that its traceback never
reaches a user as the only explanation.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Iterable
from pathlib import Path


class WfError(Exception):
    """Base class of every error raised on purpose by wf_mujoco."""


class ConfigError(WfError, ValueError):
    """A configuration (scenario, suite, parameters) is malformed or inconsistent.

    Args:
        message: what is wrong and how to fix it, one line.
        source: the file (or other origin) of the configuration, if known.
        key: the dotted key inside it, if known (``"goal.tolerance"``).
    """

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None):
        self.source = source
        self.key = key
        self.detail = message
        where = ": ".join(p for p in (source, f"[{key}]" if key else None) if p)
        super().__init__(f"{where}: {message}" if where else message)


class UnknownNameError(ConfigError):
    """A name (system, scenario, plan, ...) is not registered; the message lists the known ones."""

    def __init__(
        self,
        kind: str,
        name: str,
        known: Iterable[str],
        *,
        source: str | None = None,
        key: str | None = None,
    ):
        self.kind = kind
        self.name = name
        self.known = sorted(known)
        plural = kind + ("es" if kind.endswith(("s", "ch", "sh", "x")) else "s")
        super().__init__(
            f"unknown {kind} {shorten(repr(name))}; known {plural}: {', '.join(self.known)}",
            source=source,
            key=key,
        )


class PluginImportError(ConfigError):
    """A plugin (a ``module:attr`` reference or an entry point) cannot be imported or loaded."""


class InvalidStateError(WfError, ValueError):
    """A state or action array has the wrong shape, or holds NaN or infinite values."""


class InfeasibleProblemError(WfError):
    """A planning or optimisation problem has no solution (or the solver could not find one)."""


class SimulationDivergedError(WfError):
    """A simulation produced non-finite values or left its valid region."""


def unknown_keys(
    given: Iterable[str],
    allowed: Iterable[str],
    *,
    source: str | None = None,
    section: str | None = None,
) -> None:
    """Raise ConfigError naming the first key of ``given`` that is not in ``allowed``."""
    allowed = list(allowed)
    for key in given:
        if key not in allowed:
            dotted = f"{section}.{key}" if section else key
            raise ConfigError(
                f"unknown key {key!r}; allowed keys here: {', '.join(sorted(allowed))}",
                source=source,
                key=dotted,
            )


class FileFormatError(WfError, ValueError):
    """A data file (a saved rollout ``.npz``, ...) is unreadable or its contents disagree."""


def shorten(text: str, limit: int = 80) -> str:
    """``text`` cut to at most ``limit`` characters (its middle elided), for messages."""
    if len(text) <= limit:
        return text
    half = (limit - 1) // 2
    return f"{text[:half]}…{text[-(limit - 1 - half) :]}"


_OS_REASONS = {
    errno.ENOENT: "no such file; check the path",
    errno.EISDIR: "it is a directory; give a file path (a name inside it)",
    errno.ENOTDIR: "a part of the path is not a directory; check the path",
    errno.EACCES: "permission denied; choose a path you may use",
    errno.EPERM: "not permitted; choose a path you may use",
    errno.ENAMETOOLONG: "file name too long; use a shorter name (at most 255 bytes per "
    "path component)",
    errno.EROFS: "read-only file system; choose another place",
    errno.ENOSPC: "no space left on the device; free some or choose another place",
    errno.EDQUOT: "disk quota exceeded; free some space or choose another place",
    errno.EEXIST: "it already exists; remove it or choose another path",
    errno.ELOOP: "too many symbolic links; check the path",
    errno.ETXTBSY: "the file is busy; close what uses it or choose another path",
}


def os_error_message(exc: OSError, *, verb: str = "open") -> str:
    """One line for an ``OSError`` about a file: ``cannot VERB PATH: reason; fix``.

    A missing *directory* on the path is named as such (``/missing/x.csv``: "no such
    directory /missing; create it or choose another path").
    """
    name = exc.filename if exc.filename is not None else exc.filename2
    if name is None:
        return f"{exc.strerror or exc}"
    name = os.fsdecode(name) if isinstance(name, bytes) else str(name)
    shown = shorten(name)
    reason = _OS_REASONS.get(exc.errno, f"{(exc.strerror or str(exc)).lower()}; check the path")
    if exc.errno == errno.ENOENT:
        parent = _missing_parent(Path(name))
        if parent is not None:
            reason = f"no such directory {shorten(str(parent))}; create it or choose another path"
        elif verb.startswith("write"):
            reason = "no file can be created there; choose another path"
    return f"cannot {verb} {shown}: {reason}"


def _missing_parent(path: Path) -> Path | None:
    """The first directory of ``path``'s parents that does not exist, or None."""
    try:
        for parent in reversed(path.parents):
            if str(parent) not in ("", ".") and not parent.exists():
                return parent
    except OSError:
        return None
    return None


def not_utf8_error(exc: UnicodeDecodeError, source: str, what: str = "file") -> ConfigError:
    """ConfigError for a file that is not UTF-8: the byte, its position and its line."""
    data = exc.object if isinstance(exc.object, bytes | bytearray) else b""
    byte = data[exc.start] if exc.start < len(data) else None
    line = data[: exc.start].count(b"\n") + 1
    shown = f"byte 0x{byte:02x} at position {exc.start}" if byte is not None else exc.reason
    return ConfigError(
        f"the {what} is not UTF-8 text ({shown}); save it as UTF-8",
        source=f"{shorten(source)}:{line}",
    )


MAX_TEXT_BYTES = 64 * 2**20
"""The largest text file (scenario, suite) :func:`read_text_file` reads: 64 MiB."""


def read_text_file(
    path: str | os.PathLike[str], *, what: str = "file", max_bytes: int = MAX_TEXT_BYTES
) -> str:
    """The UTF-8 text of the file at ``path``; ConfigError (one line, naming it) if the
    file cannot be read, is larger than ``max_bytes`` or is not UTF-8."""
    source = os.fspath(path)
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(os_error_message(exc, verb=f"read the {what}")) from None
    if len(data) > max_bytes:
        raise ConfigError(
            f"the {what} is larger than {max_bytes // 2**20} MiB; is it the right file?",
            source=shorten(source),
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise not_utf8_error(exc, source, what) from None
