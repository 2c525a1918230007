"""One registry pattern for everything built by name: systems, scenarios, plans, filters,
planners, mismatch kinds and robots.

A :class:`Registry` maps a name to an :class:`Entry`: the factory, the capability tags the
thing *has* (a system: ``"wheeled"``, ``"heading"``, ``"linear"``, ...) or *requires* (a
plan, a filter, a mismatch kind), and its parameters, read from the factory's signature
so that a misspelt parameter is refused before anything runs::

    plans = Registry("plan", group="wf_mujoco.plans", skip=1)  # factory(scenario, **params)

    @plans.register("pd", requires=("point-mass",))
    def _pd(scenario, *, kp: float = 2.0) -> Plan: ...

    plans.make("pd", scenario, kp=3.0)
    plans.make("pd", scenario, k=3.0)  # ConfigError: plan 'pd' has no parameter 'k'; ...

Plugins, two ways, wherever a name is accepted:

- a reference ``"package.module:attribute"`` (the attribute may be dotted), imported on
  first use; its tags and requirements are the attribute's own ``tags`` / ``requires``;
- a Python entry point in the registry's group (``wf_mujoco.plans``, ``wf_mujoco.filters``,
  ``wf_mujoco.planners``, ``wf_mujoco.systems``, ``wf_mujoco.mismatch``), listed under its
  entry-point name next to the built-in names and loaded when first asked for.

A requirement is a tag, ``"a|b"`` (either), or ``"!a"`` (must not have); an entry
supports a set of tags when every requirement holds.
"""

from __future__ import annotations

import importlib
import inspect
import threading
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

from wf_mujoco.errors import ConfigError, PluginImportError, UnknownNameError

__all__ = [
    "REQUIRED",
    "Entry",
    "Registry",
    "is_reference",
    "missing_requirements",
    "resolve_reference",
]

REQUIRED = inspect.Parameter.empty
"""The default of a parameter that has none (it must be given)."""


def is_reference(name: object) -> bool:
    """Whether ``name`` is a plugin reference ``"package.module:attribute"``."""
    if not isinstance(name, str) or name.count(":") != 1:
        return False
    module, attr = name.split(":")
    return bool(module) and bool(attr) and all(p.isidentifier() for p in module.split("."))


def resolve_reference(ref: str, kind: str = "plugin") -> Any:
    """Import ``"package.module:attribute"`` and return the attribute.

    Raises PluginImportError (a ConfigError, one line) when the module cannot be imported
    or lacks the attribute.
    """
    module_name, attr = ref.split(":")
    try:
        obj: Any = importlib.import_module(module_name)
    except ImportError as exc:
        raise PluginImportError(
            f"{kind} {ref!r}: cannot import module {module_name!r} ({exc}); install the "
            "package that provides it or put its directory on PYTHONPATH"
        ) from None
    except Exception as exc:  # the plugin's own module failed while importing
        raise PluginImportError(
            f"{kind} {ref!r}: importing {module_name!r} raised {type(exc).__name__}: {exc}"
        ) from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise PluginImportError(
                f"{kind} {ref!r}: module {module_name!r} has no attribute {attr!r}"
            )
        obj = getattr(obj, part)
    return obj


def _signature(target: Callable) -> inspect.Signature | None:
    try:
        return inspect.signature(target)
    except (TypeError, ValueError):  # builtins without a signature
        return None


def _class_parameters(cls: type, skip: int) -> tuple[dict[str, Any], bool]:
    """Keyword parameters of a class, following ``**kwargs`` up its bases' ``__init__``."""
    found: dict[str, Any] = {}
    for base in inspect.getmro(cls):
        if "__init__" not in vars(base) or base is object:
            continue
        sig = _signature(base.__init__)
        if sig is None:
            return found, True
        params = list(sig.parameters.values())[1:]  # drop self
        open_ = _collect(params, found, skip if not found else 0)
        if not open_:
            return found, False
    return found, not found and cls.__init__ is not object.__init__


def _collect(params: list[inspect.Parameter], into: dict[str, Any], skip: int) -> bool:
    """Add the keyword-capable parameters (after ``skip`` positional ones); True if ``**``."""
    var_kw = False
    positional = 0
    for p in params:
        if p.kind is p.VAR_KEYWORD:
            var_kw = True
        elif p.kind is p.VAR_POSITIONAL:
            continue
        elif p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and positional < skip:
            positional += 1
        elif p.kind is not p.POSITIONAL_ONLY:
            into.setdefault(p.name, p.default)
    return var_kw


