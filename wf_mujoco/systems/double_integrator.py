"""The double integrator q̈ = u in d dimensions (Section II-B, Fig. 6)."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from wf_mujoco.systems._closed_form import parabola_step
from wf_mujoco.systems.base import Ops, System, int_param, real_param
from wf_mujoco.systems.registry import register


@register("double-integrator", tags=("kinodynamic", "point", "point-mass", "linear"))
class DoubleIntegrator(System):
    """Double integrator: x = (q_1..q_d, v_1..v_d) (m, m/s), u = (u_1..u_d) (m/s²).

    q̇_i = v_i, v̇_i = u_i (eq. (3) with x_1 = q, x_2 = q̇), |u_i| ≤ accel_max and, as
    state bounds, |v_i| ≤ speed_max. State names "q1".."qd", "v1".."vd"; action names
    "u1".."ud". U_d = {−a, 0, a}^d (3^d actions, a = accel_max), the lattice of Fig. 6.
    The step is exact: a parabola under constant acceleration.

    Args:
        dim: d, dimension of the configuration space C = R^d, ≥ 1.
        accel_max: a (m/s²), > 0.
        speed_max: velocity bound (m/s), > 0; ``inf`` (default) for none.
    """

    robot = "puck"  # its MuJoCo template (wf_mujoco.sim.robots.ROBOTS)

    has_exact_step = True

    def __init__(self, dim: int = 2, accel_max: float = 1.0, speed_max: float = float("inf")):
        self.dim = int_param("dim", dim, minimum=1, maximum=3)
        self.accel_max = real_param("accel_max", accel_max, low=0.0, unit="m/s²")
        self.speed_max = (
            float("inf")
            if speed_max == float("inf")
            else real_param("speed_max", speed_max, low=0.0, unit="m/s, or inf for none")
        )
        d, a, vmax = self.dim, self.accel_max, self.speed_max
        super().__init__(
            state_names=[f"q{i + 1}" for i in range(d)] + [f"v{i + 1}" for i in range(d)],
            action_names=[f"u{i + 1}" for i in range(d)],
            state_lower=[-np.inf] * d + [-vmax] * d,
            state_upper=[np.inf] * d + [vmax] * d,
            action_lower=[-a] * d,
            action_upper=[a] * d,
            config_indices=range(d),
            action_set=list(itertools.product((-a, 0.0, a), repeat=d)),
            params={"dim": d, "accel_max": a, "speed_max": vmax},
        )

    def _dynamics(self, x: list[Any], u: list[Any], ops: Ops) -> list[Any]:
        return list(x[self.dim :]) + list(u)

    def _step_exact(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        return parabola_step(x, u, dt)
