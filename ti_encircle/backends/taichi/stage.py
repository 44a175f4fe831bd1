"""A feature's Taichi stage (:class:`TaichiStage`) and the compile-time set of them (:class:`FeatureSet`).

A feature's Taichi side (``features/<name>/hooks.py``) is a class ``Stage`` deriving from
:class:`TaichiStage`. It says which arrays and scalars its argument pack holds
(:attr:`TaichiStage.members`), fills them for a run (``__init__``, :meth:`values`), acts on the host
between launches (the host hooks) and adds ``ti.func`` s at named points of the step (the device
hooks: class attributes named after the points of :data:`FOLDS` and :data:`PROVIDERS`). The kernels
of :mod:`.pipeline` are built once per set of active features; a point of the step is

* a **fold** (:data:`FOLDS`): ``x = S.point(pack, ..., x)`` for every stage of the set that has it,
  in registry order (an absent one is not in the code at all), or
* a **provider** (:data:`PROVIDERS`): the stage that has it replaces the core's computation; two
  active stages providing one point are refused when the set is made.

Each hook takes the stage's own pack first (``pack_of(fp, S)``: its members as attributes, e.g.
``pack.acc``), then the core arrays and indices the point documents. The points and their
signatures are listed in docs/architecture.md. Importing this module compiles nothing.
"""

from __future__ import annotations

__all__ = ["TaichiStage", "FeatureSet", "FOLDS", "PROVIDERS", "pack_of"]

#: Fold points: ``name -> what the hook returns`` (docs/architecture.md has the arguments).
FOLDS = {
    "step_start": "nothing (fused explicit: at the start of outer step k, per member)",
    "substep_start": "measured flag (fused explicit: before each sub-step's pass)",
    "implicit_step_start": "nothing (implicit: at the start of step k, per member)",
    "observer_metrics": "(et2, el2): the squared observer errors of follower i",
    "record": "nothing: writes the feature's records of follower i at record j",
    "feedforward": "a 2-vector added to (21)'s feed-forward sum of agent i, m/s^2",
    "control": "u_c: coordinate c of agent i's control (21), m/s^2",
    "filter_input": "the 2-vector u of agent i after (21), its feed-forward terms and a safety "
                    "filter (the whole input: the filter needs both axes)",
    "integral_rate": "the rate of the integral of (20) for agent i, coordinate c",
    "plant_input": "u_c as the plant (1) receives it (the control (21) recorded is unchanged)",
    "target_step": "nothing: may overwrite the target's step (2) in tdst",
}
#: Provider points: ``name -> what it replaces``.
PROVIDERS = {
    "residuals": "the neighbour sums z of (9), (16) for follower i (a 12-vector)",
    "row_sum": "the row-sum bound of member b's graph in the sub-step rule",
    "leader_errors": "the leader's errors (18), a 6-vector",
    "leader_implicit": "(errors (18), e_a+ offset, feed-forward) of the implicit leader step",
    "observer_step": "the observers (9), (16) of follower i over a (sub)step (explicit scheme)",
    "observer_stiffness": "rho of follower i in the explicit sub-step rule (with observer_step)",
    "control_law": "(u_c, s_c, w_c, I_c): the surface (20) and control (21) (explicit scheme)",
    "plant_r": "agent i's true r in its plant (1); the law and observers keep the nominal "
               "(explicit scheme)",
    "own_noise": "n_i, the 6-vector (p, v, a; x, y) agent i's measurement of its own state adds: "
                 "its errors (18)/(19) and a law's own-state reads see x_i + n_i, the plant the "
                 "true x_i (explicit scheme)",
}


def pack_of(fp, stage):
    """Stage ``stage``'s pack inside the root pack ``fp`` (compile time: an attribute access);
    ``fp`` itself for a stage without members (which has no pack, and reads none)."""
    return getattr(fp, stage.name, fp)


pack_of._is_taichi_function = False  # a Python call inside kernels, at compile time


class TaichiStage:
    """Base of a feature's Taichi stage: host hooks that do nothing, no device hooks.

    Attributes
    ----------
    name : str
        The feature's registry name (its pack's name in the root pack).

    :meth:`members` gives the pack's members (ndarray or scalar types) for a launch; their names
    are unique across features (Taichi 1.7.4 misbinds packs otherwise, experiments/plugin_probe/),
    and a stage without members gets no pack.
    """

    name = ""

    def __init__(self, pb, buf, launch: str):
        self.pb = pb
        self.launch = launch

    @classmethod
    def members(cls, launch: str) -> dict:
        """The pack's members for a launch (``"fused_loop"`` or ``"per_step"``)."""
        return {}

    def values(self) -> dict:
        """The pack's member values for the next launch, ``{member: array or scalar}``."""
        raise NotImplementedError

    # -- host hooks, in the order the engine calls them -----------------------------------------
    def prepare(self, buf) -> None:
        """Once, after every stage's buffers exist and before the first launch."""

    def chunk_end(self, k: int, k_end: int) -> int:
        """The fused launch's last step + 1 from step k (``k_end`` proposed): a feature that must
        act between two steps cuts the chunk there."""
        return k_end

    def before_chunk(self, k: int, buf, which) -> bool:
        """Before the fused launch from step k (``which``: per member, the half of the double
        buffer holding its state). True where arrays given to the kernel were replaced."""
        return False

    def after_chunk(self, buf) -> bool:
        """After a fused launch. True where arrays given to the kernel were replaced."""
        return False

    def before_step(self, k: int, buf, which, src, tsrc) -> bool:
        """Per-step launch: before step k's first pass, from the state ``src``, ``tsrc`` (held in
        the halves ``which``, per member). True where arrays given to the kernel were replaced."""
        return False

    def before_substep(self, buf, src, tsrc) -> None:
        """Per-step launch: before each later sub-step's pass."""

    def raw_fields(self, buf) -> dict:
        """The feature's fields of the run's :class:`~ti_encircle.backends.contract.RawRun`."""
        return {}


class FeatureSet:
    """The Taichi stages of one active set, as the kernels see them (a compile-time constant).

    ``fs.<fold>`` is the tuple of stages with that hook, ``fs.<provider>`` the stage providing it
    or None and ``fs.has_<provider>`` whether there is one, ``fs.has_feedforward`` whether any
    stage adds a feed-forward, ``fs.stages`` all of them (registry order).
    """

    _is_taichi_function = False

    def __init__(self, stages: tuple, launch: str):
        self.stages = tuple(stages)
        self.launch = launch
        for point in FOLDS:
            setattr(self, point, tuple(s for s in self.stages if hasattr(s, point)))
        for point in PROVIDERS:
            have = [s for s in self.stages if hasattr(s, point)]
            if len(have) > 1:
                raise ValueError(f"features {', '.join(s.name for s in have)} both provide "
                                 f"'{point}'; at most one active feature may")
            setattr(self, point, have[0] if have else None)
            setattr(self, f"has_{point}", bool(have))  # for ti.static (no `is` in Taichi scope)
        self.has_feedforward = bool(self.feedforward)
        names = {}
        for s in self.stages:
            for m in s.members(launch):
                if m in names:
                    raise ValueError(f"pack member '{m}' of {s.name} is also one of {names[m]}'s")
                names[m] = s.name

    def __bool__(self) -> bool:
        return bool(self.stages)
