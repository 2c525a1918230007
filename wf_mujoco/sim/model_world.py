"""The simplified model as a world: x' = f(x, u) stepped exactly or by RK4.

It plays the true world when no MuJoCo model is wanted (a plan executed on the model it
was computed on), and it is the baseline that MuJoCo's model gap is measured against.
Its observation is the full state.
"""

from __future__ import annotations

import numpy as np


class ModelWorld:
    """A world whose physics is the scenario's simplified model.

    Args:
        scenario: the Scenario.
        control_period: seconds per control; the scenario's by default.
        resolution: collision-check resolution along each step [m].
    """

    def __init__(self, scenario, *, control_period: float | None = None, resolution=0.05):
        self.scenario = scenario
        self.control_period = float(control_period or scenario.true_world.control_period)
        self.resolution = float(resolution)
        self.observation_names = tuple(scenario.system.state_names)
        self.reset()

    def reset(self, x0: np.ndarray | None = None) -> None:
        """Start again at ``x0`` ``(n,)`` (the scenario's start by default), at time 0."""
        self.time = 0.0
        self._x = np.array(self.scenario.start if x0 is None else x0, dtype=float)
        self._hit = False

    def observe(self) -> np.ndarray:
        return self._x.copy()

    def state(self) -> np.ndarray:
        return self._x.copy()

    def apply(self, u: np.ndarray) -> None:
        x_next = self.scenario.system.step(self._x, u, self.control_period)
        seg = self.scenario.checker.check_trajectory(np.stack([self._x, x_next]), self.resolution)
        self._hit = not seg.free
        self._x = x_next if seg.free else np.asarray(seg.state, dtype=float)
        self.time += self.control_period

    def collided(self) -> bool:
        return self._hit

    def diverged(self) -> str | None:
        return None if np.isfinite(self._x).all() else "the model state became non-finite"
