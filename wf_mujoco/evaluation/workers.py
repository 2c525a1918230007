"""What a suite's workers must have: its plugins, the same versions, and a live cluster.

A spec names plans, filters and mismatch kinds that each worker resolves by importing
(``module:attr`` references, entry points). The parent lists them (:func:`plugin_names`)
and ships the list with every task; a worker checks them, and its versions of wf_mujoco,
mujoco and numpy, before it runs its first task of a suite (:func:`check_worker`). A
worker that cannot raises :class:`WorkerError`, which ends the run with one line instead
of turning every rollout into an ``error`` row. Before a run on Dask, the parent asks
every worker the same at once (:func:`check_dask_workers`); before a run in other
processes, it refuses names that only exist in its own process (:func:`check_shippable`).
"""

from __future__ import annotations

import inspect
import os
import socket
import sys
from collections.abc import Iterable, Mapping
from typing import Any

from wf_mujoco.errors import ConfigError, PluginImportError, UnknownNameError, WfError
from wf_mujoco.registry import Registry, is_reference, resolve_reference

CHECKED_PACKAGES = ("wf_mujoco", "mujoco", "numpy")
"""Packages whose versions must be the same in every worker as in the suite's process:
the same seeds give the same rollouts only with the same code."""

Plugins = tuple[tuple[str, str], ...]
"""``(kind, name)`` pairs: ``("plan", "myplug:make")``, ``("mismatch", "mass_scale")``."""


class WorkerError(WfError):
    """A worker cannot run the suite (a plugin it cannot import, other versions); one line
    naming the worker and what it lacks. It ends the run: no rows are written for it."""


def runtime_versions() -> dict[str, str | None]:
    """The versions of :data:`CHECKED_PACKAGES` in this process (None: not installed)."""
    from wf_mujoco.evaluation.store import package_versions

    return package_versions(CHECKED_PACKAGES)


def worker_name() -> str:
    """How messages name this process: its Dask worker address, else ``host pid N``."""
    address = None
    if "distributed" in sys.modules:  # never import Dask into a pool worker for this
        try:
            from distributed import get_worker

            address = str(get_worker().address)
        except (ImportError, ValueError):  # not inside a Dask worker
            address = None
    return address or f"{socket.gethostname()} pid {os.getpid()}"


def _registries() -> dict[str, Registry]:
    from wf_mujoco.assembly.filters import FILTERS
    from wf_mujoco.assembly.plans import PLANS
    from wf_mujoco.sim.mismatch import MISMATCH

    return {"plan": PLANS, "filter": FILTERS, "mismatch": MISMATCH}


def plugin_names(spec: Any) -> Plugins:
    """Every plan, filter and mismatch name a suite spec resolves, in a fixed order.

    Pseudo-filters (``auto``, ``estimate``) resolve to built-in filters and are left out.
    """
    from wf_mujoco.assembly import PSEUDO_FILTERS

    found: list[tuple[str, str]] = [("plan", p.name) for p in spec.plans]
    found += [("filter", f) for f in spec.filters if f not in PSEUDO_FILTERS]
    found += [("mismatch", s.mismatch) for s in spec.sweeps if s.mismatch != "none"]
    found += [("mismatch", k) for k in spec.background]
    return tuple(dict.fromkeys(found))


def _module_of(factory: Any) -> str | None:
    """The module that defines a registered thing (a mismatch kind: its edit function)."""
    if not (inspect.isfunction(factory) or inspect.isclass(factory)):
        factory = getattr(factory, "edit", None)
    return getattr(factory, "__module__", None) if factory is not None else None


def check_shippable(plugins: Iterable[tuple[str, str]], where: str) -> None:
    """ConfigError (one line) for a name registered at run time in this process.

    ``PLANS.register("mine", f)`` in a script adds ``mine`` to this process only: worker
    processes (``where``: "spawned" or "Dask") import wf_mujoco afresh and do not know it.
    References and entry points are imported by the workers themselves.
    """
    registries = _registries()
    for kind, name in plugins:
        if is_reference(name):
            continue
        entry = registries[kind].get(name)
        if entry.origin != "built-in":  # an entry point: every worker loads it
            continue
        module = _module_of(entry.factory)
        if module is None or module == "wf_mujoco" or module.startswith("wf_mujoco."):
            continue
        qualname = getattr(entry.factory, "__qualname__", "")
        hint = (
            f"'{module}:{qualname}'"
            if module != "__main__" and qualname and "<" not in qualname
            else "'module:attr' (move it into an importable module)"
        )
        raise ConfigError(
            f"{kind} {name!r} is registered only in this process (by {module}), so {where} "
            f"workers cannot build it: name it by a reference {hint} or an entry point in "
            f"the group wf_mujoco.{'mismatch' if kind == 'mismatch' else kind + 's'}"
        )


