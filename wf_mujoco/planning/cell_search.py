"""Cell-pruned search of the reachability graph (Barraquand–Latombe; Section II-C, Fig. 7).

The space of a few state components (by default the pose (x, y, θ) of the robot, θ
periodic) is cut into cells. Each cell is free and unvisited until a vertex of the
reachability tree lands in it: the first vertex to arrive keeps the cell and every later
one is discarded, so at most one vertex per cell is ever expanded and the tree is pruned
to an approximate lattice, even for underactuated systems. Motions that collide mark the
cell they end in as a collision cell (for the record and Fig. 7; a cell is never closed
to a free motion on that mark alone). Vertices are expanded best first by cost (time)
plus an optional heuristic. When the queue runs dry without reaching the goal the cells
are halved along every component and the search restarts, up to ``max_refinements``
times.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Sequence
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
from wf_mujoco.planning.reachability import Tree, TreeBuilder, in_goal, solution_from_branch

__all__ = ["CellGrid", "CellSearch", "CellSearchResult", "planar_time_to_goal"]

VISITED, COLLISION = 1, 2
TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class CellGrid:
    """Cells over state components: integer keys, angles periodic.

    Args:
        components: state indices the cells are over, e.g. ``(0, 1, 2)``.
        sizes: cell side per component [m, rad, m/s, ...]; an angle's size divides 2π.
        origin: the state ``(n,)`` at the centre of cell 0 (the start).
        angles: which of ``components`` are angles.
    """

    components: tuple[int, ...]
    sizes: tuple[float, ...]
    origin: np.ndarray = field(repr=False)
    angles: tuple[bool, ...]

    @classmethod
    def make(cls, components, sizes, origin, angle_indices) -> CellGrid:
        """Validated grid; angle sizes rounded so that a whole number of cells spans 2π."""
        comps = tuple(int(c) for c in components)
        try:
            s = [float(v) for v in sizes]
        except (TypeError, ValueError):
            s = []
        if len(s) != len(comps) or not all(math.isfinite(v) and v > 0 for v in s):
            raise ConfigError(
                f"cells must be {len(comps)} sizes > 0, one per component {list(comps)}; "
                f"got {sizes!r}"
            )
        ang = tuple(c in angle_indices for c in comps)
        s = [TWO_PI / max(1, round(TWO_PI / v)) if a else v for v, a in zip(s, ang, strict=True)]
        return cls(comps, tuple(s), np.asarray(origin, dtype=float), ang)

    @property
    def counts_per_turn(self) -> tuple[int | None, ...]:
        """Cells around the circle for each angle component (None for the others)."""
        return tuple(
            round(TWO_PI / s) if a else None for s, a in zip(self.sizes, self.angles, strict=True)
        )

    def keys(self, states: np.ndarray) -> np.ndarray:
        """Cell keys ``(N, c)`` int of states ``(N, n)``."""
        x = np.atleast_2d(states)[:, list(self.components)]
        rel = x - self.origin[list(self.components)]
        ang = np.array(self.angles)
        if ang.any():
            rel[:, ang] = wrap_angle(rel[:, ang])
        k = np.floor(rel / np.array(self.sizes) + 0.5).astype(np.int64)
        for i, n in enumerate(self.counts_per_turn):
            if n is not None:
                k[:, i] %= n
        return k

    def lower_corners(self, keys: np.ndarray) -> np.ndarray:
        """The lower corner of cells ``(N, c)`` in the components' units (angles unwrapped)."""
        return self.origin[list(self.components)] + (np.asarray(keys) - 0.5) * np.array(self.sizes)

    def refined(self) -> CellGrid:
        """The grid with every cell halved along every component."""
        return CellGrid(self.components, tuple(s / 2 for s in self.sizes), self.origin, self.angles)


@dataclass(frozen=True)
class CellSearchResult:
    """A cell search and what it left behind, for inspection and Fig. 7.

    Attributes:
        solution: the planner's answer.
        tree: the search tree of the last resolution tried.
        grid: the cells of that resolution.
        visited: ``(V_c, c)`` keys of the cells kept by a vertex.
        collision: ``(C_c, c)`` keys of cells only collided motions ended in.
        runs: one record per resolution tried (cell sizes, expansions, vertices, outcome).
    """

    solution: Solution
    tree: Tree
    grid: CellGrid
    visited: np.ndarray
    collision: np.ndarray
    runs: tuple[dict, ...]


