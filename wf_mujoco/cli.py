"""The ``wf-mujoco`` command.

wf-mujoco demo [--out DIR] [--suite NAME] [--workers N] [--no-videos]
wf-mujoco rollout SCENARIO [--plan NAME] [--plan-param K=V ...] [--filter NAME]
                  [--filter-param K=V ...] [--planner NAME] [--mismatch K=V ...] [--json]
wf-mujoco render SCENARIO --out FILE.mp4 [the rollout options]
wf-mujoco gap SCENARIO [--samples N] [--horizon H]
wf-mujoco identify SCENARIO [--mismatch K=V ...] [--rollouts R] [--duration S] [--params a,b]
                   [--samples N] [--horizon H] [--json]
wf-mujoco suite list | show | run | status | report | export
wf-mujoco scenarios list [--tag TAG] | show NAME_OR_PATH [--out FILE.png]
wf-mujoco plans list | filters list | planners list | systems list | mismatch list [--json]

Wherever a name is taken (``--plan``, ``--filter``, ``--planner``), a plugin reference
``package.module:attribute`` is too; ``K=V`` values are TOML (``kp=2.0``,
``cells=[41, 41, 9, 9]``, ``method="fast-marching"``), bare words are strings.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from wf_mujoco.errors import WfError, not_utf8_error, os_error_message, shorten


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wf-mujoco",
        description="Motion Planning: Wild Frontiers, runnable: plans on simplified models, "
        "executed in MuJoCo.",
    )
    parser.add_argument(
        "--debug",
        action="store_true",
        default=os.environ.get("WF_MUJOCO_DEBUG", "") not in ("", "0"),
        help="show the traceback of every error (also: WF_MUJOCO_DEBUG=1)",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo", help="run and report the quick robustness suite (about 2 minutes)"
    )
    demo.add_argument("--out", default="wf_demo", help="output directory (default: wf_demo)")
    demo.add_argument("--suite", default="quick", help="the suite (default: quick)")
    demo.add_argument("--workers", type=int, default=2, help="local processes (default: 2)")
    demo.add_argument("--no-videos", action="store_true", help="skip the videos")
    demo.add_argument("--no-progress", action="store_true", help="hide the progress bar")

    def world_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("scenario", help="a built-in scenario name or a .toml path")
        p.add_argument(
            "--plan",
            help="plan name or package.module:attr (default: tracker; 'planner' with --planner)",
        )
        p.add_argument(
            "--plan-param",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="a parameter of the plan (repeatable; see `wf-mujoco plans list`)",
        )
        p.add_argument("--filter", default="perfect", help="filter name (default: perfect)")
        p.add_argument(
            "--filter-param",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="a parameter of the filter (repeatable; see `wf-mujoco filters list`)",
        )
        p.add_argument(
            "--planner",
            help="run a Section II planner's solution (plan 'planner' with planner=NAME); "
            "its parameters go in --plan-param",
        )
        p.add_argument(
            "--mismatch",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="a mismatch, e.g. mass_scale=1.2 or friction_scale=uniform:0.3 (repeatable)",
        )
        p.add_argument("--seed", type=seed_argument, default=0, help=SEED_HELP)
        p.add_argument(
            "--horizon",
            type=horizon_argument,
            help="seconds, at least one control period and at most a day (default: the scenario's)",
        )
        p.add_argument(
            "--time-limit",
            type=time_limit_argument,
            default=ROLLOUT_TIME_LIMIT,
            metavar="S",
            help="stop the rollout with status time-limit after S seconds of wall time, as a "
            f"suite's time_limit (default: {ROLLOUT_TIME_LIMIT:g})",
        )

    def video_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--camera", default="track", choices=["track", "top"])
        p.add_argument("--width", type=int, default=320)
        p.add_argument("--height", type=int, default=240)
        p.add_argument("--fps", type=positive_float, help="frames per second (default: real time)")
        p.add_argument(
            "--quality",
            default="fast",
            choices=["fast", "default"],
            help="fast: no shadows or reflections (default)",
        )

    roll = sub.add_parser("rollout", help="one closed-loop rollout in MuJoCo")
    world_options(roll)
    roll.add_argument(
        "--video", help="also render it to this .mp4 or .gif (a directory: <scenario>_seed<k>.mp4)"
    )
    roll.add_argument(
        "--save", help="save the rollout record to this .npz (a directory: <scenario>_seed<k>.npz)"
    )
    roll.add_argument("--json", action="store_true", help="print one JSON object")
    video_options(roll)

    rend = sub.add_parser("render", help="render a closed-loop rollout to a video")
    world_options(rend)
    rend.add_argument(
        "--out", required=True, help="the video file (.mp4 or .gif; a directory: one in it)"
    )
    video_options(rend)

    gap = sub.add_parser("gap", help="prediction error of the model f against MuJoCo")
    gap.add_argument("scenario", help="a built-in scenario name or a .toml path")
    gap.add_argument(
        "--samples",
        type=count_argument(MAX_GAP_SAMPLES),
        default=32,
        help=f"random (state, action) pairs, 1 to {MAX_GAP_SAMPLES}",
    )
    gap.add_argument(
        "--horizon",
        type=count_argument(MAX_GAP_PERIODS),
        default=20,
        help=f"H, in control periods, 1 to {MAX_GAP_PERIODS}",
    )
    gap.add_argument(
        "--mismatch",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help=f"the mismatched setting (default: {' '.join(DEFAULT_GAP_MISMATCH)})",
    )
    gap.add_argument("--seed", type=seed_argument, default=0, help=SEED_HELP)
    gap.add_argument("--json", action="store_true", help="print JSON rows")

    ident = sub.add_parser(
        "identify",
        help="fit f's parameters to true-world rollouts, and the model gap before and after",
    )
    ident.add_argument("scenario", help="a built-in scenario name or a .toml path")
    ident.add_argument(
        "--mismatch",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="the true world's mismatch, e.g. mass_scale=1.3 (repeatable; a distribution is "
        "sampled once; default: none, the nominal world)",
    )
    ident.add_argument("--seed", type=seed_argument, default=0, help=SEED_HELP)
    ident.add_argument(
        "--rollouts",
        type=count_argument(MAX_IDENTIFY_ROLLOUTS),
        default=3,
        help=f"exploratory rollouts, 1 to {MAX_IDENTIFY_ROLLOUTS} (default: 3)",
    )
    ident.add_argument(
        "--duration",
        type=positive_float,
        default=8.0,
        metavar="S",
        help="simulated seconds of each rollout (default: 8)",
    )
    ident.add_argument(
        "--params",
        metavar="A,B",
        help="the parameters to fit, comma-separated (default: the system's defaults, e.g. "
        "speed_gain,steering_gain for a car; add wheelbase to fit it too)",
    )
    ident.add_argument(
        "--window",
        type=count_argument(MAX_GAP_PERIODS),
        default=5,
        help="H of the fit's prediction windows, in control periods (default: 5)",
    )
    ident.add_argument(
        "--settle",
        type=_at_least_zero,
        default=10,
        help="control periods a command is held before a window may start (default: 10)",
    )
    ident.add_argument(
        "--samples",
        type=count_argument(MAX_GAP_SAMPLES),
        default=32,
        help=f"the gap's random (state, action) pairs, 1 to {MAX_GAP_SAMPLES} (default: 32)",
    )
    ident.add_argument(
        "--horizon",
        type=count_argument(MAX_GAP_PERIODS),
        default=20,
        help=f"the gap's H, in control periods, 1 to {MAX_GAP_PERIODS} (default: 20)",
    )
    ident.add_argument("--json", action="store_true", help="print one JSON object")

    suite = sub.add_parser("suite", help="robustness evaluation suites").add_subparsers(
        dest="action", required=True
    )
    suite.add_parser("list", help="list the built-in suites")
    sshow = suite.add_parser("show", help="print a suite's TOML (copy it to make your own)")
    sshow.add_argument("name")
    srun = suite.add_parser("run", help="run (or resume) a suite into a results database")
    srun.add_argument("suite", help="a built-in suite name or a .toml path")
    srun.add_argument("--db", required=True, help="the SQLite results file")
    where = srun.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=_at_least_one, default=None, help="local processes (default: cores)"
    )
    where.add_argument("--scheduler", help="address of a Dask scheduler, e.g. tcp://host:8786")
    where.add_argument(
        "--dask-local",
        type=_at_least_one,
        metavar="N",
        help="start a local Dask cluster of N worker processes (N ≥ 1)",
    )
    srun.add_argument(
        "--dashboard",
        default="127.0.0.1:8787",
        metavar="HOST:PORT",
        help="--dask-local: where its dashboard listens (default 127.0.0.1:8787, this "
        "machine only; 'off' for none)",
    )
    srun.add_argument("--no-progress", action="store_true")
    srun.add_argument(
        "--worker-timeout",
        type=positive_float,
        default=60.0,
        metavar="S",
        help="Dask: stop after S seconds without a worker (default: 60)",
    )
    sstat = suite.add_parser("status", help="how many rollouts are done, failed, left")
    sstat.add_argument("db")
    sstat.add_argument("--json", action="store_true")
    srep = suite.add_parser("report", help="curves, box plots, tables and videos")
    srep.add_argument("db")
    srep.add_argument("--out", required=True, help="output directory")
    srep.add_argument("--no-videos", action="store_true", help="skip the re-simulated videos")
    srep.add_argument("--ompl", help="also write OMPL's benchmark log (Planner Arena)")
    sexp = suite.add_parser(
        "export",
        help="export the rollouts, typed, as CSV (with its .schema.json) or Parquet",
    )
    sexp.add_argument("db")
    fmt = sexp.add_mutually_exclusive_group(required=True)
    fmt.add_argument("--csv")
    fmt.add_argument("--parquet")

    scen = sub.add_parser("scenarios", help="list or show scenarios").add_subparsers(
        dest="action", required=True
    )
    ls = scen.add_parser("list", help="list the built-in scenarios")
    ls.add_argument("--tag", help="only scenarios with this tag")
    show = scen.add_parser("show", help="describe a scenario and optionally draw it")
    show.add_argument("name", help="a built-in name or a path to a .toml file")
    show.add_argument("--out", help="write a figure to this file (png, pdf, svg)")

    for kind, what in (
        ("plans", "feedback plans"),
        ("filters", "filters"),
        ("planners", "Section II planners"),
        ("mismatch", "mismatch kinds"),
    ):
        kp = sub.add_parser(kind, help=f"list the {what}").add_subparsers(
            dest="action", required=True
        )
        kl = kp.add_parser("list", help=f"the {what}, built-in and plugin, with parameters")
        kl.add_argument("--json", action="store_true", help="print one JSON object per line")
    sysp = sub.add_parser("systems", help="list the system models").add_subparsers(
        dest="action", required=True
    )
    sl = sysp.add_parser("list", help="list the registered systems")
    sl.add_argument("--json", action="store_true", help="print one JSON object per line")
    return parser


def _demo(args: argparse.Namespace) -> None:
    from wf_mujoco.demo import run_demo

    if args.workers < 1:
        raise WfError("--workers must be at least 1")
    files, table = run_demo(
        args.out,
        suite=args.suite,
        workers=args.workers,
        videos=not args.no_videos,
        progress=not args.no_progress,
    )
    print(table)
    for kind, path in files.items():
        print(f"{kind}: {path}")


DEFAULT_GAP_MISMATCH = ("mass_scale=uniform:0.2", "actuator_gain_scale=uniform:0.2")


def _json_value(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _rollout(args: argparse.Namespace, *, video: str | None = None) -> None:
    from wf_mujoco import scenarios
    from wf_mujoco.assembly import render_run, run_rollout
    from wf_mujoco.scenarios.loader import check_horizon

    sc = scenarios.load(args.scenario)
    # Where the files go is settled before the rollout runs, so a bad path costs nothing.
    if video:
        from wf_mujoco.render.video import VIDEO_SUFFIXES

        option = "--out" if args.command == "render" else "--video"
        video = _output_file(video, option, sc.name, args.seed, VIDEO_SUFFIXES)
    save = getattr(args, "save", None)
    if save:
        save = _output_file(save, "--save", sc.name, args.seed, (".npz",))
    plan_params = parse_params(args.plan_param, "--plan-param")
    plan = args.plan or ("planner" if args.planner else "tracker")
    if args.planner:
        if plan != "planner":
            raise WfError(f"--planner runs the plan 'planner'; drop --plan {plan} or --planner")
        plan_params["planner"] = args.planner
    if args.horizon is not None:  # against this scenario's period, before anything is built
        check_horizon(args.horizon, sc.true_world.control_period, name="--horizon")
    run = run_rollout(
        sc,
        plan=plan,
        filter=args.filter,
        mismatch=args.mismatch,
        seed=args.seed,
        horizon=args.horizon,
        plan_params=plan_params,
        filter_params=parse_params(args.filter_param, "--filter-param"),
        wall_limit=args.time_limit,
    )
    r = run.rollout
    metrics = r.metrics(sc) | {"mismatch": r.info["mismatch_values"], "seed": args.seed}
    plan_info = r.info.get("plan_info")
    if plan_info:  # an MPC's solver counts, an identified model (per-period lists: --save)
        metrics["plan_info"] = {k: v for k, v in plan_info.items() if not isinstance(v, list)}
    if video:
        metrics["video"] = str(
            render_run(
                run,
                video,
                camera=args.camera,
                width=args.width,
                height=args.height,
                fps=args.fps,
                fast=args.quality == "fast",
                progress=not getattr(args, "json", False),
            )
        )
    if save:
        metrics["saved"] = str(r.save(save))
    if getattr(args, "json", False):
        print(json.dumps({k: _json_value(v) for k, v in metrics.items()}))
        return
    print(f"{sc.name}: {r.status} after {metrics['time']:.2f} s ({r.steps} steps): {r.reason}")
    print(
        f"  final error {metrics['final_error']:.3f} (≤ 1 is inside the goal), path "
        f"{metrics['path_length']:.2f} m, control effort {metrics['control_effort']:.3g}"
    )
    if r.info["mismatch_values"]:
        print(f"  mismatch: {r.info['mismatch_values']}")
    info = metrics.get("plan_info", {})
    if "solves" in info:
        print(
            f"  plan: {info['solves']} solves, {info['fallbacks']} fallbacks "
            f"({', '.join(f'{k} {v}' for k, v in info['status_counts'].items())})"
        )
    for name, fit in info.get("identified", {}).items():
        print(
            f"  identified {name}: {fit['estimate']:.4g} (nominal {fit['nominal']:.4g}, "
            f"95 % {fit['low']:.4g} to {fit['high']:.4g})"
        )
    for key, what in (("video", "the video"), ("saved", "the rollout record")):
        if key in metrics:
            print(f"wrote {metrics[key]} ({what})")


def _render(args: argparse.Namespace) -> None:
    _rollout(args, video=args.out)


def _gap(args: argparse.Namespace) -> None:
    import numpy as np

    from wf_mujoco import scenarios
    from wf_mujoco.sim.gap import format_gap, measure_gap
    from wf_mujoco.sim.mismatch import MismatchSpec
    from wf_mujoco.sim.world import TrueWorld, build_world_model

    if args.samples < 1 or args.horizon < 1:
        raise WfError("--samples and --horizon must be at least 1")
    sc = scenarios.load(args.scenario)
    spec = MismatchSpec.parse(args.mismatch if args.mismatch else DEFAULT_GAP_MISMATCH)
    nominal = build_world_model(sc)
    rows = []
    for label, mismatch in (("nominal", None), (" ".join(spec.to_strings()), spec)):
        rng = np.random.default_rng(args.seed)

        def make(rng, mismatch=mismatch):
            seed = int(rng.integers(2**31))
            if mismatch is None:
                return TrueWorld(sc, seed=seed, world_model=nominal)
            return TrueWorld(sc, mismatch=mismatch, seed=seed)

        rows += measure_gap(
            make, sc, samples=args.samples, horizon=args.horizon, rng=rng, setting=label
        )
    if args.json:
        print(json.dumps([{k: _json_value(v) for k, v in r.as_dict().items()} for r in rows]))
    else:
        print(f"{sc.name} ({sc.system.name}): error of f's prediction against MuJoCo")
        print(format_gap(rows))


def _identify(args: argparse.Namespace) -> None:
    import time

    from wf_mujoco import scenarios
    from wf_mujoco.sim.gap import format_gap, measure_gap
    from wf_mujoco.sim.identify import identify
    from wf_mujoco.sim.mismatch import MismatchSample, MismatchSpec, geometry_overrides
    from wf_mujoco.sim.world import TrueWorld, build_world_model

    sc = scenarios.load(args.scenario)
    params = None
    if args.params is not None:
        params = [p.strip() for p in args.params.split(",") if p.strip()]
    rng = np.random.default_rng(args.seed)
    spec = MismatchSpec.parse(args.mismatch)
    sample = spec.sample(rng) if spec else MismatchSample({})
    model = identify(
        sc,
        sample,
        rng=rng,
        rollouts=args.rollouts,
        duration=args.duration,
        params=params,
        window=args.window,
        settle=args.settle,
    )
    start = time.perf_counter()
    world_model = build_world_model(
        sc, geometry=geometry_overrides(sample), lag_ready="actuator_lag" in sample.values
    )

    def make(rng):
        return TrueWorld(
            sc, mismatch=sample, seed=int(rng.integers(2**31)), world_model=world_model
        )

    gap = {}
    for label, predictor in (("nominal", None), ("identified", model)):
        # One seed for both: the same states, actions and worlds, a paired comparison.
        gap[label] = measure_gap(
            make,
            sc,
            samples=args.samples,
            horizon=args.horizon,
            rng=np.random.default_rng([args.seed, 1]),
            setting=f"{label} f",
            model=predictor,
        )
    gap_seconds = time.perf_counter() - start
    record = model.to_dict()
    if args.json:
        out = {
            "scenario": sc.name,
            "system": sc.system.name,
            "mismatch": sample.to_dict(),
            "seed": args.seed,
            "params": record["params"],
            "gains": record["gains"],
            "residual_rms": record["residual_rms"],
            "condition": record["condition"],
            "correlation": record["correlation"],
            "at_bound": record["at_bound"],
            "samples": model.samples,
            "window": model.window,
            "gap": {
                k: [{n: _json_value(v) for n, v in r.as_dict().items()} for r in rows]
                for k, rows in gap.items()
            },
            "seconds": {
                "collect": model.collect_seconds,
                "fit": model.fit_seconds,
                "gap": gap_seconds,
            },
        }
        print(json.dumps(out))
        return
    from wf_mujoco.textable import format_table

    world = ", ".join(f"{k}={v:g}" for k, v in sample.values.items()) or "no mismatch"
    print(
        f"{sc.name} ({sc.system.name}), true world with {world}: {model.samples} windows of "
        f"{model.window} periods from {args.rollouts} rollouts (collect "
        f"{model.collect_seconds:.2f} s, fit {model.fit_seconds:.2f} s)"
    )
    body = [
        [name, model.nominal[name], model.estimates[name], model.std[name], *model.intervals[name]]
        for name in model.names
    ]
    print(format_table(["parameter", "nominal", "estimate", "std", "95% low", "95% high"], body))
    print(
        f"residual RMS {model.residual_rms:.3g} (≈ 1: the sensor noise alone), "
        f"condition number {model.condition:.3g}, largest |correlation| {model.trade_off:.4f}"
    )
    if model.trade_off > TRADE_OFF or model.at_bound:
        bound = f"; {', '.join(model.at_bound)} at a bound of the fit" if model.at_bound else ""
        print(
            f"note: parameters trade off against each other (|correlation| "
            f"{model.trade_off:.4f}{bound}): the data fix a combination of them, not each "
            "one; fit fewer with --params"
        )
    print(f"model gap against this world (same states and actions for both, {gap_seconds:.2f} s):")
    print(format_gap(gap["nominal"] + gap["identified"]))


TRADE_OFF = 0.95
"""``identify`` notes an |correlation| above this between two fitted parameters."""
MAX_IDENTIFY_ROLLOUTS = 1000


def _at_least_zero(text: str) -> int:
    """An argparse type: a whole number ≥ 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a whole number ≥ 0, got {text!r}")
    return value


