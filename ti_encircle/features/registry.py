"""The one list of features, and everything computed from it (docs/architecture.md).

:data:`FEATURES` is in hook order: where several features act at one point of the step they act
in this order (the push of (21) before the feed-forward terms, as the arithmetic always was).
Adding a feature is one line here and one folder under ``features/``.

The functions replace what used to be hand-kept and had to agree: which kernel instance a run
compiles (:func:`active`, :func:`instance_name`), with which compile settings
(:func:`cfg_optimization`), which launch ``auto`` takes for a feature (:func:`prefer_launch`), what
a scheme or launch refuses (:func:`refusals`, the same words from ``validate`` and ``run``), and
the optional sections of the configuration (:func:`sections`), and in which order the features'
entries of ``summary.json``, lines of the printed summary and figures come (:func:`summary_order`,
:func:`report_order`, :func:`figure_names`).
"""

from __future__ import annotations

from .aranda_law.feature import ArandaLaw
from .base import REPORT_PLACES, Feature
from .communication.feature import Communication
from .disturbance.feature import Disturbance
from .dropout.feature import Dropout
from .leader_feedforward.feature import LeaderFeedforward
from .linear_law.feature import LinearLaw
from .observer_components.feature import ObserverComponents
from .plant_mismatch.feature import PlantMismatch
from .proximity.cbf_feature import SafetyFilter
from .proximity.feature import Proximity
from .rotation.feature import Rotation
from .saturation.feature import Saturation
from .state_noise.feature import StateNoise
from .switching.feature import Switching
from .target_input.feature import TargetInput

__all__ = ["FEATURES", "by_name", "specs", "active", "active_specs", "config_features",
           "instance_name", "cfg_optimization", "prefer_launch", "refusals", "config_refusals",
           "sections", "summary_order", "report_order", "figure_names", "config_warnings",
           "result_warnings"]

#: Every feature, in hook order.
FEATURES: tuple[type[Feature], ...] = (
    ObserverComponents,
    Communication,
    Dropout,
    Switching,
    Proximity,
    SafetyFilter,
    TargetInput,
    Rotation,
    LeaderFeedforward,
    Disturbance,
    LinearLaw,
    ArandaLaw,
    Saturation,
    PlantMismatch,
    StateNoise,
)


def by_name(name: str) -> type[Feature]:
    """The registered feature called ``name``; KeyError naming the registered ones."""
    for f in FEATURES:
        if f.name == name:
            return f
    raise KeyError(f"no feature '{name}'; registered: {', '.join(f.name for f in FEATURES)}")


def specs(cfg, problem) -> dict:
    """``{name: spec}`` of the features a configuration turns on (its problem built so far)."""
    out = {}
    for f in FEATURES:
        s = f.spec(cfg, problem)
        if s is not None:
            out[f.name] = s
    return out


def active(problem) -> tuple[type[Feature], ...]:
    """The features a problem runs with, in hook order: the key of its kernel instance."""
    return tuple(f for f in FEATURES if f.spec_of(problem) is not None)


def staged(problem) -> tuple[type[Feature], ...]:
    """The active features whose stages run in the problem's step: :func:`active` less, with
    ``integration.scheme: sampled``, those whose work its message exchange does itself
    (:attr:`Feature.sampled_exchange`: the links; docs/sampled.md)."""
    sampled = getattr(problem, "scheme", None) == "sampled"
    return tuple(f for f in active(problem) if not (sampled and f.sampled_exchange))


def active_specs(problem) -> dict:
    """``{name: spec}`` of the features a built problem runs with."""
    return {f.name: f.spec_of(problem) for f in active(problem)}


def config_features(cfg) -> tuple[type[Feature], ...]:
    """The features a configuration turns on, read from it alone (:meth:`Feature.in_config`)."""
    return tuple(f for f in FEATURES if f.in_config(cfg))


def instance_name(key) -> str:
    """How compile notices and the time estimate name an instance: ``plain`` without features,
    else the names of the features with a Taichi stage joined by ``+`` (``proximity+rotation``).
    ``key``: feature classes or their Taichi stage classes."""
    return "+".join(f.name for f in key if getattr(f, "taichi", True)) or "plain"


