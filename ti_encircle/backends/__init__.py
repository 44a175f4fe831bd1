"""The two backends that advance a :class:`~ti_encircle.problem.build.Problem` in time.

* :mod:`ti_encircle.backends.taichi`: the Taichi kernels (driven by :mod:`ti_encircle.backends.taichi.engine`).
* :mod:`ti_encircle.backends.numpy`: the independent NumPy/SciPy reference (``backend: numpy``).
* :mod:`ti_encircle.backends.contract`: what both return, :class:`~.contract.RawRun`.

Each backend has one module per scheme (``explicit``, ``implicit``), the implicit observer solve in
``observer_solve`` and the stages shared by both schemes, one function per paper equation, in
``stages``. The two backends share their inputs and the contract, never step code. Importing
this package imports neither backend (and Taichi not at all).
"""

import importlib as _importlib

_SUBMODULES = ("contract", "numpy", "taichi")


def __getattr__(name: str):
    """Import a submodule on first access (the package imports nothing up front)."""
    if name in _SUBMODULES:
        return _importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
