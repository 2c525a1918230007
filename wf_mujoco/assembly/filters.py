"""Filters by name, built for a world's sensors: ``make_filter(name, world, **params)``.

:data:`FILTERS` is the registry (:class:`wf_mujoco.registry.Registry`) of filter factories
``factory(world, **params) -> Filter``, each with the capability tags it needs of the
system (``kalman`` needs ``linear``); parameters are checked against the factory's
signature before it is built. A plugin filter is a ``"package.module:attribute"``
reference or an entry point in the group ``wf_mujoco.filters``. Names:

- ``perfect``: the true state (perfect state feedback);
- ``kalman``: the linear Kalman filter of ``linear`` systems (the double integrator and
  the lander), from GPS and velocimeter readings;
- ``ekf``, ``ukf``: extended and unscented Kalman filters for every system, from the
  components its state predicts (gps, compass, gyro, velocimeter, hitch encoders,
  rangefinders against the scenario's map; differential-drive wheel encoders as
  odometry);
- ``history``: the full-history I-state η_k of eq. (12), estimated by full information
  (the MAP trajectory, moving-horizon over ``window`` stages), wherever the EKF works and
  with its measurement model, noise and process noise;
- ``particle``: a particle filter for global localisation (rangefinders in a known map);
- ``sensor-feedback``: the reactive I-state η = y (Section IV-A), each reading placed as
  the state component it measures, with no model and no memory.

Two pseudo-filters of suites resolve by the system's tags (:func:`resolve_filter`):
``auto`` (kalman for ``linear`` systems, else perfect) and ``estimate`` (kalman for
``linear`` systems, else ukf).

Sensor noise defaults to the world's nominal noise (``world.nominal_noise``), with a
small floor so that a noiseless sensor still has an invertible innovation covariance.
Process noise is settable (``process_sigma`` per state component, ``process_noise`` Q)
or derived from a measured model gap (``gap=`` the rows of
:func:`wf_mujoco.sim.gap.measure_gap`), see :func:`wf_mujoco.sensing.noise.process_noise`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.registry import Entry, Registry
from wf_mujoco.sensing.base import Filter, PerfectState
from wf_mujoco.sensing.history import HistoryFilter
from wf_mujoco.sensing.kalman import LinearKalman
from wf_mujoco.sensing.measurement import MeasurementModel, RangeMap, predictable
from wf_mujoco.sensing.noise import gap_row, isotropic_sigma, process_noise
from wf_mujoco.sensing.nonlinear import (
    ExtendedKalman,
    UnscentedKalman,
    WheelOdometry,
    default_process_sigma,
)
from wf_mujoco.sensing.particle import ParticleFilter
from wf_mujoco.sensing.sensor_feedback import SensorFeedback

FILTERS = Registry("filter", group="wf_mujoco.filters", skip=1)
"""Every filter by name: ``factory(world, **params) -> Filter``."""

PSEUDO_FILTERS = ("auto", "estimate")

# Observation components that measure a state component of the double integrator and
# the lander, x = (q1, q2, v1, v2): ground robots move in x–y, the lander in x–z.
_LINEAR_MEASUREMENTS = {"gps_x": 0, "gps_y": 1, "gps_z": 1, "vel_x": 2, "vel_y": 3, "vel_z": 3}

# Smallest σ assumed for a reading: MuJoCo's rangefinders are exact, but a ray grazing
# a corner is far from linear in the pose.
SIGMA_FLOOR = {"range": 0.05, "other": 1e-3}


@FILTERS.register("kalman", requires=("linear",), params_from=((LinearKalman, 4),))
def _kalman(world, *, gap=None, **params: Any) -> Filter:
    """The linear Kalman filter from GPS and velocimeter readings."""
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
    if gap is not None and "accel_sigma" not in params:
        # A white acceleration error a over one period moves the velocity by a Δt.
        row = gap_row(gap)
        sigma_v = isotropic_sigma(row.velocity[0], world.scenario.system.state_dim // 2)
        params["accel_sigma"] = max(sigma_v / world.control_period, 1e-6)
    return LinearKalman(world.scenario.system, world.control_period, measured, sigma, **params)


def _sensors(world):
    """The world's SensorSuite, if it has one (a TrueWorld's ``world.sensors``)."""
    return getattr(getattr(world, "world", None), "sensors", None)


def _measurements(
    world,
    filter_name: str,
    measurements: Iterable[str] | None,
    sigma,
    floor: Mapping[str, float],
    *,
    need: tuple[str, ...] = ("gps", "range"),
) -> tuple[MeasurementModel, np.ndarray, np.ndarray]:
    """The measurement model, its columns in y and the σ of each, for ``world``."""
    system = world.scenario.system
    names = list(world.observation_names)
    usable = predictable(system, names)
    if measurements is not None:
        chosen = list(measurements)
        bad = [m for m in chosen if m not in usable]
        if bad:
            raise ConfigError(
                f"the {filter_name} filter cannot use {bad}: {system.name} predicts {usable} "
                f"of the world's {names}"
            )
    else:
        chosen = usable
    if not any(c.startswith(p) for c in chosen for p in need):
        kinds = " or ".join({"gps": "gps", "range": "rangefinders"}[p] for p in need)
        raise ConfigError(
            f"the {filter_name} filter for {system.name} needs a position fix from {kinds}; "
            f"the world observes {names}: add e.g. SensorSuite(gps=True) or "
            f"SensorSuite(rangefinders=16) to the world's sensors"
        )
    suite = _sensors(world)
    ranges: dict[str, Any] = {}
    if any(c.startswith("range_") for c in chosen):
        if suite is None:
            raise ConfigError(
                "rangefinder readings need the world's SensorSuite (ray angles, range_max); "
                "use a TrueWorld or pass measurements= without range_<k>"
            )
        ranges = {
            "range_map": RangeMap.from_workspace(world.scenario.workspace),
            "ray_angles": suite.ray_angles(),
            "range_start": suite.range_start,
            "range_max": suite.range_max,
        }
    model = MeasurementModel(system, chosen, **ranges)
    columns = np.array([names.index(c) for c in chosen], dtype=int)
    if sigma is None:
        noise = getattr(world, "nominal_noise", None)
        if noise is None:
            raise ConfigError(
                f"the world has no nominal_noise; pass sigma= to the {filter_name} filter"
            )
        sig = np.asarray(noise.sigma, dtype=float)[columns]
    elif isinstance(sigma, Mapping):
        sig = np.array([_lookup_sigma(sigma, c) for c in chosen])
    else:
        sig = np.broadcast_to(np.asarray(sigma, dtype=float), columns.shape).copy()
    low = np.where(model.range_mask, floor["range"], floor["other"])
    return model, columns, np.maximum(sig, low)


def _lookup_sigma(table: Mapping[str, float], name: str) -> float:
    group = {"gps": "gps", "hea": "compass", "gyr": "gyro", "vel": "velocimeter"}.get(name[:3])
    if name.startswith("range_"):
        group = "rangefinders"
    elif name.startswith("enc_"):
        group = "encoders"
    for key in (name, group):
        if key in table:
            return float(table[key])
    raise ConfigError(f"sigma has no entry for {name!r}; name it or its sensor group {group!r}")


def _odometry(world, odometry: bool | None) -> WheelOdometry | None:
    system = world.scenario.system
    names = list(world.observation_names)
    wheels = ["enc_wheel_l", "enc_wheel_r"]
    available = "differential" in system.tags and all(w in names for w in wheels)
    if odometry and not available:
        raise ConfigError(
            "wheel odometry needs a differential drive with encoders on wheel_l and wheel_r; "
            "add SensorSuite(encoders=('wheel_l', 'wheel_r'))"
        )
    if odometry is False or not available:
        return None
    columns = [names.index(w) for w in wheels]
    noise = getattr(world, "nominal_noise", None)
    sigma = 1e-3 if noise is None else np.maximum(np.asarray(noise.sigma)[columns], 1e-3)
    return WheelOdometry(columns, world.control_period, sigma)


def _process(system, dt, process_sigma, process_noise_, gap) -> np.ndarray:
    given = [v for v in (process_sigma, process_noise_, gap) if v is not None]
    if len(given) > 1:
        raise ConfigError("give one of process_sigma, process_noise and gap, not several")
    return process_noise(system, given[0] if given else default_process_sigma(system, dt), dt=dt)


def _nonlinear(cls, filter_name: str):
    def build(
        world,
        *,
        measurements: Iterable[str] | None = None,
        sigma=None,
        sigma_floor: Mapping[str, float] | None = None,
        process_sigma=None,
        process_noise=None,
        gap=None,
        odometry: bool | None = None,
        **params: Any,
    ) -> Filter:
        system = world.scenario.system
        dt = world.control_period
        floor = {**SIGMA_FLOOR, **(sigma_floor or {})}
        model, columns, sig = _measurements(world, filter_name, measurements, sigma, floor)
        Q = _process(system, dt, process_sigma, process_noise, gap)
        odo = _odometry(world, odometry)
        return cls(
            system, dt, model, sig, obs_index=columns, process_noise=Q, odometry=odo, **params
        )

    build.__doc__ = f"{cls.__name__} ({filter_name}) from the readings the system predicts."
    return build


def _particle(
    world,
    *,
    measurements: Iterable[str] | None = None,
    sigma=None,
    sigma_floor: Mapping[str, float] | None = None,
    process_sigma=None,
    process_noise=None,
    gap=None,
    **params: Any,
) -> Filter:
    """A particle filter for global localisation in the known map."""
    system = world.scenario.system
    dt = world.control_period
    floor = {**ParticleFilter.SIGMA_FLOOR, **(sigma_floor or {})}
    model, columns, sig = _measurements(world, "particle", measurements, sigma, floor)
    if process_sigma is None and process_noise is None and gap is None:
        process_sigma = ParticleFilter.default_process_sigma(system, dt)
    Q = _process(system, dt, process_sigma, process_noise, gap)
    if "seed" not in params:
        # Its own stream of the rollouts' seeds: rollouts differ, and the same seeds repeat.
        params["seed"] = np.random.SeedSequence([*getattr(world, "seeds", (0,)), 0x5EED])
    return ParticleFilter(
        world.scenario,
        dt,
        model,
        sig,
        obs_index=columns,
        process_sigma=np.sqrt(np.diag(Q)),
        **params,
    )


@FILTERS.register("perfect", params_from=(PerfectState,))
def _perfect(world, **params: Any) -> Filter:
    """The true state: perfect state feedback."""
    return PerfectState(**params)


@FILTERS.register("sensor-feedback", params_from=(SensorFeedback,))
def _sensor_feedback(world, **params: Any) -> Filter:
    """The reactive I-state η = y: the readings themselves, no model, no memory."""
    return SensorFeedback(world.scenario.system, world.observation_names, **params)


for _name, _cls in (("ekf", ExtendedKalman), ("ukf", UnscentedKalman), ("history", HistoryFilter)):
    FILTERS.register(
        _name,
        _nonlinear(_cls, _name),
        params_from=((_cls, 4),),
        hidden=("obs_index", "process_noise", "odometry"),
    )
FILTERS.register(
    "particle",
    _particle,
    params_from=((ParticleFilter, 4),),
    hidden=("obs_index", "process_sigma"),
)


def filter_names() -> list[str]:
    """Names accepted by :func:`make_filter` (built-in and entry-point plugins)."""
    return FILTERS.names()


def resolve_filter(name: str, system) -> str:
    """A suite's pseudo-filters by the system's tags: ``auto`` → ``kalman`` for ``linear``
    systems, ``perfect`` otherwise; ``estimate`` → ``kalman`` for ``linear`` systems,
    ``ukf`` otherwise (always a filtered estimate). Other names are returned as given."""
    linear = "linear" in system.tags
    if name == "auto":
        return "kalman" if linear else "perfect"
    if name == "estimate":
        return "kalman" if linear else "ukf"
    return name


def check_filter(name: str, system, params: Mapping[str, Any] | None = None) -> Entry:
    """ConfigError (one line) unless filter ``name`` exists, takes ``params`` and works for
    ``system``; nothing is built."""
    return FILTERS.check_for(
        name, system, params, verb="estimate", instead="use 'auto', 'ukf' or 'perfect'"
    )


def make_filter(name: str, world, **params: Any) -> Filter:
    """Build the filter ``name`` for ``world``'s sensors (``params`` go to its factory).

    The parameters and the system's capabilities are checked first; a factory that
    returns something without ``reset`` and ``update`` is refused.
    """
    entry = check_filter(name, world.scenario.system, params)
    filt = entry.factory(world, **params)
    if not (callable(getattr(filt, "reset", None)) and callable(getattr(filt, "update", None))):
        raise ConfigError(
            f"filter {name!r} returned {type(filt).__name__}, which has no reset/update; a "
            "filter factory is factory(world, **params) -> wf_mujoco.sensing.Filter"
        )
    return filt
