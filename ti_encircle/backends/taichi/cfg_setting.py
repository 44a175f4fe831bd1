"""Taichi's control-flow-graph optimisation, set for the kernels that compile inside a context.

Taichi compiles a kernel at its first launch with the configuration current then. The
optimisation (``cfg_optimization``) costs the large kernels most of their compile time (minutes
for the full explicit instances) and the smaller ones seconds (about 13 s for the proximity
passes), and makes them run faster, so the engine sets it per kernel: off for the implicit kernel
and the full explicit instances (:func:`.implicit.compile_settings`), on for the lean per-step
kernel of proximity-only runs (its instance, :mod:`ti_encircle.features.registry`) and the proximity passes
(:func:`ti_encircle.features.proximity.grid_passes.launch_proximity_step`: measured at 10^5 agents, 3.8 ms a step between
builds with it against 6.7 without). The setting is restored when the context ends. Importing
this module does not call ``ti.init``.
"""

import contextlib

__all__ = ["cfg_optimization"]


@contextlib.contextmanager
def cfg_optimization(on: bool):
    """Context: Taichi's ``cfg_optimization`` set to ``on`` while kernels first compile in it."""
    from taichi.lang import impl

    cfg = impl.current_cfg()
    old = cfg.cfg_optimization
    cfg.cfg_optimization = bool(on)
    try:
        yield
    finally:
        cfg.cfg_optimization = old
