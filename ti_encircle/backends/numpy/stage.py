"""The features' NumPy stages as the reference's schemes see them (:class:`FeatureStages`).

A feature's NumPy side (``features/<name>/numpy*.py``, named by :attr:`Feature.numpy
<ti_encircle.features.base.Feature.numpy>`) is a class ``Stage`` built from the problem
(``Stage(problem)``, batch 1). It has a method for each point of the step it acts at, named as on
the Taichi side (:mod:`ti_encircle.backends.taichi.stage`) where the point is the same; a stage
without a method for a point is not called there. Three kinds of point:

* a **fold** (:data:`FOLDS`): ``value = stage.point(..., value)`` for every stage that has it, in
  registry order (the order of the arithmetic, e.g. the push of (21) before the feed-forward);
* a **provider** (:data:`PROVIDERS`): the one stage that has it replaces the core's value; two
  active stages providing one point are refused when the set is made;
* a **host hook** (:data:`HOST`): called between evaluations, in registry order.

The observers (9)/(16) and the law (20)-(21) are the core's own providers of ``observer_step`` and
``control_law`` (:mod:`.stages`): a feature that provides one replaces them in the explicit scheme
(the implicit step, which solves both implicitly, refuses it), as on the Taichi side. The schemes
(:mod:`.explicit`, :mod:`.implicit`) call these points and name no feature; a run without a
feature that has a NumPy stage calls nothing. Units: m, m/s, m/s^2, s.
"""

from __future__ import annotations

from ...features import registry

__all__ = ["FOLDS", "PROVIDERS", "HOST", "FeatureStages"]

#: Fold points: ``name -> (arguments, what the hook returns)``; the value folded comes last.
FOLDS = {
    "control": ("u (N, 2)", "u: the control (21) with the feature's term added (the push)"),
    "feedforward": ("co, x (N, 20), t, u (N, 2)", "u with the feature's feed-forward added"),
    "filter_input": ("x (N, 20), target (6,), t, u (N, 2)",
                     "u after a safety filter (after the feed-forward; explicit scheme)"),
    "integral_rate": ("w (N, 2)", "the rate of the integral of (20) (held where pushed)"),
    "plant_input": ("t, u (N, 2)", "u as the plant (1) receives it (the recorded u unchanged)"),
    "target_step": ("target (6,), t, h, euler (6,)", "the target at t + h (replaces Euler)"),
    "observer_metrics": ("k, terr (M,), lerr (M,)", "nothing: may change the errors in place"),
    "record": ("ri, x (N, 20), ref (12,)", "nothing: writes the feature's record ri"),
}
#: Provider points: ``name -> (arguments, what it replaces)``.
PROVIDERS = {
    "residuals": ("x (N, 20), target (6,)", "the neighbour sums z (M, 12) of (9), (16)"),
    "observer_step": ("co, x (N, 20), z (M, 12)",
                      "the observers' right-hand side (M, 12) of (9), (16) (explicit scheme)"),
    "observer_stiffness": ("co, z (M, 12)",
                           "rho of the explicit sub-step rule, 1/s (the row sum included)"),
    "control_law": ("co, x (N, 20), e (N, 6)",
                    "(u, s, w) (N, 2) each: the control (21), the surface (20) and the integral's "
                    "rate (explicit scheme; x's columns 0..5 as each agent measures them)"),
    "own_noise": ("", "n (N, 6): what each agent's measurement of its own (p, v, a) adds; its "
                      "errors (18)/(19) and its law's own-state reads see x + n (explicit scheme)"),
    "plant_r": ("", "every agent's true r in the plant (1), (N, 1) (explicit scheme)"),
    "leader_errors": ("x (N, 20), target (6,), t", "the leader's errors (18), (6,)"),
    "leader_implicit": ("a_nom0 (2,), target_new (6,), integral_new0 (2,), t, h",
                        "the implicit leader's s~ at k + 1 without the sign term, (2,)"),
}
#: Host hooks: ``name -> (arguments, when)``.
HOST = {
    "before_step": ("k, x (N, 20), target (6,), co", "before outer step k's first evaluation"),
    "before_substep": ("x (N, 20), target (6,)", "explicit: before each later sub-step"),
    "slots_changed": ("cos (M,), sin (M,)", "the followers' slots R_i were reassigned"),
    "raw_fields": ("", "at the end: the feature's RawRun fields, batch-first"),
}


class FeatureStages:
    """The NumPy stages of a problem's active features, by point.

    Parameters
    ----------
    stages : sequence
        The stages, in registry order (:meth:`of` builds them for a problem).

    Attributes
    ----------
    stages : list
        The stages, registry order.
    """

    @classmethod
    def of(cls, problem) -> FeatureStages:
        """The stages of the features a (batch 1) problem runs with in its step
        (:func:`registry.staged <ti_encircle.features.registry.staged>`) that have a NumPy
        stage, each built from it."""
        return cls([f.numpy_stage()(problem) for f in registry.staged(problem) if f.numpy])

    def __init__(self, stages):
        self.stages = list(stages)
        self._calls = {p: tuple(getattr(st, p) for st in self.stages if hasattr(st, p))
                       for p in (*FOLDS, *HOST)}
        self._provided = {}
        for point in PROVIDERS:
            have = [st for st in self.stages if hasattr(st, point)]
            if len(have) > 1:
                raise ValueError(f"NumPy stages {', '.join(type(s).__module__ for s in have)} "
                                 f"both provide '{point}'; at most one active feature may")
            self._provided[point] = getattr(have[0], point) if have else None

    def fold(self, point: str, *args):
        """``args[-1]`` through every stage's ``point`` hook (called with all of ``args``), in
        registry order; ``args[-1]`` itself where no stage has the point."""
        *head, value = args
        for call in self._calls[point]:
            value = call(*head, value)
        return value

    def each(self, point: str, *args) -> None:
        """Call every stage's ``point`` hook with ``args`` (a host hook, or a fold that works in
        place, :data:`FOLDS` ``observer_metrics`` and ``record``), in registry order."""
        for call in self._calls[point]:
            call(*args)

    def provider(self, point: str):
        """The bound hook of the stage providing ``point``, or None (the core computes it)."""
        return self._provided[point]

    def refuse(self, points, scheme: str) -> None:
        """ValueError where a stage provides one of ``points``, which ``scheme`` cannot take."""
        for point in points:
            if self._provided[point] is not None:
                owner = type(self._provided[point].__self__).__module__
                raise ValueError(f"{owner} provides '{point}', which the {scheme} scheme does not "
                                 "take (its feature must say schemes = ('explicit',))")

    def raw_fields(self) -> dict:
        """The fields of :class:`~ti_encircle.backends.contract.RawRun` the stages give."""
        out: dict = {}
        for call in self._calls["raw_fields"]:
            out.update(call())
        return out
