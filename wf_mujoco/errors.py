"""The one error hierarchy of wf_mujoco.

Every error a user can cause carries a one-line message that names the problem and the
fix. Code deep inside MuJoCo, CasADi or shapely is wrapped so that its traceback never
reaches a user as the only explanation.
"""

from __future__ import annotations

from collections.abc import Iterable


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
            f"unknown {kind} {name!r}; known {plural}: {', '.join(self.known)}",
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
