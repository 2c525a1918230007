"""Predictive sampling on a MuJoCo model (Section III-C, dynamic replanning as feedback):
the receding-horizon plan of MuJoCo MPC's sampling planner, on the planner's own MuJoCo
model of the robot instead of the simplified f.

Every control period, per world: the plan's model (the scenario's robot as the planner
believes it, :func:`~wf_mujoco.sim.world.build_world_model` with no mismatch) is put in
the state the estimate η says (:meth:`SamplingMPC.initial_state`); K candidate action
sequences over the horizon — the previous best shifted by one control period, and K − 1
perturbations of it by Gaussian noise on P spline knots — are rolled out in one
``mujoco.rollout`` call for all worlds, each action held for a control period of
``substeps`` physics steps as :meth:`TrueWorld.apply <wf_mujoco.sim.world.TrueWorld.apply>`
holds it; each is scored by the shared :class:`~wf_mujoco.feedback.receding.HorizonCost`
toward the path reference plus a penalty per physics step in contact with an obstacle,
and the best one's first action is applied. The best, shifted, is the next period's
nominal.

The horizon is N intervals of Δt, Δt a whole number q of control periods (default one),
so a candidate is N q control periods; the cost's states are those at the interval ends
and its action term the mean of (u / s)ᵀ R (u / s) over each interval's periods (exact
for actions held per period).

What η does not say — the MuJoCo state's other parts (a car's speed, its wheels' steering
angles, a thruster's lagging force) — is, with ``hidden = "predicted"`` (the default), the
plan's own prediction of it: the best candidate's state one control period ahead, with
η's configuration written over it (a free body's pose moved rigidly in the plane, so its
velocity turns with it). ``hidden = "rest"`` starts every period at rest, as
:meth:`TrueWorld.reset <wf_mujoco.sim.world.TrueWorld.reset>` places a robot.

A world's actions depend on its own estimates alone: its perturbations are drawn from a
Generator seeded by (``seed``, the period's index, the bytes of η), and every candidate's
rollout starts from its full physics state with a zero warm start, whatever else shares
the call or the thread.
"""

from __future__ import annotations

from typing import Any

import mujoco
import mujoco.rollout
import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.receding import HorizonCost, RecedingHorizonPlan, action_scales

FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS
"""The state :func:`mujoco.rollout.rollout` reads and writes: time, qpos, qvel, act, ..."""

INTERPOLATIONS = ("zero", "linear")
"""How the knots' noise fills the control periods between them."""

HIDDEN = ("predicted", "rest")
"""Where the parts of the MuJoCo state that η does not give come from."""


def state_slice(model: mujoco.MjModel, component: int) -> slice:
    """Where ``component`` (``mjSTATE_QPOS``, ...) lies in ``model``'s full physics state
    vector: MuJoCo lays the components out in the order of their bits."""
    spec, bit = int(FULLPHYSICS), int(component)
    start = mujoco.mj_stateSize(model, spec & (bit - 1))
    return slice(start, start + mujoco.mj_stateSize(model, bit))


def knot_weights(periods: int, knots: int, interpolation: str) -> np.ndarray:
    """``W`` ``(periods, knots)``: the per-period values of a spline are ``W @ knots``.

    ``"zero"``: the horizon split in ``knots`` equal runs of periods, each holding its
    knot; ``"linear"``: knots at periods ``j (periods − 1) / (knots − 1)``, linear between.
    """
    i = np.arange(periods)
    w = np.zeros((periods, knots))
    if knots == 1:
        w[:] = 1.0
    elif interpolation == "zero":
        w[i, np.minimum(knots - 1, i * knots // periods)] = 1.0
    else:
        at = np.linspace(0.0, periods - 1.0, knots)
        for j in range(knots):
            w[:, j] = np.interp(i, at, np.eye(knots)[j])
    return w


def _whole(name: str, value: Any, low: int) -> int:
    number = isinstance(value, int | float | np.integer) and not isinstance(value, bool)
    if not number or not np.isfinite(value) or value != int(value) or value < low:
        raise ConfigError(f"{name}={value!r} is invalid; choose a whole number >= {low}")
    return int(value)


def _nonnegative(name: str, value: Any) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not np.isfinite(value) or value < 0:
        raise ConfigError(f"{name}={value!r} is invalid; choose a finite number >= 0")
    return float(value)


def _periods_of(dt: Any, period: float) -> int:
    """Δt as a whole number of control periods (ConfigError otherwise)."""
    ok = isinstance(dt, int | float) and not isinstance(dt, bool) and np.isfinite(dt)
    q = round(dt / period) if ok and dt > 0 else 0
    if q < 1 or abs(q * period - dt) > 1e-9 * max(1.0, dt):
        raise ConfigError(
            f"dt={dt!r} is invalid for sampling-mpc; choose a whole number of control "
            f"periods of {period:g} s (e.g. dt = {max(1, q) * period:g})"
        )
    return q


def _yaw(quat: np.ndarray) -> float:
    """Heading of the body x axis (rad) of MuJoCo quaternion (w, x, y, z)."""
    w, x, y, z = quat
    return float(np.arctan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z)))


