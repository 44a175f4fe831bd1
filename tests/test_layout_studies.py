"""The layout of the studies and the figures: short modules, no import cycle through them, no
private name imported across modules, matplotlib loaded only when a figure is drawn."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "ti_encircle"

#: The modules of the study core, the scenarios, the figures and the commands built on them.
STUDY_MODULES = sorted({*(PKG / "studies").glob("*.py"), *(PKG / "plots").glob("*.py"),
                        *(PKG / "bench").glob("*.py"), *(PKG / "cli").glob("*.py"),
                        *(PKG / n for n in ("config/scenarios.py", "results/tables.py"))})


def _name(path: Path) -> str:
    parts = path.with_suffix("").relative_to(ROOT).parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path):
    """(target module, imported names) of every ``from`` import, module-level or in a function."""
    me = _name(path)
    pkg = me if path.name == "__init__.py" else me.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            yield target, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []


def _graph() -> dict[str, set[str]]:
    mods = {_name(p): p for p in PKG.rglob("*.py")}
    graph = {m: set() for m in mods}
    for m, p in mods.items():
        for target, names in _imports(p):
            for t in [target, *(f"{target}.{n}" for n in names)]:
                if t in mods and t != m and t != "ti_encircle":
                    graph[m].add(t)
    return graph


def _reaches(graph, start, goal) -> bool:
    seen, todo = set(), [start]
    while todo:
        m = todo.pop()
        for n in graph[m]:
            if n == goal:
                return True
            if n not in seen:
                seen.add(n)
                todo.append(n)
    return False


@pytest.mark.parametrize("path", STUDY_MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_module_is_short(path):
    assert len(path.read_text().splitlines()) <= 450, f"{path.name}: over 450 lines"


def test_no_import_cycle_through_the_study_modules():
    graph = _graph()
    cyclic = [_name(p) for p in STUDY_MODULES if _reaches(graph, _name(p), _name(p))]
    assert cyclic == []


@pytest.mark.parametrize("path", STUDY_MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_no_private_name_imported_across_modules(path):
    private = [f"{t}.{n}" for t, names in _imports(path) for n in names
               if t.startswith("ti_encircle") and n.startswith("_") and not n.startswith("__")]
    assert private == [], f"{path.name} imports {private} (renames.py is the one place for those)"


def test_importing_the_studies_and_plots_loads_no_matplotlib():
    """Only plots.run and plots.scale import matplotlib at their top (as plotting did); every
    caller imports those inside the function that draws."""
    code = ("import sys; import ti_encircle.studies.sweep, ti_encircle.cli.sweep, ti_encircle.studies.compare, "
            "ti_encircle.bench.engine, ti_encircle.cli.bench, ti_encircle.cli.main, ti_encircle.results.ensemble, "
            "ti_encircle.results.single, ti_encircle.plots, ti_encircle.plots.sweep, "
            "ti_encircle.plots.compare, ti_encircle.plots.ensemble, ti_encircle.plots.style, "
            "ti_encircle.config.scenarios, ti_encircle.studies.runner; "
            "print(any(m == 'matplotlib' or m.startswith('matplotlib.') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "False"
