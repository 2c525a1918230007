"""Many perturbed worlds of one scenario in lockstep, on ``mujoco.batch.Batch``.

:class:`BatchedWorlds` holds B worlds, each with its own seed, mismatch sample, sensor
noise stream, latency and initial-state error, drawn exactly as :class:`TrueWorld`
draws them from the same seed. Model-kind mismatch goes into per-simulation model fields
(``Batch.expand``); when a world needs a rebuilt robot (wheel radius, wheelbase, ...),
every world runs on its own compiled model (``Batch.set_models``).

:func:`execute_batch` runs the executor's one closed loop
(:func:`wf_mujoco.sim.executor._closed_loop`, which :func:`~wf_mujoco.sim.executor.execute`
runs on a batch of one) on all worlds at once: the plan and the filter are called once
per period on the batch. World i's rollout equals
``execute(TrueWorld(scenario, seed=seeds[i], ...))`` bit for bit. An exception of the
plan, the filter or the simulator never leaves :func:`execute_batch`: the worlds that
were active in the failing call are run again one by one, so that the world that raised
ends ``diverged`` with a reason naming what raised and the others reach their own ends
(see :mod:`wf_mujoco.sim.executor`).
"""

from __future__ import annotations

import copy
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import mujoco
import mujoco.batch
import numpy as np

from wf_mujoco.sim.executor import Rollout, _closed_loop, default_wall_limit, execute
from wf_mujoco.sim.mismatch import (
    MismatchSample,
    MismatchSpec,
    apply_to_batch,
    apply_to_model,
    geometry_overrides,
    initial_state_offset,
    latency_periods,
    sensor_noise,
)
from wf_mujoco.sim.sensors import SensorNoise, SensorSuite
from wf_mujoco.sim.world import (
    DIVERGENCE_WARNINGS,
    TrueWorld,
    _rest,
    _sample,
    _thruster_plane,
    base_noise,
    build_world_model,
    divergence_reason,
    initial_state_scale,
)


class BatchedWorlds:
    """B true worlds of one scenario stepped together.

    Args:
        scenario: the Scenario.
        seeds: one seed per world (as :class:`TrueWorld`'s ``seed``).
        mismatch: a MismatchSpec each world samples from, one MismatchSample per world,
            or None.
        sensors, noise: as for :class:`TrueWorld`.
        nthread: threads of the batch (0: all cores).
    """

    def __init__(
        self,
        scenario,
        seeds: Sequence[int],
        *,
        mismatch: MismatchSpec | Sequence[MismatchSample] | None = None,
        sensors: SensorSuite | None = None,
        noise: SensorNoise | dict | None = None,
        nthread: int = 0,
    ):
        self.scenario = scenario
        self._sensors, self._noise_arg = sensors, noise  # to build world i alone
        self.nsim = len(seeds)
        self.seeds = tuple(int(s) for s in seeds)  # what a filter's random draws are seeded from
        streams = [np.random.SeedSequence(s).spawn(3) for s in seeds]
        self._init_rng = [np.random.default_rng(s[1]) for s in streams]
        self._noise_rng = [np.random.default_rng(s[2]) for s in streams]
        if mismatch is None or isinstance(mismatch, MismatchSpec):
            self.samples = [_sample(mismatch, np.random.default_rng(s[0])) for s in streams]
            names = set(mismatch or ())
        else:
            self.samples = list(mismatch)
            names = set().union(*(s.values for s in self.samples))
        lag = "actuator_lag" in names
        geometries = [geometry_overrides(s) for s in self.samples]
        self.world = build_world_model(scenario, sensors=sensors, lag_ready=lag)
        plane = _thruster_plane(self.world)
        # Placing a rebuilt robot at rest depends on its own geometry (wheel radius).
        self._placers = [self.world.adapter] * self.nsim
        if any(geometries):
            models = []
            for i, (sample, geom) in enumerate(zip(self.samples, geometries, strict=True)):
                wm = build_world_model(scenario, sensors=sensors, geometry=geom, lag_ready=lag)
                m = copy.copy(wm.model)
                apply_to_model(m, sample, thruster_plane=plane)
                models.append(m)
                self._placers[i] = wm.adapter
            self.batch = mujoco.batch.Batch(self.world.model, self.nsim, nthread=nthread)
            self.batch.set_models(models)
        else:
            self.batch = mujoco.batch.Batch(self.world.model, self.nsim, nthread=nthread)
            apply_to_batch(self.batch, self.samples, thruster_plane=plane)
        self.adapter = self.world.adapter
        self.observation_names = self.world.layout.names
        self.control_period = scenario.true_world.control_period
        self.nominal_noise = base_noise(self.world.layout, noise)
        self.noise = [sensor_noise(s, self.nominal_noise) for s in self.samples]
        self.latency = [latency_periods(s) for s in self.samples]
        self._rest_ctrl = self.adapter.ctrl(_rest(scenario.system)[None])[0]
        b = self.batch
        # Bind every field before the first call, so that outputs are filled by it.
        self._qpos, self._qvel, self._ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._sensordata = b.bind("sensordata")
        self.reset()

    def single(self, i: int) -> TrueWorld:
        """World ``i`` alone: a TrueWorld of its seed and mismatch sample whose random
        streams stand where row ``i``'s stood at this batch's last reset, so that a run
        from its reset equals row ``i`` of the batch's last run bit for bit."""
        world = TrueWorld(
            self.scenario,
            mismatch=self.samples[i],
            sensors=self._sensors,
            noise=self._noise_arg,
            seed=self.seeds[i],
        )
        init, noise = self._streams_at_reset[i]
        world._init_rng.bit_generator.state = init
        world._noise_rng.bit_generator.state = noise
        return world

    def reset(self) -> None:
        """Every world at the scenario's start plus its own initial-state error."""
        # Where each world's random streams stand now, for :meth:`single`.
        self._streams_at_reset = [
            (a.bit_generator.state, b.bit_generator.state)
            for a, b in zip(self._init_rng, self._noise_rng, strict=True)
        ]
        system, b = self.scenario.system, self.batch
        b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        scale = initial_state_scale(system)
        x0 = np.array(
            [
                system.wrap(
                    self.scenario.start + initial_state_offset(s, rng, system.state_dim, scale)
                )
                for s, rng in zip(self.samples, self._init_rng, strict=True)
            ]
        )
        for i, placer in enumerate(self._placers):
            placer.set_state(self._qpos[i : i + 1], self._qvel[i : i + 1], x0[i : i + 1])
        self._ctrl[:] = self._rest_ctrl
        b.forward()
        self.time = 0.0
        self._queues = [deque([self._rest_ctrl.copy() for _ in range(k)]) for k in self.latency]
        self._hit = (self._sensordata[:, self.world.hit_adr] > 0).any(axis=1)
        self._warnings = self._warning_counts()

    def observe(self) -> np.ndarray:
        """Observations ``(B, p)`` with each world's own noise stream."""
        y = self.world.layout.read(self._sensordata)
        return np.concatenate(
            [
                noise.apply(y[i : i + 1], rng)
                for i, (noise, rng) in enumerate(zip(self.noise, self._noise_rng, strict=True))
            ]
        )

    def state(self) -> np.ndarray:
        """True states ``(B, n)``."""
        return self.adapter.get_state(self._qpos, self._qvel)

    def apply(self, u: np.ndarray, active: np.ndarray) -> None:
        """Hold actions ``u`` ``(B, m)`` for one control period in the ``active`` worlds."""
        ids = np.flatnonzero(active)
        ctrl = self.adapter.ctrl(np.asarray(u, dtype=float))
        for i in ids:
            self._queues[i].append(ctrl[i])
            self._ctrl[i] = self._queues[i].popleft()
        hit = self.world.hit_adr
        for _ in range(self.world.substeps):
            self.batch.step(ids)
            self._hit[ids] |= (self._sensordata[ids][:, hit] > 0).any(axis=1)
        self.batch.forward(ids)
        self._hit[ids] |= (self._sensordata[ids][:, hit] > 0).any(axis=1)
        self.time += self.control_period

    def collided(self) -> np.ndarray:
        """``(B,)``: whether each robot has touched an obstacle or a wall."""
        return self._hit.copy()

    def diverged(self) -> list[str | None]:
        """Per world, why its simulation diverged, or None."""
        new = self._warning_counts() - self._warnings
        return [divergence_reason(self._qpos[i], self._qvel[i], new[i]) for i in range(self.nsim)]

    def _warning_counts(self) -> np.ndarray:
        return np.array(self.batch.warning[:, [int(w) for w in DIVERGENCE_WARNINGS], 1])


