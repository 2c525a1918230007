"""Planners by name, for scripts, the CLI and suites: ``make_planner("sst", delta_s=0.5)``.

:data:`PLANNERS` is the registry (:class:`wf_mujoco.registry.Registry`) of factories
``(**params) → Planner``; parameters are checked against the factory's signature (through
``**params`` to its bases) before it is built. Add one with :func:`register_planner`, a
``"package.module:attribute"`` reference, or an entry point in the group
``wf_mujoco.planners``. Names:

- ``rrt``: kinodynamic RRT forward from x_I (Fig. 8a), :class:`~wf_mujoco.planning.rrt.RRT`;
- ``rrt-backward``: RRT backward from the goal with a BVP to x_I (Fig. 8c);
- ``birrt``: bidirectional RRT, the trees joined by a BVP (Fig. 8d);
- ``sst``: Stable Sparse RRT, asymptotically near-optimal, :class:`~wf_mujoco.planning.sst.SST`;
- ``lattice``: Dijkstra or A* on the double-integrator lattice (Fig. 6);
- ``cell-search``: Barraquand and Latombe's cell-pruned search (Fig. 7);
- ``state-lattice``: A* over motion primitives that end on an (x, y, θ) lattice.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from wf_mujoco.planning.base import Planner
from wf_mujoco.planning.cell_search import CellSearch
from wf_mujoco.planning.lattice import LatticePlanner
from wf_mujoco.planning.primitives import StateLatticePlanner
from wf_mujoco.planning.rrt import RRT, BackwardRRT, BidirectionalRRT
from wf_mujoco.planning.sst import SST
from wf_mujoco.registry import Registry

PlannerFactory = Callable[..., Planner]

PLANNERS = Registry("planner", group="wf_mujoco.planners")
"""Planner factories by name."""

for _name, _factory in (
    ("rrt", RRT),
    ("rrt-backward", BackwardRRT),
    ("birrt", BidirectionalRRT),
    ("sst", SST),
    ("lattice", LatticePlanner),
    ("cell-search", CellSearch),
    ("state-lattice", StateLatticePlanner),
):
    PLANNERS.register(_name, _factory)


def register_planner(name: str, factory: PlannerFactory, *, replace: bool = False) -> None:
    """Make ``factory`` available as ``name``; ConfigError if the name is taken."""
    PLANNERS.register(name, factory, replace=replace)


def planner_names() -> list[str]:
    """The registered planner names (entry-point plugins included), sorted."""
    return PLANNERS.names()


def make_planner(name: str, **params: Any) -> Planner:
    """The planner ``name`` (or a ``module:attr`` reference) built with ``params``.

    Raises UnknownNameError for an unknown name and ConfigError for a parameter the
    planner does not take (naming the ones it does).
    """
    return PLANNERS.make(name, **params)
