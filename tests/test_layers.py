"""The package's layers: imports run downward only (README, "What is here").

Every ``import`` and ``from ... import`` of ``wf_mujoco`` code is read from the source
(module level and inside functions alike) and checked against the layer table; a test
fails on each import of a higher layer, naming the file, the line and the module.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import wf_mujoco

ROOT = Path(wf_mujoco.__file__).parent

# Top to bottom; a module may import its own layer's and lower layers' modules. Within
# the algorithms, planning < feedback < {trajectory, sensing}: the tutorial's Section II
# planners serve the feedback plans of Section III, whose Plan interface the trackers
# of Fig. 1 and the plans over I-states of Section IV implement.
LAYERS: dict[str, int] = {
    "cli": 10,
    "demo": 10,
    "gym": 10,
    "evaluation": 9,
    "assembly": 8,
    "trajectory": 7,
    "sensing": 7,
    "feedback": 6,
    "planning": 5,
    "sim": 4,
    "render": 3,
    "scenarios": 2,
    "systems": 1,
    "geometry": 1,
    "errors": 0,
    "angles": 0,
    "resources": 0,
    "textable": 0,
    "registry": 0,
    "paths": 0,
    "__init__": 0,
}
# render is below sim, but no algorithm and not sim may import it: figures and videos
# are drawn by the layers that assemble and report.
RENDER_USERS = {"assembly", "evaluation", "cli", "demo", "gym"}


def _part(module: str) -> str:
    """The layer name of a dotted module ``wf_mujoco.x.y``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _parse(path: Path) -> ast.Module:
    # CPython < 3.11.8 can fail a parse spuriously while other threads of the test
    # process run (gh-106905: "AST constructor recursion depth mismatch"); the counter
    # is reset at the start of every parse, so a second parse of the same text succeeds.
    for attempt in range(3):
        try:
            return ast.parse(path.read_text(encoding="utf-8"))
        except SystemError:
            if attempt == 2:
                raise
    raise AssertionError("unreachable")


def _imports(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of every wf_mujoco import in ``path``, relative ones resolved."""
    rel = path.relative_to(ROOT.parent).with_suffix("")
    package = list(rel.parts[:-1])  # a module's package, or the package of an __init__
    found = []
    for node in ast.walk(_parse(path)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            names = [f"{module}.{a.name}" for a in node.names]
            # `from wf_mujoco import scenarios` imports the subpackage scenarios.
            targets = names if module == "wf_mujoco" else [module]
            found += [(node.lineno, t) for t in targets if t.startswith("wf_mujoco")]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("wf_mujoco")]
    return found


def _edges():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        source = _part(".".join(rel.parts)) if len(rel.parts) > 1 else "__init__"
        if rel.parts[-1] == "__init__" and len(rel.parts) == 2:
            source = "__init__"
        for line, target in _imports(path):
            yield path, line, source, target


def test_every_module_is_in_the_layer_table():
    parts = {
        _part(".".join(p.relative_to(ROOT.parent).with_suffix("").parts))
        for p in ROOT.rglob("*.py")
    }
    assert parts - set(LAYERS) == set(), "add new packages to LAYERS and to the README's table"


def test_imports_run_downward_only():
    back = []
    for path, line, source, target in _edges():
        layer = _part(target)
        if source == "__init__" or layer not in LAYERS:
            continue
        if LAYERS[layer] > LAYERS[source]:
            back.append(f"{path.relative_to(ROOT.parent)}:{line}: {source} imports {target}")
    assert back == []


def test_only_the_assembling_layers_import_render():
    bad = [
        f"{path.relative_to(ROOT.parent)}:{line}: {source} imports {target}"
        for path, line, source, target in _edges()
        if _part(target) == "render" and source not in RENDER_USERS | {"render", "__init__"}
    ]
    assert bad == []


@pytest.mark.parametrize("name", ["sim", "feedback", "sensing", "planning", "trajectory"])
def test_the_lower_layers_build_nothing_by_plan_or_filter_name(name):
    # The composition layer is the one place that assembles rollouts from names.
    users = [
        f"{path.relative_to(ROOT.parent)}:{line}"
        for path, line, source, target in _edges()
        if source == name and _part(target) == "assembly"
    ]
    assert users == []
