"""Filters by name, built for a world's sensors: ``make_filter(name, world)``.

Names: ``perfect`` (the true state: perfect state feedback) and ``kalman`` (the double
integrator and the lander, from GPS and velocimeter readings, tuned to the world's
nominal sensor noise).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.sensing.base import Filter, PerfectState
from wf_mujoco.sensing.kalman import LinearKalman

# Observation components that measure a state component of the double integrator and
# the lander, x = (q1, q2, v1, v2): ground robots move in x–y, the lander in x–z.
_LINEAR_MEASUREMENTS = {"gps_x": 0, "gps_y": 1, "gps_z": 1, "vel_x": 2, "vel_y": 3, "vel_z": 3}


def _kalman(world, **params: Any) -> Filter:
    names = list(world.observation_names)
    measured = {
        i: _LINEAR_MEASUREMENTS[n] for i, n in enumerate(names) if n in _LINEAR_MEASUREMENTS
    }
    if not measured:
        raise ConfigError(
            f"the Kalman filter needs GPS or velocimeter readings; the world observes {names}"
        )
    sigma = world.nominal_noise.sigma[list(measured)]
    # A noiseless sensor still gets a small σ, so that the innovation covariance is invertible.
    sigma = sigma.clip(min=1e-3)
    return LinearKalman(world.scenario.system, world.control_period, measured, sigma, **params)


FILTERS: dict[str, Callable[..., Filter]] = {
    "perfect": lambda world, **params: PerfectState(**params),
    "kalman": _kalman,
}


def filter_names() -> list[str]:
    """Names accepted by :func:`make_filter`."""
    return sorted(FILTERS)


def make_filter(name: str, world, **params: Any) -> Filter:
    """Build the filter ``name`` for ``world``'s sensors (``params`` to its constructor)."""
    if name not in FILTERS:
        raise UnknownNameError("filter", name, filter_names())
    try:
        return FILTERS[name](world, **params)
    except TypeError as exc:
        raise ConfigError(f"filter {name!r}: bad parameters ({exc})") from None
