"""The differential-drive robot (Roomba-like), a relative of eq. (2) (Section II-A)."""

from __future__ import annotations

from typing import Any

import numpy as np

from wf_mujoco.systems._closed_form import unicycle_step
from wf_mujoco.systems.base import Ops, System, real_param
from wf_mujoco.systems.registry import register


@register("diff-drive", tags=("kinematic", "wheeled", "differential"))
class DifferentialDrive(System):
    """Differential drive: x = (x, y, θ) (m, m, rad), u = (ω_l, ω_r) wheel speeds (rad/s).

    ẋ = (r/2)(ω_l + ω_r) cos θ, ẏ = (r/2)(ω_l + ω_r) sin θ, θ̇ = (r/b)(ω_r − ω_l), with
    |ω_l|, |ω_r| ≤ w = wheel_speed_max; (x, y) is the midpoint of the axle.
    U_d (six actions, w = wheel_speed_max): forward (w, w), backward (−w, −w),
    spin left (−w, w), spin right (w, −w), arc left (w/2, w), arc right (w, w/2).
    The step is exact: a constant action drives a line or a circular arc.

    Args:
        wheel_radius: r (m), > 0.
        axle_length: b, distance between the wheels (m), > 0.
        wheel_speed_max: w (rad/s), > 0.
    """

    robot = "diff_drive"  # its MuJoCo template (wf_mujoco.sim.robots.ROBOTS)

    has_exact_step = True

    def __init__(
        self, wheel_radius: float = 0.1, axle_length: float = 0.4, wheel_speed_max: float = 10.0
    ):
        self.wheel_radius = real_param("wheel_radius", wheel_radius, low=0.0, unit="m")
        self.axle_length = real_param("axle_length", axle_length, low=0.0, unit="m")
        self.wheel_speed_max = real_param("wheel_speed_max", wheel_speed_max, low=0.0, unit="rad/s")
        w = self.wheel_speed_max
        super().__init__(
            state_names=("x", "y", "theta"),
            action_names=("omega_l", "omega_r"),
            state_lower=(-np.inf, -np.inf, -np.pi),
            state_upper=(np.inf, np.inf, np.pi),
            action_lower=(-w, -w),
            action_upper=(w, w),
            config_indices=(0, 1, 2),
            angle_indices=(2,),
            heading_index=2,
            action_set=[(w, w), (-w, -w), (-w, w), (w, -w), (w / 2, w), (w, w / 2)],
            params={
                "wheel_radius": self.wheel_radius,
                "axle_length": self.axle_length,
                "wheel_speed_max": w,
            },
        )

    def body_velocity(self, u: Any) -> tuple[np.ndarray, np.ndarray]:
        """Forward speed v (m/s) and turn rate ω (rad/s) of wheel speeds ``u`` ``(..., 2)``."""
        u = self.check_action(u)
        return self._unicycle(u[..., 0], u[..., 1])

    def _unicycle(self, omega_l: Any, omega_r: Any) -> tuple[Any, Any]:
        r, b = self.wheel_radius, self.axle_length
        return r / 2 * (omega_l + omega_r), r / b * (omega_r - omega_l)

    def _dynamics(self, x: list[Any], u: list[Any], ops: Ops) -> list[Any]:
        _, _, theta = x
        v, omega = self._unicycle(*u)
        return [v * ops.cos(theta), v * ops.sin(theta), omega]

    def _step_exact(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        v, omega = self._unicycle(u[..., 0], u[..., 1])
        return np.stack(unicycle_step(x[..., 0], x[..., 1], x[..., 2], v, omega, dt), -1)
