"""The five-step design procedure at the end of Section IV, worked through for one task.

Task: a differential-drive robot with only a ring of rangefinders must reach a goal in
``symmetric-room``, a room whose walls and benches are symmetric under a half turn but
for one pillar. The script goes through the tutorial's five steps with this package and
prints what each step decides, measured:

1. Formulate the task and the system: the robot, the environment, the sensors.
2. Define the models: X, the sensor mapping h and the state transition f, and how far
   f is from MuJoCo (the model gap); h is not injective (a pose and its twin read alike).
3. Determine an I-space with a practical filter: what each candidate filter costs per
   update and in memory (counter, I = Y, EKF from the start, particle posterior).
4. Express the goal over the I-space: I_G = {η : P(x ∈ X_G | η) ≥ p}. The counter
   I-space cannot say whether the goal is reached (Step 4 fails, as the tutorial warns);
   the particle posterior can.
5. Compute a plan over the I-space and run it in MuJoCo: the certainty-equivalent
   tracker on the posterior's mean against ``localize`` (resolve the twin ambiguity
   first, then commit), with open loop and the true state as references.

    python scripts/five_step_design.py                 # 3 seeds per plan, ~3 min
    python scripts/five_step_design.py --seeds 10 --start-error 0.3
    python scripts/five_step_design.py --seeds 1 --horizon 30
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wf_mujoco import scenarios
from wf_mujoco.angles import wrap_angle
from wf_mujoco.assembly import make_filter, make_plan
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.gap import format_gap, measure_gap
from wf_mujoco.sim.mismatch import MismatchSpec
from wf_mujoco.sim.world import TrueWorld, build_world_model

SCENARIO = "symmetric-room"
CONFIDENCE = 0.9  # p of Step 4


def twin(x: np.ndarray, sc) -> np.ndarray:
    """The pose a half turn about the room's centre maps ``x`` to ``(..., 3)``."""
    x0, y0, x1, y1 = sc.workspace.bounds
    out = np.array(x, dtype=float)
    out[..., 0], out[..., 1] = x0 + x1 - out[..., 0], y0 + y1 - out[..., 1]
    out[..., 2] = wrap_angle(out[..., 2] + np.pi)
    return out


def step1(sc) -> None:
    print("Step 1 - the task and the system")
    print(f"  {sc.summary}; start {sc.start.round(2)}")
    print(f"  goal: within {sc.goal.tolerance[:2]} m of {sc.goal.center[:2]} (any heading)")
    s = sc.sensors
    print(
        f"  sensors: {s.rangefinders} rangefinders to {s.range_max} m, gps={s.gps}, "
        f"compass={s.compass}: the robot does not know where it starts"
    )


def step2(sc, rng: np.random.Generator) -> None:
    print("Step 2 - the models: X, h, f")
    print("  X = SE(2) poses (x, y, θ); f: differential drive; h: ray casts in the known map")
    world = TrueWorld(sc)
    filt = make_filter("particle", world)
    poses = np.array([sc.start, [5.0, 1.2, 1.0], [6.0, 2.0, 2.0]])  # pillar out of range
    dz = np.abs(filt.model.predict(poses) - filt.model.predict(twin(poses, sc))).max(axis=1)
    print(f"  |h(x) − h(twin(x))| max over rays at three poses: {dz.round(3)} m")
    near = np.array([[9.5, 1.0, 0.0]])
    dz_near = np.abs(filt.model.predict(near) - filt.model.predict(twin(near, sc))).max()
    print(
        f"  ... and {dz_near:.2f} m with the pillar in range: h is not injective, so no "
        "filter can hold one pose until the robot has been near the pillar"
    )
    nominal = build_world_model(sc)
    rows = measure_gap(
        lambda r: TrueWorld(sc, seed=int(r.integers(2**31)), world_model=nominal),
        sc,
        samples=8,
        horizon=20,
        rng=rng,
    )
    print("  model gap of f against MuJoCo (wf-mujoco gap):")
    print("    " + format_gap(rows).replace("\n", "\n    "))


def _filter_cost(name: str, sc, steps: int = 20) -> tuple[float, int]:
    """Mean time per update [s] and the I-state's memory [bytes] of filter ``name``."""
    world = TrueWorld(sc)
    world.reset()
    filt = make_filter(name, world)
    filt.reset(sc.start[None])
    filt.update(None, world.observe()[None], world.state()[None])
    u = np.zeros((1, sc.system.action_dim))
    t0 = time.perf_counter()
    for _ in range(steps):
        world.apply(u[0])
        filt.update(u, world.observe()[None], world.state()[None])
    dt = (time.perf_counter() - t0) / steps
    memory = sum(
        getattr(filt, a).nbytes
        for a in ("particles", "weights", "covariance", "x", "P")
        if isinstance(getattr(filt, a, None), np.ndarray)
    )
    return dt, memory


