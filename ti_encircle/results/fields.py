"""The fields of a result, defined once: the arrays of a run and of an ensemble, those recorded
only when asked, the files a run writes, the format number, and the versions a result records.

:class:`~ti_encircle.backends.contract.RawRun`, :mod:`.single`, :mod:`.ensemble` and :mod:`.store`
read them from here.
"""

from __future__ import annotations

import platform

from ..version import __version__

#: The format :meth:`SimulationResult.save` writes. 0: files without a number (ti_encircle 0.1.0).
FORMAT_VERSION = 1
#: The arrays of a single run's ``timeseries.npz``: ``t`` (R,) s, then the recorded arrays.
SINGLE_ARRAYS = ("t", "target", "agents", "u", "s", "target_obs_error", "leader_obs_error",
                 "final_state", "final_target")
#: The arrays of an ensemble's ``timeseries.npz`` (each with the member axis first but ``t``).
ENSEMBLE_ARRAYS = SINGLE_ARRAYS[:-1]
#: The arrays a backend returns with a batch axis (:class:`~ti_encircle.backends.contract.RawRun`).
BATCH_ARRAYS = SINGLE_ARRAYS[1:]
#: Arrays a run holds only when asked (None otherwise); a file without them loads as a run without
#: them (the format number is unchanged): ``output.observer_components``; with proximity measured
#: (``vehicle`` or ``safety``) ``min_distance`` (R,) m, the closest pair at each sample (inf: none
#: within the search radius), and ``colliding_pairs`` (R,), the pairs closer than two vehicle
#: radii (docs/collisions.md, "Collisions over time"); with ``controller.slots: {assign:
#: bearing}`` ``slot_of`` (N,), the slot index of every agent (docs/collisions.md, "Slot
#: assignment").
OPTIONAL_ARRAYS = ("target_obs_components", "leader_obs_components", "min_distance",
                   "colliding_pairs", "slot_of")
#: The arrays of :data:`OPTIONAL_ARRAYS` that hold integers (int64 in the file).
INTEGER_ARRAYS = ("colliding_pairs", "slot_of")
#: The figures every run draws (the features add theirs:
#: :func:`ti_encircle.features.registry.figure_names`).
FIGURE_NAMES = ("trajectories", "target_observer_errors", "leader_observer_errors", "formation_errors")
#: The file names every run writes in its output directory (with the features' figures:
#: :func:`ti_encircle.results.run_output.run_files`).
OUTPUT_FILES = ("timeseries.npz", "summary.json", *(f"{n}.png" for n in FIGURE_NAMES))


def package_versions() -> dict[str, str]:
    """Versions of ti_encircle, Python and the numerical packages a result depends on."""
    import importlib.metadata as md

    out = {"ti_encircle": __version__, "python": platform.python_version()}
    for name in ("taichi", "numpy", "scipy", "networkx"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:  # pragma: no cover - all are dependencies
            out[name] = "not installed"
    return out
