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

__all__ = ["Feature", "SCHEMES", "LAUNCHES", "REPORT_PLACES"]

#: The schemes and launches a feature may support (``integration.scheme``, ``.launch``).
SCHEMES = ("explicit", "implicit", "sampled")
LAUNCHES = ("fused_loop", "per_step")
#: Where a feature's lines may go in the printed summary (:attr:`Feature.report_place`).
REPORT_PLACES = ("conditions", "outcomes")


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
        the registry adds them to :class:`~ti_encircle.config.ScenarioConfig`, optional,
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
    #: the feature's YAML path, as messages name it (default: its first section, else its name)
    path: ClassVar[str] = ""
    requires: ClassVar[tuple[str, ...]] = ()
    sections: ClassVar[dict[str, type]] = {}
    schemes: ClassVar[tuple[str, ...]] = SCHEMES
    launches: ClassVar[tuple[str, ...]] = LAUNCHES
    #: The other way out that the default :meth:`refusal` names.
    remedy: ClassVar[str] = "remove the section"
    cfg_optimization: ClassVar[dict[str, bool]] = {"fused_loop": False, "per_step": False}
    taichi: ClassVar[str | None] = None
    numpy: ClassVar[str | None] = None
    #: the sampled scheme's message exchange does the feature's work itself, so that its stages
    #: stay out of that scheme's step (the links: docs/sampled.md)
    sampled_exchange: ClassVar[bool] = False

    # -- the problem ---------------------------------------------------------------------------
    @classmethod
    def spec(cls, cfg, problem) -> Any:
        """The feature's spec for a configuration (None: the feature is off).

        Parameters
        ----------
        cfg : ScenarioConfig
        problem : Problem or None
            The problem built so far (its core fields; ``problem.features`` is not yet set).
            The features older than the registry read their spec from it (:meth:`spec_of`),
            which is the default here; a feature that reads its own section overrides this.
        """
        return None if problem is None else cls.spec_of(problem)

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
                    f"{cls.schemes[0]}, or {cls.remedy}")
        if launch is not None and launch not in cls.launches:
            return (f"{cls.describe()} runs with the {' or '.join(cls.launches)} launch only "
                    f"(integration.launch is {launch}); set integration.launch: auto")
        return None

    @classmethod
    def config_refusal(cls, cfg, scheme: str) -> str | None:
        """Why the feature, as a configuration sets it, cannot run with ``scheme`` (None: it
        can): :meth:`refusal` from the configuration alone (``validate`` and ``integration.
        scheme: auto``, before a problem is built). A feature whose refusal reads its spec says
        how to read it from the configuration here."""
        return cls.refusal(None, scheme, None)

    @classmethod
    def describe(cls) -> str:
        """How messages name the feature: :attr:`path`."""
        return cls.path or next(iter(cls.sections), cls.name)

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

    # -- the results ---------------------------------------------------------------------------
    # What a run reports of the feature: its entries of summary.json, its lines of the printed
    # summary, its figures. Each hook says itself whether the run has anything to report (None,
    # [] or {} when not): results/ and plots/ ask every registered feature, in the orders below.
    # The report and figure modules are imported inside the hooks, so that this class (read by the
    # configuration) loads no matplotlib and nothing of the results.

    #: Where the feature's entries go in ``summary.json`` among the other features' (lower
    #: first; equal ranks in registry order).
    summary_rank: ClassVar[int] = 0
    #: Where the feature's lines go in the printed summary (:data:`REPORT_PLACES`):
    #: ``"conditions"`` with the run's own lines, before the settling diagnosis; ``"outcomes"``
    #: after it, beside the warnings.
    report_place: ClassVar[str] = "conditions"
    #: The figures the feature may add to a run's (the names of :meth:`figures`), beside
    #: :data:`ti_encircle.results.fields.FIGURE_NAMES`.
    figure_names: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def summary(cls, result) -> dict | None:
        """The feature's entries of a single run's ``summary.json`` (``{key: block}``, merged
        into its top level), or None (nothing to report).

        Parameters
        ----------
        result : SimulationResult
        """
        return None

    @classmethod
    def member_summary(cls, result, member: int) -> dict | None:
        """The feature's entries of member ``member``'s block of an ensemble's ``summary.json``
        (``members[member]``), or None.

        Parameters
        ----------
        result : EnsembleResult
        member : int
        """
        return None

    @classmethod
    def ensemble_summary(cls, result) -> dict | None:
        """The feature's entries of an ensemble's ``summary.json`` (its top level, after
        ``members``), or None.

        Parameters
        ----------
        result : EnsembleResult
        """
        return None

    @classmethod
    def report_lines(cls, summary: dict) -> list[str]:
        """The feature's lines of the summary ``ti-encircle run`` prints for a single run (each
        indented by two spaces), read from its ``summary.json`` (a run's, or one loaded back)."""
        return []

    @classmethod
    def ensemble_report_lines(cls, summary: dict) -> list[str]:
        """The feature's lines of the summary printed for an ensemble, from its ``summary.json``."""
        return []

    @classmethod
    def figures(cls, result, columns: int = 2) -> dict:
        """The feature's figures of a single run: ``{name: draw}``, ``draw()`` returning a
        matplotlib ``Figure``; names among :attr:`figure_names`. ``columns``: as
        :meth:`~ti_encircle.results.single.SimulationResult.plot`'s."""
        return {}

    @classmethod
    def config_warnings(cls, cfg) -> list[str]:
        """Warnings a configuration gives because of the feature (``validate`` prints them, a
        run's ``summary.json`` lists them in ``warnings``); [] by default."""
        return []

    @classmethod
    def result_warnings(cls, result) -> list[str]:
        """Warnings a run gives because of the feature where its start is known (a single run or
        an ensemble, each member from its own start: the proximity's feasibility of the start);
        listed in ``summary.json``'s ``warnings`` after :meth:`config_warnings`; [] by default."""
        return []

    @classmethod
    def flying(cls, result, at_end: bool = False):
        """The agents still part of the formation, where the feature removes some (dropout).

        Parameters
        ----------
        result : SimulationResult
        at_end : bool
            After the last step instead of at every recorded sample.

        Returns
        -------
        (numpy.ndarray of bool, numpy.ndarray) or None
            ``active`` and the slot ``offsets`` (rad, relative to the leader's slot), shape (R, N)
            each, or (N,) each with ``at_end``; None: every agent throughout (the default).
        """
        return None