def step3(sc) -> None:
    print("Step 3 - an I-space with a practical filter")
    p = len(TrueWorld(sc).observation_names)
    print("  counter (open loop): η = k, one integer; nothing learnt from y")
    print(f"  I = Y (sensor feedback): η = y, {p} readings, no memory; not a pose")
    for name, why in (
        ("ekf", "a pose, but only if the start is known (here it is not)"),
        ("particle", "the posterior over poses: holds both twins"),
    ):
        try:
            dt, memory = _filter_cost(name, sc)
        except Exception as exc:  # a filter that cannot run on these sensors says why
            print(f"  {name}: not available here ({exc})")
            continue
        period = TrueWorld(sc).control_period
        print(
            f"  {name}: {1e3 * dt:.2f} ms per update ({dt / period:.2f} × the {1e3 * period:g} ms "
            f"control period here), {memory / 1e3:.1f} kB; {why}"
        )
    print("  chosen: the particle posterior (it keeps every hypothesis; KLD-sized cloud)")


def goal_probability(filt, sc, b: int = 0) -> float:
    """P(x ∈ X_G | η): the weight of the particles inside the goal region."""
    return float(filt.weights[b][sc.in_goal(filt.particles[b])].sum())


def step4(sc) -> None:
    print(f"Step 4 - the goal over I: I_G = {{η : P(x ∈ X_G | η) ≥ {CONFIDENCE}}}")
    print("  counter: P(x ∈ X_G | k) is not determined by k: no I-state certifies the goal")
    world = TrueWorld(sc)
    world.reset()
    filt = make_filter("particle", world)
    filt.reset(sc.start[None])
    filt.update(None, world.observe()[None], None)
    print(
        f"  particle posterior at the start: P(x ∈ X_G | η_0) = {goal_probability(filt, sc):.3f}; "
        "the same kind of test, the weight of the heaviest mode ≥ p, is what Step 5's plan "
        "commits on"
    )


def step5(sc, seeds: int, horizon: float, start_error: float) -> None:
    print(
        f"Step 5 - plans over I, executed in MuJoCo (start known to σ = {start_error:g} m, "
        f"{0.1 * start_error:g} rad)"
    )
    spec = MismatchSpec.parse([f"initial_state_error=fixed:{start_error:g}"])
    cases = [
        ("tracker", "perfect", "the true state (a reference, not available)"),
        ("open-loop", "counter", "the counter I-space: actions by time"),
        ("tracker", "particle", "certainty equivalence on the posterior mean"),
        ("localize", "particle", "resolve the twin ambiguity, then commit"),
    ]
    print(f"  {'plan':<10} {'I-state':<9} {'success':>8} {'time [s]':>9} {'|x̂ − x|':>9}  what")
    for plan_name, filter_name, what in cases:
        outcomes, times, errors = [], [], []
        for seed in range(seeds):
            world = TrueWorld(sc, mismatch=spec, seed=seed)
            plan = make_plan(plan_name, sc)
            if filter_name == "particle":
                filt = make_filter("particle", world, seed=seed)
            else:  # open loop reads nothing; the perfect filter stands in for "no filter"
                filt = make_filter("perfect", world)
            r = execute(world, plan, filt, horizon=horizon)
            outcomes.append(r.status == "goal")
            times.append(r.times[-1])
            last = np.flatnonzero(np.isfinite(r.estimates[:, 0]))[-1]
            errors.append(np.hypot(*(r.estimates[last, :2] - r.states[last, :2])))
        cert = f"{np.median(errors):9.2f}" if filter_name == "particle" else f"{'-':>9}"
        print(
            f"  {plan_name:<10} {filter_name:<9} {np.mean(outcomes):8.2f} "
            f"{np.median(times):9.1f} {cert}  {what}"
        )
    print("  |x̂ − x|: median position error [m] of the estimate at the last filter update")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=3, help="rollouts per plan")
    parser.add_argument("--horizon", type=float, default=60.0, help="rollout horizon [s]")
    parser.add_argument("--seed", type=int, default=0, help="seed of the model-gap samples")
    parser.add_argument(
        "--start-error",
        type=float,
        default=0.3,
        help="σ of the true start's error [m] (and a tenth of it in rad); the open-loop "
        "plan and the tracker's path assume the scenario's start",
    )
    args = parser.parse_args()
    sc = scenarios.load(SCENARIO)
    step1(sc)
    step2(sc, np.random.default_rng(args.seed))
    step3(sc)
    step4(sc)
    step5(sc, args.seeds, args.horizon, args.start_error)


if __name__ == "__main__":
    main()