class SamplingMPC(RecedingHorizonPlan):
    """Predictive sampling (MuJoCo MPC's sampling planner) on the planner's own MuJoCo
    model of the robot: K rolled-out candidates per period, the best one's first action.

    Args:
        scenario: the Scenario; its robot is compiled as the planner's model.
        samples: K, candidates per world and period (the previous best among them).
        horizon: N, intervals of the horizon.
        dt: Δt [s] of an interval, a whole number of control periods (default one).
        knots: P, spline knots of the noise over the horizon.
        interpolation: "zero" (each knot held) or "linear".
        noise: σ of the knots' noise, as a fraction of each action's scale
            (:func:`~wf_mujoco.feedback.receding.action_scales`).
        collision_weight: cost of each physics step in which the robot touches an
            obstacle (a contact sensor of the world model fires).
        seed: seeds the perturbations (with the period and η).
        nthread: threads of the rollouts (1: the calling thread).
        hidden: "predicted" or "rest" (see the module's docstring).
        reference, speed: the base's reference (:class:`RecedingHorizonPlan`).
        action_weight, terminal_weight: the :class:`HorizonCost`'s, unless ``cost``.
            R is a tenth of the cost's default: over a horizon of half a second the
            tracking error a lag builds is small, and at R = 0.1 the cheapest plan for
            a robot whose cruise speed is well inside its bounds (the differential
            drive: 0.21 m/s at 60 % of its wheel speed) is to trail the reference at
            about 60 % of its speed.
        cost: a :class:`HorizonCost` to use instead.

    Attributes:
        world: the planner's :class:`~wf_mujoco.sim.world.WorldModel` (nominal).
        periods: control periods of a candidate, N q.
        steps: physics steps of a candidate, ``periods × substeps``.
    """

    name = "sampling-mpc"

    def __init__(
        self,
        scenario,
        *,
        samples: int = 8,
        horizon: int = 10,
        dt: float | None = None,
        knots: int = 3,
        interpolation: str = "linear",
        noise: float = 0.15,
        collision_weight: float = 1.0,
        seed: int = 0,
        nthread: int = 1,
        hidden: str = "predicted",
        reference: str = "path",
        speed: float | None = None,
        action_weight: float = 0.01,
        terminal_weight: float = 5.0,
        cost: HorizonCost | None = None,
    ):
        from wf_mujoco.sim.world import build_world_model

        self.samples = _whole("samples", samples, 1)
        n_int = _whole("horizon", horizon, 1)
        period = float(scenario.true_world.control_period)
        self.period_ratio = 1 if dt is None else _periods_of(dt, period)
        self.periods = n_int * self.period_ratio
        self.knots = _whole("knots", knots, 1)
        if self.knots > self.periods:
            raise ConfigError(
                f"knots={knots} exceeds the horizon's {self.periods} control periods; "
                f"choose knots <= {self.periods}"
            )
        if interpolation not in INTERPOLATIONS:
            raise ConfigError(
                f"interpolation={interpolation!r} is unknown; choose one of {INTERPOLATIONS}"
            )
        if hidden not in HIDDEN:
            raise ConfigError(f"hidden={hidden!r} is unknown; choose one of {HIDDEN}")
        self.noise = _nonnegative("noise", noise)
        self.collision_weight = _nonnegative("collision_weight", collision_weight)
        self.seed = _whole("seed", seed, 0)
        self.nthread = _whole("nthread", nthread, 1)
        self.interpolation, self.hidden = interpolation, hidden
        if cost is None:
            cost = HorizonCost(
                scenario.system, action_weight=action_weight, terminal_weight=terminal_weight
            )
        super().__init__(
            scenario,
            horizon=n_int,
            dt=self.period_ratio * period,
            reference=reference,
            speed=speed,
            cost=cost,
        )
        self.world = build_world_model(scenario)
        self.model, self.adapter = self.world.model, self.world.adapter
        self.substeps = int(self.world.substeps)
        self.steps = self.periods * self.substeps
        m = self.model
        self._nstate = mujoco.mj_stateSize(m, FULLPHYSICS)
        self._time = state_slice(m, mujoco.mjtState.mjSTATE_TIME)
        self._qs = state_slice(m, mujoco.mjtState.mjSTATE_QPOS)
        self._vs = state_slice(m, mujoco.mjtState.mjSTATE_QVEL)
        data = mujoco.MjData(m)
        mujoco.mj_resetData(m, data)
        self._state0 = np.empty(self._nstate)
        mujoco.mj_getState(m, data, self._state0, FULLPHYSICS)
        self._q_from_x, self._v_from_x = self._probe_masks()
        free = np.flatnonzero(m.jnt_type == mujoco.mjtJoint.mjJNT_FREE)
        self._free = [(int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])) for j in free]
        self._weights = knot_weights(self.periods, self.knots, interpolation)
        self._sigma = self.noise * action_scales(self.system)
        self._lo, self._hi = self.system.action_lower, self.system.action_upper
        self._rest_u = np.clip(np.zeros(self.system.action_dim), self._lo, self._hi)
        self._hit = np.asarray(self.world.hit_adr, dtype=int)
        self._pool: mujoco.rollout.Rollout | None = None
        self._datas: list[mujoco.MjData] = []
        self._buffers: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------ Plan protocol

    def reset(self, batch: int = 1) -> None:
        super().reset(batch)
        self._hidden: list[np.ndarray | None] = [None] * batch
        self._costs: list[list[float | None]] = [[] for _ in range(batch)]

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        """Actions ``(B, m)``: every active world's candidates in one rollout call."""
        eta = np.atleast_2d(np.asarray(eta, dtype=float))
        if len(eta) != len(self._progress):
            self.reset(len(eta))
        out = self._u.copy()
        rows = np.flatnonzero(self._active[: len(eta)])
        if len(rows):
            refs = np.stack([self.horizon_reference(b, eta[b]) for b in rows])
            for b, (u, status, ok) in zip(rows, self._plan(rows, eta[rows], refs, t), strict=True):
                self._statuses[b].append(status)
                if not ok:
                    self._fallbacks[b] += 1
                out[b] = self._u[b] = u
        return out

    def rollout_info(self, i: int) -> dict[str, Any]:
        """The base's counts and statuses, plus ``samples`` (K), ``physics_steps`` (of
        all candidates), ``costs`` (the chosen candidate's J each period, None where not
        finite) and ``mean_cost`` (over the finite ones; None if none)."""
        info = super().rollout_info(i)
        info["samples"] = self.samples
        info["physics_steps"] = info["solves"] * self.samples * self.steps
        info["costs"] = list(self._costs[i])
        finite = [c for c in self._costs[i] if c is not None]
        info["mean_cost"] = float(np.mean(finite)) if finite else None
        return info

    def _solve(
        self, b: int, x: np.ndarray, refs: np.ndarray, t: float
    ) -> tuple[np.ndarray, str, bool]:
        return self._plan(np.array([b]), x[None], refs[None], t)[0]

    # ------------------------------------------------------------------ public

    def warm_start(self, actions: np.ndarray, worlds: list[int] | None = None) -> None:
        """Make ``actions`` ``(T, m)`` (clipped; cut or held to the horizon's periods) the
        nominal of the next period of ``worlds`` (default all), as if it were the
        previous best shifted."""
        u = np.clip(np.atleast_2d(np.asarray(actions, dtype=float)), self._lo, self._hi)
        if u.shape[1:] != (self.system.action_dim,) or not len(u):
            raise ConfigError(
                f"warm_start needs actions of shape (T, {self.system.action_dim}), "
                f"got {np.shape(actions)}"
            )
        idx = np.minimum(np.arange(self.periods), len(u) - 1)
        for b in range(len(self._last)) if worlds is None else worlds:
            self._last[b] = u[idx].copy()

    def initial_state(self, x: np.ndarray, b: int | None = None, t: float = 0.0) -> np.ndarray:
        """The full physics state ``(nstate,)`` the candidates of world ``b`` start from
        for estimate ``x`` ``(n,)`` at time ``t``: at rest (no prediction yet, ``b``
        None, or ``hidden = "rest"``) or the plan's prediction with ``x`` written in."""
        prev = None if b is None or self.hidden == "rest" else self._hidden[b]
        s = (self._state0 if prev is None else prev).copy()
        q, v = s[self._qs], s[self._vs]  # views into s
        keep_q, keep_v = q.copy(), v.copy()
        self.adapter.set_state(q[None], v[None], np.asarray(x, dtype=float)[None])
        if prev is not None:
            given_q = q.copy()
            q[~self._q_from_x] = keep_q[~self._q_from_x]
            v[~self._v_from_x] = keep_v[~self._v_from_x]
            for qa, da in self._free:
                if self._q_from_x[qa + 3 : qa + 7].any():
                    # η's heading: turn the predicted body (tilt, velocity) about z onto it.
                    turn = _yaw(given_q[qa + 3 : qa + 7]) - _yaw(keep_q[qa + 3 : qa + 7])
                    rz = np.array([np.cos(turn / 2), 0.0, 0.0, np.sin(turn / 2)])
                    mujoco.mju_mulQuat(q[qa + 3 : qa + 7], rz, keep_q[qa + 3 : qa + 7])
                    if not self._v_from_x[da : da + 2].any():
                        c, sn = np.cos(turn), np.sin(turn)
                        vx, vy = keep_v[da], keep_v[da + 1]
                        v[da], v[da + 1] = c * vx - sn * vy, sn * vx + c * vy
            mujoco.mj_normalizeQuat(self.model, q)
        s[self._time] = t
        return s

    def candidates(self, b: int, x: np.ndarray) -> np.ndarray:
        """The K action sequences ``(K, periods, m)`` of world ``b`` at its next period
        from estimate ``x``: the nominal first, then its perturbations, clipped."""
        nominal = self._last[b]
        if nominal is None:
            nominal = np.tile(self._rest_u, (self.periods, 1))
        out = np.empty((self.samples, self.periods, self.system.action_dim))
        out[0] = nominal
        if self.samples > 1:
            rng = self._rng(len(self._statuses[b]), x)
            eps = rng.standard_normal((self.samples - 1, self.knots, self.system.action_dim))
            out[1:] = nominal + np.einsum("hp,kpm->khm", self._weights, eps * self._sigma)
        return np.clip(out, self._lo, self._hi, out=out)

    def predict(self, initial: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roll out ``actions`` ``(R, periods', m)`` (each held for a control period) from
        full physics states ``initial`` ``(R, nstate)``; returns the states
        ``(R, periods' × substeps, nstate)`` and sensordata ``(R, ·, nsensordata)`` after
        every physics step (views of reused buffers, valid until the next call)."""
        actions = np.asarray(actions, dtype=float)
        r, p, m = actions.shape
        ctrl = self.adapter.ctrl(actions.reshape(r * p, m)).reshape(r, p, 1, -1)
        nu, steps = ctrl.shape[-1], p * self.substeps
        control = self._buffer("control", (r, steps, nu))
        control.reshape(r, p, self.substeps, nu)[:] = ctrl
        state = self._buffer("state", (r, steps, self._nstate))
        sensordata = self._buffer("sensordata", (r, steps, self.model.nsensordata))
        pool, datas = self._runner()
        state, sensordata = pool.rollout(
            self.model,
            datas,
            np.ascontiguousarray(initial, dtype=float),
            control,
            state=state,
            sensordata=sensordata,
        )
        return state, sensordata

    def close(self) -> None:
        """Stop the rollout threads (started again by the next call)."""
        if self._pool is not None:
            self._pool.close()
        self._pool, self._datas = None, []

    def __enter__(self) -> SamplingMPC:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---------------------------------------------------------------- helpers

    def _plan(
        self, rows: np.ndarray, eta: np.ndarray, refs: np.ndarray, t: float
    ) -> list[tuple[np.ndarray, str, bool]]:
        """``(u, status, ok)`` of every world in ``rows`` (estimates ``eta`` ``(b, n)``,
        references ``(b, N + 1, n)``), from one rollout of all their candidates."""
        k, sub, q = self.samples, self.substeps, self.period_ratio
        init = np.stack([self.initial_state(x, b, t) for b, x in zip(rows, eta, strict=True)])
        cand = np.concatenate([self.candidates(b, x) for b, x in zip(rows, eta, strict=True)])
        states, sensordata = self.predict(np.repeat(init, k, axis=0), cand)
        r, n, m = len(cand), self.horizon, self.system.action_dim
        ends = states[:, q * sub - 1 :: q * sub]  # (R, N, nstate): the intervals' ends
        xs = np.empty((r, n + 1, self.system.state_dim))
        xs[:, 0] = np.repeat(eta, k, axis=0)
        xs[:, 1:] = self.adapter.get_state(ends[..., self._qs], ends[..., self._vs])
        u_rms = np.sqrt((cand.reshape(r, n, q, m) ** 2).mean(axis=2))
        cost = self.cost.total(xs, u_rms, np.repeat(refs, k, axis=0), self.dt)
        hits = (sensordata[:, :, self._hit] > 0).any(axis=2).sum(axis=1)
        cost = np.where(np.isfinite(cost), cost + self.collision_weight * hits, np.inf)
        out = []
        for j, b in enumerate(rows):
            cj, hj = cost[j * k : (j + 1) * k], hits[j * k : (j + 1) * k]
            c, ok = 0, False
            if (hj > 0).all():
                status = "all-colliding"
            elif not np.isfinite(cj.min()):
                status = "non-finite"
            else:
                c, ok = int(np.argmin(cj)), True
                status = "best:previous" if c == 0 else "best:sampled"
            best = cand[j * k + c]
            self._costs[b].append(float(cj[c]) if np.isfinite(cj[c]) else None)
            self._last[b] = np.concatenate([best[1:], best[-1:]])
            if self.hidden == "predicted":
                self._hidden[b] = states[j * k + c, sub - 1].copy()
            out.append((best[0].copy(), status, ok))
        return out

    def _rng(self, period: int, x: np.ndarray) -> np.random.Generator:
        words = np.frombuffer(np.ascontiguousarray(x, dtype=np.float64).tobytes(), np.uint32)
        return np.random.default_rng(np.random.SeedSequence([self.seed, period, *words.tolist()]))

    def _probe_masks(self) -> tuple[np.ndarray, np.ndarray]:
        """Which qpos and qvel entries the adapter sets from x: those that differ when
        it places the robot at a few different states."""
        system = self.system
        rng = np.random.default_rng(0)
        start = np.asarray(self.scenario.start, dtype=float)
        probes = system.wrap(start + rng.uniform(-0.3, 0.3, (4, system.state_dim)))
        probes[0] = start
        q = np.tile(self._state0[self._qs], (len(probes), 1))
        v = np.tile(self._state0[self._vs], (len(probes), 1))
        self.adapter.set_state(q, v, probes)
        return np.ptp(q, axis=0) > 0, np.ptp(v, axis=0) > 0

    def _runner(self) -> tuple[mujoco.rollout.Rollout, list[mujoco.MjData]]:
        if self._pool is None:
            threads = 0 if self.nthread == 1 else self.nthread
            self._pool = mujoco.rollout.Rollout(nthread=threads)
            self._datas = [mujoco.MjData(self.model) for _ in range(self.nthread)]
        return self._pool, self._datas

    def _buffer(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        """A C-contiguous ``shape`` view of a reused array, grown when too small."""
        size = int(np.prod(shape))
        buf = self._buffers.get(name)
        if buf is None or buf.size < size:
            buf = self._buffers[name] = np.empty(size)
        return buf[:size].reshape(shape)
