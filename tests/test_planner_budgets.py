"""No test's verdict may depend on the machine's speed: planner budgets in tests count work.

A planner stopped by its wall-clock budget finds less on a slow or loaded machine, so a
test that passes here can fail there. Every planner call in a test therefore gets an
iteration (expansion, node) budget and no wall-clock limit: ``Budget(math.inf,
iterations=N)``, or ``budget=math.inf`` with ``iterations=N`` for the plan and scenario
helpers. This test reads the tests' source and names every call that breaks the rule. A
call that means to test the clock itself carries the comment ``# wall-clock: <why>``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent

#: Helpers whose ``budget`` keyword is wall-clock seconds (default 10 s or 2 s).
TIMED_HELPERS = {"solve_scenario", "planned_plan", "geometric_path"}

#: Files not read (none: the benchmark smoke tests pass their scripts' ``--budget`` as a
#: command-line string, which no verdict depends on).
NOT_CHECKED: set[str] = set()


def _name(func: ast.expr) -> str:
    return func.id if isinstance(func, ast.Name) else getattr(func, "attr", "")


def _is_inf(node: ast.expr | None) -> bool:
    """``math.inf``, ``np.inf``, ``inf`` or ``float("inf")``."""
    if isinstance(node, ast.Attribute | ast.Name):
        return _name(node) == "inf"
    if isinstance(node, ast.Call) and _name(node.func) == "float" and node.args:
        arg = node.args[0]
        return isinstance(arg, ast.Constant) and str(arg.value).lower() in ("inf", "infinity")
    return False


def _keyword(call: ast.Call, key: str) -> ast.expr | None:
    return next((k.value for k in call.keywords if k.arg == key), None)


def _raises_blocks(tree: ast.AST) -> set[int]:
    """Line numbers inside ``with pytest.raises(...)`` blocks: the call is rejected
    before any search, so its budget cannot bind."""
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.With) and any(
            isinstance(i.context_expr, ast.Call) and _name(i.context_expr.func) == "raises"
            for i in node.items
        ):
            lines.update(range(node.lineno, node.end_lineno + 1))
    return lines


def _violations(path: Path) -> list[str]:
    text = path.read_text()
    source = text.splitlines()
    tree = ast.parse(text)
    exempt = _raises_blocks(tree)
    found = []
    for call in ast.walk(tree):
        if not isinstance(call, ast.Call) or call.lineno in exempt:
            continue
        if any("# wall-clock:" in source[i - 1] for i in range(call.lineno, call.end_lineno + 1)):
            continue
        name = _name(call.func)
        why = None
        if name == "Budget":
            seconds = call.args[0] if call.args else _keyword(call, "time")
            if not _is_inf(seconds):
                why = "Budget without time=math.inf (give iterations or nodes instead)"
        elif name in TIMED_HELPERS:
            # geometric_path searches with the RRT only for method "rrt" (default "auto");
            # a method held in a variable is taken to be one of the graph methods
            method = call.args[1] if len(call.args) > 1 else _keyword(call, "method")
            sampled = isinstance(method, ast.Constant) and method.value == "rrt"
            if (name != "geometric_path" or sampled) and not _is_inf(_keyword(call, "budget")):
                why = f"{name} without budget=math.inf"
        elif name == "make_plan" and call.args and isinstance(call.args[0], ast.Constant):
            kind = call.args[0].value
            searched = kind == "planner" or (kind == "replanning" and _keyword(call, "planner"))
            if searched and not _is_inf(_keyword(call, "budget")):
                why = f"make_plan({kind!r}, planner=...) without budget=math.inf"
        if why:
            found.append(f"{path.relative_to(TESTS)}:{call.lineno}: {why}")
    return found


def test_no_planner_call_in_the_tests_has_a_wall_clock_budget_that_could_bind():
    files = [
        p for p in sorted(TESTS.rglob("test_*.py")) if str(p.relative_to(TESTS)) not in NOT_CHECKED
    ]
    assert len(files) > 50
    bad = [v for p in files for v in _violations(p)]
    assert not bad, "wall-clock planner budgets in tests:\n" + "\n".join(bad)


@pytest.mark.parametrize(
    "line, ok",
    [
        ("Budget(math.inf, iterations=5)", True),
        ("Budget(time=np.inf, nodes=5)", True),
        ("Budget(time=20)", False),
        ("Budget(iterations=5)", False),  # the default 10 s
        ("Budget(2, iterations=5)  # wall-clock: the clock itself", True),
        ("with pytest.raises(ConfigError):\n    Budget(time=-1)", True),
        ('make_plan("planner", sc, planner="rrt", iterations=9)', False),
        ('make_plan("planner", sc, planner="rrt", iterations=9, budget=math.inf)', True),
        ('make_plan("replanning", sc, tube=0.5)', True),  # grid paths, no planner
        ('make_plan("replanning", sc, planner="rrt", budget=5.0)', False),
        ('solve_scenario(sc, "rrt", budget=0.05, iterations=5)', False),
        ('geometric_path(sc, "grid")', True),
        ("geometric_path(sc)", True),
        ('geometric_path(sc, "rrt", rng, budget=float("inf"))', True),
        ('geometric_path(sc, "rrt", rng)', False),
    ],
)
def test_the_check_itself(tmp_path, line, ok):
    path = tmp_path / "test_x.py"
    path.write_text(line + "\n")
    global TESTS
    saved, TESTS = TESTS, tmp_path
    try:
        assert (not _violations(path)) == ok
    finally:
        TESTS = saved
