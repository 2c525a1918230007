"""Motion primitives (Section II-D) and a state-lattice planner built on them.

A motion primitive is an action history ũ: [0, T] → U, here piecewise constant: actions
``(K, m)`` held for durations ``(K,)``. A :class:`PrimitiveLibrary` is either

- every action of U_d held for each of a few durations (:meth:`PrimitiveLibrary.from_actions`),
  usable by :class:`~wf_mujoco.planning.cell_search.CellSearch`; or
- primitives designed to connect the states of a lattice (:meth:`PrimitiveLibrary.car_lattice`):
  for a car or a differential drive, every primitive starts on a lattice heading at a
  lattice point and ends exactly (to rounding) on another, the positions on a square grid
  of side ``resolution`` and the headings those of small grid vectors ((1, 0), (2, 1),
  (1, 1), ... — 8 or 16 of them, so that straight motions along every heading also end
  on the grid). Each is a shortest Dubins path (arcs of a given radius and segments,
  from :func:`wf_mujoco.planning.steering.dubins`) turned into the system's own actions,
  reversed copies for systems that can back up, and spins on the spot for the
  differential drive.

:class:`StateLatticePlanner` runs A* over such a library with exact integer keys
``(i, j, heading)``: composing primitives never leaves the lattice, so states merge
exactly as on a grid.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.planning.base import (
    BUDGET_EXHAUSTED,
    SEARCH_EXHAUSTED,
    Budget,
    Clock,
    Planner,
    PlannerStats,
    PlanningProblem,
    Solution,
    no_solution,
)
from wf_mujoco.planning.model import DiscreteTimeModel
from wf_mujoco.planning.reachability import in_goal, solution_from_branch

__all__ = [
    "HeadingLattice",
    "MotionPrimitive",
    "PrimitiveLibrary",
    "StateLatticePlanner",
]

# Grid vectors of the lattice headings in the first quadrant; the others are rotations.
_QUADRANT = {8: ((1, 0), (1, 1)), 16: ((1, 0), (2, 1), (1, 1), (1, 2))}


@dataclass(frozen=True)
class MotionPrimitive:
    """A piecewise-constant action history: ``actions`` ``(K, m)`` held for ``durations``
    ``(K,)`` [s].

    Lattice primitives also carry where they go on the lattice: ``start_heading`` and
    ``end_heading`` (indices into :attr:`HeadingLattice.headings`) and ``offset``, the
    displacement in grid cells; and ``twists`` ``(K, 2)``, the forward speed [m/s] and
    turn rate [rad/s] of each piece (the motion is a unicycle's).
    """

    actions: np.ndarray
    durations: np.ndarray
    start_heading: int | None = None
    end_heading: int | None = None
    offset: tuple[int, int] | None = None
    twists: np.ndarray | None = field(default=None, repr=False)

    @property
    def duration(self) -> float:
        """T [s], the primitive's cost."""
        return float(np.sum(self.durations))

    @property
    def reverses(self) -> bool:
        """Whether any piece drives backwards."""
        return self.twists is not None and bool((self.twists[:, 0] < 0).any())


@dataclass(frozen=True)
class HeadingLattice:
    """Positions on a square grid of side ``resolution`` [m] and headings of grid vectors.

    Attributes:
        resolution: grid side [m].
        directions: ``(H, 2)`` integer grid vectors, counter-clockwise from (1, 0).
    """

    resolution: float
    directions: np.ndarray

    @classmethod
    def make(cls, resolution: float, headings: int = 16) -> HeadingLattice:
        """The lattice with 8 or 16 headings."""
        if headings not in _QUADRANT:
            raise ConfigError(f"headings must be 8 or 16; got {headings!r}")
        if not (isinstance(resolution, int | float) and math.isfinite(resolution)):
            raise ConfigError(f"resolution must be a distance > 0 m; got {resolution!r}")
        if resolution <= 0:
            raise ConfigError(f"resolution must be a distance > 0 m; got {resolution!r}")
        quarter = _QUADRANT[headings]
        dirs = []
        for r in range(4):  # rotate the first quadrant by r·90°
            for a, b in quarter:
                for _ in range(r):
                    a, b = -b, a
                dirs.append((a, b))
        return cls(float(resolution), np.array(dirs, dtype=np.int64))

    @property
    def count(self) -> int:
        """H, the number of headings."""
        return len(self.directions)

    @property
    def headings(self) -> np.ndarray:
        """``(H,)`` heading angles [rad] in (−π, π]."""
        d = self.directions
        return np.asarray(wrap_angle(np.arctan2(d[:, 1], d[:, 0])), dtype=float)

    def index(self, theta: float, tol: float = 1e-9) -> int | None:
        """The heading index of angle ``theta`` [rad], or None when it is not a lattice heading."""
        k, gap = self.nearest(theta)
        return k if gap <= tol else None

    def nearest(self, theta: float) -> tuple[int, float]:
        """The index of the lattice heading nearest ``theta`` [rad] and its distance [rad]."""
        gap = np.abs(np.asarray(wrap_angle(self.headings - theta)))
        k = int(np.argmin(gap))
        return k, float(gap[k])

    def neighbours(self, theta: float) -> tuple[float, float]:
        """The lattice headings [rad] on either side of ``theta`` (clockwise, then
        counter-clockwise); both the same heading when ``theta`` is one."""
        diff = np.asarray(wrap_angle(self.headings - theta), dtype=float)
        below = np.where(diff <= 0, diff, -np.inf)
        above = np.where(diff >= 0, diff, np.inf)
        th = self.headings
        return float(th[int(np.argmax(below))]), float(th[int(np.argmin(above))])


def _unicycle(system) -> str:
    """Which unicycle-like family ``system`` belongs to, for turning twists into actions:
    its tag ``"car"`` (simple-car, dubins, reeds-shepp) or ``"differential"``
    (diff-drive); see :data:`wf_mujoco.systems.base.TAGS`."""
    for tag in ("car", "differential"):
        if tag in system.tags:
            return tag
    raise ConfigError(
        f"lattice primitives are built for systems tagged 'car' (simple-car, dubins, "
        f"reeds-shepp) or 'differential' (diff-drive), state (x, y, θ); {system.name!r} "
        f"(tags {sorted(system.tags)}) is neither — use CellSearch or LatticePlanner"
    )


def _action(system, kind: str, speed_sign: float, curvature: float) -> tuple[np.ndarray, float]:
    """The action driving at curvature [1/m] (inf = spin) at top speed, and its twist (v, ω)."""
    if kind == "car":
        v = system.speed_max if speed_sign > 0 else system.speed_min
        return np.array([v, math.atan(system.wheelbase * curvature)]), v
    r, b, w = system.wheel_radius, system.axle_length, system.wheel_speed_max
    if math.isinf(curvature):  # spin on the spot, left for +inf
        s = 1.0 if curvature > 0 else -1.0
        return np.array([-s * w, s * w]), 0.0
    v = speed_sign * w * r / (1.0 + 0.5 * b * abs(curvature))
    return np.array([v / r * (1 - 0.5 * b * curvature), v / r * (1 + 0.5 * b * curvature)]), v


def _spin_rate(system) -> float:
    return 2.0 * system.wheel_radius * system.wheel_speed_max / system.axle_length


class PrimitiveLibrary:
    """A set of motion primitives for one system (Section II-D).

    Args:
        system: the system the actions are for.
        primitives: the primitives.
        lattice: the lattice they connect, for lattice primitives (else None).
    """

    def __init__(
        self,
        system,
        primitives: Sequence[MotionPrimitive],
        lattice: HeadingLattice | None = None,
    ):
        if not primitives:
            raise ConfigError("a PrimitiveLibrary needs at least one primitive")
        self.system = system
        self.primitives = tuple(primitives)
        self.lattice = lattice
        if lattice is not None:
            self._by_heading = [
                [i for i, p in enumerate(self.primitives) if p.start_heading == h]
                for h in range(lattice.count)
            ]

    def __len__(self) -> int:
        return len(self.primitives)

    def __iter__(self):
        return iter(self.primitives)

    def from_heading(self, h: int) -> list[int]:
        """Indices of the lattice primitives that start on heading ``h``."""
        if self.lattice is None:
            raise ConfigError("this library is not a lattice library; build it with car_lattice")
        return self._by_heading[h]

    @property
    def single_piece(self) -> bool:
        """Whether every primitive holds one action (as :meth:`from_actions` builds)."""
        return all(len(p.durations) == 1 for p in self.primitives)

    # ---------------------------------------------------------------- builders

    @classmethod
    def from_actions(
        cls, system, durations: Sequence[float], actions: np.ndarray | None = None
    ) -> PrimitiveLibrary:
        """Every action of U_d (default the system's ``action_set``) held for each duration [s]."""
        acts = system.action_set if actions is None else np.atleast_2d(actions)
        if acts is None:
            raise ConfigError(f"{system.name!r} has no finite action set; pass actions=(k, m)")
        acts = system.check_action(acts)
        ds = [float(d) for d in durations]
        if not ds or not all(math.isfinite(d) and d > 0 for d in ds):
            raise ConfigError(f"durations must be seconds > 0; got {durations!r}")
        prims = [
            MotionPrimitive(u[None].copy(), np.array([d])) for d in ds for u in np.asarray(acts)
        ]
        return cls(system, prims)

    @classmethod
    def car_lattice(
        cls,
        system,
        resolution: float,
        *,
        headings: int = 16,
        radius: float | None = None,
        turns: Sequence[int] = (-2, -1, 1, 2),
        per_turn: int = 2,
        lane_changes: bool = True,
        reverse: bool | None = None,
        spins: bool | None = None,
        reach: int | None = None,
    ) -> PrimitiveLibrary:
        """Lattice-connecting primitives for a car-like system or a differential drive.

        From every lattice heading: the straight step along the heading's grid vector;
        for each heading change in ``turns`` (in heading indices) the ``per_turn``
        shortest Dubins paths of ``radius`` to lattice points within ``reach`` cells that
        turn by at most the heading change plus π/2 in all (no loops); with
        ``lane_changes`` the shortest sideways shift to each side. Pieces run at the top
        speed the curvature allows.

        Args:
            system: tagged "car" (dubins, reeds-shepp, simple-car) or "differential"
                (diff-drive).
            resolution: grid side [m].
            headings: 8 or 16.
            radius: arc radius [m]; default the car's turning radius, or 2 grid sides for
                the differential drive. It must be ≥ the car's turning radius.
            reverse: add reversed copies (default: a car tagged "reverses", and the
                differential drive).
            spins: spins on the spot to the neighbouring headings (default: the systems
                tagged "differential").
            reach: the largest offset searched [cells]; default enough for a quarter turn.
        """
        try:
            from wf_mujoco.planning.steering import dubins, dubins_distance
        except ImportError:  # pragma: no cover - steering is part of the package
            raise ConfigError(
                "lattice primitives need wf_mujoco.planning.steering.dubins"
            ) from None
        kind = _unicycle(system)
        lat = HeadingLattice.make(resolution, headings)
        res = lat.resolution
        if kind == "car":
            r_min = system.turning_radius
            radius = r_min if radius is None else float(radius)
            if radius < r_min * (1 - 1e-12):
                raise ConfigError(
                    f"radius={radius!r} m is below the turning radius {r_min:.4g} m of "
                    f"{system.name!r}; use a larger radius"
                )
            back = "reverses" in system.tags if reverse is None else bool(reverse)
            if back and "reverses" not in system.tags:
                raise ConfigError(
                    f"{system.name!r} cannot reverse (no tag 'reverses': speed_min >= 0)"
                )
        else:
            radius = 2 * res if radius is None else float(radius)
            back = True if reverse is None else bool(reverse)
        if not (math.isfinite(radius) and radius > 0):
            raise ConfigError(f"radius must be a distance > 0 m; got {radius!r}")
        spin = (kind == "differential") if spins is None else bool(spins)
        if spin and kind != "differential":
            raise ConfigError(
                f"{system.name!r} cannot spin on the spot (spins need the tag 'differential'); "
                "pass spins=False"
            )
        m = reach if reach is not None else max(3, math.ceil(1.5 * radius / res) + 1)
        H = lat.count
        th = lat.headings
        grid = np.arange(-m, m + 1)
        gx, gy = (a.ravel() for a in np.meshgrid(grid, grid, indexing="ij"))
        away = (gx != 0) | (gy != 0)
        gx, gy = gx[away], gy[away]
        targets_xy = np.stack([gx, gy], -1) * res

        def build(hs: int, he: int, cell: tuple[int, int]) -> MotionPrimitive | None:
            path = dubins((0.0, 0.0, th[hs]), (cell[0] * res, cell[1] * res, th[he]), radius)
            turning = sum(abs(s) for k, s in path.segments if k != "S") / radius
            needed = abs(float(wrap_angle(th[he] - th[hs])))
            if turning > needed + math.pi / 2 + 1e-9:
                return None
            acts, twists, durs = [], [], []
            for k, s in path.segments:
                if abs(s) < 1e-12:
                    continue
                curv = {"L": 1.0, "S": 0.0, "R": -1.0}[k] / radius
                u, v = _action(system, kind, 1.0, curv)
                acts.append(u)
                twists.append((v, v * curv))
                durs.append(abs(s) / abs(v))
            return MotionPrimitive(np.array(acts), np.array(durs), hs, he, cell, np.array(twists))

        prims: list[MotionPrimitive] = []
        for hs in range(H):
            d = lat.directions[hs]
            prims.append(build(hs, hs, (int(d[0]), int(d[1]))))
            ahead = targets_xy @ np.array([math.cos(th[hs]), math.sin(th[hs])]) > 0
            side = targets_xy @ np.array([-math.sin(th[hs]), math.cos(th[hs])])
            for turn in [0, *turns] if lane_changes else turns:
                he = (hs + turn) % H
                q0 = np.array([0.0, 0.0, th[hs]])
                q1 = np.column_stack([targets_xy, np.full(len(targets_xy), th[he])])
                lengths = dubins_distance(q0, q1, radius)
                order = np.argsort(lengths, kind="stable")
                picked: list[MotionPrimitive] = []
                sides_done: set[int] = set()
                for i in order:
                    if not ahead[i]:
                        continue
                    if turn == 0:
                        s = int(np.sign(round(side[i] / res, 9)))
                        if s == 0 or s in sides_done:
                            continue
                    p = build(hs, he, (int(gx[i]), int(gy[i])))
                    if p is None:
                        continue
                    picked.append(p)
                    if turn == 0:
                        sides_done.add(s)
                        if len(sides_done) == 2:
                            break
                    elif len(picked) >= per_turn:
                        break
                prims.extend(picked)
        prims = [p for p in prims if p is not None]
        if back:
            prims += [_reversed(system, kind, p) for p in prims]
        if spin:
            w = _spin_rate(system)
            for hs in range(H):
                for step in (-1, 1):
                    he = (hs + step) % H
                    turn = float(wrap_angle(th[he] - th[hs]))
                    u, _ = _action(system, kind, 1.0, math.copysign(math.inf, turn))
                    prims.append(
                        MotionPrimitive(
                            u[None],
                            np.array([abs(turn) / w]),
                            hs,
                            he,
                            (0, 0),
                            np.array([[0.0, math.copysign(w, turn)]]),
                        )
                    )
        return cls(system, prims, lat)

    # ---------------------------------------------------------------- sampling

    def samples(self, model: DiscreteTimeModel, index: int) -> np.ndarray:
        """States ``(S, n)`` along lattice primitive ``index`` from the lattice origin on its
        start heading, start excluded, at most ``model.resolution / 2`` apart in footprint
        displacement."""
        p = self.primitives[index]
        if p.twists is None or self.lattice is None:
            raise ConfigError("samples are kept for lattice primitives only")
        pose = np.array([0.0, 0.0, self.lattice.headings[p.start_heading]])
        out = []
        for (v, w), d in zip(p.twists, p.durations, strict=True):
            count = 4
            while True:
                t = np.linspace(0.0, d, count + 1)[1:]
                pts = _arc(pose, v, w, t)
                path = np.vstack([pose, pts])
                gap = model.checker.displacement(path[:-1], path[1:])
                if gap.max() <= 0.5 * model.resolution or count >= 8192:
                    break
                count *= 2
            out.append(pts)
            pose = pts[-1]
        return np.vstack(out)


def _arc(pose: np.ndarray, v: float, w: float, t: np.ndarray) -> np.ndarray:
    """Unicycle poses ``(T, 3)`` after times ``t`` at speed v and turn rate w (exact)."""
    turn = w * t
    chord = v * t * np.sinc(turn / (2.0 * np.pi))
    mid = pose[2] + 0.5 * turn
    return np.column_stack(
        [pose[0] + chord * np.cos(mid), pose[1] + chord * np.sin(mid), wrap_angle(pose[2] + turn)]
    )


def _reversed(system, kind: str, p: MotionPrimitive) -> MotionPrimitive:
    """The primitive driven backwards in time: from its end heading back to its start.

    Reversing time negates ẋ, which for a unicycle-like system is the same steering at the
    opposite speed; the pieces come in reverse order.
    """
    acts, twists, durs = [], [], []
    for (v, w), d in zip(p.twists[::-1], p.durations[::-1], strict=True):
        curv = w / v if v != 0 else math.copysign(math.inf, w)
        u, v2 = _action(system, kind, -1.0, curv)
        acts.append(u)
        twists.append((v2, v2 * curv))
        durs.append(d * abs(v) / abs(v2))
    return MotionPrimitive(
        np.array(acts),
        np.array(durs),
        p.end_heading,
        p.start_heading,
        (-p.offset[0], -p.offset[1]),
        np.array(twists),
    )


class StateLatticePlanner(Planner):
    """A* over a lattice :class:`PrimitiveLibrary`, cost = time [s] (Section II-D).

    Vertices are lattice keys ``(i, j, h)``: the position ``start + (i, j)·resolution``
    and heading ``h``. The start's heading must be a lattice heading to within
    ``heading_tol``: a heading δ off the nearest (1.5708 for π/2) is snapped to it, and
    since the car's motions turn with the start, the trajectory replayed from the true
    start is the lattice one rotated by δ about the start; the goal test is made on those
    rotated states, and the path is re-checked from them (below). The goal is a region
    and is not snapped: it must hold a lattice heading (plus δ). A primitive's
    motion is checked through the model: its states, sampled at half the model's
    resolution, are translated to the vertex and tested with ``model.valid``. The path
    found is then re-checked with ``model.propagate`` piece by piece from the replayed
    states; an edge that fails there is removed and the search is repeated. The
    heuristic is the planar distance to the goal box over the top speed, consistent, so
    with ``batch=1`` the path is optimal over the lattice.

    Args:
        library: a lattice library; default :meth:`PrimitiveLibrary.car_lattice` built at
            solve time with ``resolution`` and ``headings``.
        resolution: grid side [m] for the default library; default the smaller of a
            quarter turning radius (cars; 4 model resolutions for the differential
            drive) and 0.99 of the goal's position tolerance width, so the goal box holds
            a lattice point.
        headings: 8 or 16, for the default library.
        weight: heuristic weight (> 1 trades optimality for speed).
        batch: vertices expanded together (1 = strict A* order).
        heading_tol: how far [rad] the start heading may be from a lattice heading and
            still be snapped to it; default 1e-3 rad (0.057°), which takes headings
            written to 3 decimals (1.571 for π/2). Farther, ``solve`` raises a
            ConfigError naming the nearest lattice headings.
    """

    name: ClassVar[str] = "state-lattice"

    #: Default ``heading_tol`` [rad].
    HEADING_TOL: ClassVar[float] = 1e-3

    def __init__(
        self,
        library: PrimitiveLibrary | None = None,
        *,
        resolution: float | None = None,
        headings: int = 16,
        weight: float = 1.0,
        batch: int = 1,
        heading_tol: float = HEADING_TOL,
    ):
        if library is not None and library.lattice is None:
            raise ConfigError("StateLatticePlanner needs a lattice library (car_lattice)")
        if not (isinstance(weight, int | float) and math.isfinite(weight) and weight >= 0):
            raise ConfigError(f"weight must be a finite number >= 0; got {weight!r}")
        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise ConfigError(f"batch must be an integer >= 1; got {batch!r}")
        self.library = library
        self.resolution = resolution
        self.headings = headings
        ok = isinstance(heading_tol, int | float) and not isinstance(heading_tol, bool)
        if not (ok and 0 <= heading_tol < math.pi / 8):
            raise ConfigError(f"heading_tol must be an angle in [0, π/8) rad; got {heading_tol!r}")
        self.weight = float(weight)
        self.batch = batch
        self.heading_tol = float(heading_tol)

    def default_resolution(self, problem: PlanningProblem) -> float:
        """The grid side [m] used when no library or resolution is given."""
        sys_ = problem.system
        ix, iy = sys_.config_indices[:2]
        tol = problem.goal.tolerance[[ix, iy]]
        scale = (
            sys_.turning_radius / 4
            if hasattr(sys_, "turning_radius")
            else 4 * problem.model.resolution
        )
        return float(min(scale, 0.99 * 2 * tol.min()))

    def solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator | None = None
    ) -> Solution:
        """A* from ``problem.start`` over the library's lattice into ``problem.goal``."""
        clock = Clock(budget)
        model = problem.model
        stats = PlannerStats(self.name)
        checks0 = model.collision_checks
        lib = self.library
        if lib is None:
            res = self.resolution or self.default_resolution(problem)
            lib = PrimitiveLibrary.car_lattice(problem.system, res, headings=self.headings)
        elif type(lib.system) is not type(problem.system):
            raise ConfigError(
                f"{problem.name}: the library is for {lib.system.name!r}, the problem's system "
                f"is {problem.system.name!r}; build the library for the problem's system"
            )
        lat = lib.lattice
        stats.extra.update(primitives=len(lib), resolution=lat.resolution, headings=lat.count)
        h0, snap = self._start_heading(problem, lat)
        goal = problem.goal
        th = lat.headings
        probe = np.column_stack([np.repeat(goal.center[None, :2], lat.count, 0), th + snap])
        if not in_goal(goal, probe, 0.0).any() and not np.isinf(goal.tolerance[2]):
            stats.time = clock.elapsed
            return no_solution(
                problem,
                stats,
                SEARCH_EXHAUSTED,
                "no lattice heading lies within the goal's heading tolerance; use 16 headings",
            )
        samples = [lib.samples(model, i) for i in range(len(lib))]
        ix, iy = problem.system.config_indices[:2]
        speed = max(abs(v) for p in lib for v in p.twists[:, 0]) or 1.0
        tol = goal.tolerance[[ix, iy]]
        x0 = problem.start[:2]

        def h(xy: np.ndarray) -> np.ndarray:
            gap = np.maximum(np.abs(xy - goal.center[[ix, iy]]) - tol, 0.0)
            return self.weight * np.hypot(gap[:, 0], gap[:, 1]) / speed

        blocked: set[tuple[tuple[int, int, int], int]] = set()
        expansions = 0
        searches = 0
        while True:
            searches += 1
            found = self._astar(
                problem, lib, samples, h, x0, (h0, snap), blocked, clock, expansions
            )
            expansions += found["expansions"]
            nodes = found["nodes"]
            stats.time = clock.elapsed
            stats.iterations = expansions
            stats.nodes = nodes
            stats.collision_checks = model.collision_checks - checks0
            stats.extra.update(expansions=expansions, searches=searches, blocked=len(blocked))
            if found["status"] != "solved":
                reason = (
                    f"{clock.spent(expansions, nodes)}: {expansions} expansions, "
                    f"{nodes} lattice states"
                    if found["status"] == BUDGET_EXHAUSTED
                    else f"the {nodes} lattice states reachable with these primitives hold no "
                    "goal state; try a finer resolution or more headings"
                )
                return no_solution(problem, stats, found["status"], reason)
            edges = found["edges"]  # [(key, primitive index), ...]
            m = problem.system.action_dim
            acts = np.vstack([lib.primitives[i].actions for _, i in edges] or [np.zeros((0, m))])
            durs = np.concatenate([lib.primitives[i].durations for _, i in edges] or [[]])
            sol = solution_from_branch(
                problem,
                stats,
                acts,
                durs,
                f"{problem.name}: state lattice path of {len(edges)} primitives "
                f"({durs.sum():.3g} s) after {expansions} expansions",
            )
            bad = _first_invalid(model, sol)
            if bad is None:
                stats.time_to_first = stats.time
                stats.cost_history.append((stats.time, sol.cost))
                return sol
            piece = 0
            for edge in edges:  # the edge holding the bad piece is removed
                piece += len(lib.primitives[edge[1]].durations)
                if bad < piece:
                    blocked.add(edge)
                    break

    def _start_heading(self, problem: PlanningProblem, lat: HeadingLattice) -> tuple[int, float]:
        """The start's lattice heading index and the snap δ = start heading − it [rad]."""
        theta = float(problem.start[2])
        k, gap = lat.nearest(theta)
        if gap > self.heading_tol:
            lo, hi = lat.neighbours(theta)
            raise ConfigError(
                f"{problem.name}: the start heading {theta:.6g} rad is not a lattice heading "
                f"to within heading_tol = {self.heading_tol:g} rad; the nearest are "
                f"{lo:.6g} and {hi:.6g} rad ({lat.count} headings): start on one, use "
                "16 headings, or raise heading_tol"
            )
        return k, float(wrap_angle(theta - lat.headings[k]))

    def _astar(self, problem, lib, samples, h, x0, start_heading, blocked, clock, done) -> dict:
        model = problem.model
        check = _margin_check(model)
        lat = lib.lattice
        res = lat.resolution
        th = lat.headings
        h0, snap = start_heading
        # A start δ off its lattice heading turns the whole replayed path by δ about x0.
        cos_d, sin_d = math.cos(snap), math.sin(snap)
        start = (0, 0, h0)
        g: dict[tuple[int, int, int], float] = {start: 0.0}
        parent: dict[tuple[int, int, int], tuple] = {start: (None, -1)}
        closed: set[tuple[int, int, int]] = set()
        heap = [(float(h(x0[None])[0]), 0, start)]
        counter = 1
        expansions = 0
        out = {"status": SEARCH_EXHAUSTED, "expansions": 0, "nodes": 1}
        while heap:
            if clock.expired(iterations=done + expansions, nodes=len(g)):
                out.update(status=BUDGET_EXHAUSTED, expansions=expansions, nodes=len(g))
                return out
            group = []
            size = clock.batch(self.batch, done + expansions)
            while heap and len(group) < size:
                _, _, key = heapq.heappop(heap)
                if key not in closed:
                    closed.add(key)
                    group.append(key)
            if not group:
                continue
            pose = np.array([[x0[0] + k[0] * res, x0[1] + k[1] * res, th[k[2]]] for k in group])
            full = np.repeat(problem.start[None], len(group), 0)
            full[:, :3] = pose
            if snap:
                di, dj = pose[:, 0] - x0[0], pose[:, 1] - x0[1]
                full[:, 0] = x0[0] + cos_d * di - sin_d * dj
                full[:, 1] = x0[1] + sin_d * di + cos_d * dj
                full[:, 2] = wrap_angle(pose[:, 2] + snap)
            hit = in_goal(problem.goal, full)
            if hit.any():
                key = group[int(np.argmax(hit))]
                edges = []
                while parent[key][0] is not None:
                    edges.append((parent[key][0], parent[key][1]))
                    key = parent[key][0]
                out.update(status="solved", expansions=expansions, nodes=len(g))
                out["edges"] = edges[::-1]
                return out
            expansions += len(group)
            rows, owners, prims = [], [], []
            for gi, key in enumerate(group):
                for pi in lib.from_heading(key[2]):
                    if (key, pi) in blocked:
                        continue
                    s = samples[pi].copy()
                    s[:, 0] += pose[gi, 0]
                    s[:, 1] += pose[gi, 1]
                    rows.append(s)
                    owners.append(gi)
                    prims.append(pi)
            if not rows:
                continue
            counts = np.array([len(r) for r in rows])
            flat = np.repeat(problem.start[None], counts.sum(), 0)
            flat[:, :3] = np.vstack(rows)
            ok = check(flat)
            ok_edge = np.logical_and.reduceat(ok, np.concatenate([[0], np.cumsum(counts)[:-1]]))
            for gi, pi, valid in zip(owners, prims, ok_edge, strict=True):
                if not valid:
                    continue
                key = group[gi]
                p = lib.primitives[pi]
                nk = (key[0] + p.offset[0], key[1] + p.offset[1], p.end_heading)
                gn = g[key] + p.duration
                if nk in closed or gn >= g.get(nk, math.inf):
                    continue
                g[nk] = gn
                parent[nk] = (key, pi)
                xy = np.array([[x0[0] + nk[0] * res, x0[1] + nk[1] * res]])
                heapq.heappush(heap, (gn + float(h(xy)[0]), counter, nk))
                counter += 1
        out.update(expansions=expansions, nodes=len(g))
        return out


