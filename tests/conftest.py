"""Test-session set-up shared by every test directory."""

from __future__ import annotations

import os

# CPython 3.11 before 3.11.8 keeps the AST converter's recursion counter in global state
# (CPython gh-106905), and a parse that overlaps other work in the process can fail with
# "SystemError: AST constructor recursion depth mismatch". Hypothesis's pytest plugin
# imports this module lazily in its terminal summary, which pytest then rewrites, that is
# parses, after every test has run, when the Dask and process-pool tests have left
# threads behind; importing it now keeps the summary from parsing anything.
import hypothesis.internal.observability  # noqa: F401
from hypothesis import settings

# Property tests draw the same examples on every run, so CI's verdict cannot depend on a
# lucky draw; HYPOTHESIS_PROFILE=explore draws new ones (and keeps failures locally).
settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
