"""The closed-loop executor: every ending is an event with a reason, records round-trip."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_plan
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback import OpenLoop, Plan, rest_action
from wf_mujoco.geometry import GoalRegion
from wf_mujoco.sensing.base import PerfectState
from wf_mujoco.sim import executor
from wf_mujoco.sim.executor import Rollout, execute
from wf_mujoco.sim.model_world import ModelWorld


class Constant(Plan):
    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def action(self, eta, t):
        return np.tile(self.u, (len(eta), 1))


def test_goal_event_and_metrics_on_a_straight_run():
    sc = scenarios.load("open-field")
    world = ModelWorld(sc)
    r = execute(world, Constant([1.0, 0.0]), PerfectState(), horizon=3.0)
    assert r.status == "timeout" and "3 s" in r.reason
    m = r.metrics(sc)
    # 3 s at 1 m/s straight ahead: path length 3 m, effort ∫ u_s² dt = 3.
    assert m["path_length"] == pytest.approx(3.0)
    assert m["control_effort"] == pytest.approx(3.0)
    assert m["steps"] == 60 and not m["success"]
    np.testing.assert_allclose(r.states[-1], [6.0, 3.0, 0.0], atol=1e-12)


def test_collision_event():
    sc = scenarios.load("open-field")
    r = execute(ModelWorld(sc), Constant([-1.0, 0.0]), PerfectState())
    assert r.status == "collision" and r.collided
    assert not sc.is_free(r.states[-1])
    assert r.events[-1]["kind"] == "collision"


def test_tracker_reaches_the_goal_on_the_model():
    sc = scenarios.load("bug-trap")
    r = execute(ModelWorld(sc), make_plan("tracker", sc), PerfectState())
    assert r.success, r.reason
    assert sc.in_goal(r.states[-1])


def test_open_loop_replays_the_tracker_exactly_on_the_model():
    """The same actions on the same deterministic model give the same states."""
    sc = scenarios.load("open-field")
    plan = make_plan("open-loop", sc)
    r = execute(ModelWorld(sc), plan, PerfectState())
    assert r.success
    # The plan was recorded until halfway into the goal's tolerance: the replay enters
    # the goal on the way, along exactly the recorded states.
    np.testing.assert_array_equal(r.states, plan.reference[: len(r.states)])
    g = sc.goal
    assert GoalRegion(g.center, 0.5 * g.tolerance, g.angle_indices).contains(plan.reference[-1])


def test_clipped_actions_are_counted_as_constraint_violations():
    sc = scenarios.load("open-field")
    r = execute(ModelWorld(sc), Constant([2.0, 0.0]), PerfectState(), horizon=1.0)
    assert r.info["constraint_violations"] == r.steps == 20
    np.testing.assert_array_equal(r.actions[:, 0], 1.0)  # clipped to speed_max


class Exploding(Plan):
    def action(self, eta, t):
        return np.full((len(eta), 2), np.nan) if t > 0.2 else np.ones((len(eta), 2)) * 0.1


class BrokenWorld(ModelWorld):
    def apply(self, u):
        raise RuntimeError("solver blew up")


def test_non_finite_action_is_a_diverged_rollout():
    sc = scenarios.load("open-field")
    r = execute(ModelWorld(sc), Exploding(), PerfectState())
    assert r.status == "diverged" and "non-finite action" in r.reason


def test_failing_world_is_a_diverged_rollout_not_an_exception():
    sc = scenarios.load("open-field")
    r = execute(BrokenWorld(sc), Constant([1.0, 0.0]), PerfectState())
    assert r.status == "diverged" and "solver blew up" in r.reason


def test_rollout_saves_and_loads(tmp_path):
    sc = scenarios.load("bug-trap")
    plan = OpenLoop(np.ones((5, 2)) * 0.5, 0.05, final_action=rest_action(sc.system))
    r = execute(ModelWorld(sc), plan, PerfectState(), horizon=0.5, info={"seed": 3})
    back = Rollout.load(r.save(tmp_path / "r.npz"))
    for key in ("times", "states", "estimates", "observations", "actions"):
        np.testing.assert_array_equal(getattr(back, key), getattr(r, key))
    assert (back.status, back.reason) == (r.status, r.reason)
    assert back.info["seed"] == 3 and back.info["constraint_violations"] == 0
    assert np.isnan(back.info["nees"])  # the perfect-state filter keeps no covariance
    # The double integrator under u = 0.5 for 0.25 s then rest: v = 0.125 m/s after.
    np.testing.assert_allclose(back.states[-1, 2:], [0.125, 0.125], atol=1e-12)


# ----------------------------------------------------------------------------- ranges


@pytest.mark.parametrize(
    ("horizon", "match"),
    [
        (float("nan"), "finite"),
        (float("inf"), "finite"),
        (0.0, "outside"),
        (-1.0, "outside"),
        (1e9, r"outside \(0, 86400\]"),
        (0.01, "longer than the horizon"),
        (86_400.0, "more than 1000000"),  # 1,728,000 periods of 0.05 s
    ],
)
def test_a_horizon_out_of_range_is_an_error_before_anything_runs(horizon, match):
    sc = scenarios.load("open-field")
    world = ModelWorld(sc)
    with pytest.raises(ConfigError, match=match):
        execute(world, Constant([1.0, 0.0]), PerfectState(), horizon=horizon)


def test_a_rollout_never_runs_past_its_horizon():
    sc = scenarios.load("open-field")
    r = execute(ModelWorld(sc), Constant([0.1, 0.0]), PerfectState(), horizon=0.12)
    assert r.status == "timeout" and r.steps == 2 and r.times[-1] <= 0.12
    r = execute(ModelWorld(sc), Constant([0.1, 0.0]), PerfectState(), horizon=0.05)
    assert r.steps == 1 and r.times[-1] == pytest.approx(0.05)


def test_trajectory_arrays_grow_in_chunks_and_give_the_same_rollout(monkeypatch):
    """Memory follows the periods run: a long horizon allocates one chunk at first."""
    sc = scenarios.load("open-field")
    whole = execute(ModelWorld(sc), Constant([0.2, 0.1]), PerfectState(), horizon=4.0)
    sizes = []
    grow = executor._Trajectories.grow

    def counting(self):
        sizes.append(self.capacity)
        return grow(self)

    monkeypatch.setattr(executor, "CHUNK", 7)
    monkeypatch.setattr(executor._Trajectories, "grow", counting)
    chunked = execute(ModelWorld(sc), Constant([0.2, 0.1]), PerfectState(), horizon=4.0)
    assert sizes == [7, 14, 28, 56]  # 80 periods: 7 → 14 → 28 → 56 → 80
    assert (chunked.status, chunked.steps) == (whole.status, whole.steps) == ("timeout", 80)
    for name in ("times", "states", "estimates", "observations", "actions"):
        np.testing.assert_array_equal(getattr(chunked, name), getattr(whole, name))


def test_a_long_horizon_allocates_a_chunk_not_the_horizon(monkeypatch):
    sc = scenarios.load("open-field")
    made = []
    init = executor._Trajectories.__init__

    def record(self, *args):
        init(self, *args)
        made.append((self.steps, self.capacity))

    monkeypatch.setattr(executor._Trajectories, "__init__", record)
    r = execute(ModelWorld(sc), Constant([-1.0, 0.0]), PerfectState(), horizon=50_000.0)
    assert r.status == "collision"
    assert made == [(1_000_000, executor.CHUNK)]


def test_the_wall_time_limit_stops_with_a_status_and_a_reason():
    sc = scenarios.load("open-field")
    r = execute(ModelWorld(sc), Constant([0.1, 0.0]), PerfectState(), wall_limit=0.0)
    assert (r.status, r.steps) == ("time-limit", 0)
    assert r.reason == "stopped at the wall-time limit of 0 s"
    with executor.wall_time_limit(0.0):
        r = execute(ModelWorld(sc), Constant([0.1, 0.0]), PerfectState(), horizon=50_000.0)
        assert (r.status, r.steps) == ("time-limit", 0)
    # outside the block: no limit again (a short horizon ends on its own)
    r = execute(ModelWorld(sc), Constant([0.1, 0.0]), PerfectState(), horizon=0.1)
    assert r.status == "timeout"


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0, "60", True])
def test_a_bad_wall_limit_is_an_error(bad):
    sc = scenarios.load("open-field")
    with pytest.raises(ConfigError, match="finite number of seconds"):
        execute(ModelWorld(sc), Constant([0.1, 0.0]), PerfectState(), wall_limit=bad)
    with pytest.raises(ConfigError, match="finite number of seconds"):
        executor.wall_time_limit(bad).__enter__()  # the check runs on entering


def test_cli_rollout_time_limit_records_the_status(capsys):
    """`wf-mujoco rollout --time-limit 0`: stopped at once, a recorded status, exit 0."""
    import json

    from wf_mujoco.cli import main

    assert main(["rollout", "open-field", "--time-limit", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (out["status"], out["steps"]) == ("time-limit", 0)
    assert out["reason"] == "stopped at the wall-time limit of 0 s"


class Recording(Constant):
    """Records which worlds the executor says are running, and reports per world."""

    def reset(self, batch=1):
        self.seen = []

    def set_active(self, active):
        self.seen.append(np.asarray(active).copy())

    def rollout_info(self, i):
        return {"periods_told": len(self.seen), "counts": np.array([1, 2]), "why": None}


def test_a_plan_learns_which_worlds_run_and_its_record_is_kept():
    sc = scenarios.load("open-field")
    plan = Recording([1.0, 0.0])
    r = execute(ModelWorld(sc), plan, PerfectState(), horizon=1.0)
    assert len(plan.seen) == r.steps == 20 and all(a.tolist() == [True] for a in plan.seen)
    # JSON-able: numpy arrays as lists, so the record saves and loads
    assert r.info["plan_info"] == {"periods_told": 20, "counts": [1, 2], "why": None}
    assert (
        "plan_info"
        not in execute(ModelWorld(sc), Constant([1.0, 0.0]), PerfectState(), horizon=0.1).info
    )


def test_a_plan_whose_record_raises_keeps_its_rollout():
    class Broken(Constant):
        def rollout_info(self, i):
            raise ValueError("no record")

    r = execute(
        ModelWorld(scenarios.load("open-field")), Broken([1.0, 0.0]), PerfectState(), horizon=0.5
    )
    assert r.status == "timeout" and r.steps == 10
    assert "ValueError: no record" in r.info["plan_info"]["error"]
