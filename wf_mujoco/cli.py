"""The ``wf-mujoco`` command.

wf-mujoco demo [--out DIR] [--rollouts N] [--seed S] [--scenario NAME ...]
wf-mujoco scenarios list [--tag TAG]
wf-mujoco scenarios show NAME_OR_PATH [--out FILE.png]
wf-mujoco systems list
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from wf_mujoco.errors import WfError


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wf-mujoco",
        description="Motion Planning: Wild Frontiers, runnable: plans on simplified models, "
        "executed in MuJoCo.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="simulate every scenario's model and write a figure")
    demo.add_argument("--out", default="wf_demo", help="output directory (default: wf_demo)")
    demo.add_argument("--rollouts", type=int, default=8, help="rollouts per scenario")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--scenario", action="append", help="only this scenario (repeatable)")
    demo.add_argument("--no-progress", action="store_true", help="hide the progress bar")

    scen = sub.add_parser("scenarios", help="list or show scenarios").add_subparsers(
        dest="action", required=True
    )
    ls = scen.add_parser("list", help="list the built-in scenarios")
    ls.add_argument("--tag", help="only scenarios with this tag")
    show = scen.add_parser("show", help="describe a scenario and optionally draw it")
    show.add_argument("name", help="a built-in name or a path to a .toml file")
    show.add_argument("--out", help="write a figure to this file (png, pdf, svg)")

    sysp = sub.add_parser("systems", help="list the system models").add_subparsers(
        dest="action", required=True
    )
    sysp.add_parser("list", help="list the registered systems")
    return parser


def _demo(args: argparse.Namespace) -> None:
    from wf_mujoco.demo import format_demo_table, run_demo

    if args.rollouts < 1:
        raise WfError("--rollouts must be at least 1")
    path, table = run_demo(
        args.out,
        rollouts=args.rollouts,
        seed=args.seed,
        names=args.scenario,
        progress=not args.no_progress,
    )
    print(format_demo_table(table))
    print(f"figure: {path}")


def _scenarios_list(args: argparse.Namespace) -> None:
    from wf_mujoco import scenarios

    for name in scenarios.names(args.tag):
        sc = scenarios.load(name)
        print(
            f"{name:<18} {sc.system.name:<18} {len(sc.workspace.obstacles):>2} obstacles  "
            f"[{', '.join(sc.tags)}]"
        )


def _scenarios_show(args: argparse.Namespace) -> None:
    from wf_mujoco import scenarios
    from wf_mujoco.render import save_figure, scenario_figure

    sc = scenarios.load(args.name)
    system = sc.system
    with np.printoptions(precision=4, suppress=True):
        print(f"{sc.name} ({sc.source})")
        if sc.description:
            print(f"  {sc.description}")
        print(f"  system:    {system!r}")
        print(f"  state:     ({', '.join(system.state_names)})")
        print(f"  action:    ({', '.join(system.action_names)})")
        print(f"  workspace: {list(sc.workspace.bounds)}, {len(sc.workspace.obstacles)} obstacles")
        print(f"  start:     {sc.start}")
        print(f"  goal:      {sc.goal.center} ± {sc.goal.tolerance}")
        tw = sc.true_world
        print(
            f"  true world: physics dt {tw.physics_dt} s, control period "
            f"{tw.control_period} s ({tw.substeps} steps), horizon {tw.horizon} s"
        )
    if args.out:
        print(f"figure: {save_figure(scenario_figure(sc), args.out)}")


def _systems_list(args: argparse.Namespace) -> None:
    from wf_mujoco import systems

    for name in systems.names():
        s = systems.make(name)
        print(f"{name:<18} x = ({', '.join(s.state_names)})  u = ({', '.join(s.action_names)})")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``wf-mujoco``; returns the exit status."""
    args = _parser().parse_args(argv)
    handlers = {
        ("demo", None): _demo,
        ("scenarios", "list"): _scenarios_list,
        ("scenarios", "show"): _scenarios_show,
        ("systems", "list"): _systems_list,
    }
    try:
        handlers[(args.command, getattr(args, "action", None))](args)
    except WfError as exc:
        print(f"wf-mujoco: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wf-mujoco: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
