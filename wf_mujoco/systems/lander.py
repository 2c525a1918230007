"""The lunar lander with three on/off thrusters, eq. (4) (Section II-B, Fig. 3)."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from wf_mujoco.systems._closed_form import parabola_step
from wf_mujoco.systems.base import Ops, System, real_param
from wf_mujoco.systems.registry import register


@register("lander", tags=("kinodynamic", "point", "point-mass", "linear", "thrusters"))
class Lander(System):
    """Lander, eq. (4): x = (q1, q2, v1, v2) (m, m, m/s, m/s), u = (u_l, u_r, u_u) ∈ {0, 1}³.

    ẋ1 = x3, ẋ2 = x4, ẋ3 = (u_l f_l − u_r f_r) / m, ẋ4 = (u_u f_u − m g) / m: q1 is
    horizontal, q2 vertical (up), the spacecraft does not rotate. Actions are relaxed to
    [0, 1]³ (throttle). U_d = all eight on/off combinations. The lander can hover only if
    f_u > m g (true for the defaults: 3 N > 1.62 N); this is not enforced.
    The step is exact: a parabola under constant acceleration.

    Args:
        mass: m (kg), > 0.
        thrust_left, thrust_right, thrust_up: f_l, f_r, f_u (N), each > 0.
        gravity: g (m/s², lunar by default), ≥ 0.
    """

    robot = "lander"  # its MuJoCo template (wf_mujoco.sim.robots.ROBOTS)

    has_exact_step = True
    plane = "xz"  # q1 horizontal (world x), q2 vertical (world z)

    def __init__(
        self,
        mass: float = 1.0,
        thrust_left: float = 1.0,
        thrust_right: float = 1.0,
        thrust_up: float = 3.0,
        gravity: float = 1.62,
    ):
        self.mass = real_param("mass", mass, low=0.0, unit="kg")
        self.thrust_left = real_param("thrust_left", thrust_left, low=0.0, unit="N")
        self.thrust_right = real_param("thrust_right", thrust_right, low=0.0, unit="N")
        self.thrust_up = real_param("thrust_up", thrust_up, low=0.0, unit="N")
        self.gravity = real_param("gravity", gravity, low=0.0, low_open=False, unit="m/s²")
        super().__init__(
            state_names=("q1", "q2", "v1", "v2"),
            action_names=("u_l", "u_r", "u_u"),
            state_lower=(-np.inf,) * 4,
            state_upper=(np.inf,) * 4,
            action_lower=(0.0, 0.0, 0.0),
            action_upper=(1.0, 1.0, 1.0),
            config_indices=(0, 1),
            action_set=list(itertools.product((0.0, 1.0), repeat=3)),
            params={
                "mass": self.mass,
                "thrust_left": self.thrust_left,
                "thrust_right": self.thrust_right,
                "thrust_up": self.thrust_up,
                "gravity": self.gravity,
            },
        )

    def _dynamics(self, x: list[Any], u: list[Any], ops: Ops) -> list[Any]:
        _, _, v1, v2 = x
        u_l, u_r, u_u = u
        m, g = self.mass, self.gravity
        return [
            v1,
            v2,
            (u_l * self.thrust_left - u_r * self.thrust_right) / m,
            (u_u * self.thrust_up - m * g) / m,
        ]

    def _step_exact(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        # The acceleration depends on u only, so f evaluated once gives it exactly.
        accel = self._rhs(x, u)[..., 2:]
        return parabola_step(x, accel, dt)