def _existing_db(path: str):
    """The results database at ``path``, read-only: a reading command creates nothing."""
    from wf_mujoco.evaluation.store import ResultStore

    return ResultStore(path, readonly=True)


def _at_least_one(text: str) -> int:
    """An argparse type: a whole number ≥ 1 (worker counts)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number ≥ 1, got {text!r}")
    return value


def _suite_list(args: argparse.Namespace) -> None:
    from wf_mujoco.evaluation.spec import load_suite, suite_names

    names = suite_names()
    width = max(map(len, names), default=0)
    for name in names:
        spec = load_suite(name)
        print(
            f"{name:<{width}} {spec.total:>6} rollouts in {len(spec.cells()):>4} cells  "
            f"{' '.join(spec.description.split())[:70]}"
        )


def _suite_show(args: argparse.Namespace) -> None:
    from wf_mujoco.evaluation.spec import suite_text

    print(suite_text(args.name)[0], end="")


def _suite_run(args: argparse.Namespace) -> None:
    import os

    from wf_mujoco.evaluation.runner import run_suite
    from wf_mujoco.evaluation.spec import load_suite

    spec = load_suite(args.suite)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    stats = run_suite(
        spec,
        args.db,
        workers=workers,
        scheduler=args.scheduler,
        dask_local=args.dask_local,
        dashboard=None if args.dashboard == "off" else args.dashboard,
        progress=not args.no_progress,
        worker_timeout=args.worker_timeout,
    )
    print(stats.summary(spec.name, args.db))
    if stats.interrupted:
        print("interrupted: what finished is kept; run the same command again to resume")
        raise KeyboardInterrupt


def _suite_status(args: argparse.Namespace) -> None:
    with _existing_db(args.db) as store:
        status = store.status()
    if args.json:
        print(json.dumps(status))
    else:
        print(
            f"{status['suite']}: {status['done']}/{status['total']} done, "
            f"{status['failed']} not ok, {status['left']} left  {status.get('by_status', '')}"
        )


def _suite_report(args: argparse.Namespace) -> None:
    from wf_mujoco.evaluation.reporting import report_suite

    with _existing_db(args.db) as store:
        status = store.status()
        if not status["done"]:
            raise WfError(
                f"{args.db}: nothing to report, "
                + (
                    "its suite has no cells; run a suite with at least one cell"
                    if not status["total"]
                    else "no rollout has finished yet; run `wf-mujoco suite run` on it first"
                )
            )
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise WfError(f"--out {args.out!r} is a file; give a directory for the report")
        files = report_suite(store, out, videos=not args.no_videos, ompl=args.ompl)
    print(_wrote(files, out))


def _suite_export(args: argparse.Namespace) -> None:
    from wf_mujoco.evaluation.store import EXPORT_SCHEMA_VERSION, csv_schema_path

    with _existing_db(args.db) as store:
        if args.csv:
            rows = store.export_csv(args.csv)
            wrote = f"{args.csv} and its column types to {csv_schema_path(args.csv)}"
        else:
            rows = store.export_parquet(args.parquet)
            wrote = args.parquet
    print(f"wrote {rows} rows to {wrote} (export schema {EXPORT_SCHEMA_VERSION})")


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

    if args.out:
        _check_figure_suffix(args.out)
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
        print(f"wrote {save_figure(scenario_figure(sc), args.out)} (the scenario's figure)")


def _check_figure_suffix(path: str) -> None:
    """WfError unless ``path`` ends in a suffix matplotlib writes (.png, .pdf, .svg, ...)."""
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    suffix = os.path.splitext(path)[1].lower().lstrip(".")
    if suffix not in formats:
        got = f"'.{suffix}'" if suffix else "no suffix"
        raise WfError(
            f"--out {shorten(path)}: a figure file ends in one of "
            f"{', '.join('.' + f for f in sorted(formats))}; got {got}"
        )


MAX_SEED = 2**63 - 1
ROLLOUT_TIME_LIMIT = 600.0
"""``--time-limit``'s default [s of wall time]: a suite's default ``time_limit``."""
MAX_GAP_SAMPLES = 100_000
MAX_GAP_PERIODS = 10_000


def horizon_argument(text: str) -> float:
    """An argparse type: a horizon, finite seconds in (0, a day] (the period, later)."""
    from wf_mujoco.scenarios.loader import MAX_HORIZON

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(value) and 0 < value <= MAX_HORIZON):
        raise argparse.ArgumentTypeError(
            f"a horizon is a finite number of seconds in (0, {MAX_HORIZON:g}], got {text}"
        )
    return value


def time_limit_argument(text: str) -> float:
    """An argparse type: a wall-time limit, finite seconds ≥ 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds ≥ 0, got {text}")
    return value


