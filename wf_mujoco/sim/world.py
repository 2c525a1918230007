"""The MuJoCo true world of a scenario: a robot among the planner's obstacles.

:func:`build_world_model` composes the robot (sized to the simplified model, with any
geometric mismatch), its sensors and the scene, and adds one contact sensor per
obstacle geom, so collisions are read from ``sensordata`` both here and in the batched
executor. :class:`TrueWorld` runs one world: ``reset``, ``observe`` (y), ``apply(u)`` (one
control period of whole physics steps), ``state()`` (the true x, for scoring only),
``collided()`` and ``diverged()``.

Semantics shared with :mod:`wf_mujoco.sim.batch`, so the two agree bit for bit: a
control period is ``substeps`` calls of ``mj_step`` with the contact sensors checked
after each, then ``mj_forward`` so that observations and contacts describe the state
reached.
"""

from __future__ import annotations

import copy
from collections import deque
from dataclasses import dataclass, field

import mujoco
import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.sim import robots
from wf_mujoco.sim.mismatch import (
    MismatchSample,
    MismatchSpec,
    apply_to_model,
    geometry_overrides,
    initial_state_offset,
    latency_periods,
    prepare_spec,
    sensor_noise,
)
from wf_mujoco.sim.scene import Scene, build_scene
from wf_mujoco.sim.sensors import (
    GaussianNoise,
    ObservationLayout,
    SensorNoise,
    SensorSuite,
    add_sensors,
)

# MuJoCo warnings that mean the simulation has gone wrong.
DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)

# Per-component scale of the initial-state error: 1 m per metre component, 0.1 rad
# per angle, 0.1 m/s per velocity.
_ANGLE_SCALE, _SPEED_SCALE = 0.1, 0.1


def default_sensors(system) -> SensorSuite:
    """The sensors a robot carries unless told otherwise: GPS and compass (and a gyro)
    for wheeled robots; GPS and velocimeter for the puck and the lander."""
    if system.heading_index is None:
        return SensorSuite(gps=True, compass=False, velocimeter=True)
    return SensorSuite(gps=True, compass=True, gyro=True)


DEFAULT_NOISE = {"gps": 0.02, "compass": 0.01, "gyro": 0.005, "velocimeter": 0.02}


@dataclass(frozen=True, eq=False)
class WorldModel:
    """A compiled true world and the maps between it and the simplified model.

    Attributes:
        scene: the composed scene (its ``model`` has no contact sensors).
        model: the compiled model with sensors and contact sensors; shared, never edited.
        adapter: the system's adapter, bound to ``model``.
        layout: the observation layout of the robot's sensors.
        hit_adr: ``(K,)`` sensordata addresses of the obstacle contact sensors.
        substeps: physics steps per control period.
    """

    scene: Scene
    model: mujoco.MjModel
    adapter: object
    layout: ObservationLayout
    hit_adr: np.ndarray
    substeps: int
    sensors: SensorSuite = field(repr=False)


