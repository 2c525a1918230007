"""The system registry: ``@register("dubins")`` on a class, ``make("dubins", ...)`` to build one."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.systems.base import System

S = TypeVar("S", bound=type[System])

_REGISTRY: dict[str, tuple[type[System], tuple[str, ...]]] = {}


def register(name: str, *, tags: Sequence[str] = ()) -> Callable[[S], S]:
    """Class decorator: register a System under ``name`` (sets ``cls.name``) with ``tags``."""

    def decorator(cls: S) -> S:
        if name in _REGISTRY and _REGISTRY[name][0] is not cls:
            raise ValueError(f"system name {name!r} is already registered")
        cls.name = name
        _REGISTRY[name] = (cls, tuple(tags))
        return cls

    return decorator


def names(tag: str | None = None) -> list[str]:
    """Registered system names (sorted), optionally only those carrying ``tag``."""
    return sorted(n for n, (_, tags) in _REGISTRY.items() if tag is None or tag in tags)


def _lookup(name: str) -> type[System]:
    try:
        return _REGISTRY[name][0]
    except (KeyError, TypeError):
        raise UnknownNameError("system", str(name), names()) from None


def parameters(name: str) -> dict[str, Any]:
    """The constructor parameters of system ``name`` and their defaults."""
    sig = inspect.signature(_lookup(name))
    return {
        p.name: p.default
        for p in sig.parameters.values()
        if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    }


def make(name: str, **params: Any) -> System:
    """Build the system registered as ``name`` with constructor ``params``.

    Raises UnknownNameError for an unknown name and ConfigError for a parameter the
    constructor does not accept (the message lists the accepted ones).
    """
    cls = _lookup(name)
    accepted = parameters(name)
    for key in params:
        if key not in accepted:
            raise ConfigError(
                f"system {name!r} has no parameter {key!r}; "
                f"accepted parameters: {', '.join(accepted) or '(none)'}"
            )
    return cls(**params)
