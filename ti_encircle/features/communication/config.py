"""The ``communication`` section of a scenario (issue 13): schema and cross-field checks.

:class:`CommunicationConfig` is the ``communication`` field of
:class:`~ti_encircle.config.ScenarioConfig`; :func:`check_communication` is its part of the cross
checks. :func:`validate_communication` checks a raw section alone the same way: every problem
found, as ``"communication.path: what was wrong; what to do"`` strings in one
:class:`~ti_encircle.errors.ConfigError`.

.. code-block:: yaml

    communication:
      noise: {std: 0.01, seed: 7}           # or std: {p: 0.01, v: 0.001, a: 0}  (m, m/s, m/s^2)
      delay: 0.002                          # s, a whole number of steps of integration.dt
      loss: {model: bernoulli, p: 0.2}      # or {model: gilbert_elliott, p_gb:, p_bg:,
                                            #     loss_good:, loss_bad:}; optional seed
      switching: {kind: proximity, radius: 3.0, every: 10}
                                            # or {kind: schedule, graphs: [topology, ...], dwell:}
      dropout: [{follower: 3, t: 2.5}]      # or {rate: 0.01, seed: 1} (1/s per follower);
                                            # or {events: [...], reassign: true}
      period: 0.01                          # s, integration.scheme: sampled only: messages
                                            # every T_s (a whole number of steps; default dt)
      trigger: {kind: threshold, constant: 0.01, decaying: 0.5, rate: 1.0}
                                            # sampled only: send when the estimate moved more
                                            # than constant + decaying exp(-rate t) (docs/sampled.md)

An absent section, or one whose imperfections are all zero (:meth:`CommunicationConfig.is_perfect`),
is today's perfect graph: the engine must then take exactly today's code path (bit-identical
results).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal, Optional

import numpy as np
from pydantic import Field, ValidationError, field_serializer, model_validator

from ...errors import ConfigError
from ...config.fields import (NonNegFloat, PosFloat, PosInt, StrictModel, is_list, is_map,
                              tagged_union, tagger)
from ...config.noise import NoiseStd, StreamSeed, noise_levels
from ...core.streams import WORD_MAX
from ...config.scenario import TopologyConfig
from ...config.wording import translate_errors

__all__ = ["NoiseConfig", "BernoulliLoss", "GilbertElliottLoss",
           "ProximitySwitching", "ScheduleSwitching", "DropoutEventConfig", "DropoutEvents",
           "DropoutRandom", "CommunicationConfig", "check_communication",
           "validate_communication", "not_wired", "WIRED", "SEED_MAX", "STEP_LIMIT",
           "ThresholdTrigger"]

SEED_MAX = WORD_MAX  # the largest seed (a stream key word)
#: Most steps a run with imperfect communication may take: the streams' step word is 32 bits.
STEP_LIMIT = 2**32 - 1
Seed = StreamSeed
Prob = Annotated[NonNegFloat, Field(le=1)]


class NoiseConfig(StrictModel):
    """Additive Gaussian noise on every received value, drawn per step, link and channel."""

    std: NoiseStd
    seed: Seed = 0

    def levels(self) -> np.ndarray:
        """(3,) float64 standard deviations of the p, v, a levels."""
        return noise_levels(self.std)


class BernoulliLoss(StrictModel):
    """Each directed link loses each step's packet independently with probability p."""

    model: Literal["bernoulli"]
    p: Prob
    seed: Seed = 0

    def stationary_loss(self) -> float:
        return self.p


class GilbertElliottLoss(StrictModel):
    """Two-state Markov loss per directed link: good -> bad with p_gb, bad -> good with p_bg."""

    model: Literal["gilbert_elliott"]
    p_gb: Prob
    p_bg: Prob
    loss_good: Prob = 0.0
    loss_bad: Prob = 1.0
    seed: Seed = 0

    @model_validator(mode="after")
    def _moves(self):
        if self.p_gb + self.p_bg <= 0:
            raise ValueError("p_gb and p_bg are both 0: the chain never moves and its loss rate "
                             "depends on the start; give p_gb + p_bg > 0 (or use model: bernoulli)")
        return self

    def stationary_loss(self) -> float:
        from .links import ge_stationary_loss

        return ge_stationary_loss(self.p_gb, self.p_bg, self.loss_good, self.loss_bad)


def _model_is(name):
    return lambda v: is_map(v) and (v.get("model") if isinstance(v, Mapping)
                                     else getattr(v, "model", None)) == name


