"""A simple car pulling k trailers (Section II-A; Planning Algorithms §13.1.2.4)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from wf_mujoco.errors import ConfigError
from wf_mujoco.systems.base import Ops, System, int_param, real_param, wrap_angle
from wf_mujoco.systems.registry import register
from wf_mujoco.systems.simple_car import car_action_set, car_params


@register("car-trailers", tags=("kinematic", "wheeled", "steered", "trailers"))
class CarTrailers(System):
    """Car with k trailers: x = (x, y, θ0, θ1, ..., θk) (m, m, rad...), u = (u_s, u_φ).

    ẋ = u_s cos θ0, ẏ = u_s sin θ0, θ̇0 = (u_s / L) tan u_φ, and for trailer i = 1..k
    θ̇_i = (u_s / d_i) (∏_{j=1}^{i−1} cos(θ_{j−1} − θ_j)) sin(θ_{i−1} − θ_i).
    Headings are absolute; trailer i is hitched at the axle midpoint of body i − 1 and
    its own axle is d_i behind the hitch. U_d is the simple car's: each non-zero speed
    bound × {−φmax, 0, φmax} — Reeds–Shepp-like (six actions) for the default speed
    bounds [−1, 1], Dubins-like (three) with speed_min = 0. Reversing is open-loop
    unstable (the trailers jackknife). RK4 step (no closed form).

    Args:
        num_trailers: k ≥ 1.
        hitch_lengths: d_1..d_k (m), each > 0; default 1.0 each.
        wheelbase: L (m), > 0.
        phi_max: steering bound (rad), 0 < φmax < π/2.
        speed_min, speed_max: speed bounds (m/s), speed_min < speed_max.
    """

    robot = "trailer"  # its MuJoCo template (wf_mujoco.sim.robots.ROBOTS)

    def __init__(
        self,
        num_trailers: int = 1,
        hitch_lengths: Sequence[float] | None = None,
        wheelbase: float = 1.0,
        phi_max: float = 0.5,
        speed_min: float = -1.0,
        speed_max: float = 1.0,
    ):
        k = int_param("num_trailers", num_trailers, minimum=1, maximum=10)
        if hitch_lengths is None:
            hitch_lengths = (1.0,) * k
        if isinstance(hitch_lengths, str | bytes) or not isinstance(hitch_lengths, Sequence):
            raise ConfigError(
                f"hitch_lengths={hitch_lengths!r} is invalid; give a list of {k} lengths (m)"
            )
        if len(hitch_lengths) != k:
            raise ConfigError(
                f"hitch_lengths has {len(hitch_lengths)} entries but num_trailers={k}; "
                f"give exactly {k} lengths (m)"
            )
        self.num_trailers = k
        self.hitch_lengths = tuple(
            real_param(f"hitch_lengths[{i}]", d, low=0.0, unit="m")
            for i, d in enumerate(hitch_lengths)
        )
        p = car_params(wheelbase, phi_max, speed_min, speed_max)
        self.wheelbase, self.phi_max = p["wheelbase"], p["phi_max"]
        self.speed_min, self.speed_max = p["speed_min"], p["speed_max"]
        headings = [f"theta{i}" for i in range(k + 1)]
        super().__init__(
            state_names=["x", "y", *headings],
            action_names=("u_s", "u_phi"),
            state_lower=[-np.inf, -np.inf] + [-np.pi] * (k + 1),
            state_upper=[np.inf, np.inf] + [np.pi] * (k + 1),
            action_lower=(self.speed_min, -self.phi_max),
            action_upper=(self.speed_max, self.phi_max),
            config_indices=range(k + 3),
            angle_indices=range(2, k + 3),
            heading_index=2,
            action_set=car_action_set(self.speed_min, self.speed_max, self.phi_max),
            params={"num_trailers": k, "hitch_lengths": self.hitch_lengths, **p},
        )

    def _dynamics(self, x: list[Any], u: list[Any], ops: Ops) -> list[Any]:
        speed, steer = u
        theta = x[2:]
        out = [
            speed * ops.cos(theta[0]),
            speed * ops.sin(theta[0]),
            speed / self.wheelbase * ops.tan(steer),
        ]
        # chain = ∏_{j<i} cos(θ_{j−1} − θ_j): the speed of hitch i relative to u_s.
        chain: Any = 1.0
        for i, d in enumerate(self.hitch_lengths, start=1):
            out.append(speed / d * chain * ops.sin(theta[i - 1] - theta[i]))
            chain = chain * ops.cos(theta[i - 1] - theta[i])
        return out

    def hitch_angles(self, x: ArrayLike) -> np.ndarray:
        """Hitch angles β_i = wrap(θ_{i−1} − θ_i) (rad) of states ``(..., n)`` → ``(..., k)``."""
        theta = self.check_state(x)[..., 2:]
        return np.asarray(wrap_angle(theta[..., :-1] - theta[..., 1:]))

    def body_poses(self, x: ArrayLike) -> np.ndarray:
        """Axle midpoint and heading of the car and each trailer: ``(..., n)`` → ``(..., k+1, 3)``.

        p_0 = (x, y) and p_i = p_{i−1} − d_i (cos θ_i, sin θ_i) (m); headings in rad.
        """
        x = self.check_state(x)
        theta = x[..., 2:]
        px, py = [x[..., 0]], [x[..., 1]]
        for i, d in enumerate(self.hitch_lengths, start=1):
            px.append(px[-1] - d * np.cos(theta[..., i]))
            py.append(py[-1] - d * np.sin(theta[..., i]))
        return np.stack([np.stack(px, -1), np.stack(py, -1), theta], -1)
