"""Active localisation: a plan over the whole posterior that resolves ambiguity first.

Section IV's claim is that the task, not the state, decides what information a plan
needs. In a map with a symmetry (``symmetric-room``) a particle filter's posterior is
several modes whose readings agree; a certainty-equivalent plan trusts the mean (or the
heaviest mode) and may drive its half-turned twin's way. :class:`Localize` is a plan over
the filter's I-state itself (the weighted particles, through their modes), eq. (14):

- while no mode holds ``confidence`` of the weight, it drives, along the shortest path
  that is free under *every* hypothesis, to the nearest place where the hypotheses
  predict readings that differ by more than the sensor noise, and waits there for the
  filter to take them in;
- it commits only at a decision point (after waiting at such a place, or when the mode
  it steers by is gone), when one mode holds ``confidence`` of the weight, an
  informative place has been seen or nothing else explains the readings, and the
  readings agree with the filter; the task plan is then built from that mode as its
  start and runs certainty-equivalent on the filter's estimate from then on.

The hypotheses are the filter's modes and the *aliases* of the current readings, poses
on a grid over the free space that explain them about as well as the best one
(:func:`aliases`): a sparse cloud may hold no particle at all near the robot's twin.

The search is the hypothesis overlay of minimum-distance localisation (Dudek, Romanik
and Whitesides): a motion in the robot's own frame is the same physical motion under
every hypothesis, so the candidate places are displacements d in the body frame, free
where x_h ⊕ d is free for every hypothesis h, and informative where the predicted
readings h(x_h ⊕ d) differ between hypotheses on at least ``rays`` components by more
than ``distinct`` standard deviations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.base import Plan
from wf_mujoco.feedback.open_loop import rest_action
from wf_mujoco.feedback.trackers import PurePursuit
from wf_mujoco.geometry import CollisionChecker, DiscFootprint
from wf_mujoco.planning.grid import grid_graph, half_width


@dataclass
class LocalizeEvent:
    """One decision of the plan: ``kind`` is "plan", "arrived", "stuck" or "commit"."""

    world: int
    time: float
    kind: str
    modes: int
    detail: str


class Localize(Plan):
    """Resolve a multi-modal posterior by moving where the modes read differently, then
    commit to the task plan.

    Args:
        scenario: the scenario (its workspace is the known map).
        task: builds the task plan from a committed state ``(n,)``.
        confidence: weight of the heaviest mode at which the plan commits, in (0.5, 1].
        spacing: cell size [m] of the body-frame grid of candidate places.
        margin: clearance [m] beyond the robot's half width kept under every hypothesis.
        distinct: how many σ two predicted readings must differ by to tell them apart.
        rays: how many components must differ for two hypotheses to be told apart.
        min_weight: modes lighter than this are ignored; a lighter twin may still be the
            true pose, so it is small.
        max_hypotheses: at most this many of the heaviest modes are planned for.
        cluster_radius: radius [m] of a mode (and the heading radius, rad).
        dwell: time [s] to wait at the start and at each informative place, so that the
            filter takes in the readings, before deciding again.
        lookahead, speed: the pure-pursuit tracker driving to a place [m, m/s].
        slack: poses whose readings' log-likelihood is within this many nats of the best
            one on a grid over the free space are aliases (hypotheses the filter's cloud
            may have missed).
        headings: headings of that grid (its positions are ``spacing`` apart).

    Attributes:
        events: the :class:`LocalizeEvent` log of every world since the last reset.
    """

    name = "localize"

    def __init__(
        self,
        scenario,
        task: Callable[[np.ndarray], Plan],
        *,
        confidence: float = 0.95,
        spacing: float = 0.2,
        margin: float = 0.1,
        distinct: float = 4.0,
        rays: int = 3,
        min_weight: float = 0.005,
        max_hypotheses: int = 4,
        cluster_radius: float = 0.5,
        dwell: float = 1.0,
        lookahead: float = 0.5,
        speed: float = 0.3,
        slack: float = 3.0,
        headings: int = 36,
    ):
        system = scenario.system
        if system.heading_index is None:
            raise ConfigError(
                f"plan 'localize' drives a robot with a heading; {system.name!r} has none"
            )
        checks = {
            "confidence": 0.5 < confidence <= 1.0,
            "spacing": spacing > 0,
            "margin": margin >= 0,
            "distinct": distinct > 0,
            "rays": isinstance(rays, int) and rays >= 1,
            "min_weight": 0.0 < min_weight < 0.5,
            "max_hypotheses": isinstance(max_hypotheses, int) and max_hypotheses >= 2,
            "cluster_radius": cluster_radius > 0,
            "dwell": dwell >= 0,
            "slack": slack > 0,
            "headings": isinstance(headings, int) and headings >= 4,
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ConfigError(
                f"plan 'localize': invalid {', '.join(bad)}; see the Localize docstring "
                "for the ranges"
            )
        self.scenario, self.system, self.task = scenario, system, task
        self.confidence, self.spacing, self.distinct = confidence, spacing, distinct
        self.rays, self.min_weight, self.max_hypotheses = rays, min_weight, max_hypotheses
        self.cluster_radius, self.dwell = cluster_radius, dwell
        self.lookahead, self.speed = lookahead, speed
        self.slack, self.headings = slack, headings
        self._grid: np.ndarray | None = None
        self._checker = CollisionChecker(
            scenario.workspace, DiscFootprint(half_width(scenario) + margin), (0, 1)
        )
        self._rest = rest_action(system)
        self._filter = None
        self.reset(1)

    # ------------------------------------------------------------------ the loop

    def attach(self, filt) -> None:
        """Read the posterior of ``filt``, which must keep weighted modes (``clusters``)."""
        needs = ("clusters", "log_likelihood")
        if not all(callable(getattr(filt, a, None)) for a in needs) or not hasattr(filt, "model"):
            raise ConfigError(
                f"plan 'localize' reads the posterior's modes; filter "
                f"{getattr(filt, 'name', type(filt).__name__)!r} keeps none: use 'particle'"
            )
        self._filter = filt

    def reset(self, batch: int = 1) -> None:
        self._task: list[Plan | None] = [None] * batch
        self._tracker: list[PurePursuit | None] = [None] * batch
        self._end: list[np.ndarray | None] = [None] * batch
        self._pose: list[np.ndarray | None] = [None] * batch
        self._modes = np.zeros(batch, dtype=int)
        self._wait = np.full(batch, -np.inf)
        self._arrived = np.zeros(batch, dtype=bool)
        self._arrived_once = np.zeros(batch, dtype=bool)
        self.events: list[LocalizeEvent] = []

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        if self._filter is None:
            raise ConfigError("plan 'localize' needs its filter: call attach(filter) first")
        eta = np.atleast_2d(np.asarray(eta, dtype=float))
        return np.stack([self._act(b, eta[b], float(t)) for b in range(len(eta))])

    def committed(self, b: int = 0) -> bool:
        """Whether world ``b`` has committed to its task plan."""
        return self._task[b] is not None

    def _act(self, b: int, eta: np.ndarray, t: float) -> np.ndarray:
        if self._task[b] is not None:
            return self._task[b].action(eta[None], t)[0]
        if not np.isfinite(self._wait[b]):  # the first call: let the global cloud settle
            self._wait[b] = t + self.dwell
        if t < self._wait[b]:
            return self._rest
        modes = self._filter.clusters(
            b,
            radius=self.cluster_radius,
            angle_radius=self.cluster_radius,
            min_weight=self.min_weight,
        )[: self.max_hypotheses]
        if not modes:
            return self._rest
        ref = self._follow(b, modes) if self._tracker[b] is not None else None
        if ref is None or len(modes) > self._modes[b]:
            # A decision point: settled, arrived and waited, or the mode steered by is
            # gone. A heavy mode is trusted only after the readings of an informative
            # place, or when nothing else explains the readings: modes that read alike
            # drift apart in weight by resampling alone, and a sparse cloud may hold no
            # particle at all near the robot's twin.
            hypotheses, better = self._hypotheses(b, modes)
            evidence = self._arrived[b] or len(hypotheses) == 1
            consistent = not better and float(getattr(self._filter, "injected", [0.0])[b]) < 0.01
            self._arrived[b] = False
            if modes[0][0] >= self.confidence and evidence and consistent:
                self._commit(b, modes, t)
                return self._task[b].action(eta[None], t)[0]
            if not consistent and self._arrived_once[b]:
                # The readings here contradict the filter: let it recover before moving.
                self.events.append(
                    LocalizeEvent(b, t, "inconsistent", len(modes), "waiting for the filter")
                )
                self._wait[b] = t + self.dwell
                return self._rest
            ref = 0
            self._plan(b, hypotheses, ref, t)
            if self._tracker[b] is None:
                return self._rest
        pose = modes[ref][1]
        ix, iy = self.system.config_indices[:2]
        if np.hypot(*(pose[[ix, iy]] - self._end[b])) <= max(self.spacing, 0.1):
            self.events.append(LocalizeEvent(b, t, "arrived", len(modes), "waiting"))
            self._tracker[b] = None
            self._arrived[b] = self._arrived_once[b] = True
            self._wait[b] = t + self.dwell
            return self._rest
        return self._tracker[b].action(pose[None], t)[0]

    def _hypotheses(self, b: int, modes) -> tuple[list, bool]:
        """The filter's modes, and the poses it may have missed that explain the readings
        as well (:func:`aliases`); and whether some pose explains them much better than
        the heaviest mode (the filter has lost the robot)."""
        if self._grid is None:
            self._grid = pose_grid(self.scenario, self.spacing, self.headings)
        found, best = aliases(
            self._filter, self._grid, b, slack=self.slack, radius=self.cluster_radius
        )
        if len(found) == 0:
            return list(modes), False
        ix, iy = self.system.config_indices[:2]
        h = self.system.heading_index
        mode_ll = self._filter.log_likelihood(np.array([m for _, m in modes]), b)
        out = list(modes)
        for x in found:
            far = all(
                np.hypot(*(x[[ix, iy]] - m[[ix, iy]])) > self.cluster_radius
                or abs(wrap_angle(x[h] - m[h])) > self.cluster_radius
                for _, m in out
            )
            if far and len(out) < self.max_hypotheses:
                out.append((modes[0][0], x))  # as plausible as the mode: the readings agree
        return out, bool(best > mode_ll[0] + self.slack)

    def _commit(self, b: int, modes, t: float) -> None:
        weight, mean = modes[0]
        self._task[b] = self.task(np.asarray(mean, dtype=float))
        self._task[b].reset(1)
        self.events.append(
            LocalizeEvent(b, t, "commit", len(modes), f"weight {weight:.3f} at {np.round(mean, 2)}")
        )

    def _follow(self, b: int, modes) -> int | None:
        """The mode that continues the one being steered by (None if it is gone)."""
        ix, iy = self.system.config_indices[:2]
        d = [np.hypot(*(m[[ix, iy]] - self._pose[b][[ix, iy]])) for _, m in modes]
        j = int(np.argmin(d))
        if d[j] > self.cluster_radius:
            self._pose[b] = modes[0][1]
            return None
        self._pose[b] = modes[j][1]
        return j

    # ------------------------------------------------------------------ the search

    def _plan(self, b: int, modes, ref: int, t: float) -> None:
        """Path to the nearest place that tells the modes apart, in mode ``ref``'s frame."""
        self._modes[b] = len(modes)
        self._pose[b] = modes[ref][1]
        found = informative_place(
            self.scenario,
            self._filter,
            np.array([m for _, m in modes]),
            np.array([w for w, _ in modes]),
            ref=ref,
            spacing=self.spacing,
            checker=self._checker,
            distinct=self.distinct,
            rays=self.rays,
        )
        if found is None:
            self._tracker[b] = None
            self._wait[b] = t + self.dwell
            self.events.append(
                LocalizeEvent(b, t, "stuck", len(modes), "no reachable place tells the modes apart")
            )
            return
        path, told = found
        self._end[b] = path[-1]
        self._tracker[b] = PurePursuit(
            self.system,
            path,
            lookahead=self.lookahead,
            speed=self.speed,
            goal_tolerance=0.5 * self.spacing,
        )
        self._tracker[b].reset(1)
        length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        self.events.append(
            LocalizeEvent(
                b, t, "plan", len(modes), f"{length:.2f} m to a place telling apart {told}"
            )
        )


