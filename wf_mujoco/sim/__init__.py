"""The MuJoCo true world: robots, scenes, sensors, mismatch, and the closed-loop executor."""

from __future__ import annotations