def factory_parameters(
    factory: Callable,
    skip: int = 0,
    params_from: Iterable[Callable | tuple[Callable, int]] = (),
    hidden: Iterable[str] = (),
) -> tuple[dict[str, Any], bool]:
    """``(name → default, open)`` of ``factory`` after its first ``skip`` positional
    parameters; ``open`` is True when it takes ``**kwargs`` that cannot be listed.

    ``params_from`` names where a factory's ``**params`` go, each a callable or
    ``(callable, k)`` when the factory itself gives its first k positional arguments:
    their optional parameters are added. ``hidden`` are names the factory sets itself.
    """
    found: dict[str, Any] = {}
    if inspect.isclass(factory):
        found, open_ = _class_parameters(factory, skip)
    else:
        sig = _signature(factory)
        if sig is None:
            return {}, True
        open_ = _collect(list(sig.parameters.values()), found, skip)
    targets = [t if isinstance(t, tuple) else (t, 0) for t in params_from]
    if open_ and targets:
        open_ = False
        for target, given in targets:
            extra: dict[str, Any] = {}
            if inspect.isclass(target):
                extra, more = _class_parameters(target, given)
            else:
                sig = _signature(target)
                more = sig is None or _collect(list(sig.parameters.values()), extra, given)
            for name, default in extra.items():
                if default is not REQUIRED and name not in hidden:
                    found.setdefault(name, default)
            open_ = open_ or more
    return found, open_


def _summary(obj: Any) -> str:
    """The first paragraph of ``obj``'s docstring, on one line."""
    doc = (inspect.getdoc(obj) or "").strip()
    return " ".join(doc.split("\n\n")[0].split())


def _requirement_holds(req: str, tags: frozenset[str]) -> bool:
    if req.startswith("!"):
        return req[1:] not in tags
    return any(alt in tags for alt in req.split("|"))


def missing_requirements(requires: Iterable[str], tags: Iterable[str]) -> list[str]:
    """The requirements (tags, ``"a|b"``, ``"!a"``) that a system with ``tags`` does not meet."""
    have = frozenset(tags)
    return [r for r in requires if not _requirement_holds(r, have)]


MAX_PARAM = 1e6
"""The largest magnitude of a number parameter (gains, lengths, times, counts)."""