Loss = tagged_union({"bernoulli": BernoulliLoss, "gilbert_elliott": GilbertElliottLoss},
              tagger(bernoulli=_model_is("bernoulli"), gilbert_elliott=_model_is("gilbert_elliott")),
              "{model: bernoulli, p:} or {model: gilbert_elliott, p_gb:, p_bg:, loss_good:, "
              "loss_bad:}")


class ProximitySwitching(StrictModel):
    """The follower graph rebuilt every ``every`` steps: links between followers closer than R_c."""

    kind: Literal["proximity"]
    radius: PosFloat
    every: PosInt = 1


class ScheduleSwitching(StrictModel):
    """Named topologies in turn, each for ``dwell`` seconds, cycling."""

    kind: Literal["schedule"]
    graphs: Annotated[list[TopologyConfig], Field(min_length=1)]
    dwell: PosFloat

    @field_serializer("graphs")
    def _graphs_without_pinning(self, graphs, info):
        """The graphs as given: without ``pinned``, which the section refuses (pinning stays
        ``topology.pinned``), so that a dumped configuration loads back (``cfg.replace``)."""
        return [g.model_dump(mode=info.mode, exclude={"pinned"}, exclude_none=info.exclude_none)
                for g in graphs]


def _kind_is(name):
    return lambda v: is_map(v) and (v.get("kind") if isinstance(v, Mapping)
                                     else getattr(v, "kind", None)) == name


Switching = tagged_union({"proximity": ProximitySwitching, "schedule": ScheduleSwitching},
                   tagger(proximity=_kind_is("proximity"), schedule=_kind_is("schedule")),
                   "{kind: proximity, radius:, every:} or {kind: schedule, graphs: [...], dwell:}")


class DropoutEventConfig(StrictModel):
    """Follower ``follower`` (1..M) stops communicating at ``t`` (s)."""

    follower: PosInt
    t: NonNegFloat


class DropoutEvents(StrictModel):
    """An explicit dropout list with the slot rule."""

    events: list[DropoutEventConfig]
    reassign: bool = False


class DropoutRandom(StrictModel):
    """Random failures: every follower fails at an exponential time of rate ``rate`` (1/s)."""

    rate: NonNegFloat
    seed: Seed = 0
    reassign: bool = False


Dropout = tagged_union({"list": list[DropoutEventConfig], "events": DropoutEvents,
                  "random": DropoutRandom},
                 tagger(list=is_list,
                         events=lambda v: isinstance(v, DropoutEvents) or (
                             isinstance(v, Mapping) and "events" in v),
                         random=is_map),
                 "a list of {follower:, t:}, {events: [...], reassign:} or {rate:, seed:, reassign:}")


class ThresholdTrigger(StrictModel):
    """Event-triggered exchange (integration.scheme: sampled, docs/sampled.md): at an exchange
    instant t an agent sends only if ``max |estimate - last sent| > constant + decaying
    exp(-rate t)`` over its 12 broadcast values (m, m/s, m/s^2 alike)."""

    kind: Literal["threshold"]
    constant: NonNegFloat = 0.0
    decaying: NonNegFloat = 0.0
    rate: NonNegFloat = 0.0  # 1/s

    def threshold(self, t: float) -> float:
        """The threshold at time ``t`` (s)."""
        return self.constant + self.decaying * math.exp(-self.rate * t)


class CommunicationConfig(StrictModel):
    """The whole section; every part optional (absent = perfect). ``period`` and ``trigger``
    belong to ``integration.scheme: sampled`` (docs/sampled.md)."""

    noise: Optional[NoiseConfig] = None
    delay: NonNegFloat = 0.0
    loss: Optional[Loss] = None  # type: ignore[valid-type]
    switching: Optional[Switching] = None  # type: ignore[valid-type]
    dropout: Optional[Dropout] = None  # type: ignore[valid-type]
    period: Optional[PosFloat] = None  # s; sampled scheme: the exchange period T_s (default dt)
    trigger: Optional[ThresholdTrigger] = None

    def dropout_events(self) -> list[DropoutEventConfig]:
        """The explicit events ([] for none or the random form)."""
        d = self.dropout
        if isinstance(d, list):
            return d
        return d.events if isinstance(d, DropoutEvents) else []

    @property
    def reassign(self) -> bool:
        """Whether the remaining followers spread evenly over the ring after a dropout."""
        return bool(getattr(self.dropout, "reassign", False))

    def is_perfect(self) -> bool:
        """Every imperfection zero: sigma = 0, tau = 0, no loss, no switching, no dropout."""
        d = self.dropout
        no_drop = d is None or (isinstance(d, DropoutRandom) and d.rate == 0) or (
            not isinstance(d, DropoutRandom) and not self.dropout_events())
        return ((self.noise is None or not self.noise.levels().any()) and self.delay == 0
                and (self.loss is None or self.loss.stationary_loss() == 0
                     and (not isinstance(self.loss, GilbertElliottLoss)
                          or self.loss.loss_bad == 0))
                and self.switching is None and no_drop)


