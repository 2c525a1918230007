"""The closed-loop executor (eqs. (13)–(14)) and the Rollout record.

Every control period: read y, update the filter η = κ(η, u_prev, y), ask the plan for
u = π(η), apply u for the period. A rollout ends on reaching the goal region, on a
collision, at the horizon, or on divergence (non-finite values, a failing simulator,
filter or plan); each end is an event with its reason, never an exception out of
:func:`execute`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

STATUSES = ("goal", "collision", "timeout", "diverged", "time-limit")


class World(Protocol):
    """What the executor needs of a world: the simplified model itself or MuJoCo."""

    scenario: Any
    control_period: float
    observation_names: tuple[str, ...]
    time: float

    def reset(self) -> None: ...
    def observe(self) -> np.ndarray: ...
    def apply(self, u: np.ndarray) -> None: ...
    def state(self) -> np.ndarray: ...
    def collided(self) -> bool: ...
    def diverged(self) -> str | None: ...


@dataclass
class Rollout:
    """One closed-loop execution.

    Attributes:
        times: ``(T + 1,)`` [s].
        states: ``(T + 1, n)`` true states of the simplified model, read from the world.
        estimates: ``(T + 1, n)`` information states η (filter means).
        observations: ``(T + 1, p)`` observations y (NaN for a dropped reading).
        actions: ``(T, m)`` actions applied.
        status: one of ``goal``, ``collision``, ``timeout`` (the horizon), ``diverged``,
            ``time-limit`` (stopped at a wall-time limit by the batched executor).
        reason: a sentence saying why the rollout ended.
        events: ``[{"time": t, "kind": ..., "reason": ...}]``.
        info: scenario, plan, filter, seed, mismatch values and other metadata, and the
            executor's ``constraint_violations`` (actions the plan asked outside the
            bounds, which were clipped) and ``nees`` (mean NEES; NaN without a covariance).
    """

    times: np.ndarray
    states: np.ndarray
    estimates: np.ndarray
    observations: np.ndarray
    actions: np.ndarray
    status: str
    reason: str
    events: list[dict[str, Any]] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """The goal region was reached without collision within the horizon."""
        return self.status == "goal"

    @property
    def collided(self) -> bool:
        return self.status == "collision"

    @property
    def steps(self) -> int:
        """Control periods executed."""
        return len(self.actions)

    def metrics(self, scenario) -> dict[str, Any]:
        """The rollout's headline numbers (SI units)."""
        n = scenario.system.state_dim
        finite = np.isfinite(self.states).all(axis=1)
        last = self.states[finite][-1] if finite.any() else np.full(n, np.nan)
        ix, iy = scenario.system.config_indices[:2]
        xy = self.states[finite][:, [ix, iy]]
        est = self.estimates - self.states
        ang = list(scenario.system.angle_indices)
        if ang:
            from wf_mujoco.angles import wrap_angle

            est[:, ang] = wrap_angle(est[:, ang])
        est_err = np.linalg.norm(est[:, [ix, iy]], axis=1)
        return {
            "success": self.success,
            "collided": self.collided,
            "status": self.status,
            "reason": self.reason,
            "time": float(self.times[-1]),
            "steps": self.steps,
            "final_error": float(scenario.goal.distance(last)) if finite.any() else math.nan,
            "path_length": float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()),
            "control_effort": float(
                (self.actions**2).sum() * (self.times[1] - self.times[0]) if self.steps else 0.0
            ),
            "estimation_error": float(np.nanmean(est_err)) if len(est_err) else math.nan,
        }

    def save(self, path: str | Path) -> Path:
        """Write the rollout to a compressed ``.npz`` (metadata as JSON)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {"status": self.status, "reason": self.reason, "events": self.events}
        meta["info"] = self.info
        np.savez_compressed(
            path,
            times=self.times,
            states=self.states,
            estimates=self.estimates,
            observations=self.observations,
            actions=self.actions,
            meta=np.array(json.dumps(meta, default=_jsonable)),
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> Rollout:
        """Read a rollout written by :meth:`save`."""
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            arrays = {k: z[k] for k in ("times", "states", "estimates", "observations", "actions")}
        return cls(**arrays, **meta)


def violations(u: np.ndarray, system) -> np.ndarray:
    """``(B,)``: whether each action of ``u`` ``(B, m)`` leaves the system's action bounds."""
    tol = 1e-9
    return ((u < system.action_lower - tol) | (u > system.action_upper + tol)).any(axis=-1)


