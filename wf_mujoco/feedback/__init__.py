"""Feedback plans (Section III): π : I → U, batched over worlds.

So far the baseline trackers (pure pursuit, PD) and open-loop action sequences; plans are
built by name with :func:`make_plan`.
"""

from __future__ import annotations

from wf_mujoco.feedback.base import Plan
from wf_mujoco.feedback.open_loop import OpenLoop, rest_action
from wf_mujoco.feedback.registry import make_plan, plan_names
from wf_mujoco.feedback.trackers import PDTracker, PurePursuit

__all__ = ["OpenLoop", "PDTracker", "Plan", "PurePursuit", "make_plan", "plan_names", "rest_action"]
