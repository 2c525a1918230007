"""The MuJoCo true world: robots, scenes, sensors, mismatch, and the closed-loop executor.

>>> from wf_mujoco import scenarios
>>> from wf_mujoco.sim import TrueWorld, execute, MismatchSpec
>>> from wf_mujoco.assembly import make_filter, make_plan
>>> sc = scenarios.load("bug-trap")
>>> world = TrueWorld(sc, mismatch=MismatchSpec.parse(["mass_scale=uniform:0.2"]), seed=1)
>>> rollout = execute(world, make_plan("tracker", sc), make_filter("kalman", world))
>>> rollout.status
'goal'
"""

from __future__ import annotations

from wf_mujoco.sim.batch import BatchedWorlds, execute_batch
from wf_mujoco.sim.executor import Rollout, execute
from wf_mujoco.sim.gap import measure_gap
from wf_mujoco.sim.identify import (
    IdentificationData,
    IdentifiedModel,
    collect_data,
    default_parameters,
    fit_model,
    identifiable_parameters,
    identified_scenario,
    identify,
)
from wf_mujoco.sim.mismatch import MISMATCH_KINDS, MismatchSample, MismatchSpec
from wf_mujoco.sim.model_world import ModelWorld
from wf_mujoco.sim.robots import adapter_for, robot_spec
from wf_mujoco.sim.scene import Scene, build_scene
from wf_mujoco.sim.sensors import Bias, Dropout, GaussianNoise, SensorNoise, SensorSuite
from wf_mujoco.sim.world import TrueWorld, build_world_model

__all__ = [
    "MISMATCH_KINDS",
    "BatchedWorlds",
    "Bias",
    "Dropout",
    "GaussianNoise",
    "IdentificationData",
    "IdentifiedModel",
    "MismatchSample",
    "MismatchSpec",
    "ModelWorld",
    "Rollout",
    "Scene",
    "SensorNoise",
    "SensorSuite",
    "TrueWorld",
    "adapter_for",
    "build_scene",
    "build_world_model",
    "collect_data",
    "default_parameters",
    "execute",
    "execute_batch",
    "fit_model",
    "identifiable_parameters",
    "identified_scenario",
    "identify",
    "measure_gap",
    "robot_spec",
]
