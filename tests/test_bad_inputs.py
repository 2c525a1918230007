"""Bad input, as a careless or hostile user gives it: one line, a non-zero exit, bounded cost.

Every directory under ``tests/bad_inputs/`` is one case: the input files and a
``case.toml``:

```toml
# what the case is (a comment)
args = ["scenarios", "show", "{case}/bad.toml"]  # the wf-mujoco arguments
exit = 2                                         # the expected exit status (non-zero)
message = "bad.toml:7: .*unknown key"            # a regex the last stderr line must match
copy = true          # optional: run on a copy of the case's files (the command may write)
```

``{case}`` is the case's directory (or its copy) and ``{out}`` a fresh empty directory,
which is also the working directory. Each case runs ``wf-mujoco`` in a subprocess
under a memory limit (``resource.setrlimit`` on the address space) and a CPU-time
limit, and must: exit with ``exit`` within the limits, print no traceback, end stderr
with a line matching ``message`` (argparse's usage lines may come before it), and leave
every file outside ``{out}`` (and the copy) untouched: nothing written where the user
did not ask.
"""

from __future__ import annotations

import os
import re
import resource
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

CASES = Path(__file__).resolve().parent / "bad_inputs"
MEMORY_LIMIT = 6 * 2**30  # bytes of address space: MuJoCo, numba and CasADi fit in it
CPU_LIMIT = 60  # seconds of CPU time, a bound, not a verdict on speed
CASE_KEYS = {"args", "exit", "message", "copy"}


def _limits() -> None:  # runs in the child, before exec
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_LIMIT, CPU_LIMIT))


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every file under ``root`` with its size and modification time."""
    return {
        str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in root.rglob("*")
        if p.is_file() or p.is_symlink()
    }


def _cases() -> list[Path]:
    return sorted(p for p in CASES.iterdir() if (p / "case.toml").is_file())


def _load(case: Path) -> dict:
    spec = tomllib.loads((case / "case.toml").read_text(encoding="utf-8"))
    unknown = set(spec) - CASE_KEYS
    assert not unknown, f"{case.name}/case.toml: unknown keys {sorted(unknown)}"
    assert spec["exit"] != 0, f"{case.name}: a bad input must exit non-zero"
    return spec


@pytest.mark.parametrize("case", _cases(), ids=lambda p: p.name)
def test_bad_input_gets_one_line(case: Path, tmp_path: Path):
    spec = _load(case)
    out = tmp_path / "out"
    out.mkdir()
    where = case
    if spec.get("copy", False):
        where = tmp_path / "case"
        shutil.copytree(case, where)
    args = [a.replace("{case}", str(where)).replace("{out}", str(out)) for a in spec["args"]]
    before = _snapshot(CASES)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    env["MUJOCO_GL"] = env.get("MUJOCO_GL", "egl")
    run = subprocess.run(
        [sys.executable, "-m", "wf_mujoco.cli", *args],
        cwd=out,
        env=env,
        capture_output=True,
        text=True,
        errors="replace",
        timeout=4 * CPU_LIMIT,
        preexec_fn=_limits,
    )
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert "Traceback" not in run.stderr, run.stderr
    assert run.returncode == spec["exit"], (run.returncode, run.stderr)
    assert lines, "no message on stderr"
    assert re.search(spec["message"], lines[-1]), lines[-1]
    assert _snapshot(CASES) == before, "the command wrote into the test cases"
    outside = [p for p in tmp_path.iterdir() if p.name not in ("out", "case")]
    assert outside == [], f"files written outside {out}: {outside}"


def test_every_case_directory_has_a_case_file():
    stray = [p.name for p in CASES.iterdir() if p.is_dir() and not (p / "case.toml").is_file()]
    assert stray == []
