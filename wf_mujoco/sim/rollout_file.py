"""Reading a saved rollout (``.npz``, :meth:`~wf_mujoco.sim.executor.Rollout.save`), checked.

A file that is not such a record, or whose fields disagree (50 states for 2 time
steps, a status no executor writes, NaN times), is a one-line
:class:`~wf_mujoco.errors.FileFormatError` naming the file and the field, never a
record that loads and reports ``success=True``. The arrays' headers are read before
their data, so a member that claims more than :data:`MAX_ELEMENTS` values is refused
without being decompressed.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from wf_mujoco.errors import FileFormatError, os_error_message, shorten

STATUSES = ("goal", "collision", "timeout", "diverged", "time-limit")
"""How a rollout ends (:class:`~wf_mujoco.sim.executor.Rollout`'s ``status``)."""

ARRAYS = ("times", "states", "estimates", "observations", "actions")
META_KEYS = ("status", "reason", "events", "info")
MAX_ELEMENTS = 10**8
"""The most values one array of a rollout file may hold (800 MB of float64)."""
MAX_META_CHARS = 64 * 2**20
"""The longest metadata JSON (characters)."""


def read_rollout_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The fields of the rollout file at ``path`` (the keyword arguments of ``Rollout``),
    checked; FileFormatError (one line naming the file and the field) otherwise."""
    shown = shorten(os.fspath(path))

    def bad(field: str | None, problem: str) -> FileFormatError:
        where = f"{shown}: [{field}]" if field else shown
        return FileFormatError(
            f"{where}: {problem}; this is not a rollout file written by wf-mujoco "
            "(Rollout.save, rollout --save), or it was changed since"
        )

    if not Path(path).is_file():
        try:
            Path(path).stat()
        except OSError as exc:
            raise FileFormatError(os_error_message(exc, verb="read the rollout file")) from None
        raise bad(None, "not a regular file")
    try:
        z = np.load(path, allow_pickle=False)
    except OSError as exc:
        if exc.filename is not None:
            raise FileFormatError(os_error_message(exc, verb="read the rollout file")) from None
        raise bad(None, f"not an .npz archive ({exc})") from None
    except (ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise bad(None, f"not an .npz archive ({shorten(str(exc))})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise bad(None, "a single .npy array, not an .npz archive of a rollout")
    with z:
        missing = [k for k in (*ARRAYS, "meta") if k not in z.files]
        if missing:
            raise bad(missing[0], f"missing (the file has {', '.join(z.files) or 'no arrays'})")
        arrays = {k: _array(z, k, bad) for k in ARRAYS}
        meta_array = _member(z, "meta", bad, numeric=False)
    meta = _meta(meta_array, bad)
    _check(arrays, meta, bad)
    return arrays | meta


def _header(z: np.lib.npyio.NpzFile, name: str) -> tuple[tuple[int, ...], np.dtype]:
    with z.zip.open(f"{name}.npy") as f:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(f)
        else:
            shape, _, dtype = np.lib.format.read_array_header_2_0(f)
    return shape, dtype


def _member(z, name: str, bad, *, numeric: bool) -> np.ndarray:
    try:
        shape, dtype = _header(z, name)
        if int(np.prod(shape, dtype=object)) > MAX_ELEMENTS:
            raise bad(name, f"claims {shape} values, more than {MAX_ELEMENTS:,}")
        if numeric and dtype.kind not in "fiu":
            raise bad(name, f"holds {dtype} values, not numbers")
        return z[name]
    except FileFormatError:
        raise
    except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise bad(name, f"unreadable ({type(exc).__name__}: {shorten(str(exc))})") from None


def _array(z, name: str, bad) -> np.ndarray:
    return np.asarray(_member(z, name, bad, numeric=True), dtype=float)


def _meta(value: np.ndarray, bad) -> dict[str, Any]:
    if value.shape != () or value.dtype.kind != "U" or len(str(value)) > MAX_META_CHARS:
        raise bad("meta", f"expected one JSON string, got {value.dtype} of shape {value.shape}")
    try:
        meta = json.loads(str(value))
    except (ValueError, RecursionError) as exc:
        raise bad("meta", f"not JSON ({shorten(str(exc))})") from None
    if not isinstance(meta, dict):
        raise bad("meta", f"expected a JSON object, got {type(meta).__name__}")
    unknown = sorted(set(meta) - set(META_KEYS))
    if unknown:
        raise bad("meta", f"unknown key {shorten(unknown[0])!r}; known: {', '.join(META_KEYS)}")
    status = meta.get("status")
    if status not in STATUSES:
        raise bad("meta.status", f"{shorten(repr(status))} is not one of {', '.join(STATUSES)}")
    if not isinstance(meta.get("reason"), str):
        raise bad("meta.reason", "missing or not a string")
    events = meta.setdefault("events", [])
    if not isinstance(events, list) or not all(isinstance(e, dict) for e in events):
        raise bad("meta.events", "not a list of objects")
    if not isinstance(meta.setdefault("info", {}), dict):
        raise bad("meta.info", "not an object")
    return meta


def _check(a: dict[str, np.ndarray], meta: dict[str, Any], bad) -> None:
    times, states, actions = a["times"], a["states"], a["actions"]
    if times.ndim != 1 or len(times) < 1:
        raise bad("times", f"expected shape (T + 1,) with T ≥ 0, got {times.shape}")
    T = len(times) - 1
    for name in ("states", "estimates", "observations"):
        value = a[name]
        if value.ndim != 2 or len(value) != T + 1:
            raise bad(
                name, f"shape {value.shape} disagrees with {T + 1} times: expected ({T + 1}, ·)"
            )
    n = states.shape[1]
    if n < 1:
        raise bad("states", "no state components")
    if a["estimates"].shape[1] != n:
        raise bad("estimates", f"shape {a['estimates'].shape}; the states have {n} components")
    if actions.ndim != 2 or len(actions) != T or actions.shape[1] < 1:
        raise bad(
            "actions", f"shape {actions.shape} disagrees with {T + 1} times: expected ({T}, m)"
        )
    if not np.isfinite(times).all():
        raise bad("times", "holds NaN or infinite values")
    if (np.diff(times) < 0).any():
        raise bad("times", "not non-decreasing")
    if not np.isfinite(actions).all():
        raise bad(
            "actions", "holds NaN or infinite values (the executor records clipped, finite ones)"
        )
    if meta["status"] != "diverged" and not np.isfinite(states).all():
        raise bad("states", f"non-finite values in a rollout of status {meta['status']!r}")