def pose_grid(scenario, spacing: float, headings: int) -> np.ndarray:
    """Free poses ``(M, n)`` on a grid over the workspace (other components 0; trailers
    straight behind the tractor)."""
    system = scenario.system
    ix, iy = system.config_indices[:2]
    x0, y0, x1, y1 = scenario.workspace.bounds
    xs = np.arange(x0 + spacing / 2, x1, spacing)
    ys = np.arange(y0 + spacing / 2, y1, spacing)
    th = np.arange(headings) * 2 * np.pi / headings - np.pi
    gx, gy, gt = np.meshgrid(xs, ys, th, indexing="ij")
    poses = np.zeros((gx.size, system.state_dim))
    poses[:, ix], poses[:, iy] = gx.ravel(), gy.ravel()
    poses[:, list(system.angle_indices)] = gt.ravel()[:, None]
    return poses[scenario.is_free(poses)]


def aliases(
    filt, grid: np.ndarray, b: int = 0, *, slack: float = 3.0, radius: float = 0.5
) -> tuple[np.ndarray, float]:
    """Where the last readings could have been taken: a one-shot grid localisation.

    Args:
        filt: a filter with ``log_likelihood(states (M, n), b)`` (the particle filter).
        grid: candidate poses ``(M, n)`` (:func:`pose_grid`).
        b: the world.
        slack: poses within this many nats of the best log-likelihood are kept.
        radius: clusters of kept poses closer than this [m, rad] give one pose.

    Returns:
        ``(poses (K, n), best)``: the best pose of each cluster, best first, and the
        largest log-likelihood on the grid.
    """
    ll = filt.log_likelihood(grid, b)
    best = float(ll.max())
    keep = np.flatnonzero(ll >= best - slack)
    keep = keep[np.argsort(-ll[keep])]
    system = filt.system
    ix, iy = system.config_indices[:2]
    h = system.heading_index
    out: list[np.ndarray] = []
    for i in keep:
        x = grid[i]
        if all(
            np.hypot(*(x[[ix, iy]] - y[[ix, iy]])) > radius or abs(wrap_angle(x[h] - y[h])) > radius
            for y in out
        ):
            out.append(x)
    return np.array(out).reshape(-1, grid.shape[1]), best


