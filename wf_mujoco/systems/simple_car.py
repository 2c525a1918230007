"""The simple car of eq. (2) and its Reeds–Shepp and Dubins specialisations (Section II-A)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.systems._closed_form import unicycle_step
from wf_mujoco.systems.base import Ops, System, real_param
from wf_mujoco.systems.registry import register


def car_params(wheelbase: Any, phi_max: Any, speed_min: Any, speed_max: Any) -> dict[str, float]:
    """Validate the car-like parameters (m, rad, m/s) and return them as floats."""
    params = {
        "wheelbase": real_param("wheelbase", wheelbase, low=0.0, unit="m"),
        "phi_max": real_param(
            "phi_max", phi_max, low=0.0, high=math.pi / 2, high_open=True, unit="rad"
        ),
        "speed_min": real_param("speed_min", speed_min, unit="m/s"),
        "speed_max": real_param("speed_max", speed_max, unit="m/s"),
    }
    if not params["speed_min"] < params["speed_max"]:
        raise ConfigError(
            f"speed_max={speed_max!r} is invalid; choose speed_max > speed_min={speed_min!r} (m/s)"
        )
    return params


def car_action_set(speed_min: float, speed_max: float, phi_max: float) -> np.ndarray:
    """U_d ``(k, 2)``: each non-zero speed bound × {−φmax, 0, φmax}, reverse first."""
    speeds = [s for s in (speed_min, speed_max) if s != 0.0]
    return np.array([(s, phi) for s in speeds for phi in (-phi_max, 0.0, phi_max)])


@register("simple-car", tags=("kinematic", "wheeled", "steered", "car"))
class SimpleCar(System):
    """The simple car, eq. (2): x = (x, y, θ) (m, m, rad), u = (u_s, u_φ) (m/s, rad).

    ẋ = u_s cos θ, ẏ = u_s sin θ, θ̇ = (u_s / L) tan u_φ, with |u_φ| ≤ φmax < π/2 and
    speed_min ≤ u_s ≤ speed_max. The point (x, y) is the midpoint of the rear axle.
    U_d is each non-zero speed bound × {−φmax, 0, φmax} (six actions by default).
    The step is exact: a constant action drives a line or a circular arc.

    Args:
        wheelbase: L, distance from rear to front axle (m), > 0.
        phi_max: steering bound φmax (rad), 0 < φmax < π/2.
        speed_min, speed_max: speed bounds (m/s), speed_min < speed_max.
    """

    robot = "car"  # its MuJoCo template (wf_mujoco.sim.robots.ROBOTS)

    has_exact_step = True

    def __init__(
        self,
        wheelbase: float = 1.0,
        phi_max: float = 0.5,
        speed_min: float = -1.0,
        speed_max: float = 1.0,
    ):
        p = car_params(wheelbase, phi_max, speed_min, speed_max)
        self._init_car(p, car_action_set(p["speed_min"], p["speed_max"], p["phi_max"]), p)

    def _init_car(self, p: dict[str, float], action_set: np.ndarray, params: dict) -> None:
        self.wheelbase, self.phi_max = p["wheelbase"], p["phi_max"]
        self.speed_min, self.speed_max = p["speed_min"], p["speed_max"]
        super().__init__(
            state_names=("x", "y", "theta"),
            action_names=("u_s", "u_phi"),
            state_lower=(-np.inf, -np.inf, -np.pi),
            state_upper=(np.inf, np.inf, np.pi),
            action_lower=(self.speed_min, -self.phi_max),
            action_upper=(self.speed_max, self.phi_max),
            config_indices=(0, 1, 2),
            angle_indices=(2,),
            heading_index=2,
            action_set=action_set,
            params=params,
        )

    @property
    def turning_radius(self) -> float:
        """Minimum turning radius L / tan φmax (m) of the rear-axle midpoint."""
        return self.wheelbase / math.tan(self.phi_max)

    def _dynamics(self, x: list[Any], u: list[Any], ops: Ops) -> list[Any]:
        _, _, theta = x
        speed, steer = u
        return [
            speed * ops.cos(theta),
            speed * ops.sin(theta),
            speed / self.wheelbase * ops.tan(steer),
        ]

    def _step_exact(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        speed, steer = u[..., 0], u[..., 1]
        omega = speed * np.tan(steer) / self.wheelbase
        return np.stack(unicycle_step(x[..., 0], x[..., 1], x[..., 2], speed, omega, dt), -1)


@register("reeds-shepp", tags=("kinematic", "wheeled", "steered", "car"))
class ReedsSheppCar(SimpleCar):
    """Reeds–Shepp car: the simple car with u_s ∈ {−1, 0, 1} m/s (Section II-A).

    Continuous relaxation u_s ∈ [−1, 1]. U_d = {−1, 1} × {−φmax, 0, φmax} (six actions).
    """

    def __init__(self, wheelbase: float = 1.0, phi_max: float = 0.5):
        p = car_params(wheelbase, phi_max, -1.0, 1.0)
        params = {"wheelbase": p["wheelbase"], "phi_max": p["phi_max"]}
        self._init_car(p, car_action_set(-1.0, 1.0, p["phi_max"]), params)


@register("dubins", tags=("kinematic", "wheeled", "steered", "car"))
class DubinsCar(SimpleCar):
    """Dubins car: the simple car with u_s ∈ {0, 1} m/s, forward only (Section II-A).

    Continuous relaxation u_s ∈ [0, 1]. U_d = {(1, −φmax), (1, 0), (1, φmax)}, the three
    actions of the reachability tree of Fig. 5; stopping (u_s = 0) is not in U_d.
    """

    def __init__(self, wheelbase: float = 1.0, phi_max: float = 0.5):
        p = car_params(wheelbase, phi_max, 0.0, 1.0)
        params = {"wheelbase": p["wheelbase"], "phi_max": p["phi_max"]}
        self._init_car(p, car_action_set(0.0, 1.0, p["phi_max"]), params)
