"""The package layout is the data flow, and imports run one way along it.

Layers, lowest first; a module may import its own layer and the ones below, never above:

0. ``errors``, ``timebase``, ``parallel``, ``lazy``, ``names``, ``vocabulary``: words every layer uses
1. ``geometry``: quaternions, rotations, the hemisphere lift, view ordering
2. ``trajectory``: the data model (``Trajectory``, ``Camera``)
3. ``curves``: spherical Bezier and Hermite curves, jets, the fast table, arc length, ``PosePath``
4. ``fitting``: interpolation, smoothing, outliers, keyframes, the torch backend, many at once
5. ``io``: readers and writers of every format, point clouds, atomic output
6. ``evaluation``, ``flythrough``, ``apriltag``, ``preview``: the features
7. ``synth``: synthetic scenes and scene folders (uses apriltag to render tags)
8. ``demo``, ``report``: the whole product as a page, on the embedded samples or the user's own file
9. ``cli``: the command line (the top-level folder ``cli/``, installed as ``camsmooth.cli``)
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "camsmooth"
CLI = REPO / "cli"  # installed as camsmooth.cli
LAYERS = {
    "errors": 0, "timebase": 0, "parallel": 0, "lazy": 0, "names": 0, "vocabulary": 0,
    "geometry": 1,
    "trajectory": 2,
    "curves": 3,
    "fitting": 4,
    "io": 5,
    "evaluation": 6, "flythrough": 6, "apriltag": 6, "preview": 6,
    "synth": 7,
    "demo": 8, "report": 8,
    "cli": 9,
}


def _sources() -> list[Path]:
    """Every module of the installed package: ``camsmooth/`` and ``cli/``."""
    return sorted(PACKAGE.rglob("*.py")) + sorted(CLI.rglob("*.py"))


def _part(path: Path) -> str:
    if path.is_relative_to(CLI):
        return "cli"
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py")


def _runtime_nodes(tree: ast.AST):
    """Every node except those under ``if TYPE_CHECKING:`` (an annotation may name the type
    a higher layer hands down, such as the report a PosePath carries; nothing is imported)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            test = child.test if isinstance(child, ast.If) else None
            if isinstance(test, ast.Name) and test.id == "TYPE_CHECKING":
                todo.extend(child.orelse)
                continue
            todo.append(child)


def _imports(path: Path):
    """``(line, top-level part of camsmooth imported)`` for every import of the package run
    at module level or inside functions (a lazy import is still a dependency)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in _runtime_nodes(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
            if node.module == "camsmooth":
                names = [f"camsmooth.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "camsmooth" and len(parts) > 1 and parts[1] in LAYERS:
                yield node.lineno, parts[1]


def test_every_module_belongs_to_a_layer():
    parts = {_part(p) for p in _sources()} - {"__init__", "__main__"}
    assert parts <= set(LAYERS), parts - set(LAYERS)


def test_imports_never_go_up_a_layer():
    wrong = []
    for path in _sources():
        if path.parent == PACKAGE and path.name in ("__init__.py", "__main__.py"):
            continue  # the package's front door names the whole API, lazily
        own = LAYERS[_part(path)]
        for line, target in _imports(path):
            if LAYERS[target] > own:
                wrong.append(f"{path.relative_to(REPO)}:{line} imports camsmooth.{target} "
                             f"(layer {LAYERS[target]} above {own})")
    assert not wrong, "\n".join(wrong)


def test_relative_imports_stay_inside_their_package():
    """Within a subpackage, ``from .x import`` is fine; reaching up with ``..`` hides a
    dependency from the reader, so imports across parts are written in full."""
    found = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level > 1:
                found.append(f"{path.relative_to(REPO)}:{node.lineno}")
    assert not found, found
