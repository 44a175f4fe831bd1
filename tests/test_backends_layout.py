"""The backends' layout: the NumPy reference shares no code with the Taichi side, no private name
crosses a module boundary, and every module stays small (read from the source, nothing run)."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "ti_encircle"
BACKENDS = PKG / "backends"
FEATURES = PKG / "features"
MODULES = sorted(BACKENDS.rglob("*.py")) + sorted(FEATURES.rglob("*.py")) + [
    PKG / "simulation.py", PKG / "results" / "single.py"]
#: the NumPy reference: its backend folder and each feature's NumPy code
NUMPY_MODULES = sorted((BACKENDS / "numpy").glob("*.py")) + sorted(FEATURES.glob("*/numpy*.py"))


def _imports(path: Path):
    """(module, names) of every ``from X import ...`` of a file, X resolved to a dotted path."""
    rel = path.relative_to(PKG.parent).with_suffix("")
    package = list(rel.parts[:-1]) if rel.name != "__init__" else list(rel.parts[:-1])
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            yield mod, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []


@pytest.mark.parametrize("path", NUMPY_MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_numpy_reference_is_independent_of_the_taichi_side(path):
    for mod, names in _imports(path):
        assert not mod.startswith(("taichi", "ti_encircle.backends.taichi")), f"{path.name} imports {mod}"
        assert not (mod.startswith("ti_encircle.features.") and mod.rpartition(".")[2].startswith("taichi")), (
            f"{path.name} imports {mod}")
        if mod.startswith("ti_encircle.features.") and mod.count(".") == 2:  # from ..x import taichi
            assert not any(n.startswith("taichi") for n in names), f"{path.name} imports {mod}.{names}"
        if mod == "ti_encircle.backends":
            assert "taichi" not in names, f"{path.name} imports the Taichi backend"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_no_private_name_crosses_a_module(path):
    for mod, names in _imports(path):
        if mod.startswith("ti_encircle"):
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            assert not private, f"{path.relative_to(PKG)} imports {private} from {mod}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_modules_stay_small(path):
    assert len(path.read_text().splitlines()) <= 450, path