def count_argument(maximum: int):
    """An argparse type: a whole number in [1, maximum]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not 1 <= value <= maximum:
            raise argparse.ArgumentTypeError(f"must be 1 to {maximum}, got {value}")
        return value

    parse.__name__ = "count"
    return parse


SEED_HELP = f"the world's seed, a whole number 0 to {MAX_SEED} (default: 0)"


def seed_argument(text: str) -> int:
    """An argparse type: a seed, a whole number in [0, 2**63) (NumPy's SeedSequence takes
    any non-negative integer; the results store keeps 64-bit signed ones)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"a seed is 0 to {MAX_SEED}, got {value}")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def _output_file(given: str, option: str, name: str, seed: int, suffixes: tuple[str, ...]) -> str:
    """The file ``option`` writes: ``given`` itself when it ends in one of ``suffixes``,
    ``given/<name>_seed<seed><suffix>`` when it is a directory (existing, or ending in
    ``/``); anything else is a one-line error, never a file of another name."""
    from wf_mujoco.errors import ConfigError
    from wf_mujoco.paths import inside, safe_name

    path = Path(given)
    if path.is_dir() or given.endswith(("/", os.sep)):
        return str(inside(path, f"{safe_name(name)}_seed{seed}{suffixes[0]}"))
    if path.suffix not in suffixes:
        raise ConfigError(
            f"{option} {given!r}: give a file ending in {' or '.join(suffixes)}, or a "
            f"directory (an existing one, or a name ending in '/') to write "
            f"<scenario>_seed<k>{suffixes[0]} into"
        )
    return given