def _whole_steps(path: str, what: str, value: float, dt: float) -> str | None:
    ratio = value / dt
    k = round(ratio)
    if abs(ratio - k) <= max(1e-9, 64 * 2.0**-52 * abs(ratio)):
        return None
    lo, hi = math.floor(ratio), math.ceil(ratio)
    n = hi  # the largest dt <= the current one that divides the value
    options = " or ".join(f"{j * dt:.12g}" for j in (lo, hi) if j > 0)
    return (f"{path}: {what} {value:g} s is {ratio:.6g} steps of integration.dt = {dt:g} s; it must "
            f"be a whole number of steps: give {options} s, or dt = {value / n:.12g} s "
            f"({what} / {n}) so that {what} = {n} dt")


#: The parts of the section the engines run (all of them, with the explicit scheme).
WIRED = ("noise", "loss", "delay", "dropout", "switching")


def not_wired(comm: CommunicationConfig, prefix: str = "communication",
              scheme: str | None = None) -> list[str]:
    """Errors for the parts the engines do not run with ``scheme`` (docs/communication.md,
    "Status"): switching graphs with the implicit scheme (its observer solve assumes one H).

    A part set to its zero value (``delay: 0``, an empty dropout list, ``rate: 0``) is accepted:
    it changes nothing. ``scheme: auto`` is checked once it is resolved
    (:func:`.spec.comm_spec`).
    """
    from ..switching.feature import Switching  # the registry's wording, once

    errs = []
    if comm.switching is not None and scheme == "implicit":
        errs.append(Switching.refusal(comm.switching, scheme, None))
    return errs


def check_communication(comm: CommunicationConfig, *, dt: float, t_final: float,
                        n_followers: int, prefix: str = "communication",
                        scheme: str | None = None, build: bool = True) -> list[str]:
    """Cross-field checks against the rest of the scenario.

    Parameters
    ----------
    comm : CommunicationConfig
    dt, t_final : float
        ``integration.dt`` and ``integration.t_final``, s.
    n_followers : int
        M.
    prefix : str
        YAML path of the section.
    scheme : str, optional
        ``integration.scheme``; given, the parts the engines do not run yet are refused too
        (:func:`not_wired`).

    Returns
    -------
    list of str
        ``"path: message"`` for every problem (empty when all is well).
    """
    errs = []
    errs += _sampled_errors(comm, dt, t_final, prefix, scheme)
    steps = t_final / dt
    if not comm.is_perfect() and steps > STEP_LIMIT:
        errs.append(f"{prefix}: t_final/dt = {steps:.4g} steps is past the {STEP_LIMIT} steps the "
                    "communication streams can count (a 32-bit step counter); use a shorter "
                    "integration.t_final or a larger integration.dt")
    if comm.delay > 0:
        msg = _whole_steps(f"{prefix}.delay", "delay", comm.delay, dt)
        if msg:
            errs.append(msg)
        elif comm.delay >= t_final:
            errs.append(f"{prefix}.delay: {comm.delay:g} s is not shorter than integration.t_final"
                        f" = {t_final:g} s; nothing delayed would ever arrive")
    sw = comm.switching
    if isinstance(sw, ScheduleSwitching):
        msg = _whole_steps(f"{prefix}.switching.dwell", "dwell", sw.dwell, dt)
        if msg:
            errs.append(msg)
        if not msg and sw.dwell > t_final:
            errs.append(f"{prefix}.switching.dwell: {sw.dwell:g} s is longer than "
                        f"integration.t_final = {t_final:g} s: the first graph would never switch;"
                        " give a shorter dwell (or a fixed topology)")
        errs += _schedule_graph_errors(sw, n_followers, f"{prefix}.switching.graphs", build)
    d = comm.dropout
    where = f"{prefix}.dropout" if isinstance(d, list) else f"{prefix}.dropout.events"
    seen: dict[int, int] = {}
    for n, ev in enumerate(comm.dropout_events()):
        if ev.follower > n_followers:
            errs.append(f"{where}[{n}].follower: follower {ev.follower} does not exist (followers "
                        f"are 1..{n_followers})")
        if ev.follower in seen:
            errs.append(f"{where}[{n}].follower: follower {ev.follower} already drops out at "
                        f"[{seen[ev.follower]}]; give each follower once")
        seen.setdefault(ev.follower, n)
        if ev.t > t_final:
            errs.append(f"{where}[{n}].t: {ev.t:g} s is after integration.t_final = {t_final:g} s;"
                        " the follower would never drop out")
    if len(seen) and len(seen) >= n_followers:
        errs.append(f"{where}: every follower drops out; leave at least one")
    if scheme is not None:
        errs += not_wired(comm, prefix, scheme)
    return errs


