"""Shared fixtures: the repository's configs and a cache of the paper scenario's runs."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"


@pytest.fixture(scope="session")
def configs_dir() -> Path:
    return CONFIGS


@pytest.fixture(scope="session")
def paper_runs():
    """Runs of the paper configs, computed once per session (each takes well under a second)."""
    from ti_encircle import simulate

    cache: dict = {}

    def get(name: str, *overrides: str):
        key = (name, overrides)
        if key not in cache:
            cache[key] = simulate(CONFIGS / name, overrides=list(overrides))
        return cache[key]

    return get
