"""The NumPy/SciPy reference backend (``integration.backend: numpy``).

An implementation of the same discrete schemes as the Taichi kernels, written independently of
them (it shares their inputs, never their step code), so that each checks the other.
:mod:`.stages` holds one function per paper equation (used by both schemes), :mod:`.explicit`
and :mod:`.implicit` the schemes, :mod:`.observer_solve` the implicit observer inclusion,
:mod:`.driver` the entry point :func:`~.driver.run_reference`, :mod:`.loop` the checks both schemes
share. The features' NumPy stages live in their folders, ``ti_encircle/features/<name>/numpy*.py``
(named by each feature's ``Feature.numpy``); the schemes call them at the points of :mod:`.stage`.
"""

import importlib as _importlib

_SUBMODULES = ("driver", "explicit", "implicit", "observer_newton", "observer_solve", "sampled",
               "stage", "stages")


def __getattr__(name: str):
    """Import a submodule on first access (the package imports nothing up front)."""
    if name in _SUBMODULES:
        return _importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