def nees(system, x_true: np.ndarray, estimate: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Normalised estimation error squared e^T P^-1 e ``(B,)``, angles wrapped.

    Args:
        x_true, estimate: ``(B, n)`` true and estimated states.
        cov: ``(B, n, n)`` estimate covariances.
    """
    from wf_mujoco.angles import wrap_angle

    e = np.asarray(x_true, dtype=float) - estimate
    ang = list(system.angle_indices)
    if ang:
        e[:, ang] = wrap_angle(e[:, ang])
    return np.einsum("bi,bi->b", e, np.linalg.solve(cov, e[..., None])[..., 0])


class _Diagnostics:
    """Per-world counts the metrics need: clipped actions and the running NEES."""

    def __init__(self, batch: int):
        self.clipped = np.zeros(batch, dtype=int)
        self.nees_sum = np.zeros(batch)
        self.nees_count = np.zeros(batch, dtype=int)

    def filter_step(self, system, filt, x_true, estimate, rows) -> None:
        if getattr(filt, "covariance", None) is None:
            return
        value = nees(system, x_true[rows], estimate[rows], np.asarray(filt.covariance)[rows])
        self.nees_sum[rows] += value
        self.nees_count[rows] += 1

    def info(self, i: int) -> dict[str, Any]:
        mean = self.nees_sum[i] / self.nees_count[i] if self.nees_count[i] else math.nan
        return {"constraint_violations": int(self.clipped[i]), "nees": float(mean)}


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def execute(
    world: World,
    plan,
    filt,
    *,
    horizon: float | None = None,
    prior_cov: np.ndarray | None = None,
    info: dict[str, Any] | None = None,
    choose=None,
) -> Rollout:
    """Run ``plan`` with ``filt`` in ``world`` from its start until an ending event.

    Args:
        world: a reset-able world (see :class:`World`).
        plan: a Plan; called on ``(1, n)`` information states.
        filt: a Filter; reset to the scenario's nominal start (the plan's belief).
        horizon: the longest rollout [s]; the scenario's true-world horizon by default.
        prior_cov: the filter's prior covariance ``(n, n)``.
        info: metadata recorded with the rollout.
        choose: a :class:`~wf_mujoco.feedback.base.ProgressChoice`: pick among the plan's
            progress actions (Section III-C) instead of taking its single action.

    Returns:
        The Rollout; failures inside the world, filter or plan end it as ``diverged``.
    """
    scenario = world.scenario
    system = scenario.system
    horizon = horizon if horizon is not None else scenario.true_world.horizon
    steps = max(1, math.ceil(horizon / world.control_period - 1e-9))
    n, m = system.state_dim, system.action_dim
    p = len(world.observation_names)
    times, states = np.full(steps + 1, np.nan), np.full((steps + 1, n), np.nan)
    estimates, obs = np.full((steps + 1, n), np.nan), np.full((steps + 1, p), np.nan)
    actions = np.full((steps, m), np.nan)
    events: list[dict[str, Any]] = []
    diag = _Diagnostics(1)
    every = np.array([0])

    def finish(k: int, status: str, reason: str) -> Rollout:
        events.append({"time": float(times[k]), "kind": status, "reason": reason})
        return Rollout(
            times[: k + 1],
            states[: k + 1],
            estimates[: k + 1],
            obs[: k + 1],
            actions[:k],
            status,
            reason,
            events,
            dict(info or {}) | diag.info(0),
        )

    k = 0
    try:
        world.reset()
        plan.reset(1)
        times[0], states[0], obs[0] = world.time, world.state(), world.observe()
        filt.reset(scenario.start[None], prior_cov)
        plan.attach(filt)
        estimates[0] = filt.update(None, obs[0][None], states[0][None])[0]
        diag.filter_step(system, filt, states[:1], estimates[:1], every)
    except Exception as exc:  # a world that cannot even start is a diverged rollout
        return finish(0, "diverged", f"initialisation failed: {type(exc).__name__}: {exc}")
    if world.collided() or not scenario.is_free(states[0]):
        return finish(0, "collision", "the start state is in collision")

    for k in range(steps):
        try:
            eta, t = estimates[k][None], float(times[k])
            if choose is None:
                u = np.asarray(plan.action(eta, t), dtype=float)[0]
            else:
                u = choose.pick(plan, eta, t, actions[k - 1][None] if k else None)[0]
            if not np.isfinite(u).all():
                return finish(k, "diverged", f"the plan returned a non-finite action {u}")
            diag.clipped += violations(u[None], system)
            u = np.clip(u, system.action_lower, system.action_upper)
            world.apply(u)
            actions[k] = u
            times[k + 1], states[k + 1], obs[k + 1] = world.time, world.state(), world.observe()
        except Exception as exc:
            return finish(k, "diverged", f"the world failed: {type(exc).__name__}: {exc}")
        why = world.diverged()
        if why is not None or not np.isfinite(states[k + 1]).all():
            return finish(k + 1, "diverged", why or "the state became non-finite")
        if world.collided():
            return finish(k + 1, "collision", "the robot touched an obstacle or a wall")
        if scenario.in_goal(states[k + 1]):
            return finish(k + 1, "goal", "reached the goal region")
        try:
            estimates[k + 1] = filt.update(u[None], obs[k + 1][None], states[k + 1][None])[0]
        except Exception as exc:
            return finish(k + 1, "diverged", f"the filter failed: {type(exc).__name__}: {exc}")
        if not np.isfinite(estimates[k + 1]).all():
            return finish(k + 1, "diverged", "the filter's estimate became non-finite")
        diag.filter_step(system, filt, states[k + 1 : k + 2], estimates[k + 1 : k + 2], every)
    return finish(steps, "timeout", f"the goal was not reached within {horizon:g} s")
