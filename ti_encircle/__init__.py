"""ti_encircle: distributed target encirclement of leader-follower quadrotor swarms on Taichi.

The public API (imported lazily, so that ``import ti_encircle`` neither imports nor initialises
Taichi):

- :func:`load_config` -- read and validate a scenario (YAML file or dict, with overrides);
- :func:`simulate` -- run it and return a :class:`SimulationResult`;
- :class:`SimulationResult` -- named arrays, ``summary``, ``save(dir)``, ``plot()``,
  ``animate()``, ``to_dataframe()``, ``to_xarray()``;
- :func:`load` -- a saved run folder back as the result that was saved;
- :func:`sweep` -- a parameter study (``ti-encircle sweep``), a :class:`~ti_encircle.studies.api.SweepResult`
  with ``to_dataframe()`` and ``plot()``;
- :func:`compare` -- one scenario on several graphs (``ti-encircle compare``), a
  :class:`~ti_encircle.studies.compare.CompareResult` with ``to_dataframe()`` and ``plot()``;
- :mod:`studies` -- sweep results as tables (``studies.load_results(SWEEP_DIR)``).
"""

from .version import __version__

__all__ = ["load_config", "simulate", "load", "sweep", "compare", "SimulationResult", "ConfigError",
           "SimulationError", "studies", "__version__"]


def __getattr__(name):
    if name == "load_config":
        from .config import load_config

        return load_config
    if name == "simulate":
        from .simulation import simulate

        return simulate
    if name == "load":
        from .results.load import load

        return load
    if name in ("sweep", "compare"):
        from .studies import api

        return getattr(api, name)
    if name == "SimulationResult":
        from .results.single import SimulationResult

        return SimulationResult
    if name in ("ConfigError", "SimulationError"):
        from . import errors

        return getattr(errors, name)
    if name == "studies":
        import importlib

        return importlib.import_module(".studies", __name__)
    raise AttributeError(f"module 'ti_encircle' has no attribute {name!r}")


def __dir__():
    """The public names (for tab completion), beside the module's own attributes."""
    return sorted(set(globals()) | set(__all__))