def execute_batch(
    worlds: BatchedWorlds,
    plan,
    filt,
    *,
    horizon: float | None = None,
    prior_cov: np.ndarray | None = None,
    info: Sequence[dict[str, Any]] | None = None,
    wall_limit: float | None = None,
    choose=None,
    isolate: bool = True,
) -> list[Rollout]:
    """Run ``plan`` with ``filt`` in every world; one Rollout per world, as :func:`execute`.

    The plan and the filter see all B worlds each period (finished worlds keep their
    last values and are no longer stepped). ``wall_limit`` [s of wall time, default an
    enclosing :func:`~wf_mujoco.sim.executor.wall_time_limit`'s] stops the worlds still
    running with status ``time-limit``. ``choose`` picks among the plan's
    progress actions, as in :func:`execute`.

    An exception isolates the world that raised it: a batched call of the plan or the
    filter that raises (or a failing ``apply``) ends every world in that call, and each
    of them is then run again alone (:meth:`BatchedWorlds.single`, the same world bit for
    bit), within what is left of ``wall_limit``. The one that raises ends ``diverged``
    with the exception as its reason ("the plan raised ValueError: ..."); the others
    get the rollouts they would have had without it. Worlds that had already ended keep
    their rollouts; ``KeyboardInterrupt`` propagates. ``isolate=False`` keeps the
    batch's outcome instead (every world of the failing call ``diverged``).
    """
    wall_limit = default_wall_limit(wall_limit)
    deadline = None if wall_limit is None else time.perf_counter() + wall_limit
    rollouts, shared = _closed_loop(
        worlds,
        plan,
        filt,
        horizon=horizon,
        prior_cov=prior_cov,
        info=info,
        wall_limit=wall_limit,
        choose=choose,
    )
    if not isolate:
        return rollouts
    for i in np.flatnonzero(shared > 1):
        left = None if deadline is None else max(0.0, deadline - time.perf_counter())
        cov = prior_cov[i] if prior_cov is not None and np.ndim(prior_cov) == 3 else prior_cov
        rollouts[i] = execute(
            worlds.single(i),
            plan.row(i) if hasattr(plan, "row") else plan,  # a plan per world: world i's
            filt,
            horizon=horizon,
            prior_cov=cov,
            info=None if info is None else dict(info[i]),
            wall_limit=left,
            choose=choose,
        )
    return rollouts
