"""The package layout is the data flow, and imports run one way along it.

Layers, lowest first; a module may import its own layer and the ones below, never above:

0. ``errors``, ``timebase``, ``parallel``, ``lazy``, ``names``, ``vocabulary``, ``wording``: words
   every layer uses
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

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "camsmooth"
CLI = REPO / "cli"  # installed as camsmooth.cli
LAYERS = {
    "errors": 0, "timebase": 0, "parallel": 0, "lazy": 0, "names": 0, "vocabulary": 0, "wording": 0,
    "geometry": 1,
    "trajectory": 2,
    "curves": 3,
    "fitting": 4,
    "io": 5,
    "evaluation": 6, "flythrough": 6, "apriltag": 6, "preview": 6,
    "synth": 7,
    "demo": 8, "report": 8,
    "summaries": 0,  # with the words of layer 0: how every report shows itself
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
    """Every node except those under ``if TYPE_CHECKING:`` (an annotation may name a type
    defined beside or above, such as the scene a demo step is handed; nothing is imported)."""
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


def _module_name(path: Path) -> str:
    """``camsmooth.a.b`` of a source file (``cli/x.py`` is ``camsmooth.cli.x``)."""
    base, prefix = (CLI, ("camsmooth", "cli")) if path.is_relative_to(CLI) else (PACKAGE, ("camsmooth",))
    parts = path.relative_to(base).with_suffix("").parts
    return ".".join(prefix + (parts[:-1] if parts[-1] == "__init__" else parts))


def _module_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports at run time (lazy imports included, a
    package's own front door naming its children left out)."""
    names = {_module_name(p): p for p in _sources()}
    graph = {}
    for name, path in names.items():
        deps = set()
        for node in _runtime_nodes(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                deps |= {m for m in [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
                         if m in names}
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name in names}
        graph[name] = {d for d in deps if d != name and not d.startswith(name + ".")}
    return graph


def test_no_module_imports_itself_through_a_circle():
    """The import graph is a hierarchy inside the layers too: no two modules need each other,
    directly or around a loop (Tarjan's strongly connected components)."""
    graph = _module_graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, circles


LONG_MODULE = 500  # lines; a longer module says why in its docstring ("... lines, on purpose")


def test_a_long_module_says_why():
    long = []
    for path in _sources():
        text = path.read_text(encoding="utf-8")
        doc = ast.get_docstring(ast.parse(text)) or ""
        if text.count("\n") > LONG_MODULE and "lines, on purpose" not in " ".join(doc.split()):
            long.append(f"{path.relative_to(REPO)}: {text.count(chr(10))} lines")
    assert not long, long