def _margin_check(model: DiscreteTimeModel):
    """A validity test ``(N, n) → (N,)`` with the footprint grown by 0.3 × the model's
    resolution, counted in ``model.collision_checks``.

    Primitive samples lie at most half a resolution apart, so every state that
    ``model.propagate`` samples along the same motion is within a quarter resolution
    (footprint displacement) of one of them; a footprint grown by more than that which is
    free keeps the propagated one free, however rounding moved it. Other footprints are
    checked as they are (the path is re-checked with ``propagate`` anyway).
    """
    from wf_mujoco.geometry import (
        CollisionChecker,
        DiscFootprint,
        RectangleChainFootprint,
        RectangleFootprint,
    )

    c, delta = model.checker, 0.3 * model.resolution
    fp = c.footprint
    if isinstance(fp, DiscFootprint):
        grown = DiscFootprint(fp.radius + delta)
    elif isinstance(fp, RectangleFootprint):
        grown = RectangleFootprint(fp.length + 2 * delta, fp.width + 2 * delta, fp.offset)
    elif isinstance(fp, RectangleChainFootprint):
        grown = RectangleChainFootprint(
            fp.hitch_lengths,
            tuple(v + 2 * delta for v in fp.lengths),
            tuple(v + 2 * delta for v in fp.widths),
            fp.offsets,
        )
    else:
        return lambda x: np.asarray(model.valid(x))
    checker = CollisionChecker(c.workspace, grown, c.config_indices, c.angle_indices)

    def check(x: np.ndarray) -> np.ndarray:
        model.collision_checks += len(x)
        ok = model.in_bounds(x) & checker.is_free(x)
        if model.inevitable is not None:
            ok &= ~np.asarray(model.inevitable(x), dtype=bool)
        return ok

    return check


def _first_invalid(model: DiscreteTimeModel, sol: Solution) -> int | None:
    """The first piece of ``sol`` whose motion ``model.propagate`` finds invalid, or None."""
    for i, (u, d) in enumerate(zip(sol.actions, sol.durations, strict=True)):
        if not model.propagate(sol.states[i], u, d).valid[0]:
            return i
    return None
