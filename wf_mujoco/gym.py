"""Gymnasium environments: a scenario's MuJoCo true world behind ``reset`` and ``step``.

>>> import gymnasium
>>> import wf_mujoco.gym  # registers wf_mujoco/<scenario>-v0 for every built-in scenario
>>> env = gymnasium.make("wf_mujoco/open-field-v0")
>>> y, info = env.reset(seed=1)
>>> y.shape, y.dtype, sorted(info)
((4,), dtype('float32'), ['goal_distance', 'mismatch', 'seed', 'state', 'time'])
>>> env.spec.max_episode_steps  # ⌈60 s horizon / 0.05 s control period⌉
1200

:class:`WfEnv` wraps one :class:`~wf_mujoco.sim.world.TrueWorld` per episode. The agent
sees the observation y of the robot's sensors (never the true state x, which ``info``
carries for scoring), and each step holds an action u of the simplified model for one
control period. ``gymnasium.make("wf_mujoco.gym:wf_mujoco/<scenario>-v0")`` imports this
module on the way.

The reward is sparse (±1 at the end, −1/N per step) unless ``shaping`` is given; the
shaping is potential-based, ``γΦ(x') − Φ(x)`` (Ng, Harada & Russell 1999), with the γ
of the learner, so it changes no policy's ranking (see :class:`WfEnv`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.render.video import iter_frames
from wf_mujoco.scenarios import Scenario
from wf_mujoco.sim.mismatch import MismatchSample, MismatchSpec, mismatch_kind
from wf_mujoco.sim.sensors import SensorNoise, SensorSuite
from wf_mujoco.sim.world import TrueWorld

__all__ = ["DEFAULT_GAMMA", "NAMESPACE", "WfEnv", "env_id", "episode_steps", "register_envs"]

NAMESPACE = "wf_mujoco"
GOAL_REWARD = 1.0
"""Reward on the step that enters the goal region."""
FAILURE_REWARD = -1.0
"""Reward on the step that touches an obstacle or a wall, or on which MuJoCo diverges."""
RENDER_MODES = ("rgb_array",)
DEFAULT_GAMMA = 0.99
"""The discount of the potential-based shaping; match it to the learner's γ."""


class WfEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """A scenario executed in MuJoCo: observations y ``(p,)``, actions u ``(m,)``, float32.

    Spaces: ``observation_space`` is an unbounded float32 Box over y (components named by
    :attr:`observation_names`), and observations are float32 arrays;
    ``action_space`` is the float32 ``Box(action_lower, action_upper)`` of the
    scenario's system. Actions outside it are clipped, as the executor does. The
    lander's thrusters are on/off (eq. (4)): each component of u in [0, 1] is on when
    ≥ 0.5 (``binary_thrusters=False`` applies it as a throttle instead).

    Reward, with N = ⌈horizon / control period⌉ steps in an episode (:attr:`max_steps`):
    −1/N every step, +1 on entering the goal region, −1 on a collision or divergence.
    Undiscounted, a timeout thus returns −1, a crash between −2 and −1, reaching the
    goal between 0 and 1.

    Shaping (``shaping`` = s > 0) adds ``F = γ Φ(x') − Φ(x)`` on every step, the
    potential-based shaping of Ng, Harada & Russell (1999), with the potential

        Φ(x) = −s · d(x) / d₀,   d₀ = max(d(start), 1),

    d the goal distance (:meth:`~wf_mujoco.geometry.GoalRegion.distance`: the largest
    state error in units of the goal tolerance, ≤ 1 inside) and ``start`` the scenario's
    start. Dividing by d₀ makes Φ = −s at the start on every scenario (d(start) is 14
    tolerances on bug-trap, 123 on canyon-landing), so the shaping an episode collects
    is O(s): it telescopes, Σₖ γᵏ Fₖ = γᵀ Φ(x_T) − Φ(x₀), which is s·d(x₀)/d₀ ≈ s for
    every episode that terminates. With s = 0.5 (the value the PPO script uses) this
    stays well below the ±1 of the endings, so a learner reads the shaping as a hint
    toward the goal and the endings as what counts. Why the form matters:

    - ``γ`` must be the learner's discount. Then the shaped discounted return of every
      policy is its unshaped one plus the constant −Φ(x₀), so the optimal policy, and the
      order of all policies, are unchanged. A γ other than the learner's γ_L adds
      (γ − γ_L)·Φ(x') to every step: with the undiscounted ``d_k − d_{k+1}`` (γ = 1)
      under γ_L = 0.99 a toll of 0.01·d per step, which makes crashing early pay.
    - Φ(x') = 0 when the step terminates (goal, collision, divergence): the end of an
      episode is an absorbing state whose potential is zero, the convention under which
      the theorem holds on episodic tasks; SB3 and other learners do not bootstrap past
      ``terminated`` either. A crash thus returns the remaining −Φ(x) = s·d(x)/d₀, exactly
      what the discounted stream of shaping would have paid for staying, so it neither
      gains nor loses from the shaping.
    - A truncated step (timeout) keeps Φ(x') of the reached state: truncation is not an
      absorbing state, a learner should bootstrap its value there. A return read to the
      timeout differs from the unshaped one by γᴺ Φ(x_N) − Φ(x₀) (|γᴺ Φ| ≤ 6·10⁻⁶ · s ·
      d/d₀ for N = 1200, γ = 0.99).

    The shaping uses the true state x, never y: it is the trainer's, not the robot's.

    An episode terminates on the goal, a collision (also one at the start) or divergence
    (``info["status"]`` is ``goal``, ``collision`` or ``diverged``, ``info["reason"]`` a
    sentence), and is truncated after N steps (``status`` ``timeout``). On divergence a
    non-finite observation is replaced by the previous one. The registered ids carry
    ``max_episode_steps`` = N of the scenario's own horizon, so ``gymnasium.make``'s
    TimeLimit truncates on the same step as the env; with a longer ``horizon=`` pass
    ``max_episode_steps=`` (or -1) to ``gymnasium.make`` as well.

    Seeding: ``reset(seed=s)`` builds ``TrueWorld(scenario, seed=s)`` (mismatch sample,
    initial-state error and sensor noise stream all follow from s), so an episode with a
    seed and an action sequence is reproducible, in the very world the executor runs
    with that seed. ``reset()`` without a seed builds a world with the next seed drawn
    from ``np_random``: a new mismatch sample every episode (pass a
    :class:`~wf_mujoco.sim.mismatch.MismatchSample` to keep one). The default noise has
    no dropouts; a noise setting with dropouts yields NaN components of y, which lie
    outside ``observation_space``.

    Args:
        scenario: a built-in scenario name (:func:`wf_mujoco.scenarios.names`) or a Scenario.
        mismatch: ``KEY=VALUE`` strings (``["mass_scale=uniform:0.2"]``), a MismatchSpec
            to sample per episode, a fixed MismatchSample, or None (the nominal world).
        sensors: the robot's sensors (:func:`~wf_mujoco.sim.world.default_sensors` if None).
        noise: the sensors' nominal noise (see :func:`~wf_mujoco.sim.world.base_noise`).
        horizon: the longest episode [s]; the scenario's true-world horizon by default.
        shaping: the scale s ≥ 0 of the potential Φ (0: the sparse reward); 0.5 keeps
            an episode's shaping at about half of the goal reward.
        gamma: the discount γ ∈ (0, 1] of the shaping, which must equal the learner's.
        binary_thrusters: threshold the thrusters at 0.5 of a system tagged "thrusters"
            (the lander; ignored by other systems).
        render_mode: None or ``"rgb_array"`` (``(height, width, 3)`` uint8 frames).
        camera: the scene camera to render, ``"track"`` (follows the robot) or ``"top"``.
        width, height: frame size, pixels.
    """

    # A class attribute: gymnasium.make reads the render modes before constructing.
    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 20}  # noqa: RUF012

    def __init__(
        self,
        scenario: str | Scenario,
        *,
        mismatch: str | Sequence[str] | MismatchSpec | MismatchSample | None = None,
        sensors: SensorSuite | None = None,
        noise: SensorNoise | dict[str, float] | None = None,
        horizon: float | None = None,
        shaping: float = 0.0,
        gamma: float = DEFAULT_GAMMA,
        binary_thrusters: bool = True,
        render_mode: str | None = None,
        camera: str = "track",
        width: int = 320,
        height: int = 240,
    ):
        self.scenario = scenario if isinstance(scenario, Scenario) else scenarios.load(scenario)
        self.mismatch = _mismatch(mismatch)
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ConfigError(
                f"render_mode {render_mode!r} is not supported; use None or 'rgb_array'"
            )
        self.render_mode = render_mode
        self.camera, self.width, self.height = camera, width, height
        self.shaping = float(shaping)
        if not (math.isfinite(self.shaping) and self.shaping >= 0):
            raise ConfigError(f"shaping must be a finite scale ≥ 0, got {shaping!r}")
        self.gamma = float(gamma)
        if not (0 < self.gamma <= 1):
            raise ConfigError(
                f"gamma must be in (0, 1], the learner's discount (e.g. 0.99), got {gamma!r}"
            )
        # d₀: Φ is −shaping at the scenario's start; max(…, 1) keeps it finite and
        # positive when the start is in the goal region (d ≤ 1 there).
        self.potential_scale = max(float(self.scenario.goal.distance(self.scenario.start)), 1.0)
        self._sensors, self._noise = sensors, noise
        self.horizon = float(self.scenario.true_world.horizon if horizon is None else horizon)
        if not (math.isfinite(self.horizon) and self.horizon > 0):
            raise ConfigError(f"horizon must be a positive number of seconds, got {horizon!r}")
        system = self.scenario.system
        self._on_off = binary_thrusters and "thrusters" in system.tags
        # A probe world gives the observation layout; its compiled model is shared by
        # every later world whose mismatch leaves the robot's geometry alone.
        self._world = self._make_world(0, reuse=False)
        self._reuse = _same_geometry(self.mismatch)
        self.control_period = self._world.control_period
        self.max_steps = episode_steps(self.horizon, self.control_period)
        self.observation_names: tuple[str, ...] = tuple(self._world.observation_names)
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(len(self.observation_names),), dtype=np.float32
        )
        self.action_space = spaces.Box(
            np.asarray(system.action_lower, dtype=np.float32),
            np.asarray(system.action_upper, dtype=np.float32),
            dtype=np.float32,
        )
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.control_period}
        self._steps: int | None = None  # None until the first reset
        self._potential = 0.0
        self._last_obs = np.zeros(len(self.observation_names), dtype=np.float32)
        self._frames: Iterator[np.ndarray] | None = None

    @property
    def world(self) -> TrueWorld:
        """The current episode's true world."""
        return self._world

    def potential(self, goal_distance: float) -> float:
        """Φ = −shaping · d / d₀ of a state at goal distance d (0 without shaping)."""
        return -self.shaping * goal_distance / self.potential_scale if self.shaping else 0.0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode in a new world; returns y ``(p,)`` and info.

        ``options={"x0": x}`` starts at state x ``(n,)`` instead of the scenario's start.
        info: ``mismatch`` (the world's sampled values), ``seed`` (its TrueWorld seed),
        ``state`` (true x), ``time`` [s], ``goal_distance``.
        """
        super().reset(seed=seed)
        world_seed = int(self.np_random.integers(2**63)) if seed is None else int(seed)
        self._close_frames()
        self._world = self._make_world(world_seed, reuse=self._reuse)
        x0 = (options or {}).get("x0")
        if x0 is not None:
            self._world.reset(self.scenario.system.check_state(x0))
        self._steps = 0
        y = self._observe()
        info = self._info()
        self._potential = self.potential(info["goal_distance"])
        info.update(mismatch=self._world.sample.to_dict(), seed=world_seed)
        return y, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold ``action`` ``(m,)`` for one control period.

        Returns y, reward, terminated, truncated, info (``state``, ``time``,
        ``goal_distance``; ``status`` and ``reason`` when the episode ends).
        """
        if self._steps is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        world, system = self._world, self.scenario.system
        u = system.clip_action(action)
        if u.shape != (system.action_dim,):
            raise InvalidStateError(
                f"action must have shape ({system.action_dim},), got {np.shape(action)}"
            )
        if self._on_off:
            u = (u >= 0.5).astype(float)
        world.apply(u)
        self._steps += 1
        y, info = self._observe(), self._info()
        status, reason = _ending(world, info["state"], self.scenario)
        terminated = status is not None
        # Φ = 0 on the absorbing end (a diverged state has no distance anyway).
        potential = 0.0 if terminated else self.potential(info["goal_distance"])
        reward = -1.0 / self.max_steps + (self.gamma * potential - self._potential)
        self._potential = potential
        if status == "goal":
            reward += GOAL_REWARD
        elif status in ("collision", "diverged"):
            reward += FAILURE_REWARD
            if status == "diverged" and not np.isfinite(y).all():
                y = self._last_obs.copy()
        elif self._steps >= self.max_steps:
            status, reason = "timeout", f"the goal was not reached within {self.horizon:g} s"
        self._last_obs = y.copy()
        if status is not None:
            info.update(status=status, reason=reason)
        return y, float(reward), terminated, status == "timeout", info

    def render(self) -> np.ndarray | None:
        """The current frame ``(height, width, 3)`` uint8 in ``rgb_array`` mode, else None."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() without a render_mode returns nothing; make the env with "
                "render_mode='rgb_array'"
            )
            return None
        if self._frames is None:
            self._frames = iter_frames(
                self._world.model,
                _live(self._world.data),
                camera=self.camera,
                width=self.width,
                height=self.height,
            )
        return next(self._frames)

    def close(self) -> None:
        """Release the renderer (safe to call twice)."""
        self._close_frames()

    def _make_world(self, seed: int, *, reuse: bool) -> TrueWorld:
        return TrueWorld(
            self.scenario,
            mismatch=self.mismatch,
            sensors=self._sensors,
            noise=self._noise,
            seed=seed,
            world_model=self._world.world if reuse else None,
        )

    def _observe(self) -> np.ndarray:
        return np.array(self._world.observe(), dtype=np.float32)

    def _info(self) -> dict[str, Any]:
        x = np.array(self._world.state(), dtype=float)
        d = float(self.scenario.goal.distance(x)) if np.isfinite(x).all() else math.nan
        return {"state": x, "time": float(self._world.time), "goal_distance": d}

    def _close_frames(self) -> None:
        if self._frames is not None:
            self._frames.close()  # type: ignore[attr-defined]
            self._frames = None


def _live(data: mujoco.MjData) -> Iterator[mujoco.MjData]:
    """The world's MjData, forwarded by ``apply``, once per frame asked for."""
    while True:
        yield data


def _mismatch(
    mismatch: str | Sequence[str] | MismatchSpec | MismatchSample | None,
) -> MismatchSpec | MismatchSample | None:
    if mismatch is None or isinstance(mismatch, MismatchSpec | MismatchSample):
        return mismatch
    if isinstance(mismatch, str):
        return MismatchSpec.parse([mismatch])
    return MismatchSpec.parse(mismatch)


def _same_geometry(mismatch: MismatchSpec | MismatchSample | None) -> bool:
    """Whether every world of this mismatch has the same compiled model (no rebuild kinds)."""
    if isinstance(mismatch, MismatchSpec):
        return all(mismatch_kind(name).kind != "rebuild" for name in mismatch)
    return True  # the nominal world, or one fixed sample


def _ending(world: TrueWorld, x: np.ndarray, scenario: Scenario) -> tuple[str | None, str]:
    """Why the episode ends after this step, in the executor's order and words."""
    why = world.diverged()
    if why is not None or not np.isfinite(x).all():
        return "diverged", why or "the state became non-finite"
    if world.collided():
        return "collision", "the robot touched an obstacle or a wall"
    if scenario.in_goal(x):
        return "goal", "reached the goal region"
    return None, ""


def env_id(scenario: str) -> str:
    """The Gymnasium id of a built-in scenario: ``wf_mujoco/<scenario>-v0``."""
    return f"{NAMESPACE}/{scenario}-v0"


def episode_steps(horizon: float, control_period: float) -> int:
    """N = ⌈horizon / control period⌉ (at least 1): the steps of a full episode."""
    return max(1, math.ceil(horizon / control_period - 1e-9))


def register_envs() -> list[str]:
    """Register every built-in scenario with Gymnasium (idempotent); returns the ids.

    Each spec's ``max_episode_steps`` is the N of the scenario's horizon and control period.
    """
    ids = []
    for name in scenarios.names():
        id_ = env_id(name)
        if id_ not in gymnasium.registry:
            tw = scenarios.load(name).true_world
            gymnasium.register(
                id_,
                entry_point=f"{__name__}:WfEnv",
                kwargs={"scenario": name},
                max_episode_steps=episode_steps(tw.horizon, tw.control_period),
            )
        ids.append(id_)
    return ids


register_envs()
