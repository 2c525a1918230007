"""Filters by name, built for a world's sensors: ``make_filter(name, world, **params)``.

Names:

- ``perfect``: the true state (perfect state feedback);
- ``kalman``: the linear Kalman filter of the double integrator and the lander, from GPS
  and velocimeter readings;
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

Sensor noise defaults to the world's nominal noise (``world.nominal_noise``), with a
small floor so that a noiseless sensor still has an invertible innovation covariance.
Process noise is settable (``process_sigma`` per state component, ``process_noise`` Q)
or derived from a measured model gap (``gap=`` the rows of
:func:`wf_mujoco.sim.gap.measure_gap`), see :func:`process_noise`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy.special import gammaln

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.sensing.base import Filter, PerfectState
from wf_mujoco.sensing.history import HistoryFilter
from wf_mujoco.sensing.kalman import LinearKalman
from wf_mujoco.sensing.measurement import MeasurementModel, RangeMap, predictable
from wf_mujoco.sensing.nonlinear import (
    ExtendedKalman,
    UnscentedKalman,
    WheelOdometry,
    default_process_sigma,
)
from wf_mujoco.sensing.particle import ParticleFilter
from wf_mujoco.sensing.sensor_feedback import SensorFeedback

# Observation components that measure a state component of the double integrator and
# the lander, x = (q1, q2, v1, v2): ground robots move in x–y, the lander in x–z.
_LINEAR_MEASUREMENTS = {"gps_x": 0, "gps_y": 1, "gps_z": 1, "vel_x": 2, "vel_y": 3, "vel_z": 3}

# Smallest σ assumed for a reading: MuJoCo's rangefinders are exact, but a ray grazing
# a corner is far from linear in the pose.
SIGMA_FLOOR = {"range": 0.05, "other": 1e-3}


def _kalman(world, *, gap=None, **params: Any) -> Filter:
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
        row = _gap_row(gap)
        sigma_v = _isotropic_sigma(row.velocity[0], world.scenario.system.state_dim // 2)
        params["accel_sigma"] = max(sigma_v / world.control_period, 1e-6)
    return LinearKalman(world.scenario.system, world.control_period, measured, sigma, **params)


# ------------------------------------------------------------------ process noise


def _isotropic_sigma(mean_norm: float, k: int) -> float:
    """σ of each of k i.i.d. N(0, σ²) components whose norm has mean ``mean_norm``.

    E|e| = σ √2 Γ((k+1)/2) / Γ(k/2): σ √(2/π) for k = 1, σ √(π/2) for k = 2.
    """
    scale = math.sqrt(2.0) * math.exp(gammaln((k + 1) / 2) - gammaln(k / 2))
    return float(mean_norm) / scale


def _gap_row(gap):
    rows = [gap] if hasattr(gap, "horizon") else list(gap)
    if not rows or not all(hasattr(r, "horizon") for r in rows):
        raise ConfigError("gap must be GapRow results of wf_mujoco.sim.gap.measure_gap")
    shortest = min(r.horizon for r in rows)
    # Of the one-period rows (one per setting), the largest gap: a filter tuned to the
    # worst setting it will meet.
    return max((r for r in rows if r.horizon == shortest), key=lambda r: r.position[0])


def process_noise(system, source, *, dt: float | None = None) -> np.ndarray:
    """Process noise Q ``(n, n)`` per control period for ``system``.

    Args:
        system: the simplified model.
        source: one of
            - GapRow results of :func:`wf_mujoco.sim.gap.measure_gap` (one row or a
              list): the one-period prediction errors give σ per axis from their means
              (a 2-D position error of mean m has σ = m / √(π/2) per axis, a heading
              error σ = m √(π/2); velocities likewise); rows of a longer horizon H only
              are divided by √H (a random walk); the largest setting wins;
            - a mapping of σ per state component name (``"x"``, ``"theta"``) or per kind
              (``"position"``, ``"angle"``, ``"velocity"``), others defaulting;
            - σ per component ``(n,)`` or a full Q ``(n, n)``.
        dt: the control period [s], for the defaults of components not given.

    Returns:
        A diagonal Q (or the matrix given), every σ at least 1e-6.
    """
    n = system.state_dim
    base = default_process_sigma(system, dt if dt is not None else 0.05)
    kinds = {
        "position": list(system.config_indices[: min(2, len(system.config_indices))]),
        "angle": list(system.angle_indices),
        "velocity": [i for i in range(n) if i not in system.config_indices],
    }
    if hasattr(source, "horizon") or (
        isinstance(source, Sequence) and source and hasattr(source[0], "horizon")
    ):
        row = _gap_row(source)
        shrink = math.sqrt(row.horizon)
        sigma = base.copy()
        for kind, stat, k in (
            ("position", row.position, 2),
            ("angle", row.heading, 1),
            ("velocity", row.velocity, len(kinds["velocity"])),
        ):
            if kinds[kind] and math.isfinite(stat[0]):
                sigma[kinds[kind]] = _isotropic_sigma(stat[0], k) / shrink
        return np.diag(np.maximum(sigma, 1e-6) ** 2)
    if isinstance(source, Mapping):
        sigma = base.copy()
        for key, value in source.items():
            if key in kinds:
                sigma[kinds[key]] = float(value)
            elif key in system.state_names:
                sigma[system.state_names.index(key)] = float(value)
            else:
                known = [*kinds, *system.state_names]
                raise UnknownNameError("process-noise component", key, known)
        return np.diag(np.maximum(sigma, 1e-6) ** 2)
    arr = np.asarray(source, dtype=float)
    if arr.shape == (n,):
        return np.diag(np.maximum(arr, 1e-6) ** 2)
    if arr.shape == (n, n):
        return arr
    raise ConfigError(
        f"process noise for {system.name} must be gap rows, a name → σ table, σ of shape "
        f"({n},) or Q of shape ({n}, {n}); got shape {arr.shape}"
    )


# ------------------------------------------------------------------ measurements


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
    available = system.name == "diff-drive" and all(w in names for w in wheels)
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


FILTERS: dict[str, Callable[..., Filter]] = {
    "perfect": lambda world, **params: PerfectState(**params),
    "kalman": _kalman,
    "ekf": _nonlinear(ExtendedKalman, "ekf"),
    "ukf": _nonlinear(UnscentedKalman, "ukf"),
    "history": _nonlinear(HistoryFilter, "history"),
    "particle": _particle,
    "sensor-feedback": lambda world, **params: SensorFeedback(
        world.scenario.system, world.observation_names, **params
    ),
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
