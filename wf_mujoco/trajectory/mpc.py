"""Nonlinear model predictive control on f (Section III-C: re-planning as feedback).

Every control period, per world, :class:`NonlinearMPC` solves one nonlinear program by
direct multiple shooting (CasADi, ipopt) over N intervals of Δt from the estimate x̂:

- nodes X_0..X_N and actions U_0..U_{N−1} (each held over its interval, within the
  action bounds); X_0 = x̂ and X_{k+1} = RK4(X_k, U_k, Δt) with ``substeps`` substeps
  (exact for the double integrator and the lander: their states are quadratic in time
  under a constant action);
- the cost of :class:`~wf_mujoco.feedback.receding.HorizonCost` toward the reference of
  :class:`~wf_mujoco.feedback.receding.RecedingHorizonPlan` (:func:`horizon_cost_casadi`),
  plus ``soft_weight`` Σ (s + s²) over the slacks below;
- at the nodes 1..N, the distance rows of trajectory optimisation
  (:func:`~wf_mujoco.trajectory.trajopt.obstacle_constraints`: the robot's cover discs
  (:func:`~wf_mujoco.trajectory.smoothing.body_discs`), disc obstacles exactly, convex
  pieces through the conservative smooth max, the workspace shrunk, all grown by
  ``margin``) and the finite state bounds (speed limits), each made soft, c + s ≥ 0 with
  its own slack s ≥ 0: a state pushed inside a margin, or an obstacle, by a disturbance
  never makes the program infeasible, it only costs. Disc rows, |c − c_o|² − R² ≥ 0,
  are divided by 2R so that every clearance and slack reads in metres (m/s for speeds).

Three choices on top of trajopt's geometry, each needed by a built-in scenario:

- the pieces' sharp corners are bevelled (``obstacle_data(bevel=True)``): without,
  the mitres of the bug trap's 45° piece corners reach 2.6 ρ out and close the way
  under the trap that the reference path takes (the puck stops there for good);
- ``sharpness`` β = 60 /m (trajopt's 20): the smooth max costs up to log(V)/β of extra
  clearance, 0.10 m at β = 20 for a bevelled box, which shuts the maze's 0.55 m gap by
  its pillar to the 0.4 m robot;
- a body that never turns (the lander) keeps its exact rectangle
  (``obstacle_data(rectangle=...)``, Minkowski sums, as smoothing does): its cover
  disc (0.64 m) cannot come down to canyon-landing's goal, 0.1 m above the pad.

The program is built once per plan with x̂ and the reference as parameters; the plan
applies U_0 (clipped to the bounds). Warm start: the previous accepted solution (primal
and dual), shifted by the time τ elapsed since it was computed, σ = τ / Δt intervals.
A control period may be shorter than Δt (0.05 s against 0.1 s on the built-ins): every
period is solved, and a fractional σ interpolates every node's values linearly (the
actions too: the mean of the old piecewise-constant action over the new interval).
Past the end the last interval is repeated: the states by one more step of f under the
last action, the rest by the last column. Then it is re-anchored on x̂: angles moved by
whole turns to x̂'s branch, X_0 := x̂ and the difference tapered to zero over the
horizon, slacks raised where the moved states need them. The first solve of a world
starts cold from a rollout of f from x̂ under the reference's implied actions (least
squares of f(r_k, u) against the reference's finite differences), not from rest: a car
at rest cannot steer (∂f/∂φ = 0) and a lander at rest falls. A kinematic robot at rest short of
the goal can be at the program's optimum (measured on open-field: a car stopped 3 m
before its goal for the last 20 s of its rollout, because the path's last corner is
sharper than it turns): then the horizon's reference is moved on by one point each
period, as a time-indexed reference would be, until moving costs less than waiting
(``stalls`` in the rollout info counts those periods).

A failed solve (ipopt's status not a success, a non-finite point, or a constraint
violated beyond ipopt's ``constr_viol_tol``, 1e-4) is not applied: the plan falls back
to the last accepted solution's action at the elapsed time (before any, the first
guess's action), the base class counts it, and the next period warm-starts from that
accepted solution again.

Solver: ipopt (MUMPS, exact Hessian of the SX graph), ``tol`` 1e-4, at most 100
iterations; warm solves with ``warm_start_init_point``, μ_0 = 1e-4, bound pushes 1e-6
and the adaptive barrier update. Measured in MuJoCo closed loops
(``scripts/bench_mpc.py --sections nmpc-options``), in ipopt iterations per solve:
the warm start (a cold start every period takes 4–5× the iterations), the adaptive μ
(monotone: 1.4–1.8×) and the tolerance (1e-6: up to 1.4×) matter; a limited-memory
Hessian takes 4–6×; the other linear solvers are absent (MA27) or 3× slower per
iteration (SPRAL); sqpmethod with qrqp did not converge; fatrop without its structure
detection is 18× slower.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.receding import HorizonCost, RecedingHorizonPlan
from wf_mujoco.trajectory.smoothing import BodyDiscs, body_discs
from wf_mujoco.trajectory.trajopt import obstacle_constraints, obstacle_data

__all__ = ["NonlinearMPC", "horizon_cost_casadi"]

TWO_PI = 2.0 * math.pi


def horizon_cost_casadi(cost: HorizonCost, xs, us, refs, dt: float):
    """J of :meth:`HorizonCost.total` as a CasADi expression.

    Args:
        cost: the HorizonCost (its weights, action scales and angle components).
        xs: ``(n, N + 1)`` node states, one column per node (SX, MX or DM).
        us: ``(m, N)`` actions.
        refs: ``(n, N + 1)`` references.
        dt: Δt [s].
    """
    n = xs.shape[0]
    d = xs - refs
    rows = [2.0 * ca.sin(0.5 * d[i, :]) if cost.angles[i] else d[i, :] for i in range(n)]
    e = ca.vertcat(*rows)
    e2 = e * e
    v = us / ca.repmat(ca.DM(cost.u_scale), 1, us.shape[1])
    run = ca.sum2(ca.mtimes(ca.DM(cost.q).T, e2[:, :-1])) + ca.sum2(
        ca.mtimes(ca.DM(cost.r).T, v * v)
    )
    return dt * run + ca.mtimes(ca.DM(cost.qf).T, e2[:, -1])


@dataclass
class _Solution:
    """A world's accepted solution: columns per node, and when it started [s]."""

    xs: np.ndarray  # (n, N + 1)
    us: np.ndarray  # (m, N)
    ss: np.ndarray  # (r, N)
    lam: tuple[np.ndarray, ...]  # the same blocks for lam_x (X, U, S), lam_g (dyn, soft)
    t: float