def planar_time_to_goal(problem: PlanningProblem) -> Callable[[np.ndarray], np.ndarray]:
    """A lower bound [s] on the time to the goal: the planar distance from (x, y) to the
    goal box over the top speed of U_d at the start (exact for cars, whose speed does not
    depend on the state). ``(N, n) → (N,)``."""
    sys_, goal = problem.system, problem.goal
    ix, iy = sys_.config_indices[:2]
    vel = sys_.f(problem.start[None], problem.model.actions)
    speed = float(np.hypot(vel[:, ix], vel[:, iy]).max())
    if not (math.isfinite(speed) and speed > 0):
        raise ConfigError(
            f"{sys_.name}: U_d does not move the start, so the planar heuristic has no "
            "speed; use heuristic='none' or pass a callable"
        )
    tol = goal.tolerance[[ix, iy]]

    def h(x: np.ndarray) -> np.ndarray:
        e = np.abs(goal.errors(x)[:, [ix, iy]])
        gap = np.maximum(e - tol, 0.0)
        return np.hypot(gap[:, 0], gap[:, 1]) / speed

    return h


class CellSearch(Planner):
    """Barraquand–Latombe search: at most one expanded vertex per cell (Fig. 7).

    Args:
        cells: cell sizes, one per component (m for positions, rad for angles, SI for
            the rest); default half of the largest change of each component over one
            step of U_d from the start (angles kept within 2π/64 .. 2π/8).
        components: the state components the cells are over: a sequence of indices,
            "pose" (x, y and the heading, the default for systems with a heading — for
            the car with trailers the tractor's pose, so trailer angles are not told
            apart), "config" (the whole configuration, e.g. (x, y, θ0, θ1)) or "state"
            (every component, the default for systems without a heading).
        max_refinements: how many times the cells may be halved after the queue ran dry.
        heuristic: "distance" (:func:`planar_time_to_goal`; none when U_d does not move
            the start, as for a double integrator at rest), "none", or a callable
            ``(N, n) → (N,)`` seconds.
        weight: the heuristic's weight in the priority ``cost + weight · h`` (> 1 is
            greedier, faster and further from optimal).
        batch: most vertices taken off the queue and expanded in one batched call.
        keep_tree: keep the sampled edges of the tree (for drawing).
        primitives: a :class:`~wf_mujoco.planning.primitives.PrimitiveLibrary` of
            one-action primitives (``from_actions``: U_d held for several durations) to
            expand with instead of U_d for Δt; the edge cost is the duration.
    """

    name: ClassVar[str] = "cell-search"

    def __init__(
        self,
        cells: Sequence[float] | None = None,
        *,
        components: Sequence[int] | str | None = None,
        max_refinements: int = 3,
        heuristic: str | Callable[[np.ndarray], np.ndarray] = "distance",
        weight: float = 1.0,
        batch: int = 64,
        keep_tree: bool = True,
        primitives=None,
    ):
        if isinstance(max_refinements, bool) or not isinstance(max_refinements, int):
            raise ConfigError(f"max_refinements must be an integer >= 0; got {max_refinements!r}")
        if max_refinements < 0:
            raise ConfigError(f"max_refinements must be an integer >= 0; got {max_refinements!r}")
        if not (callable(heuristic) or heuristic in ("distance", "none")):
            raise ConfigError(
                f"heuristic must be 'distance', 'none' or a callable; got {heuristic!r}"
            )
        if not (isinstance(weight, int | float) and math.isfinite(weight) and weight >= 0):
            raise ConfigError(f"weight must be a finite number >= 0; got {weight!r}")
        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise ConfigError(f"batch must be an integer >= 1; got {batch!r}")
        if isinstance(components, str) and components not in ("pose", "config", "state"):
            raise ConfigError(
                f"components must be 'pose', 'config', 'state' or indices; got {components!r}"
            )
        self.cells = None if cells is None else tuple(cells)
        self.components = components
        self.max_refinements = max_refinements
        self.heuristic = heuristic
        self.weight = float(weight)
        self.batch = batch
        self.keep_tree = keep_tree
        self.primitives = primitives
        if primitives is not None:
            if not getattr(primitives, "single_piece", False):
                raise ConfigError(
                    "CellSearch takes primitives of one action each "
                    "(PrimitiveLibrary.from_actions); use StateLatticePlanner for lattice ones"
                )
            by_duration: dict[float, list[np.ndarray]] = {}
            for p in primitives:
                by_duration.setdefault(float(p.durations[0]), []).append(p.actions[0])
            self._groups = [(d, np.array(a)) for d, a in sorted(by_duration.items())]

    # ------------------------------------------------------------------ set-up

    def _components(self, system) -> tuple[int, ...]:
        spec = self.components
        if spec is None:
            spec = "pose" if system.heading_index is not None else "state"
        if spec == "pose":
            if system.heading_index is None:
                raise ConfigError(f"{system.name} has no heading; use components='state'")
            return (*system.config_indices[:2], system.heading_index)
        if spec == "config":
            return tuple(system.config_indices)
        if spec == "state":
            return tuple(range(system.state_dim))
        comps = tuple(int(c) for c in spec)
        if not comps or any(not 0 <= c < system.state_dim for c in comps):
            raise ConfigError(
                f"components must be state indices in [0, {system.state_dim}); got {spec!r}"
            )
        return comps

    def _grid(self, problem: PlanningProblem, comps: tuple[int, ...]) -> CellGrid:
        sys_ = problem.system
        angles = set(sys_.angle_indices)
        if self.cells is not None:
            return CellGrid.make(comps, self.cells, problem.start, angles)
        model = problem.model
        step = model.successors(problem.start[None])
        delta = step.states - problem.start
        ang = [c for c in comps if c in angles]
        delta[:, ang] = wrap_angle(delta[:, ang])
        ix, iy = sys_.config_indices[:2]
        planar = float(np.hypot(delta[:, ix], delta[:, iy]).max())
        sizes = []
        for c in comps:
            change = float(np.abs(delta[:, c]).max())
            if c in angles:
                sizes.append(min(max(0.5 * change, TWO_PI / 64), TWO_PI / 8))
            elif c in (ix, iy) and planar > 0:
                sizes.append(0.5 * planar)
            else:
                sizes.append(0.5 * change if change > 0 else 1.0)
        return CellGrid.make(comps, sizes, problem.start, angles)

    def _heuristic(self, problem: PlanningProblem) -> tuple[Callable | None, str]:
        if self.heuristic == "none" or self.weight == 0:
            return None, "none"
        if self.heuristic == "distance":
            try:
                return planar_time_to_goal(problem), "distance"
            except ConfigError:  # U_d does not move the start (a double integrator at rest)
                return None, "none (U_d does not move the start)"
        return self.heuristic, getattr(self.heuristic, "__name__", "callable")

    # ------------------------------------------------------------------ search

    def solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator | None = None
    ) -> Solution:
        """Search from ``problem.start`` into ``problem.goal``, refining the cells as needed."""
        return self.explore(problem, budget, rng).solution

    def explore(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator | None = None
    ) -> CellSearchResult:
        """:meth:`solve`, also returning the last tree and the cell marks (Fig. 7)."""
        clock = Clock(budget)
        model = problem.model
        checks0 = model.collision_checks
        stats = PlannerStats(self.name)
        comps = self._components(problem.system)
        grid = self._grid(problem, comps)
        h, h_name = self._heuristic(problem)
        runs: list[dict] = []
        expansions = 0
        while True:
            outcome = self._search(problem, grid, h, clock, expansions)
            expansions += outcome["expansions"]
            tree, cells, goal_vertex, status = (
                outcome["tree"],
                outcome["cells"],
                outcome["goal"],
                outcome["status"],
            )
            runs.append(
                {
                    "cells": [round(s, 6) for s in grid.sizes],
                    "expansions": outcome["expansions"],
                    "vertices": tree.size,
                    "pruned": outcome["pruned"],
                    "outcome": status,
                }
            )
            if status != SEARCH_EXHAUSTED or len(runs) > self.max_refinements:
                break
            grid = grid.refined()
        stats.time = clock.elapsed
        stats.iterations = expansions
        stats.nodes = tree.size
        stats.collision_checks = model.collision_checks - checks0
        keys = np.array(list(cells.keys()), dtype=np.int64).reshape(-1, len(comps))
        marks = np.fromiter(cells.values(), dtype=int, count=len(cells))
        stats.extra.update(
            refinements=len(runs) - 1,
            cell_sizes=list(grid.sizes),
            components=list(comps),
            heuristic=h_name,
            cells_visited=int((marks == VISITED).sum()),
            cells_collision=int((marks == COLLISION).sum()),
            runs=runs,
        )
        sizes = ", ".join(f"{s:.3g}" for s in grid.sizes)
        if status == "solved":
            _, acts, durs = tree.branch(goal_vertex)
            stats.time_to_first = stats.time
            stats.cost_history.append((stats.time, float(durs.sum())))
            sol = solution_from_branch(
                problem,
                stats,
                acts,
                durs,
                f"{problem.name}: cell search solved in {len(acts)} steps ({durs.sum():.3g} s) "
                f"with cells ({sizes}) after {len(runs) - 1} refinements",
            )
        elif status == BUDGET_EXHAUSTED:
            sol = no_solution(
                problem,
                stats,
                BUDGET_EXHAUSTED,
                f"{clock.spent(expansions, tree.size)}: {expansions} expansions, "
                f"{tree.size} vertices at cells ({sizes})",
            )
        else:
            sol = no_solution(
                problem,
                stats,
                SEARCH_EXHAUSTED,
                f"every reachable cell was visited at {len(runs)} resolutions down to cells "
                f"({sizes}); raise max_refinements or refine cells, or the goal is unreachable",
            )
        return CellSearchResult(
            sol, tree, grid, keys[marks == VISITED], keys[marks == COLLISION], tuple(runs)
        )

    def _search(self, problem, grid: CellGrid, h, clock: Clock, done: int) -> dict:
        """One best-first search at one resolution."""
        model = problem.model
        tree = TreeBuilder(problem.start, problem.system.action_dim, keep_edges=self.keep_tree)
        cells: dict[tuple[int, ...], int] = {tuple(grid.keys(problem.start)[0].tolist()): VISITED}
        out = {"tree": None, "cells": cells, "goal": None, "expansions": 0, "pruned": 0}
        if in_goal(problem.goal, problem.start[None])[0]:
            out.update(tree=tree.freeze(), goal=0, status="solved")
            return out
        h0 = 0.0 if h is None else float(h(problem.start[None])[0])
        heap: list[tuple[float, int, int]] = [(self.weight * h0, 0, 0)]
        counter = 1
        cost = [0.0]
        while heap:
            if clock.expired(iterations=done + out["expansions"], nodes=tree.size):
                out.update(tree=tree.freeze(), status=BUDGET_EXHAUSTED)
                return out
            take = min(clock.batch(self.batch, done + out["expansions"]), len(heap))
            ids = np.array([heapq.heappop(heap)[2] for _ in range(take)], dtype=int)
            out["expansions"] += len(ids)
            for ends, valid, samples, rows, acts, durs in self._motions(model, tree.states(ids)):
                parents = ids[rows]
                keys = grid.keys(ends).tolist()
                goal_hit = in_goal(problem.goal, ends) & valid
                if goal_hit.any():
                    r = int(np.argmax(goal_hit))
                    v = tree.add(ends[[r]], parents[[r]], acts[[r]], durs[[r]], samples[[r]])
                    cells[tuple(keys[r])] = VISITED
                    out.update(tree=tree.freeze(), goal=int(v[0]), status="solved")
                    return out
                keep = []
                for r, key in enumerate(map(tuple, keys)):
                    mark = cells.get(key)
                    if not valid[r]:
                        if mark is None:
                            cells[key] = COLLISION
                    elif mark == VISITED:
                        out["pruned"] += 1
                    else:
                        cells[key] = VISITED  # the first to arrive keeps the cell
                        keep.append(r)
                if not keep:
                    continue
                keep = np.array(keep)
                new = tree.add(ends[keep], parents[keep], acts[keep], durs[keep], samples[keep])
                g = np.array([cost[p] for p in parents[keep]]) + durs[keep]
                cost.extend(g.tolist())
                pri = g if h is None else g + self.weight * np.asarray(h(ends[keep]))
                for p, v in zip(pri.tolist(), new.tolist(), strict=True):
                    heapq.heappush(heap, (p, counter, v))
                    counter += 1
        out.update(tree=tree.freeze(), status=SEARCH_EXHAUSTED)
        return out

    def _motions(self, model, x: np.ndarray):
        """Groups of motions from states ``x`` ``(N, n)``: (end states, valid, samples,
        row of x, actions, durations), one group per distinct duration."""
        n = len(x)
        if self.primitives is None:
            groups = [(model.dt, model.actions)]
        else:
            groups = self._groups
        for d, acts in groups:
            k = len(acts)
            step = model.propagate(np.repeat(x, k, axis=0), np.tile(acts, (n, 1)), d)
            yield (
                step.states,
                step.valid,
                step.samples,
                np.repeat(np.arange(n), k),
                np.tile(acts, (n, 1)),
                np.full(n * k, d),
            )