def plugin_problem(kind: str, name: str) -> str | None:
    """Why this process cannot resolve ``name`` of ``kind`` (a phrase), or None if it can."""
    registry = _registries()[kind]
    try:
        if is_reference(name):
            resolve_reference(name, kind)
        registry.get(name)
    except UnknownNameError:
        return (
            f"does not know {kind} {name!r}: it was registered only in the suite's process "
            "or this worker has another wf_mujoco; name it by a 'module:attr' reference or "
            "an entry point"
        )
    except PluginImportError as exc:  # the registry's one line: "plan 'm:a': cannot import"
        return f"cannot import plugin {exc}"
    except ConfigError as exc:  # it imports, but is not a valid plan, filter or kind
        return f"cannot use plugin {exc}"
    return None


def version_difference(
    theirs: Mapping[str, str | None], ours: Mapping[str, str | None]
) -> str | None:
    """A phrase naming the first package whose version differs, or None."""
    for name in CHECKED_PACKAGES:
        if name in ours and theirs.get(name) != ours[name]:
            return (
                f"has {name} {theirs.get(name) or '(not installed)'} where the suite's process "
                f"has {ours[name] or '(not installed)'}; install the same versions of "
                f"{', '.join(CHECKED_PACKAGES)} on every worker"
            )
    return None


_checked: set[tuple[Plugins, tuple[tuple[str, str | None], ...]]] = set()


def check_worker(plugins: Plugins, versions: Mapping[str, str | None]) -> None:
    """WorkerError (one line naming this worker) unless it resolves every plugin and has
    ``versions``; checked once per process and suite."""
    key = (tuple(plugins), tuple(sorted(versions.items())))
    if key in _checked:
        return
    for kind, name in plugins:
        problem = plugin_problem(kind, name)
        if problem:
            raise WorkerError(f"worker {worker_name()} {problem}")
    problem = version_difference(runtime_versions(), versions)
    if problem:
        raise WorkerError(f"worker {worker_name()} {problem}")
    _checked.add(key)


def worker_report(plugins: Plugins) -> dict[str, Any]:
    """What :func:`check_dask_workers` asks each worker: its versions and the first plugin
    it cannot resolve."""
    problems = [p for p in (plugin_problem(k, n) for k, n in plugins) if p]
    return {"versions": runtime_versions(), "problem": problems[0] if problems else None}


def _probe():
    """:func:`worker_report` behind a function pickled by value, so that a worker without
    wf_mujoco answers with its ImportError instead of failing to unpickle the call."""

    def probe(plugins):
        import importlib

        return importlib.import_module("wf_mujoco.evaluation.workers").worker_report(plugins)

    return probe


def check_dask_workers(
    client: Any,
    plugins: Plugins,
    versions: Mapping[str, str | None],
    *,
    timeout: float,
    where: str,
) -> None:
    """WorkerError (one line naming the worker) unless every worker imports wf_mujoco and
    the plugins and has the same ``versions``; WfError if no worker is there within
    ``timeout`` s."""
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        raise WfError(
            f"no Dask worker joined {where} within {timeout:g} s (worker_timeout): start "
            "workers for it (dask worker ADDRESS) or check that they can reach it"
        ) from None
    replies = client.run(_probe(), plugins, on_error="return")
    for address, reply in sorted(replies.items()):
        if isinstance(reply, BaseException):
            detail = " ".join(f"{type(reply).__name__}: {reply}".split())
            raise WorkerError(
                f"worker {address} cannot import wf_mujoco ({detail}); install it, the same "
                "version as here, on every worker"
            )
        if reply["problem"]:
            raise WorkerError(f"worker {address} {reply['problem']}")
        problem = version_difference(reply["versions"], versions)
        if problem:
            raise WorkerError(f"worker {address} {problem}")
