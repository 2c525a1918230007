"""File names made from user text, and paths kept inside the directory they belong to.

Labels, scenario and plan names reach file names from suite specs and results databases
that people mail each other, so they are untrusted: :func:`safe_name` turns any text
into one harmless file-name component, and :func:`inside` refuses a path that resolves
(``..``, an absolute part, a symbolic link) outside its root.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from wf_mujoco.errors import ConfigError

__all__ = ["MAX_NAME", "inside", "safe_name"]

MAX_NAME = 80
"""The most characters :func:`safe_name` keeps of the text, before its hash."""

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")


def safe_name(text: object, *, limit: int = MAX_NAME) -> str:
    """``text`` as one file-name component: never empty, never a path, never hidden.

    Characters other than ``A-Z a-z 0-9 . _ -`` become ``_``, leading dots are dropped
    and at most ``limit`` characters are kept. A text that needed any of that gets
    ``-`` and 8 hex digits of its SHA-256 appended, so distinct texts keep distinct
    names (``"a b"`` and ``"a_b"`` do not collide); a text that is already a safe name
    is returned unchanged.

    >>> safe_name("cluttered")
    'cluttered'
    >>> safe_name("x /../../tmp/pwned")
    'x__.._.._tmp_pwned-7a2032c3'
    """
    raw = str(text)
    name = _UNSAFE.sub("_", raw).lstrip(".")[:limit]
    if name == raw and name:
        return name
    digest = hashlib.sha256(raw.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{name}-{digest}" if name else f"_{digest}"


def inside(root: str | os.PathLike[str], relative: str | os.PathLike[str]) -> Path:
    """``root / relative``, checked to resolve inside ``root``; returns that join.

    Symbolic links are followed as far as the path exists, so a link inside ``root``
    that points out of it is refused too.

    Raises:
        ConfigError: one line naming the path, when it is absolute or leaves ``root``.
    """
    base = Path(root)
    target = base / relative
    if Path(relative).is_absolute():
        raise ConfigError(
            f"refusing to write {os.fspath(relative)!r}: an absolute path, where a name "
            f"inside {os.fspath(base)!r} was expected"
        )
    try:
        ok = target.resolve().is_relative_to(base.resolve())
    except (OSError, RuntimeError):  # a symbolic-link loop
        ok = False
    if not ok:
        raise ConfigError(
            f"refusing to write {os.fspath(target)!r}: it resolves outside the output "
            f"directory {os.fspath(base)!r}; a name (or a symbolic link) leads out of it"
        )
    return target
