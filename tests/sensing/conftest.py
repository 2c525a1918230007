"""Shared fixtures of the sensing tests: the symmetric room and its rangefinder ring."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.angles import wrap_angle
from wf_mujoco.sensing.measurement import MeasurementModel, RangeMap
from wf_mujoco.sim.sensors import SensorSuite

RING = SensorSuite(gps=False, compass=False, rangefinders=16, range_max=3.0, range_start=0.21)


@pytest.fixture(scope="session")
def ring() -> SensorSuite:
    """The symmetric room's sensors: 16 rangefinders to 3 m, nothing else."""
    return RING


@pytest.fixture(scope="session")
def room():
    """``(scenario, MeasurementModel)`` of ``symmetric-room`` with :data:`RING`."""
    sc = scenarios.load("symmetric-room")
    model = MeasurementModel(
        sc.system,
        [f"range_{k}" for k in range(RING.rangefinders)],
        range_map=RangeMap.from_workspace(sc.workspace),
        ray_angles=RING.ray_angles(),
        range_start=RING.range_start,
        range_max=RING.range_max,
    )
    return sc, model


def _twin(x: np.ndarray) -> np.ndarray:
    """The pose a half turn about the room's centre (6, 1.5) maps ``x`` to."""
    return np.array([12.0 - x[0], 3.0 - x[1], wrap_angle(x[2] + np.pi)])


@pytest.fixture(scope="session")
def twin():
    """``twin(x)``: the pose a half turn about the room's centre maps ``x`` ``(3,)`` to."""
    return _twin