class NonlinearMPC(RecedingHorizonPlan):
    """Nonlinear MPC on f: multiple shooting re-solved by ipopt every period, warm-started.

    For the cars (simple, Dubins, Reeds–Shepp), the differential drive, the double
    integrator and the lander; the lander's on/off thrusters are relaxed to throttles in
    [0, 1] (its action bounds), recorded as ``"relaxed": true`` in the rollout's plan
    info. Cars with trailers are refused.

    Args:
        scenario: the Scenario.
        horizon: N intervals.
        dt: Δt [s] of an interval.
        substeps: RK4 substeps per interval.
        reference: "path" or "goal" (see :class:`RecedingHorizonPlan`).
        speed: the reference's speed [m/s] (default the cruise speed).
        state_weight, action_weight, terminal_weight: :class:`HorizonCost`'s weights.
        cost: a HorizonCost instead of those weights.
        margin: clearance [m] added to the robot's cover discs.
        soft_weight: w of the slack penalty w Σ (s + s²).
        sharpness: β [1/m] of the convex pieces' smooth max.
        tolerance: ipopt's ``tol``.
        max_iter: ipopt's ``max_iter`` per solve.
        ipopt_options: more ``ipopt.*`` options (both the cold and the warm solver).

    Rollout info, beyond the base class's solves, fallbacks and ipopt statuses:
    ``iterations`` (ipopt's, in all) and ``max_iterations`` (of one solve),
    ``max_slack`` (the largest slack of an accepted solve, m or m/s, to 1 µm),
    ``softened`` (accepted solves with a slack above 1e-4) and, for the lander,
    ``relaxed``. No wall times: the record must not depend on the machine.

    Attributes:
        solve_times: per world, the wall time [s] of every solve (for benchmarks; not
            in the rollout info, which must not depend on the machine).
        solve_cpu_times: the same in CPU seconds of the process (a loaded machine
            inflates wall times more than these).
        build_time: seconds spent building the program and its two solvers.
    """

    name = "mpc"

    def __init__(
        self,
        scenario,
        *,
        horizon: int = 20,
        dt: float = 0.1,
        substeps: int = 1,
        reference: str = "path",
        speed: float | None = None,
        state_weight: float | None = None,
        action_weight: float = 0.1,
        terminal_weight: float = 5.0,
        cost: HorizonCost | None = None,
        margin: float = 0.05,
        soft_weight: float = 1e3,
        sharpness: float = 60.0,
        tolerance: float = 1e-4,
        max_iter: int = 100,
        ipopt_options: dict | None = None,
    ):
        t0 = time.perf_counter()
        system = scenario.system
        if "trailers" in system.tags:
            raise ConfigError(
                f"plan 'mpc' cannot drive {system.name!r} (trailers); use 'tracker' or "
                "'pipeline' for cars with trailers"
            )
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ConfigError(f"substeps={substeps!r} is invalid; choose an integer >= 1")
        if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
            raise ConfigError(f"max_iter={max_iter!r} is invalid; choose an integer >= 1")
        for key, value in (
            ("margin", margin),
            ("soft_weight", soft_weight),
            ("sharpness", sharpness),
            ("tolerance", tolerance),
        ):
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if not ok or not math.isfinite(value) or value < 0 or (key != "margin" and value == 0):
                above = ">= 0" if key == "margin" else "> 0"
                raise ConfigError(f"{key}={value!r} is invalid; choose a finite {key} {above}")
        if ipopt_options is not None and not isinstance(ipopt_options, dict):
            raise ConfigError(f"ipopt_options={ipopt_options!r} is invalid; give a table")
        if cost is None:
            cost = HorizonCost(
                system,
                state_weight=state_weight,
                action_weight=action_weight,
                terminal_weight=terminal_weight,
            )
        self.substeps = int(substeps)
        self.margin, self.soft_weight = float(margin), float(soft_weight)
        self.sharpness, self.tolerance = float(sharpness), float(tolerance)
        self.accept = float((ipopt_options or {}).get("constr_viol_tol", 1e-4))
        self.relaxed = "thrusters" in system.tags
        super().__init__(
            scenario, horizon=horizon, dt=dt, reference=reference, speed=speed, cost=cost
        )
        self._angles = np.array(system.angle_indices, dtype=int)
        self._build()
        base = {
            "expand": True,
            "print_time": False,
            "error_on_fail": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": self.tolerance,
            "ipopt.max_iter": int(max_iter),
        }
        base |= {f"ipopt.{k}": v for k, v in (ipopt_options or {}).items()}
        warm = base | {
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_strategy": "adaptive",
            "ipopt.mu_init": 1e-4,
            "ipopt.warm_start_bound_push": 1e-6,
            "ipopt.warm_start_slack_bound_push": 1e-6,
            "ipopt.warm_start_mult_bound_push": 1e-6,
        }
        warm |= {f"ipopt.{k}": v for k, v in (ipopt_options or {}).items()}
        self._warm_options = warm
        try:
            self._cold = ca.nlpsol("mpc_cold", "ipopt", self._nlp, base)
            self._warm = ca.nlpsol("mpc_warm", "ipopt", self._nlp, warm)
        except RuntimeError as exc:
            lines = [ln for ln in str(exc).splitlines() if ln.strip()]
            raise ConfigError(
                f"ipopt_options={ipopt_options!r} were refused ({lines[-1] if lines else exc}); "
                "give ipopt option names without the 'ipopt.' prefix"
            ) from None
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ building

    def _build(self) -> None:
        sc, sys_, big_n = self.scenario, self.system, self.horizon
        n, m = sys_.state_dim, sys_.action_dim
        xs = ca.SX.sym("X", n, big_n + 1)
        us = ca.SX.sym("U", m, big_n)
        par = ca.SX.sym("p", n * (big_n + 2))
        x0 = par[:n]
        refs = ca.reshape(par[n:], n, big_n + 1)
        step = sys_.discrete_casadi(self.dt, self.substeps)
        nxt = step.map(big_n)(xs[:, :-1], us)
        dyn = ca.horzcat(xs[:, 0] - x0, xs[:, 1:] - nxt)  # (n, N + 1): node k's rows

        cover, bounds = body_discs(sc), sc.workspace.bounds
        rectangle = None
        if cover.half_extents is not None:  # a body that never turns: its exact rectangle
            hx, hy = cover.half_extents
            off = float(cover.offsets[0])
            rectangle = (hx, hy, off)
            xmin, ymin, xmax, ymax = bounds
            bounds = (xmin + hx - off, ymin + hy, xmax - hx - off, ymax - hy)
            cover = BodyDiscs(np.zeros(1), 0.0, False)
        discs, pieces = obstacle_data(sc.workspace.obstacles, bevel=True, rectangle=rectangle)
        rows = obstacle_constraints(
            sys_,
            xs[:, 1:],
            cover,
            discs,
            pieces,
            margin=self.margin,
            sharpness=self.sharpness,
            bounds=bounds,
        )
        # The disc rows come first, |c − c_o|² − R² ≥ 0 per cover disc: divided by 2R
        # they read in metres near the boundary, like the others (and their slacks).
        rho = cover.radius + self.margin
        scales = [2.0 * (r + rho) for *_, r in discs for _ in cover.offsets]
        rows = [
            (expr / scales[j], lo, hi) if j < len(scales) and scales[j] > 0 else (expr, lo, hi)
            for j, (expr, lo, hi) in enumerate(rows)
        ]
        clear = []  # clearances c ≥ 0, (1, N) each
        for expr, lo, hi in rows:
            if math.isfinite(lo):
                clear.append(expr - lo)
            if math.isfinite(hi):
                clear.append(hi - expr)
        for i in range(n):
            if i in sys_.angle_indices:
                continue
            if math.isfinite(sys_.state_lower[i]):
                clear.append(xs[i, 1:] - float(sys_.state_lower[i]))
            if math.isfinite(sys_.state_upper[i]):
                clear.append(float(sys_.state_upper[i]) - xs[i, 1:])
        r = len(clear)
        c = ca.vertcat(*clear) if r else ca.SX(0, big_n)
        ss = ca.SX.sym("S", r, big_n)
        soft = c + ss  # (r, N): node k + 1's rows in column k

        cost = horizon_cost_casadi(self.cost, xs, us, refs, self.dt)
        cost += self.soft_weight * (ca.sum1(ca.vec(ss)) + ca.sumsqr(ss)) if r else 0
        w = ca.vertcat(ca.vec(xs), ca.vec(us), ca.vec(ss))
        g = ca.vertcat(ca.vec(dyn), ca.vec(soft))
        self._nlp = {"x": w, "p": par, "f": cost, "g": g}
        self._clearance = ca.Function("clearance", [xs], [c])
        self._r = r
        self._sizes = ((n, big_n + 1), (m, big_n), (r, big_n))  # blocks of w
        self._gsizes = ((n, big_n + 1), (r, big_n))  # blocks of g
        self._lbx = np.concatenate(
            [
                np.full(n * (big_n + 1), -np.inf),
                np.tile(sys_.action_lower, big_n),
                np.zeros(r * big_n),
            ]
        )
        self._ubx = np.concatenate(
            [
                np.full(n * (big_n + 1), np.inf),
                np.tile(sys_.action_upper, big_n),
                np.full(r * big_n, np.inf),
            ]
        )
        self._lbg = np.zeros(n * (big_n + 1) + r * big_n)
        self._ubg = np.concatenate([np.zeros(n * (big_n + 1)), np.full(r * big_n, np.inf)])

    # ---------------------------------------------------------- Plan protocol

    def reset(self, batch: int = 1) -> None:
        super().reset(batch)
        self.solve_times: list[list[float]] = [[] for _ in range(batch)]
        self.solve_cpu_times: list[list[float]] = [[] for _ in range(batch)]
        self._iterations: list[list[int]] = [[] for _ in range(batch)]
        self._max_slack = np.zeros(batch)
        self._softened = np.zeros(batch, dtype=int)
        self._stalls = np.zeros(batch, dtype=int)

    def rollout_info(self, i: int) -> dict[str, Any]:
        info = super().rollout_info(i)
        iters = self._iterations[i]
        info |= {
            "iterations": int(sum(iters)),
            "max_iterations": int(max(iters, default=0)),
            # to the micrometre: interior-point residues (1e-8) are not a softened row
            "max_slack": round(float(self._max_slack[i]), 6),
            "softened": int(self._softened[i]),
            "stalls": int(self._stalls[i]),
        }
        if self.relaxed:
            info["relaxed"] = True
        return info

    def _solve(
        self, b: int, x: np.ndarray, refs: np.ndarray, t: float
    ) -> tuple[np.ndarray, str, bool]:
        last = self._last[b]
        p = np.concatenate([x, refs.ravel()])
        if last is None:
            guess = self._first_guess(x, refs, t)
            solver = self._cold
        else:
            guess = self._shifted(last, (t - last.t) / self.dt, x)
            solver = self._warm
        w0 = np.concatenate([a.T.ravel() for a in (guess.xs, guess.us, guess.ss)])
        lam_x0 = np.concatenate([a.T.ravel() for a in guess.lam[:3]])
        lam_g0 = np.concatenate([a.T.ravel() for a in guess.lam[3:]])
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            sol = solver(
                x0=w0,
                p=p,
                lbx=self._lbx,
                ubx=self._ubx,
                lbg=self._lbg,
                ubg=self._ubg,
                lam_x0=lam_x0,
                lam_g0=lam_g0,
            )
        except RuntimeError as exc:
            self._timed(b, t0, c0)
            self._iterations[b].append(0)
            return self._fallback(b, guess, t), f"solver-error: {str(exc).splitlines()[0]}", False
        self._timed(b, t0, c0)
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        self._iterations[b].append(int(stats.get("iter_count", 0)))
        w = np.asarray(sol["x"]).ravel()
        gv = np.asarray(sol["g"]).ravel()
        finite = bool(np.isfinite(w).all() and np.isfinite(gv).all())
        viol = max(
            float(np.max(np.maximum(self._lbg - gv, gv - self._ubg), initial=0.0)),
            float(np.max(np.maximum(self._lbx - w, w - self._ubx), initial=0.0)),
        )
        ok = bool(stats.get("success", False)) and finite and viol <= self.accept
        if not ok:
            return self._fallback(b, guess, t), status, False
        if self._stalled(w, x):
            # At rest short of the goal, the horizon's reference ahead can cost more to
            # reach (round a corner sharper than the robot turns) than to wait for: move
            # the reference on by one point a period, as a time-indexed one would.
            self._progress[b] = min(len(self.reference) - 1, self._progress[b] + 1)
            self._stalls[b] += 1
        xs, us, ss = self._blocks(w, self._sizes)
        lam_x = self._blocks(np.asarray(sol["lam_x"]).ravel(), self._sizes)
        lam_g = self._blocks(np.asarray(sol["lam_g"]).ravel(), self._gsizes)
        self._last[b] = _Solution(xs, us, ss, (*lam_x, *lam_g), t)
        top = float(ss.max(initial=0.0))
        self._max_slack[b] = max(self._max_slack[b], top)
        self._softened[b] += top > self.accept
        return self._clip(us[:, 0]), status, True

    def _stalled(self, w: np.ndarray, x: np.ndarray) -> bool:
        """Whether a kinematic system's solution starts at rest (every action component
        within 1 % of its scale of the rest action) outside the goal region."""
        m, n = self.system.action_dim, self.system.state_dim
        u0 = w[n * (self.horizon + 1) : n * (self.horizon + 1) + m]
        rest = np.clip(np.zeros(m), self.system.action_lower, self.system.action_upper)
        if "kinematic" not in self.system.tags:  # a point mass at zero force still moves
            return False
        still = bool((np.abs(u0 - rest) <= 0.01 * self.cost.u_scale).all())
        return still and not bool(self.scenario.in_goal(x[None])[0])

    def _timed(self, b: int, t0: float, c0: float) -> None:
        self.solve_times[b].append(time.perf_counter() - t0)
        self.solve_cpu_times[b].append(time.process_time() - c0)

    # --------------------------------------------------------------- guesses

    @staticmethod
    def _blocks(v: np.ndarray, sizes) -> tuple[np.ndarray, ...]:
        """Split a stacked vector into its column-major ``(d, K)`` blocks."""
        out, at = [], 0
        for d, k in sizes:
            out.append(v[at : at + d * k].reshape(k, d).T.copy())
            at += d * k
        return tuple(out)

    def _clip(self, u: np.ndarray) -> np.ndarray:
        return np.clip(u, self.system.action_lower, self.system.action_upper)

    def _fallback(self, b: int, guess: _Solution, t: float) -> np.ndarray:
        """The last good solution's action in effect at ``t`` (else the guess's first)."""
        last = self._last[b]
        if last is None:
            return self._clip(guess.us[:, 0])
        k = int(np.clip(math.floor((t - last.t) / self.dt + 1e-9), 0, self.horizon - 1))
        return self._clip(last.us[:, k])

    def _implied_actions(self, refs: np.ndarray) -> np.ndarray:
        """Actions ``(N, m)`` that best reproduce the reference's finite differences under
        f (Gauss–Newton on ‖f(r_k, u) − Δr_k / Δt‖², within the bounds)."""
        sys_ = self.system
        lo, hi = sys_.action_lower, sys_.action_upper
        mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
        x = refs[:-1]
        target = np.diff(refs, axis=0)
        if len(self._angles):
            target[:, self._angles] = wrap_angle(target[:, self._angles])
        target /= self.dt
        u = np.tile(np.clip(mid, lo, hi), (len(x), 1))
        for _ in range(5):
            res = sys_.f(x, u) - target
            _, jac = sys_.jacobians(x, u)
            u = np.clip(u - (np.linalg.pinv(jac) @ res[..., None])[..., 0], lo, hi)
        return u

    def _step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """One interval of f from ``x`` ``(n,)``, angles kept continuous (unwrapped)."""
        nxt = self.system.step(x, u, self.dt)
        if len(self._angles):
            a = self._angles
            nxt[a] = x[a] + wrap_angle(nxt[a] - x[a])
        return nxt

    def _first_guess(self, x: np.ndarray, refs: np.ndarray, t: float) -> _Solution:
        us = self._implied_actions(refs)
        xs = [np.asarray(x, dtype=float)]
        for u in us:
            xs.append(self._step(xs[-1], u))
        states = np.stack(xs, axis=1)
        return self._completed(states, us.T.copy(), None, t)

    def _completed(self, xs, us, lam, t) -> _Solution:
        """A guess with slacks that make every soft row hold (and zero duals if none)."""
        ss = np.maximum(0.0, -np.asarray(self._clearance(xs))).reshape(self._r, self.horizon)
        if lam is None:
            lam = tuple(np.zeros(s) for s in (*self._sizes, *self._gsizes))
        return _Solution(xs, us, ss, lam, t)

    def _shifted(self, last: _Solution, sigma: float, x: np.ndarray) -> _Solution:
        """``last`` shifted by ``sigma`` intervals and re-anchored on ``x``."""
        ext = np.column_stack([last.xs, self._step(last.xs[:, -1], last.us[:, -1])])
        xs = _shift(ext, sigma)[:, :-1]
        us = _shift(last.us, sigma)
        lam = tuple(_shift(a, sigma) for a in last.lam)
        if len(self._angles):
            a = self._angles
            turns = np.round((xs[a, 0] - x[a]) / TWO_PI)
            xs[a] -= TWO_PI * turns[:, None]
        taper = 1.0 - np.arange(self.horizon + 1) / self.horizon
        xs = xs + (x - xs[:, 0])[:, None] * taper
        guess = self._completed(xs, us, lam, last.t)
        # The slacks: the shifted ones, raised where the re-anchored states need more.
        guess.ss = np.maximum(guess.ss, _shift(last.ss, sigma))
        return guess


def _shift(a: np.ndarray, sigma: float) -> np.ndarray:
    """Columns of ``a`` ``(d, K)`` moved ``sigma`` ≥ 0 columns earlier, interpolated
    linearly, the last column repeated past the end."""
    k = a.shape[1]
    pos = np.arange(k) + max(float(sigma), 0.0)
    i = np.floor(pos).astype(int)
    f = pos - i
    i0, i1 = np.clip(i, 0, k - 1), np.clip(i + 1, 0, k - 1)
    return a[:, i0] * (1.0 - f) + a[:, i1] * f
