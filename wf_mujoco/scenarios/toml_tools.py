"""Reading TOML tables with errors that name the file, the line, the key and the fix."""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping
from datetime import date, datetime, time
from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError, unknown_keys


class TomlSource:
    """The text of one TOML document, its origin, and a way to find a key's line."""

    def __init__(self, text: str, origin: str):
        self.text = text
        self.origin = origin

    def parse(self) -> dict[str, Any]:
        """Parse the document; malformed TOML raises ConfigError with tomllib's position, an
        integer beyond 64 bits (which TOML requires be refused, and tomllib keeps) one
        naming its key."""
        try:
            doc = tomllib.loads(self.text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(
                f"malformed TOML ({exc}); fix the syntax at that line", source=self.origin
            ) from None
        key = _wide_integer(doc, "")
        if key is not None:
            raise self.error(key, "an integer beyond 64 bits (±9.2e18); give a smaller number")
        return doc

    def where(self, dotted_key: str) -> str:
        """``origin:line`` of the key ``a.b.c`` (best effort: the origin alone if not found)."""
        line = _line_of(self.text, dotted_key)
        return f"{self.origin}:{line}" if line else self.origin

    def error(self, key: str, message: str) -> ConfigError:
        """A ConfigError located at ``key``."""
        return ConfigError(message, source=self.where(key), key=key)


def _wide_integer(value: Any, key: str) -> str | None:
    """The dotted key of the first integer of ``value`` outside [-2**63, 2**63), else None."""
    if isinstance(value, int) and not -(2**63) <= value < 2**63:
        return key or "?"
    if isinstance(value, dict | list):
        for k, v in value.items() if isinstance(value, dict) else enumerate(value):
            found = _wide_integer(v, f"{key}.{k}" if key else str(k))
            if found is not None:
                return found
    return None


def _line_of(text: str, dotted_key: str) -> int | None:
    """1-based line where ``dotted_key`` is assigned or its table starts, else None.

    ``"start.state"`` is key ``state`` in ``[start]``; ``"obstacles.2.radius"`` is key
    ``radius`` in the third ``[[obstacles]]`` table; ``"goal"`` is the ``[goal]`` header.
    """
    *head, leaf = dotted_key.split(".")
    index = int(head.pop()) if head and head[-1].isdigit() else None
    section = ".".join(head)
    header = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]")
    current, count = "", -1
    for number, line in enumerate(text.splitlines(), start=1):
        match = header.match(line)
        if match:
            current = match.group(2)
            if current == section and match.group(1) == "[[":
                count += 1
            if current == dotted_key:
                return number
        elif current == section and (index is None or count == index):
            if re.match(rf"^\s*{re.escape(leaf)}\s*=", line):
                return number
    return None


def check_keys(
    table: Mapping[str, Any], allowed: list[str], src: TomlSource, section: str | None
) -> None:
    """Unknown keys are errors that name the key and list the allowed ones."""
    for key in table:
        if key not in allowed:
            dotted = f"{section}.{key}" if section else key
            try:
                unknown_keys([key], allowed, section=section)
            except ConfigError as exc:
                raise ConfigError(exc.detail, source=src.where(dotted), key=dotted) from None


def require(table: Mapping[str, Any], key: str, src: TomlSource, section: str | None) -> Any:
    """The value of a required key, or an error saying to add it."""
    dotted = f"{section}.{key}" if section else key
    if key not in table:
        where = f"[{section}]" if section else "the top level"
        raise ConfigError(
            f"missing required key {key!r}; add it to {where}", source=src.origin, key=dotted
        )
    return table[key]


def as_float(value: Any, src: TomlSource, key: str, *, positive: bool = False) -> float:
    """A finite (optionally positive) number."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise src.error(key, f"expected a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if math.isnan(value):
        raise src.error(key, "NaN is not allowed here; give a finite number")
    if positive and not value > 0:
        raise src.error(key, f"must be positive, got {value}")
    return value


def as_vector(
    value: Any,
    src: TomlSource,
    key: str,
    *,
    length: int | None = None,
    allow_inf: bool = False,
    what: str = "number",
) -> np.ndarray:
    """A list of numbers as a float array, checked for length and NaN."""
    if not isinstance(value, list) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    ):
        raise src.error(key, f"expected a list of {what}s, got {value!r}")
    arr = np.asarray(value, dtype=float)
    if length is not None and arr.shape != (length,):
        raise src.error(key, f"expected {length} {what}s, got {arr.size}")
    if np.isnan(arr).any():
        raise src.error(key, "NaN in a state or vector is not allowed; give finite numbers")
    if not allow_inf and np.isinf(arr).any():
        raise src.error(key, "infinite values are not allowed here")
    return arr


def as_str(value: Any, src: TomlSource, key: str) -> str:
    """A string value."""
    if not isinstance(value, str):
        raise src.error(key, f"expected a string, got {type(value).__name__} {value!r}")
    return value


def as_table(value: Any, src: TomlSource, key: str) -> dict[str, Any]:
    """A TOML table (``[key]`` section or inline table)."""
    if not isinstance(value, dict):
        raise src.error(key, f"expected a table [{key}], got {type(value).__name__}")
    return value


def as_names(value: Any, src: TomlSource, key: str) -> list[str]:
    """A non-empty list of strings (names) at ``key``, else a located one-line error."""
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise src.error(key, f"must be a non-empty list of names, got {value!r}")
    return list(value)


_BARE_KEY = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def _toml_key(key: str) -> str:
    return key if key and set(key) <= _BARE_KEY else json.dumps(key, ensure_ascii=False)


def _toml_value(value: Any) -> str:
    """One TOML value, inline (tables as ``{...}``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value)  # 'inf', '-inf', '1e-05', '0.5': all TOML floats
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON's escapes are TOML's
    if isinstance(value, datetime | date | time):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        items = ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items())
        return "{" + items + "}"
    raise TypeError(f"{type(value).__name__} is not a TOML value")


def to_toml(table: Mapping[str, Any], prefix: str = "") -> str:
    """TOML text of a parsed table: ``tomllib.loads(to_toml(t)) == t`` (how an inline
    scenario of a suite becomes the text of a scenario file)."""
    lines, later = [], []

    def is_tables(v: Any) -> bool:
        return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)

    for key, value in table.items():
        if isinstance(value, dict) or is_tables(value):
            later.append((key, value))
        else:
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    for key, value in later:
        path = f"{prefix}{_toml_key(key)}"
        if isinstance(value, dict):
            lines += ["", f"[{path}]", to_toml(value, f"{path}.")]
        else:
            for item in value:
                lines += ["", f"[[{path}]]", to_toml(item, f"{path}.")]
    return "\n".join(line for line in lines).strip("\n") + ("\n" if not prefix else "")
