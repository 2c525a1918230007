"""The record of one rollout of a suite: what the results store keeps and reports read.

A row is a plain dict with the keys of :data:`ROW_KEYS`; metrics are floats (NaN where
a metric does not apply: no goal reached, no filter, no reference). Statuses:

- ``ok``: the goal region was reached without collision within the horizon;
- ``failed``: collision or time-out;
- ``diverged``: the simulation, plan or filter blew up;
- ``error``: the rollout raised (a bug or bad input); ``reason`` says what.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from wf_mujoco.scenarios.bundle import ScenarioBundle

STATUSES = ("ok", "failed", "diverged", "error")

CELL_KEYS = ("scenario", "plan", "filter", "mismatch", "distribution", "magnitude")
"""What identifies a cell of the suite's grid (``mismatch`` is a name or ``none``)."""

METRICS = (
    "success",  # 1 if the goal was reached without collision within the horizon, else 0
    "collided",  # 1 if the robot touched an obstacle or a wall
    "time_to_goal",  # s; NaN if the goal was not reached
    "final_error",  # goal distance of the last state (max_i |x_i − c_i| / tol_i; ≤ 1 inside)
    "path_length",  # m, of the true trajectory's position
    "control_effort",  # Σ ‖u‖² Δt
    "tracking_error",  # m, mean distance to the plan's reference path; NaN without one
    "constraint_violations",  # actions the plan asked outside the action bounds (count)
    "estimation_error",  # m, mean position error of the filter's estimate
    "nees",  # mean normalised estimation error squared; NaN without a covariance
)

ROW_KEYS = (
    "cell",  # the cell's key string, e.g. "open-field|tracker|perfect|mass_scale|uniform|0.2"
    *CELL_KEYS,
    "index",  # rollout index within the cell, 0..N-1
    "seed",  # the world seed, derived from (suite seed, cell, index)
    "status",
    "outcome",  # the executor's status: goal, collision, timeout, diverged (or error)
    "reason",
    "steps",  # control periods executed
    "wall_time",  # s spent on this rollout (its share of a batch)
    "mismatch_values",  # dict name → sampled value
    "plan_info",  # dict the plan recorded (solver statuses, fallbacks, identification) or None
    "trajectory",  # path of the saved .npz, or None
    *METRICS,
)


def cell_key(cell: dict) -> str:
    """The stable string key of a cell: its fields joined by ``|``."""
    return "|".join(str(cell[k]) for k in CELL_KEYS)


SCENARIO_KINDS = ("built-in", "file", "inline")
"""How a suite names a scenario: a built-in name, a file path, or a ``[scenario.NAME]`` table."""


@dataclass(frozen=True)
class SuiteScenario:
    """One scenario of a suite, as stored with it: what the spec says and its whole text.

    Attributes:
        ref: the entry of the spec's ``scenarios`` list (a name, a path, a table's name).
        name: the scenario's name in the cells (the ``scenario`` column of the rows).
        kind: one of :data:`SCENARIO_KINDS`.
        bundle: the scenario's TOML text and every file it references.
    """

    ref: str
    name: str
    kind: str
    bundle: ScenarioBundle

    def describe(self) -> str:
        """How messages name it: the file's path, the built-in name or the inline table."""
        if self.kind == "file":
            return f"scenario file {self.bundle.origin}"
        if self.kind == "built-in":
            return f"built-in scenario {self.name!r}"
        return f"inline scenario [scenario.{self.ref}]"
