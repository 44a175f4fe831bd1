"""What a feature is: :class:`Feature`, the registry's entry (docs/architecture.md).

A feature is one folder, ``features/<name>/``, holding its config section, its spec (the frozen,
picklable numbers a run needs, built from the config), its NumPy stage, its Taichi stage (the
``ti.func`` hooks it adds at the named points of the step, its arrays and its host hooks), its
summary and its figures. The class here is the folder's face to the rest of the package: the
registry (:mod:`.registry`) lists the classes, and everything that used to be a hand-kept check
(which kernel instance a run compiles, which scheme or launch a feature runs with, which
sections the schema has) is computed from them.

The class imports nothing of the backends: its Taichi and NumPy stages are named by module
(:attr:`Feature.taichi`, :attr:`Feature.numpy`) and imported by the backends themselves, so that
the configuration and the problem (which read the registry) stay below the backends in the flow.
"""

from __future__ import annotations

import importlib
from typing import Any, ClassVar

__all__ = ["Feature", "SCHEMES", "LAUNCHES"]

#: The schemes and launches a feature may support (``integration.scheme``, ``.launch``).
SCHEMES = ("explicit", "implicit")
LAUNCHES = ("fused_loop", "per_step")


class Feature:
    """A registered feature. Subclasses set the class attributes and override the hooks they need.

    Attributes
    ----------
    name : str
        The registry key, also the name of the feature's argument pack in the kernels and of its
        block in ``summary.json`` where it has one.
    requires : tuple of str
        Features that must be active with it (dropout needs communication).
    sections : dict of str to type
        New top-level configuration sections the feature owns (section name -> pydantic model):
        the registry adds them to :class:`~ti_encircle.config.schema.ScenarioConfig`, optional,
        absent meaning off. Sections older than the registry stay written in the schema.
    schemes, launches : tuple of str
        What the feature runs with; a run asking for anything else is refused with
        :meth:`refusal`'s message, by ``validate`` and ``run`` alike.
    cfg_optimization : dict of str to bool
        Per launch, whether the kernel instance that holds this feature may be compiled with
        Taichi's control-flow-graph optimisation (an instance uses it only if every feature in it
        allows it; the implicit kernel never does). The optimisation makes big kernels compile
        for minutes: a feature whose hooks are long says False.
    taichi, numpy : str or None
        The modules of the feature's Taichi stage (a class ``Stage``: hooks, arrays, host hooks)
        and NumPy stage; None where the feature has none (its work is inside another feature's
        stage, or host-side only).
    """

    name: ClassVar[str] = ""
    requires: ClassVar[tuple[str, ...]] = ()
    sections: ClassVar[dict[str, type]] = {}
    schemes: ClassVar[tuple[str, ...]] = SCHEMES
    launches: ClassVar[tuple[str, ...]] = LAUNCHES
    cfg_optimization: ClassVar[dict[str, bool]] = {"fused_loop": False, "per_step": False}
    taichi: ClassVar[str | None] = None
    numpy: ClassVar[str | None] = None

    # -- the problem ---------------------------------------------------------------------------
    @classmethod
    def spec(cls, cfg, problem) -> Any:
        """The feature's spec for a configuration (None: the feature is off).

        Parameters
        ----------
        cfg : ScenarioConfig
        problem : Problem
            The problem built so far (its core fields; ``problem.features`` is not yet set).
        """
        return None

    @classmethod
    def in_config(cls, cfg) -> bool:
        """Whether a configuration turns the feature on, read from the configuration alone
        (``validate`` and the time estimate, before a problem is built)."""
        return cls.spec(cfg, None) is not None

    @classmethod
    def spec_of(cls, problem) -> Any:
        """The feature's spec in a built problem (None: off): ``problem.features[name]``. The
        features older than the registry read their own fields of the problem instead."""
        return (getattr(problem, "features", None) or {}).get(cls.name)

    @classmethod
    def refusal(cls, spec, scheme: str, launch: str | None) -> str | None:
        """Why the feature cannot run with ``scheme`` and ``launch`` (None: it can).

        ``launch`` None: only the scheme is known yet. The default message names what the
        feature supports; a feature may say more.
        """
        if scheme not in cls.schemes:
            return (f"{cls.describe()} runs with the {' or '.join(cls.schemes)} scheme only "
                    f"(integration.scheme is {scheme}); set integration.scheme: "
                    f"{cls.schemes[0]}, or remove the section")
        if launch is not None and launch not in cls.launches:
            return (f"{cls.describe()} runs with the {' or '.join(cls.launches)} launch only "
                    f"(integration.launch is {launch}); set integration.launch: auto")
        return None

    @classmethod
    def describe(cls) -> str:
        """How messages name the feature (its YAML path by default)."""
        return next(iter(cls.sections), cls.name)

    @classmethod
    def prefers_launch(cls, problem) -> str | None:
        """The launch ``integration.launch: auto`` should take for a problem because of this
        feature, or None (no preference)."""
        return None

    # -- the backends --------------------------------------------------------------------------
    @classmethod
    def taichi_stage(cls):
        """The feature's Taichi ``Stage`` class (:attr:`taichi`), imported on first use."""
        return None if cls.taichi is None else importlib.import_module(cls.taichi).Stage

    @classmethod
    def numpy_stage(cls):
        """The feature's NumPy ``Stage`` class (:attr:`numpy`), imported on first use."""
        return None if cls.numpy is None else importlib.import_module(cls.numpy).Stage
