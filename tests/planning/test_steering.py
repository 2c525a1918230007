"""Steering: Dubins and Reeds–Shepp paths against OMPL and hand cases; bang-bang against
the closed-form minimum time and a discretised linear program."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from wf_mujoco import systems
from wf_mujoco.errors import ConfigError, InfeasibleProblemError
from wf_mujoco.planning import steering
from wf_mujoco.planning.steering import (
    bang_bang,
    bang_bang_fixed_time,
    bang_bang_synchronised,
    bang_bang_time,
    bang_bang_window,
    double_integrator_min_time,
    dubins,
    dubins_distance,
    dubins_length,
    reeds_shepp,
    reeds_shepp_distance,
)

PI = math.pi
coord = st.floats(-6.0, 6.0, allow_nan=False)
angle = st.floats(-PI, PI, allow_nan=False)
pose = st.tuples(coord, coord, angle)
radius = st.floats(0.2, 3.0)
FAST = settings(max_examples=60, deadline=None)


def random_pairs(rng, n, spread):
    q0 = np.c_[rng.uniform(-spread, spread, (n, 2)), rng.uniform(-PI, PI, n)]
    q1 = np.c_[rng.uniform(-spread, spread, (n, 2)), rng.uniform(-PI, PI, n)]
    return q0, q1


def angle_error(a, b):
    return np.abs((np.asarray(a) - np.asarray(b) + PI) % (2 * PI) - PI)


def pose_error(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return max(np.abs(a[..., :2] - b[..., :2]).max(), angle_error(a[..., 2], b[..., 2]).max())


# ---------------------------------------------------------------------------- OMPL


@pytest.mark.parametrize(
    ("space", "ours"),
    [("DubinsStateSpace", dubins_distance), ("ReedsSheppStateSpace", reeds_shepp_distance)],
)
def test_lengths_match_ompl(space, ours):
    ob = pytest.importorskip("ompl.base")
    rng = np.random.default_rng(7)
    worst = 0.0
    for r, spread in ((1.0, 3.0), (0.6, 8.0), (2.5, 4.0)):
        # Near pairs (a few radii apart) exercise the CCC/CCCC/CCSC words, far ones CSC.
        q0, q1 = random_pairs(rng, 300, spread)
        sp = getattr(ob, space)(r)
        a, b = sp.allocState(), sp.allocState()
        ref = np.empty(len(q0))
        for i, (p, q) in enumerate(zip(q0, q1, strict=True)):
            a.setX(p[0]), a.setY(p[1]), a.setYaw(p[2])
            b.setX(q[0]), b.setY(q[1]), b.setYaw(q[2])
            ref[i] = sp.distance(a, b)
        worst = max(worst, np.abs(ours(q0, q1, r) - ref).max())
    assert worst < 1e-6  # observed: ~1e-13 over these 900 pairs


def test_scalar_paths_match_ompl():
    ob = pytest.importorskip("ompl.base")
    rng = np.random.default_rng(8)
    q0, q1 = random_pairs(rng, 60, 3.0)
    for space, solve in (
        (ob.DubinsStateSpace(1.3), dubins),
        (ob.ReedsSheppStateSpace(1.3), reeds_shepp),
    ):
        a, b = space.allocState(), space.allocState()
        for p, q in zip(q0, q1, strict=True):
            a.setX(p[0]), a.setY(p[1]), a.setYaw(p[2])
            b.setX(q[0]), b.setY(q[1]), b.setYaw(q[2])
            assert solve(p, q, 1.3).length == pytest.approx(space.distance(a, b), abs=1e-6)


# ------------------------------------------------------------------------ hand cases


@pytest.mark.parametrize("solve", [dubins, reeds_shepp])
def test_hand_derived_lengths(solve):
    r = 0.8
    assert solve((0, 0, 0), (3, 0, 0), r).length == pytest.approx(3.0)
    assert solve((1, 1, 0), (1, 1 + 2 * r, PI), r).length == pytest.approx(PI * r)  # half turn
    assert solve((0, 0, 0), (r, r, PI / 2), r).length == pytest.approx(PI * r / 2)  # quarter
    assert solve((0, 0, 0), (r, -r, -PI / 2), r).length == pytest.approx(PI * r / 2)
    assert solve((0, 0, 0), (r, r + 1, PI / 2), r).length == pytest.approx(PI * r / 2 + 1)
    assert solve((2, 3, 0.4), (2, 3, 0.4), r).length == pytest.approx(0.0, abs=1e-12)


def test_reeds_shepp_pure_reverse_and_dubins_detour():
    path = reeds_shepp((0, 0, 0), (-3, 0, 0), 1.0)
    assert path.length == pytest.approx(3.0)
    assert [(k, s) for k, s in path.segments if s != 0] == [("S", pytest.approx(-3.0))]
    # Forward only: half turn (π r), 3 m straight, half turn back (π r).
    assert dubins_length((0, 0, 0), (-3, 0, 0), 1.0) == pytest.approx(3 + 2 * PI)


def test_words_and_segments():
    path = reeds_shepp((0, 0, 0), (0.5, 0.3, 2.5), 0.7)
    assert re.fullmatch(r"([LSR][+-])+", path.word)
    assert len(path.word) == 2 * len(path.segments)
    assert path.length == pytest.approx(sum(abs(s) for _, s in path.segments))
    assert path.radius == 0.7 and path.start == (0.0, 0.0, 0.0)
    assert all(w[1] == "+" for w in re.findall("..", dubins((0, 0, 0), (-1, 2, 3), 1.0).word))


def test_all_48_reeds_shepp_words_are_enumerated_and_every_candidate_reaches_the_goal():
    rng = np.random.default_rng(3)
    goals = np.c_[rng.uniform(-4, 4, (3000, 2)), rng.uniform(-PI, PI, 3000)]
    x, y, phi, _ = steering._local(np.zeros(3), goals, 1.0)
    words, worst = set(), 0.0
    for kinds, lengths, valid in steering._rs_candidates(x, y, phi):
        end = np.zeros((len(goals), 3))
        for kind, seg in zip(kinds, lengths, strict=True):
            end = steering._advance(end, steering._CURVATURE[kind], seg)
        worst = max(worst, pose_error(end[valid], goals[valid]))
        clean = valid & np.all(np.abs(lengths) > 1e-6, axis=0)
        for col in np.flatnonzero(clean):
            words.add(
                "".join(
                    f"{k}{'-' if s < 0 else '+'}"
                    for k, s in zip(kinds, lengths[:, col], strict=True)
                )
            )
    assert worst < 1e-12
    assert len(words) == 48


# ------------------------------------------------------------------------ invariants


@FAST
@given(pose, pose, radius)
def test_reeds_shepp_bounds_and_symmetry(q0, q1, r):
    rs, du = reeds_shepp_distance(q0, q1, r), dubins_distance(q0, q1, r)
    euclid = math.hypot(q1[0] - q0[0], q1[1] - q0[1])
    assert rs <= du + 1e-9
    assert rs >= euclid - 1e-9 and du >= euclid - 1e-9
    assert reeds_shepp_distance(q1, q0, r) == pytest.approx(rs, abs=1e-9)
    # Lengths scale with the radius: L(λ q, λ r) = λ L(q, r).
    scaled = reeds_shepp_distance(np.multiply(q0, [2, 2, 1]), np.multiply(q1, [2, 2, 1]), 2 * r)
    assert scaled == pytest.approx(2 * rs, abs=1e-8)


@FAST
@given(pose, pose, pose, radius)
def test_triangle_inequality(a, b, c, r):
    for dist in (reeds_shepp_distance, dubins_distance):
        assert dist(a, c, r) <= dist(a, b, r) + dist(b, c, r) + 1e-9


@FAST
@given(pose, pose, st.floats(-10, 10), st.floats(-10, 10), angle)
def test_invariant_under_rigid_motion(q0, q1, tx, ty, rot):
    def move(q):
        c, s = math.cos(rot), math.sin(rot)
        return (c * q[0] - s * q[1] + tx, s * q[0] + c * q[1] + ty, q[2] + rot)

    # Dubins lengths jump by a whole turn where q1 passes q0 (just ahead: ~0, just
    # behind: ~2πr), so a rigid motion's rounding there may flip them: compare Dubins
    # away from that discontinuity only. Reeds–Shepp is continuous.
    apart = math.hypot(q1[0] - q0[0], q1[1] - q0[1]) > 1e-6 or tuple(q0) == tuple(q1)
    for dist in (reeds_shepp_distance, dubins_distance) if apart else (reeds_shepp_distance,):
        assert dist(move(q0), move(q1), 1.1) == pytest.approx(dist(q0, q1, 1.1), abs=1e-8)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(pose, pose), min_size=1, max_size=6), radius)
def test_batched_equals_scalar_paths(pairs, r):
    q0 = np.array([p for p, _ in pairs])
    q1 = np.array([q for _, q in pairs])
    batched_rs, batched_du = reeds_shepp_distance(q0, q1, r), dubins_distance(q0, q1, r)
    assert batched_rs.shape == (len(pairs),)
    for i, (p, q) in enumerate(pairs):
        assert abs(batched_rs[i] - reeds_shepp(p, q, r).length) < 1e-9
        assert abs(batched_du[i] - dubins(p, q, r).length) < 1e-9


def test_distance_broadcasting():
    rng = np.random.default_rng(0)
    q0, q1 = random_pairs(rng, 5, 3.0)
    for dist in (dubins_distance, reeds_shepp_distance):
        assert dist(q0, q1[0], 1.0).shape == (5,)
        assert dist(q0[0], q1, 1.0).shape == (5,)
        assert dist(q0[0], q1[0], 1.0).shape == ()
        table = dist(q0[:, None, :], q1[None, :, :], 1.0)
        assert table.shape == (5, 5)
        assert table[2, 3] == pytest.approx(float(dist(q0[2], q1[3], 1.0)), abs=1e-12)


# ----------------------------------------------------------------- sampled paths


def check_sampled(path, step):
    pts = path.sample(step)
    assert pose_error(pts[0], path.start) < 1e-12
    assert pose_error(pts[-1], path.goal) < 1e-9
    assert np.all((pts[:, 2] > -PI) & (pts[:, 2] <= PI))
    ds = path.length / (len(pts) - 1)
    assert ds <= step + 1e-12
    turn = angle_error(pts[1:, 2], pts[:-1, 2])
    chord = np.hypot(*np.diff(pts[:, :2], axis=0).T)
    assert np.all(turn <= ds / path.radius + 1e-9)  # curvature ≤ 1/r
    assert np.all(chord <= ds + 1e-9)


@FAST
@given(pose, pose, radius)
def test_sampled_paths_end_at_goal_with_bounded_curvature(q0, q1, r):
    for solve in (dubins, reeds_shepp):
        path = solve(q0, q1, r)
        check_sampled(path, 0.05)
        assert pose_error(path.end, path.goal) < 1e-9
        assert pose_error(path.state_at(path.length), q1) < 1e-9


def test_state_at_is_vectorised_and_clipped():
    path = reeds_shepp((0, 0, 0), (1, 2, 3), 1.0)
    s = np.linspace(-1.0, path.length + 1.0, 12).reshape(3, 4)
    out = path.state_at(s)
    assert out.shape == (3, 4, 3)
    assert pose_error(out[0, 0], path.start) < 1e-12
    assert pose_error(out[-1, -1], path.goal) < 1e-9


# --------------------------------------------------------------- actions on cars


def run_actions(system, path, speed=None):
    acts, durs = path.actions(system, speed=speed)
    assert np.all(durs > 0)
    assert np.all(acts >= system.action_lower - 1e-12) and np.all(
        acts <= system.action_upper + 1e-12
    )
    x, arclength, worst = np.array(path.start), 0.0, 0.0
    for u, dt in zip(acts, durs, strict=True):
        x = system.step(x, u, dt)
        arclength += abs(u[0]) * dt
        worst = max(worst, pose_error(x, path.state_at(arclength)))
    return x, worst


@pytest.mark.parametrize("name", ["reeds-shepp", "simple-car", "dubins"])
def test_actions_reproduce_the_path_through_system_step(name):
    car = systems.make(name, wheelbase=0.6, phi_max=0.5)
    r = car.turning_radius
    solve = dubins if name == "dubins" else reeds_shepp
    rng = np.random.default_rng(11)
    q0, q1 = random_pairs(rng, 25, 3.0)
    for p, q in zip(q0, q1, strict=True):
        end, worst = run_actions(car, solve(p, q, r))
        assert worst < 1e-9
        assert pose_error(end, q) < 1e-9


def test_actions_with_slower_speed_and_larger_radius():
    car = systems.make("simple-car", wheelbase=0.5, phi_max=0.6, speed_min=-0.5, speed_max=2.0)
    path = reeds_shepp((0, 0, 0), (-1, 1, 2), 2 * car.turning_radius)
    end, worst = run_actions(car, path, speed=0.4)
    assert worst < 1e-9 and pose_error(end, path.goal) < 1e-9
    acts, _ = path.actions(car)  # default: speed_max forward, speed_min reverse
    assert set(np.abs(acts[:, 0])) <= {2.0, 0.5}


def test_action_errors():
    dubins_car = systems.make("dubins", wheelbase=0.5, phi_max=0.5)
    r = dubins_car.turning_radius
    reverse = reeds_shepp((0, 0, 0), (-3, 0, 0), r)
    with pytest.raises(ConfigError, match="forward-only"):
        reverse.actions(dubins_car)
    with pytest.raises(ConfigError, match="turning radius"):
        dubins((0, 0, 0), (1, 1, 1), 0.5 * r).actions(dubins_car)
    with pytest.raises(ConfigError, match="car-like"):
        dubins((0, 0, 0), (1, 1, 1), r).actions(systems.make("double-integrator"))


@pytest.mark.parametrize("solve", [dubins, reeds_shepp, dubins_distance, reeds_shepp_distance])
def test_bad_input_raises_one_line_errors(solve):
    for bad_radius in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="radius"):
            solve((0, 0, 0), (1, 1, 1), bad_radius)
    with pytest.raises(ValueError, match="finite"):
        solve((0, math.nan, 0), (1, 1, 1), 1.0)
    with pytest.raises(ValueError, match="shape"):
        solve((0, 0), (1, 1, 1), 1.0)


# ------------------------------------------------------------------- bang-bang, 1-D


def lp_feasible(x0, v0, x1, v1, a, duration, pieces=400):
    """Is there a piecewise-constant |u| ≤ a reaching (x1, v1) at ``duration``? (LP oracle)."""
    h = duration / pieces
    k = np.arange(pieces)
    # Exact moments of piece k: Δv = h u_k, Δx = h (T − (k + ½) h) u_k.
    a_eq = np.vstack([np.full(pieces, h), h * (duration - (k + 0.5) * h)])
    b_eq = [v1 - v0, x1 - x0 - v0 * duration]
    res = linprog(np.zeros(pieces), A_eq=a_eq, b_eq=b_eq, bounds=[(-a, a)] * pieces)
    return res.status == 0


@pytest.mark.parametrize(("d", "a"), [(1.0, 1.0), (4.0, 2.0), (0.3, 5.0)])
def test_rest_to_rest_minimum_time(d, a):
    profile = bang_bang(0.0, 0.0, d, 0.0, a)
    assert profile.duration == pytest.approx(2 * math.sqrt(d / a))
    assert profile.switch_time == pytest.approx(math.sqrt(d / a))
    assert profile.coast_time == 0.0
    assert profile.phases[0][0] == a and profile.phases[2][0] == -a


def test_minimum_time_at_the_single_bang_boundary():
    # Staying put at −1 m/s takes no time; ending 1 cm ahead at −1 m/s needs a loop (~4 s).
    assert bang_bang(0.0, -1.0, 0.0, -1.0, 1.0).duration == 0.0
    assert bang_bang(0.0, -1.0, 0.01, -1.0, 1.0).duration == pytest.approx(4.0, abs=0.02)
    # One bang from 0 to 2 m/s covers exactly 2 m at 1 m/s².
    single = bang_bang(0.0, 0.0, 2.0, 2.0, 1.0)
    assert single.duration == pytest.approx(2.0) and single.phases[2][1] == pytest.approx(0.0)


def switching_curve_time(q, v, a):
    """Textbook minimum time to the origin, |u| ≤ a (switching curve q = −v|v|/2a)."""
    if q + v * abs(v) / (2 * a) > 0:
        return (v + 2 * math.sqrt(a * q + v * v / 2)) / a
    return (-v + 2 * math.sqrt(-a * q + v * v / 2)) / a


@FAST
@given(st.floats(-5, 5), st.floats(-3, 3), st.floats(0.2, 4))
def test_minimum_time_to_origin_matches_switching_curve(q, v, a):
    expected = switching_curve_time(q, v, a)
    assert float(double_integrator_min_time(q, v, a)) == pytest.approx(expected, abs=1e-9)
    profile = bang_bang(q, v, 0.0, 0.0, a)
    assert profile.duration == pytest.approx(expected, abs=1e-9)
    assert np.abs(profile.state_at(profile.duration) - [0.0, 0.0]).max() < 1e-9


def test_min_time_is_vectorised():
    q, v = np.meshgrid(np.linspace(-2, 2, 7), np.linspace(-1, 1, 5))
    out = double_integrator_min_time(q, v, 1.5)
    assert out.shape == q.shape
    assert out[2, 3] == pytest.approx(switching_curve_time(q[2, 3], v[2, 3], 1.5))


states_1d = st.tuples(st.floats(-4, 4), st.floats(-3, 3), st.floats(-4, 4), st.floats(-3, 3))


@FAST
@given(states_1d, st.floats(0.3, 3))
def test_bang_bang_reaches_goal_and_actions_reproduce_it(s, a):
    x0, v0, x1, v1 = s
    profile = bang_bang(x0, v0, x1, v1, a)
    assert np.abs(profile.state_at(0.0) - [x0, v0]).max() < 1e-12
    assert np.abs(profile.state_at(profile.duration) - [x1, v1]).max() < 1e-9
    assert all(abs(acc) <= a for acc, _ in profile.phases)
    system = systems.make("double-integrator", dim=1, accel_max=a)
    x = np.array([x0, v0])
    acts, durs = profile.actions()
    for u, dt in zip(acts, durs, strict=True):
        x = system.step(x, u, dt)
    assert np.abs(x - [x1, v1]).max() < 1e-9


@settings(max_examples=20, deadline=None)
@given(states_1d, st.floats(0.3, 3))
def test_minimum_time_is_minimal(s, a):
    t_min = bang_bang(*s, a).duration
    if t_min > 0.2:
        assert not lp_feasible(*s, a, 0.97 * t_min)


def test_blocked_interval_hand_case():
    # Moving at 1 m/s, coming back to the same place at 1 m/s: brake, reverse, return — 4 s.
    assert bang_bang_window(0.0, 1.0, 0.0, 1.0, 1.0) == pytest.approx((0.0, 0.0, 4.0))
    with pytest.raises(InfeasibleProblemError):
        bang_bang_fixed_time(0.0, 1.0, 0.0, 1.0, 1.0, 2.0)
    profile = bang_bang_fixed_time(0.0, 1.0, 0.0, 1.0, 1.0, 4.0)
    assert profile.duration == pytest.approx(4.0)
    assert np.abs(profile.state_at(4.0) - [0.0, 1.0]).max() < 1e-9


def test_blocked_interval_against_linear_program():
    rng = np.random.default_rng(5)
    checked = 0
    while checked < 6:
        x0, x1 = rng.uniform(-1, 1, 2)
        v0, v1 = np.sign(rng.normal()) * rng.uniform(0.5, 2.0, 2)
        t_min, lo, hi = bang_bang_window(x0, v0, x1, v1, 1.0)
        if hi - lo < 0.5:
            continue
        checked += 1
        assert not lp_feasible(x0, v0, x1, v1, 1.0, 0.5 * (lo + hi))  # inside: blocked
        assert lp_feasible(x0, v0, x1, v1, 1.0, hi + 0.05)  # beyond: feasible again
        if lo - t_min > 0.1:
            assert lp_feasible(x0, v0, x1, v1, 1.0, 0.5 * (t_min + lo))
        assert not lp_feasible(x0, v0, x1, v1, 1.0, 0.97 * t_min)


@FAST
@given(states_1d, st.floats(0.3, 3), st.floats(0.0, 3.0))
def test_fixed_time_profiles(s, a, extra):
    t_min, lo, hi = bang_bang_window(*s, a)
    duration = t_min + extra
    if lo + 1e-6 < duration < hi - 1e-6:
        with pytest.raises(InfeasibleProblemError):
            bang_bang_fixed_time(*s, a, duration)
    if lo - 1e-6 < duration < hi + 1e-6:
        return
    profile = bang_bang_fixed_time(*s, a, duration)
    assert profile.duration == pytest.approx(duration, abs=1e-9)
    assert np.abs(profile.state_at(duration) - [s[2], s[3]]).max() < 1e-9
    assert all(abs(acc) <= a for acc, _ in profile.phases)


# ------------------------------------------------------------------- bang-bang, n-D


vec3 = st.lists(st.floats(-3, 3), min_size=3, max_size=3)


@FAST
@given(vec3, vec3, vec3, vec3, st.floats(0.3, 3))
def test_synchronised_profile(p0, v0, p1, v1, a):
    prof = bang_bang_synchronised(p0, v0, p1, v1, a)
    n = 3
    assert (
        prof.duration
        >= max(bang_bang(*z, a).duration for z in zip(p0, v0, p1, v1, strict=True)) - 1e-12
    )
    assert prof.duration >= prof.lower_bound - 1e-12
    assert np.abs(prof.state_at(0.0) - np.r_[p0, v0]).max() < 1e-12
    assert np.abs(prof.state_at(prof.duration) - np.r_[p1, v1]).max() < 1e-9
    acts, durs = prof.actions()
    assert acts.shape == (len(durs), n) and np.all(durs > 0)
    assert np.all(np.abs(acts) <= a) and sum(durs) == pytest.approx(prof.duration)
    system = systems.make("double-integrator", dim=n, accel_max=a)
    x, t = np.r_[p0, v0], 0.0
    for u, dt in zip(acts, durs, strict=True):
        x, t = system.step(x, u, dt), t + dt
        assert np.abs(x - prof.state_at(t)).max() < 1e-9
    assert np.abs(x - np.r_[p1, v1]).max() < 1e-9
    vec = bang_bang_time(p0, v0, p1, v1, a)
    assert float(vec) == pytest.approx(prof.duration, abs=1e-12)


def test_synchronised_leaves_a_blocked_interval():
    # Axis 0 needs 2 s (rest to rest over 1 m); axis 1 (1 m/s back to its start at 1 m/s)
    # is blocked on (0, 4) s, so both must take 4 s.
    prof = bang_bang_synchronised([0, 0], [0, 1], [1, 0], [0, 1], 1.0)
    assert prof.lower_bound == pytest.approx(2.0)
    assert prof.duration == pytest.approx(4.0)
    assert np.abs(prof.state_at(4.0) - [1, 0, 0, 1]).max() < 1e-9
    assert float(bang_bang_time([0, 0], [0, 1], [1, 0], [0, 1], 1.0)) == pytest.approx(4.0)
    lower = bang_bang_time([0, 0], [0, 1], [1, 0], [0, 1], 1.0, blocked_intervals=False)
    assert float(lower) == pytest.approx(2.0)
    assert not lp_feasible(0, 1, 0, 1, 1.0, 3.0)


def test_synchronised_time_is_minimal_against_linear_program():
    rng = np.random.default_rng(9)
    for _ in range(4):
        p0, v0, p1, v1 = rng.uniform(-2, 2, (4, 2))
        prof = bang_bang_synchronised(p0, v0, p1, v1, 1.0)
        if prof.duration < 0.3:
            continue
        shorter = 0.97 * prof.duration
        assert not all(lp_feasible(*z, 1.0, shorter) for z in zip(p0, v0, p1, v1, strict=True))


def test_bang_bang_time_broadcasts_and_per_axis_accelerations():
    rng = np.random.default_rng(2)
    p0, v0, p1, v1 = rng.uniform(-2, 2, (4, 6, 2))
    a = np.array([0.5, 2.0])
    times = bang_bang_time(p0, v0, p1, v1, a)
    assert times.shape == (6,)
    for i in range(6):
        assert times[i] == pytest.approx(
            bang_bang_synchronised(p0[i], v0[i], p1[i], v1[i], a).duration
        )
    lower = bang_bang_time(p0, v0, p1, v1, a, blocked_intervals=False)
    expect = [
        max(
            bang_bang(*z, ai).duration
            for z, ai in zip(zip(p0[i], v0[i], p1[i], v1[i], strict=True), a, strict=True)
        )
        for i in range(6)
    ]
    assert np.allclose(lower, expect)


def test_bang_bang_input_errors():
    with pytest.raises(ConfigError, match="a_max"):
        bang_bang(0, 0, 1, 0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        bang_bang(0, math.nan, 1, 0, 1.0)
    with pytest.raises(ValueError, match="shape"):
        bang_bang_synchronised([0, 0], [0], [1, 1], [0, 0], 1.0)
