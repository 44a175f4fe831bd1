"""The project stands alone: docs/model.md and docs/equations.md exist, every name that
docs/equations.md lists exists, and nothing points outside the project for its errata."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def _names(text: str) -> tuple[set[str], set[str]]:
    code = set(re.findall(r"`((?:core\.\w+|topology|results\.\w+|problem\.\w+|features\.\w+\.\w+|"
                          r"backends\.taichi\.\w+|backends\.numpy\.\w+)\.[A-Za-z_][\w.]*)`",
                          text))
    tests = set(re.findall(r"`(tests/test_\w+\.py::\w+)`", text))
    return code, tests


def _is_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:  # a parent that is not a package
        return False


def test_equations_md_names_exist():
    text = (DOCS / "equations.md").read_text()
    code, tests = _names(text)
    assert len(code) > 30 and len(tests) > 15
    for name in sorted(code):
        parts = name.split(".")
        # the longest module prefix, then attributes (``topology.Topology.H``)
        i = next(i for i in range(len(parts), 0, -1) if _is_module(f"ti_encircle.{'.'.join(parts[:i])}"))
        obj = importlib.import_module(f"ti_encircle.{'.'.join(parts[:i])}")
        for a in parts[i:]:
            assert hasattr(obj, a), f"docs/equations.md names {name}, which does not exist"
            obj = getattr(obj, a)
    for ref in sorted(tests):
        path, func = ref.split("::")
        tree = ast.parse((ROOT / path).read_text())
        defined = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
        assert func in defined, f"docs/equations.md names {ref}, which does not exist"


def _project_files():
    for sub in ("ti_encircle", "configs", "experiments", "docs", "tests"):
        for p in (ROOT / sub).rglob("*"):
            if p.is_file() and p.suffix in (".py", ".yaml", ".md", ".json", ".toml"):
                yield p
    yield ROOT / "README.md"
    yield ROOT / "pyproject.toml"


def test_nothing_refers_to_notes_outside_the_project():
    bad = []
    for p in _project_files():
        if p.stat().st_size > 5_000_000:
            continue
        text = p.read_text(errors="replace")
        # spelled in pieces so that this file does not name them either
        for needle in ("../" + "shared", "NOTES" + ".md", "/" + "work/"):
            if needle in text:
                bad.append(f"{p.relative_to(ROOT)}: {needle}")
    assert not bad, bad


def test_readme_links_the_docs():
    text = (ROOT / "README.md").read_text()
    assert "docs/model.md" in text and "docs/equations.md" in text
    model = (DOCS / "model.md").read_text()
    for needle in ("## Errata", "printed `+r", "What the paper leaves out", "### Explicit Euler",
                   "### Implicit", "band ≈", "## Metrics"):
        assert needle in model, needle


@pytest.mark.parametrize("name", ["paper.yaml", "paper_line.yaml"])
def test_paper_configs_say_which_scheme_and_why(name):
    text = (ROOT / "configs" / name).read_text()
    assert "scheme: auto" in text and "implicit scheme" in text and "band" in text
