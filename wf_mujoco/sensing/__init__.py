"""Sensing (Section IV): filters κ turning observations into information states.

So far the perfect-state filter and a Kalman filter for the linear systems, built by
name for a world's sensors with :func:`make_filter`.
"""

from __future__ import annotations

from wf_mujoco.sensing.base import Filter, PerfectState
from wf_mujoco.sensing.kalman import LinearKalman
from wf_mujoco.sensing.registry import filter_names, make_filter

__all__ = ["Filter", "LinearKalman", "PerfectState", "filter_names", "make_filter"]
