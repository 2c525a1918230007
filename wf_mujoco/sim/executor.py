"""The closed-loop executor (eqs. (13)–(14)) and the Rollout record.

Every control period: read y, update the filter η = κ(η, u_prev, y), ask the plan for
u = π(η), apply u for the period. A rollout ends on reaching the goal region, on a
collision, at the horizon, at a wall-time limit, or on divergence (non-finite values, a
failing simulator, filter or plan); each end is an event with its reason, never an
exception out of :func:`execute` or :func:`~wf_mujoco.sim.batch.execute_batch`.

There is one loop, :func:`_closed_loop`, over B worlds in lockstep (the batched interface
of :class:`~wf_mujoco.sim.batch.BatchedWorlds`, see :class:`Worlds`): the plan and the
filter are called once per period on all B rows. :func:`execute` runs one world as a
batch of one (:class:`_OneWorld`), :func:`~wf_mujoco.sim.batch.execute_batch` runs B
MuJoCo worlds; both therefore end rollouts by the same rules.

Exceptions (any ``Exception``; ``KeyboardInterrupt`` and other ``BaseException`` pass
through) end worlds, not the executor:

- the plan (``reset``, ``attach``, ``action``, a ``choose`` rule's pick) or the filter
  (``reset``, ``update``) raising in a batched call ends the loop's *every world that
  was active in that call* as ``diverged``, with a reason naming the part and the
  exception ("the plan raised ValueError: ..."). Plans and filters keep per-row state
  that a call may have advanced part way (a tracker's progress, a filter's means) and
  offer no way to call them on fewer rows, so neither a retry nor blaming one row can
  be done safely inside the loop. :func:`~wf_mujoco.sim.batch.execute_batch` therefore
  runs each world so ended again, alone, from its seed (a world's rollout does not
  depend on the others of its batch): the world that raises ends ``diverged`` with its
  reason, the others run to their own end. Worlds that ended earlier keep their
  records. Non-finite values in some rows only (NaN actions, NaN estimates) end only
  those rows;
- the simulator (``apply``, reading the state, observations, divergence or contacts)
  raising ends the worlds stepped in that period ("the simulator raised ...");
- a failure while starting (reset, first observation, first filter update) ends every
  world at time 0 ("initialisation failed: the filter raised ...");
- a covariance whose NEES cannot be computed (singular) makes that world's ``nees``
  NaN; the diagnostic never changes a rollout.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Iterator, Sequence
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.scenarios.loader import check_horizon
from wf_mujoco.sim.rollout_file import read_rollout_file

CHUNK = 1024
"""Control periods the trajectory arrays hold at first; they double as a rollout runs
on, so memory follows the periods run, not the horizon."""

_WALL_LIMIT: ContextVar[float | None] = ContextVar("wall_limit", default=None)


def check_wall_limit(seconds: object, *, name: str = "wall_limit") -> float | None:
    """``seconds`` as a float (finite, ≥ 0), None for no limit; else a one-line ConfigError."""
    if seconds is None:
        return None
    ok = isinstance(seconds, int | float) and not isinstance(seconds, bool)
    if not ok or not math.isfinite(seconds) or seconds < 0:
        raise ConfigError(f"{name} must be a finite number of seconds ≥ 0, got {seconds!r}")
    return float(seconds)


@contextlib.contextmanager
def wall_time_limit(seconds: float | None) -> Iterator[None]:
    """Within the block, :func:`execute` and :func:`~wf_mujoco.sim.batch.execute_batch`
    calls given no ``wall_limit`` of their own stop at ``seconds`` of wall time (status
    ``time-limit``), each call counted from its start. For callers that build rollouts
    through layers that do not pass a limit on (``wf-mujoco rollout --time-limit``)."""
    token = _WALL_LIMIT.set(check_wall_limit(seconds))
    try:
        yield
    finally:
        _WALL_LIMIT.reset(token)


def default_wall_limit(wall_limit: float | None) -> float | None:
    """``wall_limit`` if given (checked), else the one of an enclosing :func:`wall_time_limit`."""
    return _WALL_LIMIT.get() if wall_limit is None else check_wall_limit(wall_limit)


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


class Worlds(Protocol):
    """What the one loop needs: B worlds stepped together (a BatchedWorlds, or one world
    as a batch of one)."""

    scenario: Any
    nsim: int
    control_period: float
    observation_names: tuple[str, ...]
    time: float

    def reset(self) -> None: ...
    def observe(self) -> np.ndarray: ...
    def apply(self, u: np.ndarray, active: np.ndarray) -> None: ...
    def state(self) -> np.ndarray: ...
    def collided(self) -> np.ndarray: ...
    def diverged(self) -> list[str | None]: ...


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
            ``time-limit`` (stopped at the executor's wall-time limit).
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
        """Read a rollout written by :meth:`save`, checked: its arrays agree in length
        (times ``(T + 1,)``, states, estimates and observations ``(T + 1, ·)``, actions
        ``(T, m)``), times are finite and non-decreasing, actions finite, states finite
        unless the rollout diverged, and the status is known. Raises FileFormatError (one
        line naming the file and the field) otherwise."""
        return cls(**read_rollout_file(path))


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


class _Trajectories:
    """The loop's arrays for B worlds, NaN where not written, grown as the periods run.

    ``arrays``: times ``(B, K + 1)``, states and estimates ``(B, K + 1, n)``,
    observations ``(B, K + 1, p)``, actions ``(B, K, m)`` for ``K = capacity`` periods:
    :data:`CHUNK` at first (at most ``steps``), doubled by :meth:`grow` up to ``steps``.
    """

    def __init__(self, B: int, n: int, m: int, p: int, steps: int):
        self.steps = steps
        self.capacity = min(steps, CHUNK)
        self.arrays = tuple(
            np.full((B, self.capacity + extra, d), np.nan)
            for extra, d in ((1, 1), (1, n), (1, n), (1, p), (0, m))
        )
        self.arrays = (self.arrays[0][..., 0], *self.arrays[1:])

    def grow(self) -> tuple[np.ndarray, ...]:
        """The arrays with room for twice the periods (at most ``steps``), values kept."""
        capacity = min(self.steps, 2 * self.capacity)
        grown = []
        for a in self.arrays:
            b = np.full((a.shape[0], a.shape[1] + capacity - self.capacity, *a.shape[2:]), np.nan)
            b[:, : a.shape[1]] = a
            grown.append(b)
        self.capacity, self.arrays = capacity, tuple(grown)
        return self.arrays


class _Diagnostics:
    """Per-world counts the metrics need: clipped actions and the running NEES."""

    def __init__(self, batch: int):
        self.clipped = np.zeros(batch, dtype=int)
        self.nees_sum = np.zeros(batch)
        self.nees_count = np.zeros(batch, dtype=int)

    def filter_step(self, system, filt, x_true, estimate, rows) -> None:
        if getattr(filt, "covariance", None) is None:
            return
        x, est, cov = x_true[rows], estimate[rows], np.asarray(filt.covariance)[rows]
        try:
            value = nees(system, x, est, cov)
        except np.linalg.LinAlgError:
            # A singular covariance in some row: NaN there (NEES is per row, so the
            # others are recomputed alone), the rollouts go on.
            value = np.array([_nees_or_nan(system, x[j], est[j], cov[j]) for j in range(len(x))])
        self.nees_sum[rows] += value
        self.nees_count[rows] += 1

    def info(self, i: int) -> dict[str, Any]:
        mean = self.nees_sum[i] / self.nees_count[i] if self.nees_count[i] else math.nan
        return {"constraint_violations": int(self.clipped[i]), "nees": float(mean)}


def _nees_or_nan(system, x_true, estimate, cov) -> float:
    try:
        return float(nees(system, x_true[None], estimate[None], cov[None])[0])
    except np.linalg.LinAlgError:
        return math.nan


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _plan_info(plan, i: int) -> dict[str, Any]:
    """``{"plan_info": ...}`` of world ``i`` when the plan records something, else {}."""
    if not hasattr(plan, "rollout_info"):
        return {}
    try:
        got = json.loads(json.dumps(plan.rollout_info(i), default=_jsonable))
    except Exception as exc:  # the record of a rollout that ran is never lost to it
        return {"plan_info": {"error": _raised("the plan's rollout_info", exc)}}
    return {"plan_info": got} if got else {}


def _raised(part: str, exc: Exception) -> str:
    """``"the plan raised ValueError: ..."``: a reason naming what failed and how."""
    return f"{part} raised {type(exc).__name__}: {exc}"


class _OneWorld:
    """One world (a TrueWorld, a ModelWorld, ...) as a batch of one, for the one loop.

    ``apply(u (1, m), active (1,))`` steps the world when ``active[0]``; ``state()``,
    ``observe()`` add the batch axis, ``collided()`` is a ``(1,)`` array, ``diverged()``
    a one-item list. Every other attribute (``seeds``, ``nominal_noise``, ``world``,
    ``sample``, ...) is the world's own.
    """

    nsim = 1

    def __init__(self, world: World):
        self._world = world

    def __getattr__(self, name: str) -> Any:
        if name == "_world":  # not set yet (copy, pickle): no recursion
            raise AttributeError(name)
        return getattr(self._world, name)

    @property
    def time(self) -> float:
        return self._world.time

    def reset(self) -> None:
        self._world.reset()

    def observe(self) -> np.ndarray:
        return np.asarray(self._world.observe())[None]

    def state(self) -> np.ndarray:
        return np.asarray(self._world.state())[None]

    def apply(self, u: np.ndarray, active: np.ndarray) -> None:
        if active[0]:
            self._world.apply(u[0])

    def collided(self) -> np.ndarray:
        return np.array([bool(self._world.collided())])

    def diverged(self) -> list[str | None]:
        return [self._world.diverged()]


def execute(
    world: World,
    plan,
    filt,
    *,
    horizon: float | None = None,
    prior_cov: np.ndarray | None = None,
    info: dict[str, Any] | None = None,
    choose=None,
    wall_limit: float | None = None,
) -> Rollout:
    """Run ``plan`` with ``filt`` in ``world`` from its start until an ending event.

    The one loop of :func:`~wf_mujoco.sim.batch.execute_batch` on ``world`` as a batch of
    one, so the rules (and the numbers, for a TrueWorld and a BatchedWorlds of the same
    seed) are the same.

    Args:
        world: a reset-able world (see :class:`World`).
        plan: a Plan; called on ``(1, n)`` information states.
        filt: a Filter; reset to the scenario's nominal start (the plan's belief).
        horizon: the longest rollout [s]; the scenario's true-world horizon by default.
        prior_cov: the filter's prior covariance ``(n, n)``.
        info: metadata recorded with the rollout.
        choose: a :class:`~wf_mujoco.feedback.base.ProgressChoice`: pick among the plan's
            progress actions (Section III-C) instead of taking its single action.
        wall_limit: [s of wall time, finite, ≥ 0]: stop with status ``time-limit`` once
            exceeded (checked before each control period); default that of an enclosing
            :func:`wall_time_limit`, else none.

    Returns:
        The Rollout; an exception of the world, filter or plan ends it as ``diverged``
        with a reason naming what raised (see the module's docstring).

    Raises:
        ConfigError: ``horizon`` is not a finite number in [control_period, a day] of at
            most 1,000,000 periods (:func:`~wf_mujoco.scenarios.loader.check_horizon`), or
            ``wall_limit`` is not a finite number ≥ 0; raised before anything runs.
    """
    return _closed_loop(
        _OneWorld(world),
        plan,
        filt,
        horizon=horizon,
        prior_cov=prior_cov,
        info=None if info is None else [info],
        wall_limit=wall_limit,
        choose=choose,
    )[0][0]


def _closed_loop(
    worlds: Worlds,
    plan,
    filt,
    *,
    horizon: float | None,
    prior_cov: np.ndarray | None,
    info: Sequence[dict[str, Any]] | None,
    wall_limit: float | None,
    choose,
) -> tuple[list[Rollout], np.ndarray]:
    """The one closed loop of both executors: one Rollout per world of ``worlds``, and
    ``(B,)`` how many worlds ended on the exception that ended each (1 if none).

    The plan and the filter see all B rows each period (finished worlds keep their last
    values and are no longer stepped). Exceptions end worlds as the module's docstring
    says.
    """
    wall_limit = default_wall_limit(wall_limit)
    scenario = worlds.scenario
    system = scenario.system
    horizon = horizon if horizon is not None else scenario.true_world.horizon
    steps = check_horizon(horizon, worlds.control_period)
    deadline = None if wall_limit is None else time.perf_counter() + wall_limit
    B, n, m = worlds.nsim, system.state_dim, system.action_dim
    p = len(worlds.observation_names)
    traj = _Trajectories(B, n, m, p, steps)
    times, states, estimates, obs, actions = traj.arrays
    end: list[tuple[int, str, str] | None] = [None] * B
    diag = _Diagnostics(B)
    shared = np.ones(B, dtype=int)  # how many worlds ended with each world's exception

    def stop(rows, k: int, status: str, reason: str) -> None:
        for i in np.flatnonzero(rows) if np.ndim(rows) else [rows]:
            end[i] = (k, status, reason)

    def fail(rows: np.ndarray, k: int, reason: str) -> None:
        """End ``rows`` on an exception of a call they all were in."""
        shared[rows] = int(np.count_nonzero(rows))
        stop(rows, k, "diverged", reason)

    def running() -> np.ndarray:
        return np.array([e is None for e in end])

    part = "the simulator"
    try:
        worlds.reset()
        part = "the plan"
        plan.reset(B)
        part = "the simulator"
        times[:, 0], states[:, 0], obs[:, 0] = worlds.time, worlds.state(), worlds.observe()
        part = "the filter"
        filt.reset(np.tile(scenario.start, (B, 1)), prior_cov)
        part = "the plan"
        plan.attach(filt)
        part = "the filter"
        estimates[:, 0] = filt.update(None, obs[:, 0], states[:, 0])
        diag.filter_step(system, filt, states[:, 0], estimates[:, 0], np.arange(B))
        part = "the simulator"
        hit = worlds.collided()
    except Exception as exc:  # worlds that cannot even start are diverged rollouts
        fail(np.ones(B, dtype=bool), 0, f"initialisation failed: {_raised(part, exc)}")
    else:
        for i in range(B):
            if hit[i] or not scenario.is_free(states[i, 0]):
                stop(i, 0, "collision", "the start state is in collision")
    eta = estimates[:, 0].copy()  # each world's latest information state

    for k in range(steps):
        active = running()
        if not active.any():
            break
        if k == traj.capacity:
            times, states, estimates, obs, actions = traj.grow()
        if deadline is not None and time.perf_counter() > deadline:
            stop(active, k, "time-limit", f"stopped at the wall-time limit of {wall_limit:g} s")
            break
        t = float(worlds.time)
        try:
            if hasattr(plan, "set_active"):  # a Plan; duck-typed plans may lack it
                plan.set_active(active)
            if choose is None:
                u = np.asarray(plan.action(eta, t), dtype=float)
            else:
                u = np.asarray(choose.pick(plan, eta, t, actions[:, k - 1] if k else None))
        except Exception as exc:
            fail(active, k, _raised("the plan", exc))
            continue
        if u.shape != (B, m):
            stop(active, k, "diverged", f"the plan returned actions of shape {u.shape}, not {B, m}")
            continue
        bad = active & ~np.isfinite(u).all(axis=1)
        for i in np.flatnonzero(bad):
            stop(i, k, "diverged", f"the plan returned a non-finite action {u[i]}")
        active &= ~bad
        if not active.any():
            continue
        diag.clipped += active & violations(np.nan_to_num(u), system)
        u = np.clip(np.nan_to_num(u), system.action_lower, system.action_upper)
        try:
            worlds.apply(u, active)
            tk, x, y = worlds.time, worlds.state(), worlds.observe()
            why, hit = worlds.diverged(), worlds.collided()
        except Exception as exc:
            fail(active, k, _raised("the simulator", exc))
            continue
        actions[active, k] = u[active]
        times[active, k + 1], states[active, k + 1], obs[active, k + 1] = tk, x[active], y[active]
        finite = np.isfinite(x).all(axis=1)
        in_goal = np.zeros(B, dtype=bool)
        in_goal[finite] = scenario.in_goal(x[finite])
        for i in np.flatnonzero(active):
            if why[i] is not None or not finite[i]:
                stop(i, k + 1, "diverged", why[i] or "the state became non-finite")
            elif hit[i]:
                stop(i, k + 1, "collision", "the robot touched an obstacle or a wall")
            elif in_goal[i]:
                stop(i, k + 1, "goal", "reached the goal region")
        active &= running()
        if not active.any():
            continue
        try:
            # Finished worlds get stand-ins (their last reading); their rows are not read.
            est = filt.update(u, np.where(active[:, None], y, obs[:, k]), x)
        except Exception as exc:
            fail(active, k + 1, _raised("the filter", exc))
            continue
        est = np.asarray(est, dtype=float)
        if est.shape != (B, n):
            stop(active, k + 1, "diverged", f"the filter returned estimates of shape {est.shape}")
            continue
        for i in np.flatnonzero(active):
            if not np.isfinite(est[i]).all():
                stop(i, k + 1, "diverged", "the filter's estimate became non-finite")
            else:
                estimates[i, k + 1] = eta[i] = est[i]
        good = np.flatnonzero(active & np.isfinite(est).all(axis=1))
        diag.filter_step(system, filt, x, est, good)
    for i in range(B):
        if end[i] is None:
            end[i] = (steps, "timeout", f"the goal was not reached within {horizon:g} s")
    rollouts = []
    for i, (k, status, reason) in enumerate(end):
        record = (dict(info[i]) if info is not None else {}) | diag.info(i)
        record |= _plan_info(plan, i)
        rollouts.append(
            Rollout(
                times[i, : k + 1],
                states[i, : k + 1],
                estimates[i, : k + 1],
                obs[i, : k + 1],
                actions[i, :k],
                status,
                reason,
                [{"time": float(times[i, k]), "kind": status, "reason": reason}],
                record,
            )
        )
    return rollouts, shared
