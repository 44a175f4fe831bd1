"""The package's architecture, read from its source: no import cycle, no private name used across
modules, no module over the size a reader can hold in mind, few modules at the top level.

These walk the source with :mod:`ast` (nothing is imported), so they are quick. An import cycle is
one among all the imports a module makes, those inside functions included (a late import hides a
cycle, it does not break it); only the imports under ``if TYPE_CHECKING:`` (annotations) are left
out.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "ti_encircle"
#: The most lines a module may have ("modules of a few hundred lines").
MAX_LINES = 450
#: The most modules at the package's top level, ``__init__.py`` included (the rest in packages).
MAX_TOP_LEVEL = 10


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _resolve(name: str, node: ast.ImportFrom) -> str:
    """The absolute module a ``from ... import`` names, from inside module ``name``."""
    if node.level == 0:
        return node.module or ""
    base = name.split(".")
    if not _is_package(name):
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes under ``if TYPE_CHECKING:`` (imports for annotations only)."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for n in ast.walk(node))
    return skip


def _in_functions(tree: ast.AST) -> set[int]:
    """ids of the nodes inside a function body (run on call, not on import)."""
    inner = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            inner.update(id(n) for n in ast.walk(node) if n is not node)
    return inner


def _imports(name: str, top_level: bool = False) -> list[tuple[str, str, int]]:
    """(imported module, imported name or '', line) for each ti_encircle import of ``name``.

    ``top_level``: only the imports that run when the module is imported.
    """
    tree = ast.parse(MODULES[name].read_text())
    skip = _type_checking_nodes(tree) | (_in_functions(tree) if top_level else set())
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out += [(a.name, "", node.lineno) for a in node.names if a.name.startswith("ti_encircle")]
        elif isinstance(node, ast.ImportFrom):
            mod = _resolve(name, node)
            if not mod.startswith("ti_encircle"):
                continue
            for a in node.names:
                sub = f"{mod}.{a.name}"
                out.append((sub, "", node.lineno) if sub in MODULES else (mod, a.name, node.lineno))
    return out


def _graph() -> dict[str, set[str]]:
    """Each module's ti_encircle imports, those inside functions included."""
    graph = {}
    for name in MODULES:
        deps = set()
        for mod, _, _ in _imports(name):
            # Importing a.b.c runs a and a.b first; count the deepest module that exists.
            while mod and mod not in MODULES:
                mod = mod.rpartition(".")[0]
            if mod and mod != name and not name.startswith(mod + "."):
                deps.add(mod)
        graph[name] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_walk_sees_the_package():
    graph = _graph()
    assert "ti_encircle.cli.main" in graph and graph["ti_encircle.cli.main"], "the walk found no imports"


def test_the_cycle_finder_finds_cycles():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _cycles(graph) == [["a", "b", "c"]]


def test_the_walk_sees_imports_inside_functions():
    # ``SimulationResult.plot`` imports the figures inside the method
    assert "ti_encircle.plots.result_figures" in _graph()["ti_encircle.results.single"]


#: No cycle is left (imports inside functions counted).
KNOWN_CYCLES: list = []


def test_no_import_cycle():
    cycles = [c for c in _cycles(_graph()) if c not in KNOWN_CYCLES]
    assert not cycles, "import cycles (each line a set of modules that import each other): " + "; ".join(
        " <-> ".join(c) for c in cycles)


def test_no_private_name_across_modules():
    bad = []
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text())
        modules_bound = set()
        for mod, what, line in _imports(name):
            if what.startswith("_") and not what.startswith("__"):
                bad.append(f"{name}:{line} imports {mod}.{what}")
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and _resolve(name, node).startswith("ti_encircle"):
                mod = _resolve(name, node)
                modules_bound.update(a.asname or a.name for a in node.names if f"{mod}.{a.name}" in MODULES)
            elif isinstance(node, ast.Import):
                modules_bound.update(a.asname or a.name.split(".")[0] for a in node.names
                                     if a.name.startswith("ti_encircle"))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in modules_bound and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                bad.append(f"{name}:{node.lineno} uses {node.value.id}.{node.attr}")
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_module_size(name):
    n = len(MODULES[name].read_text().splitlines())
    assert n <= MAX_LINES, f"{MODULES[name].relative_to(PKG.parent)} has {n} lines (> {MAX_LINES}): split it by concern"


def test_few_modules_at_the_top_level():
    top = sorted(p.name for p in PKG.glob("*.py"))
    assert len(top) <= MAX_TOP_LEVEL, (
        f"{len(top)} modules at the top of ti_encircle/ (> {MAX_TOP_LEVEL}): {', '.join(top)}; "
        "put each in the package of its concept")