def cfg_optimization(key, scheme: str, launch: str) -> bool:
    """Whether the instance of ``key`` compiles with Taichi's control-flow-graph optimisation:
    never for the implicit kernel; for the explicit ones where every feature in it allows it
    (:attr:`Feature.cfg_optimization`), so the plain kernels always do."""
    if scheme != "explicit":
        return False
    return all(f.cfg_optimization.get(launch, False) for f in key)


def prefer_launch(problem) -> str | None:
    """The launch ``integration.launch: auto`` takes because of the features (None: by size).

    A preference holds where every active feature that changes a step's cost has it (observer
    records and the leader feed-forward do not count); today only proximity states one."""
    weighed = [f for f in active(problem) if f not in (ObserverComponents, LeaderFeedforward)]
    prefs = {f.prefers_launch(problem) for f in weighed}
    return prefs.pop() if weighed and len(prefs) == 1 else None


def refusals(problem_or_specs, scheme: str, launch: str | None = None) -> list[str]:
    """What the active features refuse with ``scheme`` and ``launch``, one message each (empty:
    none). ``problem_or_specs``: a problem, or the ``{name: spec}`` of :func:`specs`."""
    feats = problem_or_specs if isinstance(problem_or_specs, dict) else \
        active_specs(problem_or_specs)
    out = []
    # a feature that needs another speaks first: its message is the more specific one
    for f in sorted(FEATURES, key=lambda f: not f.requires):
        if f.name not in feats:
            continue
        missing = [r for r in f.requires if r not in feats]
        if missing:
            out.append(f"{f.describe()} needs {', '.join(missing)} (internal: a spec without it)")
        msg = f.refusal(feats[f.name], scheme, launch)
        if msg is not None and msg not in out:
            out.append(msg)
    return out


def config_refusals(cfg, scheme: str) -> list[str]:
    """What the features a configuration turns on refuse with ``scheme``, one message each.

    The same words as :func:`refusals` on the built problem, from the configuration alone
    (:meth:`Feature.config_refusal`): ``validate`` and ``integration.scheme: auto`` ask before
    anything is built, so that ``auto`` never resolves to a scheme a section refuses and
    ``validate`` refuses exactly what ``run`` would.
    """
    on = [f for f in FEATURES if f.in_config(cfg)]
    out = []
    for f in sorted(on, key=lambda f: not f.requires):  # the more specific message first
        msg = f.config_refusal(cfg, scheme)
        if msg is not None and msg not in out:
            out.append(msg)
    return out


def sections() -> dict[str, type]:
    """The optional top-level configuration sections the features own (name -> model)."""
    out: dict[str, type] = {}
    for f in FEATURES:
        for name, model in f.sections.items():
            if name in out:
                raise ValueError(f"config section '{name}' is claimed twice")
            out[name] = model
    return out


def summary_order() -> tuple[type[Feature], ...]:
    """Every feature, in the order of its entries in ``summary.json``
    (:attr:`Feature.summary_rank`, then hook order).

    Every feature, not only the active ones: each summary hook says itself whether a run has
    anything to report (a perfect ``communication`` section runs as off, and is reported as
    perfect)."""
    return tuple(sorted(FEATURES, key=lambda f: f.summary_rank))


def report_order(place: str) -> tuple[type[Feature], ...]:
    """The features whose printed lines go at ``place`` (:data:`~.base.REPORT_PLACES`), in hook
    order; every feature, as :func:`summary_order`."""
    if place not in REPORT_PLACES:
        raise ValueError(f"no report place '{place}'; the places are {', '.join(REPORT_PLACES)}")
    bad = [f.name for f in FEATURES if f.report_place not in REPORT_PLACES]
    if bad:
        raise ValueError(f"feature {', '.join(bad)}: report_place is none of "
                         f"{', '.join(REPORT_PLACES)}")
    return tuple(f for f in FEATURES if f.report_place == place)


def config_warnings(cfg) -> list[str]:
    """The warnings every feature gives for a configuration (:meth:`Feature.config_warnings`),
    in hook order."""
    return [w for f in FEATURES for w in f.config_warnings(cfg)]


def result_warnings(result) -> list[str]:
    """The warnings every feature gives for a run's result (:meth:`Feature.result_warnings`: a
    single run or an ensemble), in hook order."""
    return [w for f in FEATURES for w in f.result_warnings(result)]


def figure_names() -> tuple[str, ...]:
    """The names of every figure a feature may add to a run's (:attr:`Feature.figure_names`),
    in hook order."""
    return tuple(n for f in FEATURES for n in f.figure_names)
