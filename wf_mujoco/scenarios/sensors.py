"""Which sensors a scenario's robot carries: the :class:`SensorSuite` of ``[sensors]``.

The specification only: the MuJoCo sensor elements, readings and noise that realise it
are :mod:`wf_mujoco.sim.sensors`'s.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from wf_mujoco.errors import ConfigError, unknown_keys

__all__ = ["SensorSuite"]


MAX_RAYS = 1024
"""The most rangefinder rays in a ring: each is a MuJoCo sensor read every physics step."""
MAX_RANGE = 1e6
"""The longest rangefinder range [m], the geometry's coordinate range."""


@dataclass(frozen=True)
class SensorSuite:
    """Which sensors the robot carries, all at site ``imu`` of body ``base``.

    Attributes:
        gps: position of ``imu`` in the plane (framepos), m.
        compass: heading of ``imu`` (framexaxis, converted to an angle), rad.
        gyro: angular rate about the plane normal in the imu frame, rad/s.
        accelerometer: in-plane specific force in the imu frame (acceleration minus
            gravity, so a lander at rest reads +g on ``accel_z``), m/s².
        velocimeter: in-plane world-frame velocity of ``imu`` (framelinvel), m/s.
        encoders: wheel joints whose angle is measured (jointpos, rad, not wrapped).
        rangefinders: k, the number of rays in a ring in the plane of motion, at evenly
            spaced angles ``range_angle0 + 2πj/k`` from the body x axis.
        range_max: the range reported when a ray hits nothing within it, m.
        range_start: radial distance from ``imu`` at which each ray starts, m. MuJoCo's
            rangefinder ignores only the body its site is on, so a ray starting at the
            imu sees the robot's own wheels and trailers; set this to the robot's
            footprint radius. Readings are still distances from ``imu``.
        range_angle0: angle of ray 0 from the body x axis, rad.
    """

    gps: bool = True
    compass: bool = True
    gyro: bool = False
    accelerometer: bool = False
    velocimeter: bool = False
    encoders: tuple[str, ...] = ()
    rangefinders: int = 0
    range_max: float = 10.0
    range_start: float = 0.0
    range_angle0: float = 0.0

    def __post_init__(self) -> None:
        for name in ("gps", "compass", "gyro", "accelerometer", "velocimeter"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(
                    f"must be true or false, got {getattr(self, name)!r}", key=f"sensors.{name}"
                )
        enc = self.encoders
        if isinstance(enc, str) or not isinstance(enc, Iterable):
            raise ConfigError(
                f"must be a list of joint names, got {enc!r}; e.g. encoders = ['wheel_l']",
                key="sensors.encoders",
            )
        enc = tuple(enc)
        for j in enc:
            if not isinstance(j, str) or not j:
                raise ConfigError(
                    f"joint names must be non-empty strings, got {j!r}", key="sensors.encoders"
                )
        if len(set(enc)) != len(enc):
            raise ConfigError(
                f"lists a joint twice: {list(enc)}; list each once", key="sensors.encoders"
            )
        object.__setattr__(self, "encoders", enc)
        k = self.rangefinders
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k <= MAX_RAYS:
            raise ConfigError(
                f"must be a whole number in [0, {MAX_RAYS}], got {k!r}; e.g. rangefinders = 8",
                key="sensors.rangefinders",
            )
        object.__setattr__(self, "rangefinders", int(k))
        for name, low, strict in (("range_max", 0.0, True), ("range_start", 0.0, False)):
            v = getattr(self, name)
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            if not ok or v < low or (strict and v == low) or v > MAX_RANGE:
                rel = ">" if strict else "≥"
                raise ConfigError(
                    f"must be a finite number {rel} 0 and ≤ {MAX_RANGE:g} (m), got {v!r}",
                    key=f"sensors.{name}",
                )
            object.__setattr__(self, name, float(v))
        if self.range_start >= self.range_max:
            raise ConfigError(
                f"range_start {self.range_start} m must be below range_max {self.range_max} m",
                key="sensors.range_start",
            )
        a0 = self.range_angle0
        if isinstance(a0, bool) or not isinstance(a0, int | float) or not math.isfinite(a0):
            raise ConfigError(
                f"must be a finite angle (rad), got {a0!r}", key="sensors.range_angle0"
            )
        object.__setattr__(self, "range_angle0", float(a0))

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, object], *, source: str | None = None) -> SensorSuite:
        """A suite from a config table (a scenario's ``[sensors]``); unknown keys are errors."""
        unknown_keys(cfg, cls.__dataclass_fields__, source=source, section="sensors")
        try:
            return cls(**cfg)  # type: ignore[arg-type]
        except ConfigError as e:
            raise ConfigError(e.detail, source=source, key=e.key) from None

    def ray_angles(self) -> np.ndarray:
        """Angles of the ring's rays from the body x axis, ``(rangefinders,)`` rad."""
        k = self.rangefinders
        return self.range_angle0 + 2.0 * np.pi * np.arange(k) / max(k, 1)
