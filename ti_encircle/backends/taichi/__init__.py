"""The Taichi backend: ndarray-only kernels, compiled once per process.

:mod:`.layout` (array layouts and kernel argument types), :mod:`.stages` (one ``ti.func`` per
paper equation, shared by both schemes), :mod:`.explicit`, :mod:`.implicit` and
:mod:`.observer_solve` (the bodies of a step), :mod:`.pipeline` (the kernels, one instance per
set of active features), :mod:`.stage` (what a feature's Taichi stage is), :mod:`.streams` (the
random streams on the device), :mod:`.schemes` (one object per scheme, for the engine). The
features' Taichi code lives in their folders, ``ti_encircle/features/<name>/`` (``hooks.py``:
the stage the registry loads; ``taichi*.py``: its device code). The engine that owns a run's arrays and launches the
kernels is :mod:`.engine`.
Importing these modules defines kernels but compiles nothing and never calls ``ti.init``.
"""

import importlib as _importlib

from .taichi_frontend import install_class_check as _install_class_check

_install_class_check()  # a lighter check at each decoration: seconds off importing the kernels

_SUBMODULES = ("explicit", "implicit", "layout", "observer_solve", "pipeline", "sampled",
               "sampled_runs", "sampled_step", "schemes", "stage", "stages", "streams")


def __getattr__(name: str):
    """Import a submodule on first access (the package imports nothing up front)."""
    if name in _SUBMODULES:
        return _importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