def _wrote(files: dict[str, Path], out: Path) -> str:
    """One line naming what a report wrote: its summaries, how many figures and videos."""
    names = [n for n in files if n.startswith("summary.")]
    figures = sum(n.endswith(".png") for n in files)
    videos = sum(n.startswith("videos/") for n in files)
    counts = f"{figures} figure{'s' * (figures != 1)}, {videos} video{'s' * (videos != 1)}"
    line = f"wrote {', '.join(names)}, {counts} into {out}{os.sep}"
    return line + (f" and the OMPL log {files['ompl']}" if "ompl" in files else "")


def parse_params(items: list[str], option: str) -> dict:
    """``KEY=VALUE`` strings as a dict; VALUE is a TOML value, or a string if it is not one."""
    import tomllib

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise WfError(f"{option} {item!r}: write KEY=VALUE, e.g. {option} kp=2.0")
        try:
            out[key] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = value  # a bare word: method=fast-marching
    return out


def _registry_rows(kind: str) -> list[dict]:
    """Name, origin, capabilities and parameters of every entry of a registry."""
    from wf_mujoco.registry import REQUIRED

    if kind == "plans":
        from wf_mujoco.assembly import PLANS as registry
    elif kind == "filters":
        from wf_mujoco.assembly import FILTERS as registry
    elif kind == "planners":
        from wf_mujoco.planning import PLANNERS as registry
    elif kind == "mismatch":
        from wf_mujoco.sim.mismatch import MISMATCH as registry
    else:
        from wf_mujoco.systems.registry import SYSTEMS as registry
    rows = []
    for entry in registry.entries():
        params, open_ = entry.parameters()
        row = {
            "name": entry.name,
            "origin": entry.origin,
            "parameters": {
                k: ("(required)" if v is REQUIRED else _json_default(v)) for k, v in params.items()
            },
            "more_parameters": open_,
            "summary": entry.summary,
        }
        if kind == "systems":
            try:  # the tags a default-built system carries, those its parameters decide too
                row["tags"] = sorted(registry.make(entry.name).tags)
            except Exception:  # a plugin system without defaults: its declared tags
                row["tags"] = sorted(entry.tags)
        elif kind == "mismatch":
            k = entry.factory
            row |= {"kind": k.kind, "nominal": k.nominal, "unit": k.unit, "summary": k.description}
            row["requires"] = list(k.requires)
            del row["parameters"], row["more_parameters"]
        else:
            row["requires"] = list(entry.requires)
        rows.append(row)
    return rows


