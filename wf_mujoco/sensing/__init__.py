"""Sensing (Section IV): information states and the filters κ that update them.

Filters κ for a world's sensors (built by name with :func:`wf_mujoco.assembly.make_filter`):
perfect state, the Kalman filter, filterpy's EKF and UKF, a particle filter, the
full-history I-state with its full-information estimate, with NEES/NIS consistency
checks; the I-space framework in small discrete worlds (history and counter I-states,
:func:`run_discrete`); grid exploration with a partial-map I-state (Fig. 14); gap
navigation trees (Figs. 15–16).

``FullHistoryFilter`` is :class:`wf_mujoco.sensing.history.HistoryFilter`, the history
I-state of the MuJoCo loop; ``HistoryFilter`` here is the discrete one of
:mod:`wf_mujoco.sensing.istate`.
"""

from __future__ import annotations

from wf_mujoco.sensing.base import Filter, PerfectState
from wf_mujoco.sensing.consistency import (
    ConsistencyRecorder,
    ConsistencyReport,
    chi2_interval,
    consistency,
    is_consistent,
    nees,
    nis,
)
from wf_mujoco.sensing.exploration import (
    FrontierPlan,
    PartialMapFilter,
    explore,
    random_environment,
)
from wf_mujoco.sensing.gap_tree import (
    GapNavigationFilter,
    GapNavigationTree,
    builtin_polygon,
    explore_polygon,
    random_polygon,
)
from wf_mujoco.sensing.history import HistoryFilter as FullHistoryFilter
from wf_mujoco.sensing.istate import (
    CounterFilter,
    HistoryFilter,
    HistoryIState,
    SensorFeedbackFilter,
    run_discrete,
)
from wf_mujoco.sensing.kalman import LinearKalman
from wf_mujoco.sensing.measurement import MeasurementModel, RangeMap
from wf_mujoco.sensing.noise import process_noise
from wf_mujoco.sensing.nonlinear import ExtendedKalman, UnscentedKalman, WheelOdometry
from wf_mujoco.sensing.particle import ParticleFilter
from wf_mujoco.sensing.sensor_feedback import SensorFeedback

__all__ = [
    "ConsistencyRecorder",
    "ConsistencyReport",
    "CounterFilter",
    "ExtendedKalman",
    "Filter",
    "FrontierPlan",
    "FullHistoryFilter",
    "GapNavigationFilter",
    "GapNavigationTree",
    "HistoryFilter",
    "HistoryIState",
    "LinearKalman",
    "MeasurementModel",
    "PartialMapFilter",
    "ParticleFilter",
    "PerfectState",
    "RangeMap",
    "SensorFeedback",
    "SensorFeedbackFilter",
    "UnscentedKalman",
    "WheelOdometry",
    "builtin_polygon",
    "chi2_interval",
    "consistency",
    "explore",
    "explore_polygon",
    "is_consistent",
    "nees",
    "nis",
    "process_noise",
    "random_environment",
    "random_polygon",
    "run_discrete",
]
