"""The system registry: ``@register("dubins", tags=...)`` on a class, ``make("dubins", ...)``.

Built on :class:`wf_mujoco.registry.Registry`: a system's capability tags (see
:data:`wf_mujoco.systems.base.TAGS`) are declared here, with its name, and read by every
plan, filter, mismatch and planner that needs one. Plugins: a ``"package.module:Class"``
reference, or an entry point in the group ``wf_mujoco.systems``, naming a
:class:`~wf_mujoco.systems.base.System` subclass.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from wf_mujoco.errors import ConfigError
from wf_mujoco.registry import REQUIRED, Entry, Registry
from wf_mujoco.systems.base import TAGS, System

S = TypeVar("S", bound=type[System])

# Systems check their own parameters, each against its stated range (systems.base).
SYSTEMS = Registry("system", group="wf_mujoco.systems", value_rule=False)
"""Every system by name (the built-in ones register on import of :mod:`wf_mujoco.systems`)."""


def register(name: str, *, tags: Sequence[str] = ()) -> Callable[[S], S]:
    """Class decorator: register a System under ``name`` (sets ``cls.name``) with ``tags``."""
    unknown = [t for t in tags if t not in TAGS]
    if unknown:
        raise ConfigError(
            f"system {name!r}: unknown tags {unknown}; known tags: {', '.join(sorted(TAGS))}"
        )

    def decorator(cls: S) -> S:
        SYSTEMS.register(name, cls, tags=tags)  # first: a taken name changes nothing
        cls.name = name
        cls.tags = frozenset(tags)
        return cls

    return decorator


def names(tag: str | None = None) -> list[str]:
    """Registered system names (sorted, entry points included), optionally only those
    carrying ``tag``."""
    if tag is None:
        return SYSTEMS.names()
    return [e.name for e in SYSTEMS.entries() if tag in e.tags]


def entry(name: str) -> Entry:
    """The registry entry of system ``name`` (a registered name or a plugin reference);
    ConfigError when it is not a System subclass."""
    found = SYSTEMS.get(name)
    if not (inspect.isclass(found.factory) and issubclass(found.factory, System)):
        raise ConfigError(
            f"system {name!r} is {found.factory!r}, not a subclass of wf_mujoco.systems.System"
        )
    return found


def parameters(name: str) -> dict[str, Any]:
    """The constructor parameters of system ``name`` and their defaults."""
    found, _ = entry(name).parameters()
    return {k: (None if v is REQUIRED else v) for k, v in found.items()}


def make(name: str, **params: Any) -> System:
    """Build the system registered as ``name`` with constructor ``params``.

    Raises UnknownNameError for an unknown name and ConfigError for a parameter the
    constructor does not accept (the message lists the accepted ones).
    """
    found = entry(name)
    found.check(params, "system", values=SYSTEMS.value_rule)
    cls = found.factory
    if "name" not in vars(cls):
        cls.name = name  # a plugin class that did not name itself is called by its reference
    return cls(**params)