def _json_default(value):
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    try:
        json.dumps(value)
    except TypeError:
        return repr(value)
    return value


def _registry_list(args: argparse.Namespace) -> None:
    rows = _registry_rows(args.command)
    if getattr(args, "json", False):
        for row in rows:
            print(json.dumps(row))
        return
    for row in rows:
        needs = row.get("requires")
        head = row["name"] + ("" if row["origin"] == "built-in" else f"  [{row['origin']}]")
        print(head)
        if row.get("summary"):
            print(f"    {row['summary']}")
        if "tags" in row:
            print(f"    tags: {', '.join(row['tags']) or '-'}")
        if needs is not None:
            print(f"    needs: {' and '.join(needs) or 'any system'}")
        if "kind" in row:
            print(f"    {row['kind']} kind, nominal {row['nominal']:g} {row['unit']}")
        if "parameters" in row:
            params = ", ".join(f"{k}={v}" for k, v in row["parameters"].items())
            more = " (and more, passed on)" if row["more_parameters"] else ""
            print(f"    parameters: {params or '-'}{more}")
    if args.command == "plans":
        print(
            "every plan also takes model=nominal|identified (built on f identified in each "
            "world; options in an identification table)"
        )


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``wf-mujoco``; returns the exit status."""
    args = _parser().parse_args(argv)
    handlers = {
        ("demo", None): _demo,
        ("rollout", None): lambda a: _rollout(a, video=a.video),
        ("render", None): _render,
        ("gap", None): _gap,
        ("identify", None): _identify,
        ("suite", "list"): _suite_list,
        ("suite", "show"): _suite_show,
        ("suite", "run"): _suite_run,
        ("suite", "status"): _suite_status,
        ("suite", "report"): _suite_report,
        ("suite", "export"): _suite_export,
        ("scenarios", "list"): _scenarios_list,
        ("scenarios", "show"): _scenarios_show,
        ("systems", "list"): _registry_list,
        ("plans", "list"): _registry_list,
        ("filters", "list"): _registry_list,
        ("planners", "list"): _registry_list,
        ("mismatch", "list"): _registry_list,
    }
    try:
        handlers[(args.command, getattr(args, "action", None))](args)
    except KeyboardInterrupt:
        print("wf-mujoco: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `wf-mujoco plans list | head`
        sys.stderr.close()
        return 0
    except (WfError, OSError, UnicodeDecodeError) as exc:
        if args.debug:
            raise
        print(f"wf-mujoco: error: {_one_line(exc, args)}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug: its traceback is what a report needs, so keep it
        if args.debug:
            raise
        import traceback

        traceback.print_exc()
        print(
            f"wf-mujoco: internal error: {type(exc).__name__}; this is a bug (of wf-mujoco or "
            "a plugin): please report it with the traceback above",
            file=sys.stderr,
        )
        return 70  # EX_SOFTWARE
    return 0


OUTPUT_OPTIONS = ("out", "csv", "parquet", "save", "video", "ompl")
"""The options that name a file or directory the command writes."""


def _one_line(exc: Exception, args: argparse.Namespace) -> str:
    """The one-line message of an ordinary mistake: a WfError, a file's OSError, bad bytes."""
    if isinstance(exc, WfError):
        return " ".join(str(exc).split("\n"))
    if isinstance(exc, UnicodeDecodeError):
        return str(not_utf8_error(exc, "the input"))
    return os_error_message(exc, verb=_verb(exc, args))


def _verb(exc: OSError, args: argparse.Namespace) -> str:
    """``write`` when the failing path is (inside, or a parent of) a path the command
    writes, ``read`` when it is one it reads, else ``open``."""
    if exc.filename is None:
        return "open"
    failed = os.path.abspath(os.fsdecode(exc.filename))
    written = [getattr(args, o, None) for o in OUTPUT_OPTIONS]
    read = [getattr(args, o, None) for o in ("scenario", "suite", "name")]
    if (args.command, getattr(args, "action", None)) == ("suite", "run"):
        written.append(args.db)
    else:
        read.append(getattr(args, "db", None))
    for verb, given in (("write", written), ("read", read)):
        for value in given:
            if not isinstance(value, str) or not value:
                continue
            path = os.path.abspath(value)
            if failed == path or _inside(failed, path) or _inside(path, failed):
                return verb
    return "open"


def _inside(path: str, directory: str) -> bool:
    return path.startswith(directory.rstrip(os.sep) + os.sep)


if __name__ == "__main__":
    sys.exit(main())