def value_problem(default: Any, value: Any) -> str:
    """What is wrong with ``value`` for a parameter whose default is ``default``, or "".

    The rule every parameter of every registry follows, so a value is refused when the
    spec or the command line is read, not when every rollout fails: a value has its
    default's kind (true/false, a number, a string); a number is finite and within
    ±:data:`MAX_PARAM` (or +∞ where the default is positive: a limit lifted, as
    ``budget = inf`` for no wall-clock limit); it is not negative where the
    default is positive (lengths, gains, times, counts); and it is a whole number where
    the default is an integer. Parameters without a default, or whose default is None,
    a list or a table, are checked by their factory when it is built.
    """
    if isinstance(default, bool):
        return "" if isinstance(value, bool) else "must be true or false"
    if isinstance(default, int | float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            return "must be a number"
        lifted = value == float("inf") and default > 0  # a limit lifted: budget = inf
        if value != value or (abs(value) == float("inf") and not lifted):
            return "must be a finite number"
        if abs(value) > MAX_PARAM and abs(value) != float("inf"):
            return f"must lie within ±{MAX_PARAM:g}"
        if default > 0 and value < 0:
            return "must not be negative"
        if isinstance(default, int) and not float(value).is_integer():
            return "must be a whole number"
        return ""
    if isinstance(default, str):
        return "" if isinstance(value, str) else "must be a string"
    return ""


@dataclass(frozen=True)
class Entry:
    """One registered name.

    Attributes:
        name: the name it is built by (a plugin reference is its own name).
        factory: the callable (a class or a function), or the object itself for kinds
            that are not built (mismatch kinds).
        tags: capabilities the thing has (systems, robots).
        requires: capabilities it needs of the system: tags, ``"a|b"`` or ``"!a"``.
        skip: leading positional arguments every factory of the kind takes (the scenario
            of a plan, the world of a filter), not parameters.
        params_from: where the factory's ``**params`` go, for checking them (see
            :func:`factory_parameters`).
        hidden: parameters of those targets that the factory sets itself.
        origin: ``"built-in"``, ``"entry point <dist>"`` or ``"reference"``.
        summary: one line of what it is (the factory's docstring's first line).
    """

    name: str
    factory: Any
    tags: frozenset[str] = frozenset()
    requires: tuple[str, ...] = ()
    skip: int = 0
    params_from: tuple[Callable | tuple[Callable, int], ...] = ()
    hidden: tuple[str, ...] = ()
    origin: str = "built-in"
    summary: str = ""
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def parameters(self) -> tuple[dict[str, Any], bool]:
        """``(name → default, open)``: the parameters it accepts (:data:`REQUIRED` for a
        parameter without default); ``open`` when it also takes unlisted ``**params``."""
        if "params" not in self._cache:
            if not callable(self.factory):
                self._cache["params"] = ({}, False)
            else:
                self._cache["params"] = factory_parameters(
                    self.factory, self.skip, self.params_from, self.hidden
                )
        found, open_ = self._cache["params"]
        return dict(found), open_

    def check(self, params: Mapping[str, Any], kind: str, *, values: bool = True) -> None:
        """ConfigError naming the accepted parameters for an unknown or missing one, or
        (with ``values``) the rule of :func:`value_problem` a value breaks."""
        accepted, open_ = self.parameters()
        listed = ", ".join(sorted(accepted)) or "(none)"
        if not open_:
            for key in params:
                if key not in accepted:
                    raise ConfigError(
                        f"{kind} {self.name!r} has no parameter {key!r}; "
                        f"accepted parameters: {listed}"
                    )
        for key, default in accepted.items():
            if default is REQUIRED and key not in params:
                raise ConfigError(
                    f"{kind} {self.name!r} needs the parameter {key!r}; "
                    f"accepted parameters: {listed}"
                )
        for key, value in params.items() if values else ():
            problem = value_problem(accepted.get(key), value)
            if problem:
                raise ConfigError(
                    f"{kind} {self.name!r}: parameter {key!r} {problem} (default "
                    f"{accepted[key]!r}), got {value!r}"
                )

    def missing(self, tags: Iterable[str]) -> list[str]:
        """The requirements that ``tags`` do not meet (empty: supported)."""
        return missing_requirements(self.requires, tags)

    def supports(self, tags: Iterable[str]) -> bool:
        """Whether every requirement holds for a system with ``tags``."""
        return not self.missing(tags)


class Registry:
    """Names → :class:`Entry` of one kind, with plugins by reference and entry point.

    Args:
        kind: what it holds, for messages (``"plan"``, ``"filter"``, ...).
        group: the entry-point group of plugins (``"wf_mujoco.plans"``), or None.
        skip: leading positional arguments of every factory, not parameters.
        builtins: a callable that registers the built-in entries on first use (so the
            registry can live low in the layers and its built-ins higher up).
        value_rule: check parameter values by :func:`value_problem` before building
            (off for kinds whose factories state their own ranges: systems, robots).
    """

    def __init__(
        self,
        kind: str,
        *,
        group: str | None = None,
        skip: int = 0,
        builtins: Callable[[], None] | None = None,
        value_rule: bool = True,
    ):
        self.kind, self.group, self.skip = kind, group, skip
        self.value_rule = value_rule
        self._entries: dict[str, Entry] = {}
        self._builtins = builtins
        self._points: dict[str, metadata.EntryPoint] | None = None
        self._lock = threading.RLock()

    # ----------------------------------------------------------------- registering

    def register(
        self,
        name: str,
        factory: Any = None,
        *,
        tags: Iterable[str] | None = None,
        requires: Iterable[str] | None = None,
        params_from: Iterable[Callable | tuple[Callable, int]] = (),
        hidden: Iterable[str] = (),
        replace: bool = False,
        origin: str = "built-in",
    ):
        """Register ``factory`` as ``name`` (or use as a decorator without ``factory``).

        Tags and requirements default to the factory's own ``tags`` / ``requires``
        attributes. ConfigError when the name is taken (unless ``replace``).
        """
        if not isinstance(name, str) or not name or ":" in name:
            raise ConfigError(
                f"a {self.kind} name must be a non-empty string without ':'; got {name!r}"
            )

        def add(obj: Any) -> Any:
            with self._lock:
                if name in self._entries:
                    if not replace:
                        raise ConfigError(
                            f"{self.kind} {name!r} is already registered; pass replace=True "
                            "or pick another name"
                        )
                self._entries[name] = self._entry(
                    name, obj, tags, requires, params_from, origin, hidden
                )
            return obj

        return add if factory is None else add(factory)

    def _entry(self, name, obj, tags, requires, params_from, origin, hidden=()) -> Entry:
        tags = getattr(obj, "tags", ()) if tags is None else tags
        requires = getattr(obj, "requires", ()) if requires is None else requires
        if isinstance(tags, str) or isinstance(requires, str):
            raise ConfigError(f"{self.kind} {name!r}: tags and requires are lists of strings")
        return Entry(
            name,
            obj,
            frozenset(tags),
            tuple(requires),
            self.skip,
            tuple(params_from),
            tuple(hidden),
            origin,
            _summary(obj),
        )

    def unregister(self, name: str) -> None:
        """Remove ``name`` (plugins registered by tests)."""
        with self._lock:
            self._entries.pop(name, None)

    # ----------------------------------------------------------------- looking up

    def _ensure(self) -> None:
        if self._builtins is not None:
            with self._lock:
                load, self._builtins = self._builtins, None
                if load is not None:
                    load()

    def _entry_points(self) -> dict[str, metadata.EntryPoint]:
        if self._points is None:
            found = {}
            if self.group:
                for ep in metadata.entry_points(group=self.group):
                    found.setdefault(ep.name, ep)
            self._points = found
        return self._points

    def refresh(self) -> None:
        """Read the installed entry points again (after installing a plugin package)."""
        self._points = None

    def names(self, *, plugins: bool = True) -> list[str]:
        """Every name, built-in and (with ``plugins``) entry-point, sorted."""
        self._ensure()
        found = set(self._entries)
        if plugins:
            found |= set(self._entry_points())
        return sorted(found)

    def __contains__(self, name: object) -> bool:
        try:
            self.get(name)  # type: ignore[arg-type]
        except ConfigError:
            return False
        return True

    def get(self, name: str) -> Entry:
        """The entry of ``name``: registered, an entry point, or a ``module:attr`` reference.

        Raises UnknownNameError (listing the known names) or ConfigError (a plugin that
        cannot be imported).
        """
        self._ensure()
        if isinstance(name, str) and name in self._entries:
            return self._entries[name]
        if is_reference(name):
            obj = resolve_reference(name, self.kind)
            with self._lock:
                if name not in self._entries:
                    self._entries[name] = self._entry(name, obj, None, None, (), "reference")
                return self._entries[name]
        point = self._entry_points().get(name) if isinstance(name, str) else None
        if point is not None:
            try:
                obj = point.load()
            except Exception as exc:
                raise PluginImportError(
                    f"{self.kind} {name!r} (entry point {point.value!r} in {self.group}): "
                    f"loading it raised {type(exc).__name__}: {exc}"
                ) from None
            dist = getattr(point.dist, "name", None) or "an installed package"
            with self._lock:
                if name not in self._entries:
                    self._entries[name] = self._entry(
                        name, obj, None, None, (), f"entry point of {dist}"
                    )
                return self._entries[name]
        raise UnknownNameError(self.kind, str(name), self.names())

    def entries(self) -> list[Entry]:
        """Every entry, loading entry points; one that fails to load is skipped with a warning."""
        out = []
        for name in self.names():
            try:
                out.append(self.get(name))
            except ConfigError as exc:
                warnings.warn(str(exc), stacklevel=2)
        return out

    def make(self, name: str, *args: Any, **params: Any) -> Any:
        """Build ``name``: check ``params`` against its signature, then call the factory."""
        entry = self.get(name)
        entry.check(params, self.kind, values=self.value_rule)
        return entry.factory(*args, **params)

    def check(self, name: str, params: Mapping[str, Any] | None = None) -> Entry:
        """The entry of ``name`` after checking ``params`` (nothing is built)."""
        entry = self.get(name)
        entry.check(params or {}, self.kind, values=self.value_rule)
        return entry

    def check_for(
        self,
        name: str,
        system: Any,
        params: Mapping[str, Any] | None = None,
        *,
        verb: str = "serve",
        instead: str = "",
    ) -> Entry:
        """The entry of ``name`` after checking ``params`` and that its requirements hold
        for ``system``'s tags: a one-line ConfigError naming the missing tags otherwise
        (``"plan 'pd' cannot drive 'dubins': it needs point-mass, and ..."``), ending
        with ``instead`` (what to use)."""
        entry = self.check(name, params)
        missing = entry.missing(system.tags)
        if missing:
            has = ", ".join(sorted(system.tags)) or "no tags"
            raise ConfigError(
                f"{self.kind} {name!r} cannot {verb} {system.name!r}: it needs "
                f"{' and '.join(missing)}, and {system.name!r} has {has}"
                + (f"; {instead}" if instead else "")
            )
        return entry

    def supports(self, name: str, tags: Iterable[str]) -> bool:
        """Whether ``name`` can be built for a system with ``tags``."""
        return self.get(name).supports(tags)