def build_world_model(
    scenario,
    *,
    sensors: SensorSuite | None = None,
    geometry: dict[str, float] | None = None,
    lag_ready: bool = False,
    plan_path: np.ndarray | None = None,
) -> WorldModel:
    """Compose the robot, its sensors and the scene, and compile them.

    Args:
        scenario: the Scenario.
        sensors: the robot's sensors; default the scenario's ``[sensors]``, else
            :func:`default_sensors`.
        geometry: rebuild-kind mismatch values (``wheel_radius_scale``, ...).
        lag_ready: give dynamics-free actuators a zero-lag filter, so that an
            ``actuator_lag`` mismatch can act (all worlds of a batch must agree).
        plan_path: ``(T, 2)`` positions drawn into the scene (visual only).
    """
    system = scenario.system
    sensors = sensors or scenario.sensors or default_sensors(system)
    true_world = scenario.true_world
    # The MJCF as read when the scenario was loaded (never the disk again), else its path.
    mjcf = getattr(true_world, "mjcf", None) or true_world.model
    table = getattr(true_world, "adapter", None)  # a robot of the user's own
    keys = set(robots.geometry_keys(system, table))
    geometry = {k: v for k, v in (geometry or {}).items() if k in keys}
    spec = robots.robot_spec(
        system, scenario.footprint, geometry=geometry, mjcf=mjcf, adapter_spec=table
    )
    if lag_ready:
        prepare_spec(spec)
    adapter = robots.adapter_for(system, table)
    add_sensors(spec, sensors, plane=adapter.plane)
    scene = build_scene(scenario, spec, plan_path=plan_path)
    full = scene.spec.copy()
    names = [
        mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_GEOM, int(g))
        for g in scene.obstacle_geom_ids
    ]
    for name in names:
        full.add_sensor(
            name=f"wf_hit_{name}",
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_XBODY,
            objname="base",
            reftype=mujoco.mjtObj.mjOBJ_GEOM,
            refname=name,
            intprm=[1, 0, 1],  # data="found", no reduction, one match
        )
    model = full.compile()
    model.opt.timestep = scenario.true_world.physics_dt
    if sensors.rangefinders:
        # Rangefinders see every geom that is not fully transparent: hide the markers.
        hidden = np.concatenate([scene.goal_geom_ids, scene.path_geom_ids]).astype(int)
        model.geom_rgba[hidden, 3] = 0.0
    hit_adr = np.array([model.sensor(f"wf_hit_{n}").adr[0] for n in names], dtype=int)
    adapter.bind(model)
    layout = ObservationLayout(model, sensors, plane=adapter.plane)
    return WorldModel(scene, model, adapter, layout, hit_adr, scenario.true_world.substeps, sensors)


def initial_state_scale(system) -> np.ndarray:
    """Units ``(n,)`` of the initial-state error: 1 m, 0.1 rad, 0.1 m/s per component."""
    scale = np.full(system.state_dim, _SPEED_SCALE)
    scale[list(system.config_indices)] = 1.0
    scale[list(system.angle_indices)] = _ANGLE_SCALE
    return scale


def base_noise(layout: ObservationLayout, noise: SensorNoise | dict | None) -> SensorNoise:
    """The sensors' nominal noise: ``noise`` as given, a table of σ per sensor group or
    component, or :data:`DEFAULT_NOISE`."""
    if isinstance(noise, SensorNoise):
        return noise
    table = DEFAULT_NOISE if noise is None else dict(noise)
    present = {k: v for k, v in table.items() if k in layout.slices or k in layout.names}
    return (
        SensorNoise.build(layout, GaussianNoise(present)) if present else SensorNoise.none(layout)
    )


