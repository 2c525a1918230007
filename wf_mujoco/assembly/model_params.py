"""Which model a plan is built on: the parameters ``model`` and ``identification`` that
every plan takes (see :mod:`wf_mujoco.assembly.identified`), split from the plan's own
and checked before anything is built."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from wf_mujoco.errors import ConfigError
from wf_mujoco.registry import factory_parameters

MODELS = ("nominal", "identified")
"""What a plan may be built on: the scenario's f, or f identified in the true world."""

MODEL_KEYS = ("model", "identification")
"""Plan parameters the assembly layer takes, whatever the plan."""

IDENTIFICATION_SEED = 0x1D
"""Mixed into a world's seed for its exploratory rollouts' Generator."""


def identification_options() -> tuple[str, ...]:
    """The options an ``identification`` table may hold."""
    from wf_mujoco.sim.identify import identify

    own, _ = factory_parameters(identify, 2)
    return tuple(k for k in own if k != "rng")


def split_model_params(
    params: Mapping[str, Any] | None,
) -> tuple[str, dict[str, Any], dict[str, Any]]:
    """``(model, identification options, the plan's own parameters)`` of ``params``;
    ConfigError (one line) for an unknown model or option."""
    params = dict(params or {})
    model = params.pop("model", "nominal")
    options = params.pop("identification", None)
    if model not in MODELS:
        raise ConfigError(f"model={model!r} is unknown; choose one of {', '.join(MODELS)}")
    if options is not None and model != "identified":
        raise ConfigError(
            "identification options are for model = 'identified'; add it or drop them"
        )
    options = dict(options or {})
    allowed = identification_options()
    for key in options:
        if key not in allowed:
            raise ConfigError(f"identification option {key!r} is unknown; use {', '.join(allowed)}")
    return model, options, params


def check_identifiable(plan_name: str, system, options: Mapping[str, Any]) -> None:
    """ConfigError unless ``system`` can be identified with ``options`` and the plan
    acts on the estimate alone (a plan over the whole I-state reads its filter per
    world, which a per-world plan does not route)."""
    from wf_mujoco.sim.identify import identifiable_parameters

    if plan_name == "localize":
        raise ConfigError(
            "plan 'localize' plans over the whole posterior and cannot be built per world "
            "on an identified model; use model = 'nominal'"
        )
    allowed = identifiable_parameters(system)  # ConfigError for the trailers, plugins
    chosen = options.get("params")
    if chosen is not None:
        names = [chosen] if isinstance(chosen, str) else list(chosen)
        for name in names:
            if name not in allowed:
                raise ConfigError(
                    f"identification params: {name!r} is not identifiable for "
                    f"{system.name!r}; choose from {', '.join(allowed)}"
                )