def _sampled_errors(comm: CommunicationConfig, dt: float, t_final: float, prefix: str,
                    scheme: str | None) -> list[str]:
    """``period`` and ``trigger``: whole steps, shorter than the run, the sampled scheme only
    (``auto`` is checked once resolved: :func:`ti_encircle.problem.sampling.sampled_spec`)."""
    errs = []
    if comm.period is not None:
        msg = _whole_steps(f"{prefix}.period", "period", comm.period, dt)
        if msg:
            errs.append(msg)
        elif comm.period > t_final:
            errs.append(f"{prefix}.period: {comm.period:g} s is longer than integration.t_final = "
                        f"{t_final:g} s: only the first exchange would happen; give a shorter "
                        "period")
    if scheme not in (None, "auto", "sampled"):
        for part in ("period", "trigger"):
            if getattr(comm, part) is not None:
                errs.append(sampled_only(f"{prefix}.{part}", scheme))
    return errs


def sampled_only(path: str, scheme: str) -> str:
    """The message for a sampled-only part of the section under another scheme."""
    return (f"{path}: sets the message exchange of integration.scheme: sampled (docs/sampled.md);"
            f" this run resolved integration.scheme to {scheme}, whose agents read their "
            "neighbours at every step; set integration.scheme: sampled, or remove it")


def _schedule_graph_errors(sw: ScheduleSwitching, n_followers: int, where: str,
                           build: bool = True) -> list[str]:
    """The graphs of a schedule: followers that exist, parameters that fit M, no own pinning
    (each graph built only with ``build``: not where the memory estimate refused the run)."""
    errs = []
    for n, g in enumerate(sw.graphs):
        if g.kind == "edges" and g.edges:
            bad = [e for e in g.edges if not all(1 <= x <= n_followers for x in e)]
            if bad:
                errs.append(f"{where}[{n}].edges: {bad[0]} names a follower outside "
                            f"1..{n_followers}")
                continue
        if "pinned" in g.model_fields_set:
            errs.append(f"{where}[{n}].pinned: pinning is kept fixed under switching "
                        "(docs/communication.md, Switching graphs); give it once in "
                        "topology.pinned and remove it here")
        if not build:
            continue
        try:
            from ...topology.families import cached_edges

            cached_edges(g.kind, n_followers, g.resolved_params(n_followers), g.edges)
        except Exception as exc:  # the builders' messages name the parameter that is wrong
            text = "; ".join(getattr(exc, "errors", None) or [str(exc)]) if not isinstance(
                exc, ValidationError) else str(exc).splitlines()[0]
            errs.append(f"{where}[{n}]: this graph cannot be built for {n_followers} followers: "
                        f"{text}")
    return errs


def validate_communication(raw: Any, *, dt: float, t_final: float, n_followers: int,
                           prefix: str = "communication") -> CommunicationConfig:
    """Parse and check a raw ``communication`` section.

    Returns
    -------
    CommunicationConfig
        The section (``CommunicationConfig()`` for None: the perfect graph).

    Raises
    ------
    ConfigError
        With every problem found, each ``"communication.path: message"``.
    """
    if raw is None:
        return CommunicationConfig()
    try:
        comm = CommunicationConfig.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(translate_errors(exc, CommunicationConfig, prefix)) from None
    errs = check_communication(comm, dt=dt, t_final=t_final, n_followers=n_followers,
                               prefix=prefix)
    if errs:
        raise ConfigError(errs)
    return comm
