"""The model gap: how far the simplified model's prediction is from MuJoCo's.

From random collision-free states and random actions, the true world is set to x₀ and
driven with the action until its actuators settle; from the state reached, MuJoCo and
the simplified model (``system.step``, or an identified model's ``step``) then run the
same H control periods. The errors (position, heading, velocity) after one step and
after H steps, with and without mismatch, are what the filters' noise and the
robustness results are read against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wf_mujoco.angles import wrap_angle
from wf_mujoco.textable import format_table


@dataclass(frozen=True)
class GapRow:
    """Prediction errors of f against MuJoCo for one setting.

    Attributes:
        setting: "nominal" or the mismatch description.
        horizon: prediction horizon in control periods.
        position: (mean, median, p90) position error [m].
        heading: (mean, median, p90) heading error [rad], NaN for systems without one.
        velocity: (mean, median, p90) velocity error [m/s], NaN for kinematic systems.
        samples: number of (state, action) samples.
    """

    setting: str
    horizon: int
    position: tuple[float, float, float]
    heading: tuple[float, float, float]
    velocity: tuple[float, float, float]
    samples: int

    def as_dict(self) -> dict:
        return {
            "setting": self.setting,
            "horizon": self.horizon,
            "samples": self.samples,
            **{
                f"{k}_{stat}": v
                for k in ("position", "heading", "velocity")
                for stat, v in zip(("mean", "median", "p90"), getattr(self, k), strict=True)
            },
        }


def sample_free_states(scenario, n: int, rng: np.random.Generator) -> np.ndarray:
    """``(n, state_dim)`` collision-free states: free positions, random headings, slow.

    Velocities (where the state has them) are drawn within ±0.5 m/s.
    """
    system = scenario.system
    out = np.tile(scenario.start, (n, 1)).astype(float)
    ix, iy = system.config_indices[:2]
    xmin, ymin, xmax, ymax = scenario.workspace.bounds
    todo = np.arange(n)
    for _ in range(1000):
        if len(todo) == 0:
            return out
        cand = out[todo].copy()
        cand[:, ix] = rng.uniform(xmin, xmax, len(todo))
        cand[:, iy] = rng.uniform(ymin, ymax, len(todo))
        for a in system.angle_indices:
            cand[:, a] = rng.uniform(-np.pi, np.pi, len(todo))
        if system.heading_index is not None and len(system.angle_indices) > 1:
            # trailers: small hitch angles, as a real rig would have
            h = system.heading_index
            for a in system.angle_indices:
                if a != h:
                    cand[:, a] = wrap_angle(cand[:, h] + rng.uniform(-0.3, 0.3, len(todo)))
        vel = [i for i in range(system.state_dim) if i not in system.config_indices]
        if vel:
            cand[:, vel] = rng.uniform(-0.5, 0.5, (len(todo), len(vel)))
        free = scenario.is_free(cand)
        out[todo[free]] = cand[free]
        todo = todo[~free]
    raise RuntimeError(f"{scenario.name}: could not sample {n} free states")


def _stats(values: np.ndarray) -> tuple[float, float, float]:
    if values.size == 0 or not np.isfinite(values).any():
        return (float("nan"),) * 3
    return (
        float(np.nanmean(values)),
        float(np.nanmedian(values)),
        float(np.nanpercentile(values, 90)),
    )


def measure_gap(
    make_world,
    scenario,
    *,
    samples: int = 32,
    horizon: int = 20,
    rng: np.random.Generator,
    setting: str = "nominal",
    warmup: int = 10,
    model=None,
) -> list[GapRow]:
    """One-step and H-step prediction errors of f against a world.

    Args:
        make_world: ``make_world(rng) -> world`` building the (perturbed) true world; the
            world must accept ``reset(x0)``.
        scenario: the Scenario.
        samples: random (state, action) pairs.
        horizon: H, in control periods.
        rng: the source of every random choice.
        setting: the label of this row.
        warmup: control periods the action is applied before the comparison starts from
            the state reached, so that actuators have settled (a robot placed at rest
            cannot be at the commanded speed yet; that start-up lag is not model error
            of a moving robot).
        model: the predictor to measure, any object with ``step(x, u, dt)`` taking the
            world's actions (an identified model,
            :class:`~wf_mujoco.sim.identify.IdentifiedModel`); default
            ``scenario.system``.

    Returns:
        rows for horizon 1 and horizon H; a sample that hits an obstacle before a
        horizon is left out of that horizon's row (``samples`` counts those kept).
    """
    system = scenario.system
    predictor = system if model is None else model
    x0s = sample_free_states(scenario, samples, rng)
    if system.action_set is not None:
        us = system.action_set[rng.integers(len(system.action_set), size=samples)]
    else:
        us = rng.uniform(system.action_lower, system.action_upper, (samples, system.action_dim))
    errors = {1: [], horizon: []}
    for x0, u in zip(x0s, us, strict=True):
        world = make_world(rng)
        world.reset(x0)
        dt = world.control_period
        for _ in range(warmup):
            world.apply(u)
        if world.collided():
            continue
        x_model = world.state()
        for k in range(1, horizon + 1):
            world.apply(u)
            if world.collided():  # f knows no obstacles: a contact ends the comparison
                break
            x_model = predictor.step(x_model, u, dt)
            if k in errors:
                errors[k].append(_error(system, world.state(), x_model))
    rows = []
    for h, errs in errors.items():
        e = np.array(errs)
        rows.append(GapRow(setting, h, _stats(e[:, 0]), _stats(e[:, 1]), _stats(e[:, 2]), len(e)))
    return rows


def _error(system, x_true: np.ndarray, x_model: np.ndarray) -> tuple[float, float, float]:
    ix, iy = system.config_indices[:2]
    pos = float(np.hypot(x_true[ix] - x_model[ix], x_true[iy] - x_model[iy]))
    h = system.heading_index
    head = float(abs(wrap_angle(x_true[h] - x_model[h]))) if h is not None else float("nan")
    vel_idx = [i for i in range(system.state_dim) if i not in system.config_indices]
    vel = float(np.linalg.norm(x_true[vel_idx] - x_model[vel_idx])) if vel_idx else float("nan")
    return pos, head, vel


def format_gap(rows: list[GapRow]) -> str:
    """The rows as an aligned text table."""
    header = ["setting", "H", "n", "pos mean", "pos p90", "head mean", "head p90", "vel mean"]
    body = []
    for r in rows:
        body.append([r.setting, r.horizon, r.samples, r.position[0], r.position[2]])
        body[-1] += [r.heading[0], r.heading[2], r.velocity[0]]
    return format_table(header, body)