def informative_place(
    scenario,
    filt,
    poses: np.ndarray,
    weights: np.ndarray,
    *,
    ref: int = 0,
    spacing: float = 0.2,
    checker: CollisionChecker | None = None,
    distinct: float = 4.0,
    rays: int = 3,
) -> tuple[np.ndarray, float] | None:
    """The shortest path to the nearest place where hypotheses read differently.

    Args:
        scenario: the known map.
        filt: a filter with ``model`` (the MeasurementModel h) and ``sigma`` ``(p,)``.
        poses: ``(H, n)`` hypotheses (mode means); weights: ``(H,)``.
        ref: the hypothesis whose frame the path is returned in.
        spacing: body-frame grid cell [m].
        checker: disc checker of the clearance kept under every hypothesis.
        distinct, rays: two hypotheses are told apart where at least ``rays`` predicted
            readings differ by more than ``distinct`` σ.

    Returns:
        ``(path (K, 2) world positions under hypothesis ref, told)`` where ``told`` is
        the weight of the pairs told apart there (Σ w_i w_j), or None when no reachable
        place tells any pair apart.
    """
    system = scenario.system
    ix, iy = system.config_indices[:2]
    h = system.heading_index
    if checker is None:
        checker = CollisionChecker(scenario.workspace, DiscFootprint(half_width(scenario)), (0, 1))
    x0, y0, x1, y1 = scenario.workspace.bounds
    reach = float(np.hypot(x1 - x0, y1 - y0))
    axis = np.arange(-reach, reach + spacing / 2, spacing)
    axis -= axis[np.argmin(np.abs(axis))]  # d = 0 is a cell centre: the robot's own place
    gx, gy = np.meshgrid(axis, axis, indexing="ij")
    d = np.stack([gx.ravel(), gy.ravel()], -1)  # (C, 2) body-frame displacements

    def world(pose: np.ndarray, disp: np.ndarray) -> np.ndarray:
        c, s = np.cos(pose[h]), np.sin(pose[h])
        return pose[[ix, iy]] + disp @ np.array([[c, s], [-s, c]])

    free = np.ones(len(d), dtype=bool)
    for pose in poses:
        free &= checker.is_free(world(pose, d))
    start = int(np.argmin(np.einsum("ij,ij->i", d, d)))
    free[start] = True  # the robot is where it is, whatever the margin says
    dist, pred = dijkstra(
        grid_graph(free.reshape(gx.shape), spacing), indices=start, return_predecessors=True
    )
    cells = np.flatnonzero(np.isfinite(dist))
    # Heading on arrival: the direction of the last grid step (the start keeps its own).
    parent = np.where(pred[cells] >= 0, pred[cells], cells)
    step = d[cells] - d[parent]
    psi = np.where(cells == start, 0.0, np.arctan2(step[:, 1], step[:, 0]))
    readings = []
    for pose in poses:
        states = np.tile(pose, (len(cells), 1))
        states[:, [ix, iy]] = world(pose, d[cells])
        states[:, h] = wrap_angle(pose[h] + psi)
        readings.append(filt.model.predict(states))
    sigma = np.broadcast_to(np.asarray(filt.sigma, dtype=float), readings[0].shape[1:])
    told = np.zeros(len(cells))
    for i in range(len(poses)):
        for j in range(i + 1, len(poses)):
            gap = np.abs(filt.model.residual(readings[i], readings[j])) > distinct * sigma
            told += np.where(gap.sum(axis=1) >= rays, weights[i] * weights[j], 0.0)
    best = told.max(initial=0.0)
    if best <= 0.0:
        return None
    goal = cells[np.flatnonzero(told >= best - 1e-12)[np.argmin(dist[cells][told >= best - 1e-12])]]
    chain = [int(goal)]
    while chain[-1] != start:
        chain.append(int(pred[chain[-1]]))
    path = world(poses[ref], d[np.array(chain[::-1])])
    if len(path) == 1:  # the robot already stands where the modes read differently
        path = np.vstack([path, path])
    return path, float(best)