class TrueWorld:
    """One MuJoCo world executing plans for a scenario, with a sampled mismatch.

    Args:
        scenario: the Scenario.
        mismatch: a MismatchSpec to sample from, a MismatchSample, or None (nominal).
        sensors: the robot's sensors (:func:`default_sensors` if None).
        noise: the nominal sensor noise (see :func:`base_noise`); scaled by mismatch.
        seed: seeds the mismatch sample, the initial-state error and the sensor noise
            (three independent streams).
        world_model: a prebuilt :class:`WorldModel` to reuse (its geometry must match
            the sample's rebuild-kind values).

    Attributes:
        sample: the mismatch values of this world (every one recorded with a rollout).
        control_period: seconds per control; a whole number of physics steps.
        observation_names: the names of y's components.
        nominal_noise: the sensor noise a filter designer assumes (before mismatch).
        qpos_log: MuJoCo's qpos at the reset and after every control period, for video.
    """

    def __init__(
        self,
        scenario,
        *,
        mismatch: MismatchSpec | MismatchSample | None = None,
        sensors: SensorSuite | None = None,
        noise: SensorNoise | dict | None = None,
        seed: int = 0,
        world_model: WorldModel | None = None,
    ):
        self.scenario = scenario
        self.seeds = (seed,)  # what a filter's own random draws are seeded from
        streams = np.random.SeedSequence(seed).spawn(3)
        self._init_rng = np.random.default_rng(streams[1])
        self._noise_rng = np.random.default_rng(streams[2])
        self.sample = _sample(mismatch, np.random.default_rng(streams[0]))
        lag = isinstance(mismatch, MismatchSpec | MismatchSample) and (
            "actuator_lag" in (mismatch if isinstance(mismatch, MismatchSpec) else mismatch.values)
        )
        self.world = world_model or build_world_model(
            scenario, sensors=sensors, geometry=geometry_overrides(self.sample), lag_ready=lag
        )
        self.model = copy.copy(self.world.model)
        apply_to_model(self.model, self.sample, thruster_plane=_thruster_plane(self.world))
        self.data = mujoco.MjData(self.model)
        self.adapter = self.world.adapter
        self.observation_names = self.world.layout.names
        self.control_period = scenario.true_world.control_period
        self.nominal_noise = base_noise(self.world.layout, noise)
        self.noise = sensor_noise(self.sample, self.nominal_noise)
        self.latency = latency_periods(self.sample)
        self._rest_ctrl = self.adapter.ctrl(_rest(scenario.system)[None])[0]
        self.reset()

    def reset(self, x0: np.ndarray | None = None) -> None:
        """Start at ``x0`` (the scenario's start by default) plus the initial-state error."""
        system = self.scenario.system
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        x = np.array(self.scenario.start if x0 is None else x0, dtype=float)
        offset = initial_state_offset(
            self.sample, self._init_rng, system.state_dim, initial_state_scale(system)
        )
        x = system.wrap(x + offset)
        self.adapter.set_state(d.qpos[None], d.qvel[None], x[None])
        d.ctrl[:] = self._rest_ctrl
        mujoco.mj_forward(m, d)
        self.time = 0.0
        self._queue = deque([self._rest_ctrl.copy() for _ in range(self.latency)])
        self._hit = bool((d.sensordata[self.world.hit_adr] > 0).any())
        self._warnings = _warning_counts(d)
        self.qpos_log = [d.qpos.copy()]

    def observe(self) -> np.ndarray:
        """The observation y ``(p,)``: sensor readings with noise (NaN: a dropout)."""
        y = self.world.layout.read(self.data.sensordata[None])
        return self.noise.apply(y, self._noise_rng)[0]

    def state(self) -> np.ndarray:
        """The true state x ``(n,)`` of the simplified model, read from MuJoCo."""
        return self.adapter.get_state(self.data.qpos[None], self.data.qvel[None])[0]

    def apply(self, u: np.ndarray) -> None:
        """Hold action ``u`` ``(m,)`` for one control period (after any latency)."""
        self._queue.append(self.adapter.ctrl(np.asarray(u, dtype=float)[None])[0])
        m, d, hit = self.model, self.data, self.world.hit_adr
        d.ctrl[:] = self._queue.popleft()
        for _ in range(self.world.substeps):
            mujoco.mj_step(m, d)
            self._hit |= bool((d.sensordata[hit] > 0).any())
        mujoco.mj_forward(m, d)
        self._hit |= bool((d.sensordata[hit] > 0).any())
        self.time += self.control_period
        self.qpos_log.append(d.qpos.copy())

    def collided(self) -> bool:
        """Whether the robot has touched an obstacle or a wall since the reset."""
        return self._hit

    def diverged(self) -> str | None:
        """Why the simulation is no longer trustworthy, or None."""
        return divergence_reason(
            self.data.qpos, self.data.qvel, _warning_counts(self.data) - self._warnings
        )


def _sample(mismatch, rng: np.random.Generator) -> MismatchSample:
    if mismatch is None:
        return MismatchSample({})
    if isinstance(mismatch, MismatchSample):
        return mismatch
    if isinstance(mismatch, MismatchSpec):
        return mismatch.sample(rng)
    raise ConfigError(f"mismatch must be a MismatchSpec or MismatchSample, got {mismatch!r}")


def _rest(system) -> np.ndarray:
    return np.clip(np.zeros(system.action_dim), system.action_lower, system.action_upper)


def _thruster_plane(world: WorldModel) -> str:
    return "xz" if world.scene.plane == "xz" else "xy"


def _warning_counts(data: mujoco.MjData) -> np.ndarray:
    return np.array([data.warning[w].number for w in DIVERGENCE_WARNINGS])


def divergence_reason(qpos: np.ndarray, qvel: np.ndarray, new_warnings: np.ndarray) -> str | None:
    """A sentence saying why a simulation diverged, or None if it did not."""
    if not (np.isfinite(qpos).all() and np.isfinite(qvel).all()):
        return "MuJoCo's state became non-finite"
    raised = [w.name for w, n in zip(DIVERGENCE_WARNINGS, new_warnings, strict=True) if n > 0]
    if raised:
        return f"MuJoCo warned {', '.join(raised)}: the simulation is unstable"
    return None
