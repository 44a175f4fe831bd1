"""The package's import graph, imports inside functions included, and its cycles.

Reads every module of ``ti_encircle`` with :mod:`ast` (nothing is imported or run), resolves each
``import``/``from ... import`` (relative ones too; ``from . import x`` is an edge to the submodule
``x`` where one exists, else to the package's ``__init__``), marks an edge *lazy* when every
import of it sits inside a function, and prints:

* the strongly connected components of more than one module (the import cycles), with each
  edge inside a component and the names it takes, lazy edges marked;
* the edges that climb against the intended flow (config -> topology -> problem -> backend ->
  results -> metrics/plots/CLI), by the layer table ``LAYER`` below;
* the private names (one leading underscore) that a module takes from another;
* the modules at the package's top level, with their line counts.

Run from the repository root::

    python experiments/plugin_probe/import_graph.py > experiments/plugin_probe/import_graph.txt
"""

import ast
import pathlib
import sys
from collections import defaultdict

ROOT = pathlib.Path("ti_encircle")
PKG = "ti_encircle"


def module_name(path: pathlib.Path) -> str:
    parts = list(path.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def is_package(mod: str) -> bool:
    return MODULES.get(mod, pathlib.Path("x.py")).name == "__init__.py"


def resolve(cur: str, level: int, target: str | None) -> str:
    base = cur.split(".")
    if not is_package(cur):
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def edges_of(mod: str, path: pathlib.Path):
    tree = ast.parse(path.read_text(), str(path))
    out = []  # (target, names, lazy, line)

    def visit(node, in_func):
        for child in ast.iter_child_nodes(node):
            lazy = in_func or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for a in child.names:
                    if a.name.startswith(PKG):
                        out.append((a.name, [a.name], in_func, child.lineno))
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    tgt = resolve(mod, child.level, child.module)
                elif child.module and child.module.startswith(PKG):
                    tgt = child.module
                else:
                    continue
                for a in child.names:
                    sub = f"{tgt}.{a.name}"
                    if sub in MODULES:
                        out.append((sub, [a.name], in_func, child.lineno))
                    else:
                        out.append((tgt, [a.name], in_func, child.lineno))
            visit(child, lazy)

    visit(tree, False)
    return out


def tarjan(graph):
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(10000)

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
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
            comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return comps


#: Intended layer of each top-level module or subpackage (higher may import lower, never up).
LAYER = {
    "errors": 0, "messages": 0, "io": 0, "tables": 0, "theory": 0, "metrics": 0,
    "precision_limits": 0, "scenarios": 0, "compile_notice": 0, "taichi_frontend": 0,
    "streams": 0, "outpaths": 0, "executors": 0,
    "topology": 1, "model": 1, "memory": 1, "dropout": 1, "switching": 1,
    "config": 2, "comm_problem": 2, "comm_report": 2, "collision_summary": 2,
    "scheme_choice": 3, "problem": 3,
    "backends": 4, "settling": 4, "peer_numba": 4,
    "engine": 5, "studies": 5,
    "results_io": 6, "results": 6, "animation": 6, "plots": 6, "compare_table": 6,
    "compare_args": 6, "ensemble": 6, "sweep": 6,
    "simulation": 7, "ensemble_split": 7, "sweep_cli": 7, "tasks": 7, "bench": 7,
    "compare": 8, "bench_peer": 8, "bench_collisions": 8, "bench_cli": 8, "cli": 9,
    "__init__": 9,
}


def top(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def main():
    graph = defaultdict(set)
    detail = defaultdict(lambda: {"names": set(), "lazy": True, "lines": []})
    for mod, path in MODULES.items():
        graph[mod]
        for tgt, names, lazy, line in edges_of(mod, path):
            if tgt == mod or tgt not in MODULES:
                continue
            graph[mod].add(tgt)
            d = detail[(mod, tgt)]
            d["names"].update(names)
            d["lazy"] = d["lazy"] and lazy
            d["lines"].append(line)
    n_edges = sum(len(v) for v in graph.values())
    n_lazy = sum(1 for d in detail.values() if d["lazy"])
    print(f"{len(MODULES)} modules, {n_edges} import edges ({n_lazy} only inside functions)")
    # package __init__ edges hide cycles only through re-exports; report cycles without them too
    for label, keep in (("all edges", lambda a, b: True),
                        ("without edges into a package's __init__",
                         lambda a, b: not is_package(b))):
        g = {v: {w for w in ws if keep(v, w)} for v, ws in graph.items()}
        comps = [c for c in tarjan(g) if len(c) > 1]
        print(f"\n== import cycles ({label}): {len(comps)}")
        for c in comps:
            print(f"-- {len(c)} modules: " + ", ".join(m[len(PKG) + 1:] or PKG for m in c))
            for a in c:
                for b in sorted(g[a]):
                    if b in c:
                        d = detail[(a, b)]
                        tag = "lazy" if d["lazy"] else "top "
                        lines = ",".join(str(x) for x in sorted(set(d["lines"])))
                        print(f"   {tag} {a[len(PKG) + 1:] or PKG} -> {b[len(PKG) + 1:] or PKG}"
                              f" (line {lines}): {', '.join(sorted(d['names']))}")
    print("\n== edges that climb the intended layers (LAYER in this script)")
    for (a, b), d in sorted(detail.items()):
        la, lb = LAYER.get(top(a)), LAYER.get(top(b))
        if la is not None and lb is not None and lb > la and top(a) != top(b):
            tag = "lazy" if d["lazy"] else "top "
            print(f"   {tag} {a[len(PKG) + 1:]} (layer {la}) -> {b[len(PKG) + 1:]} (layer {lb}):"
                  f" {', '.join(sorted(d['names']))}")
    print("\n== private names taken from another module")
    for (a, b), d in sorted(detail.items()):
        priv = sorted(x for x in d["names"] if x.startswith("_") and not x.startswith("__"))
        if priv:
            print(f"   {a[len(PKG) + 1:]} -> {b[len(PKG) + 1:] or PKG}: {', '.join(priv)}")
    tops = sorted(m for m in MODULES if m.count(".") == 1 and not is_package(m))
    print(f"\n== top-level modules: {len(tops)}")
    for m in tops:
        print(f"   {m[len(PKG) + 1:]:20s} {len(MODULES[m].read_text().splitlines()):4d} lines")


if __name__ == "__main__":
    main()
