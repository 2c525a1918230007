"""Robustness evaluation suites: specs, runners (local processes, Dask), the SQLite results
store, metrics, statistics and reports.

>>> from wf_mujoco.evaluation import load_suite
>>> spec = load_suite("quick")
>>> spec.total, len(spec.cells())
(216, 36)
"""

from __future__ import annotations

from wf_mujoco.evaluation.records import CELL_KEYS, METRICS, ROW_KEYS, STATUSES
from wf_mujoco.evaluation.runner import run_suite
from wf_mujoco.evaluation.spec import SuiteSpec, load_suite, load_suite_text, suite_names
from wf_mujoco.evaluation.store import ResultStore

__all__ = [
    "CELL_KEYS",
    "METRICS",
    "ROW_KEYS",
    "STATUSES",
    "ResultStore",
    "SuiteSpec",
    "load_suite",
    "load_suite_text",
    "run_suite",
    "suite_names",
]
