"""The usage examples in module docstrings run."""

from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize(
    "module",
    [
        "wf_mujoco.assembly",
        "wf_mujoco.sim",
        "wf_mujoco.scenarios",
        "wf_mujoco.sim.robots",
        "wf_mujoco.evaluation",
        "wf_mujoco.sensing.istate",
        "wf_mujoco.sensing.gap_tree",
        "wf_mujoco.trajectory",
        "wf_mujoco.paths",
    ],
)
def test_docstring_examples(module):
    result = doctest.testmod(importlib.import_module(module))
    assert result.attempted > 0 and result.failed == 0
