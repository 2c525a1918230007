"""The ranges of a rollout's timing: ``physics_dt``, ``control_period`` and ``horizon``.

Checked by the scenario loader (with the file, line and key), by
:class:`~wf_mujoco.scenarios.base.TrueWorldSettings` built in code, by suite specs and by
the executor, so that no input allocates or runs without bound.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError

MAX_HORIZON = 86_400.0
"""The longest horizon [s] (a day): ``horizon`` lies in [control_period, MAX_HORIZON]."""
MAX_STEPS = 1_000_000
"""The most control periods of one rollout (``horizon / control_period``)."""
PHYSICS_DT_RANGE = (1e-5, 0.1)
"""The range [s] of ``physics_dt``, MuJoCo's integration step."""
MAX_SUBSTEPS = 10_000
"""The most physics steps per control period (``control_period / physics_dt``)."""
MAX_PHYSICS_STEPS = 100_000_000
"""The most physics steps of one rollout (``horizon / physics_dt``)."""


def _seconds(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ConfigError(f"{name} must be a finite number of seconds, got {value!r}")
    return float(value)


def check_horizon(horizon: Any, control_period: float, *, name: str = "horizon") -> int:
    """The number of control periods of a rollout of ``horizon`` s, or a one-line ConfigError.

    ``horizon`` must be finite, in [control_period, :data:`MAX_HORIZON`], and span at
    most :data:`MAX_STEPS` periods. A rollout runs whole periods while the time stays
    within the horizon: ⌊horizon / control_period⌋ of them (to 1e-9 of a period).
    ``name`` is how messages call the horizon (``"--horizon"``).
    """
    h = _seconds(name, horizon)
    if not 0 < h <= MAX_HORIZON:
        raise ConfigError(f"{name} = {h:g} s is outside (0, {MAX_HORIZON:g}] s; give at most a day")
    if control_period > h:
        raise ConfigError(
            f"control_period = {control_period:g} s is longer than the {name} of {h:g} s; "
            "a rollout runs whole control periods within the horizon"
        )
    steps = int(np.floor(h / control_period + 1e-9))
    if steps > MAX_STEPS:
        raise ConfigError(
            f"{name} {h:g} s / control_period {control_period:g} s = {steps} control periods, "
            f"more than {MAX_STEPS}; shorten the horizon or lengthen the control period"
        )
    return steps


def check_timing(physics_dt: Any, control_period: Any, horizon: Any) -> None:
    """ConfigError (with the ``true_world.*`` key at fault) unless the three are in range.

    ``physics_dt`` in :data:`PHYSICS_DT_RANGE`; ``control_period`` at most
    :data:`MAX_SUBSTEPS` physics steps (that it is a whole number of them,
    :class:`~wf_mujoco.scenarios.base.TrueWorldSettings` checks); ``horizon`` as
    :func:`check_horizon`, and at most :data:`MAX_PHYSICS_STEPS` physics steps. NaN and
    infinities are errors.
    """
    values = {"physics_dt": physics_dt, "control_period": control_period, "horizon": horizon}
    key = "physics_dt"
    try:
        for key, v in values.items():
            _seconds(key, v)
        key = "physics_dt"
        low, high = PHYSICS_DT_RANGE
        if not low <= physics_dt <= high:
            raise ConfigError(
                f"physics_dt = {physics_dt:g} s is outside [{low:g}, {high:g}] s; "
                "MuJoCo's default is 0.002"
            )
        key = "control_period"
        if control_period > horizon:
            check_horizon(horizon, control_period)  # the error says why
        substeps = control_period / physics_dt
        if not control_period > 0 or substeps > MAX_SUBSTEPS + 1e-6:
            raise ConfigError(
                f"control_period = {control_period:g} s is {substeps:.6g} physics steps of "
                f"{physics_dt:g} s; give 1 to {MAX_SUBSTEPS} of them"
            )
        key = "horizon"
        check_horizon(horizon, control_period)
        key = "horizon"
        if horizon / physics_dt > MAX_PHYSICS_STEPS:
            raise ConfigError(
                f"horizon {horizon:g} s / physics_dt {physics_dt:g} s = "
                f"{horizon / physics_dt:.4g} physics steps, more than {MAX_PHYSICS_STEPS:g}; "
                "shorten the horizon or lengthen physics_dt"
            )
    except ConfigError as exc:
        raise ConfigError(exc.detail, key=f"true_world.{key}") from None
