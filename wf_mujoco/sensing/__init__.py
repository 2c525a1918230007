"""Sensing (Section IV): filters κ turning observations into information states.

So far the perfect-state filter and a Kalman filter for the linear systems.
"""

from __future__ import annotations

from wf_mujoco.sensing.base import Filter, PerfectState
from wf_mujoco.sensing.kalman import LinearKalman

__all__ = ["Filter", "LinearKalman", "PerfectState"]
