"""Scenario configuration: typed schema, YAML loading, overrides and cross-field checks.

Every model forbids unknown keys. :func:`load_config` gathers every problem it finds (schema errors
from pydantic, reworded, and the cross-field checks: list lengths, Assumption 2.1, the Hurwitz
condition of Theorem 4.1, ...) into one :class:`~ti_encircle.errors.ConfigError` whose ``errors``
are ``"yaml.path: message"`` strings, e.g. ``"followers.p0[2]: expected a 2-vector [x, y], got 3
values"``.
"""

from __future__ import annotations

import copy
import difflib
import math
import os
import re
import typing
from collections.abc import Mapping, Sequence
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import (AllowInfNan, BaseModel, BeforeValidator, ConfigDict, Discriminator, Field,
                      PrivateAttr, Tag, ValidationError, model_validator)
from pydantic_core import PydanticCustomError

from . import topology as _topo
from .errors import ConfigError
from .messages import number, show
from .safe_yaml import check_structure, load_yaml_text, read_yaml_file
from .theory import hurwitz_reason

__all__ = ["ScenarioConfig", "load_config", "validate_config", "FollowerInit", "GainLevels"]


# ----------------------------------------------------------------------------- field types
def _no_bool(v):
    if isinstance(v, bool):
        raise PydanticCustomError("bool_not_number", "expected a number, got {value}",
                                  {"value": str(v).lower()})
    return v


#: Whole numbers must fit the kernels' 64-bit integers.
INT_LIMIT = 2**63 - 1


def _no_bool_int(v):
    if isinstance(v, bool):
        raise PydanticCustomError("bool_not_int", "expected a whole number, got {value}",
                                  {"value": str(v).lower()})
    if isinstance(v, str) and _NUM_STR.fullmatch(v.strip()):
        try:  # "1e3" (a YAML 1.1 string) means 1000; int() and pydantic read only "1000"
            f = float(v)
            v = int(f) if f.is_integer() else f
        except (ValueError, OverflowError):
            pass
    if isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) > INT_LIMIT:
        raise PydanticCustomError("int_too_large", "{value} is out of range: whole numbers must be "
                                  "at most 2^63 - 1 (9.2e+18) in size", {"value": number(v)})
    return v


_NUM_STR = re.compile(r"[-+]?(\d[\d_]*\.?[\d_]*|\.\d[\d_]*)([eE][-+]?\d+)?")


Num = Annotated[float, BeforeValidator(_no_bool), AllowInfNan(False)]
PosFloat = Annotated[Num, Field(gt=0)]
NonNegFloat = Annotated[Num, Field(ge=0)]
Int = Annotated[int, BeforeValidator(_no_bool_int)]
PosInt = Annotated[Int, Field(ge=1)]
NonNegInt = Annotated[Int, Field(ge=0)]
Vec2 = Annotated[list[Num], Field(min_length=2, max_length=2)]
Box = Annotated[list[Annotated[list[Num], Field(min_length=2, max_length=2)]],
                Field(min_length=2, max_length=2)]


def _tagger(**tests):
    """Callable discriminator: the first tag whose test accepts the raw value (tags start '~')."""
    def tag(v):
        for name, test in tests.items():
            if test(v):
                return "~" + name
        return None
    return tag


def _num_str(v) -> bool:
    """A string that spells a number ("1e-3": YAML 1.1 and JSON-ish sources hand these over)."""
    return isinstance(v, str) and _NUM_STR.fullmatch(v.strip()) is not None


def _is_num(v):
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) or _num_str(v)


def _is_word(v):
    return isinstance(v, str) and not _num_str(v)


def _is_list(v):
    return isinstance(v, (list, tuple))


def _is_map(v):
    return isinstance(v, (Mapping, BaseModel))


def _union(options: dict, tagger, what: str):
    """Tagged union (no pydantic 'try every member' errors); ``what`` describes the valid forms."""
    members = tuple(Annotated[t, Tag("~" + k)] for k, t in options.items())
    return Annotated[Union[members], Discriminator(tagger, custom_error_type="bad_form",
                                                   custom_error_message=f"expected {what}")]


LevelGain = _union({"paper": Literal["paper"], "scalar": PosFloat, "list": list[PosFloat]},
                   _tagger(paper=_is_word, scalar=_is_num, list=_is_list),
                   "'paper', a number > 0 or a list of one number > 0 per follower")
AgentNum = _union({"scalar": Num, "list": list[Num]}, _tagger(scalar=_is_num, list=_is_list),
                  "a number or a list of one number per agent (leader first)")
AgentPos = _union({"scalar": PosFloat, "list": list[PosFloat]},
                  _tagger(scalar=_is_num, list=_is_list),
                  "a number > 0 or a list of one number > 0 per agent (leader first)")
FollowerVec = _union({"one": Vec2, "each": list[Vec2]},
                     _tagger(each=lambda v: _is_list(v) and len(v) > 0 and _is_list(v[0]),
                             one=_is_list),
                     "[x, y] for every follower or a list of one [x, y] per follower")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class GainLevels(_Model):
    """One gain per level of (9)/(16): p, v, a."""

    p: LevelGain
    v: LevelGain
    a: LevelGain


Gain = _union({"paper": Literal["paper"], "scalar": PosFloat, "list": list[PosFloat],
               "levels": GainLevels},
              _tagger(paper=_is_word, scalar=_is_num, list=_is_list, levels=_is_map),
              "'paper', a number > 0, a list of one number > 0 per follower, or {p:, v:, a:}")


PinCount = _union({"sqrt": Literal["sqrt"], "count": NonNegInt},
                  _tagger(sqrt=lambda v: v == "sqrt",
                          count=lambda v: not isinstance(v, str) or _num_str(v)),
                  "a whole number >= 0 or sqrt (round(sqrt(M)))")


class PinRule(_Model):
    """Rule-based pinning: exactly one of ``first``, ``evenly_spaced``, ``highest_degree``; the
    count k may be ``sqrt``: round(sqrt(M)) (for studies over M)."""

    first: Optional[PinCount] = None
    evenly_spaced: Optional[PinCount] = None
    highest_degree: Optional[PinCount] = None

    @model_validator(mode="after")
    def _exactly_one(self):
        if sum(v is not None for v in (self.first, self.evenly_spaced, self.highest_degree)) != 1:
            raise ValueError("give exactly one of first, evenly_spaced, highest_degree, "
                             "e.g. {first: 1}")
        return self


Pinned = _union({"list": list[Int], "rule": PinRule}, _tagger(list=_is_list, rule=_is_map),
                "a list of follower numbers or one of {first: k}, {evenly_spaced: k}, "
                "{highest_degree: k} (k a count or sqrt)")


# ----------------------------------------------------------------------------- sections
class ModelSection(_Model):
    """Quadrotor model (1): ``r`` of A and B."""

    r: PosFloat = 5.6956


class TargetConfig(_Model):
    """Target initial state (2), m, m/s, m/s^2."""

    p0: Vec2 = [0.0, 0.0]
    v0: Vec2 = [0.0, 0.0]
    a0: Vec2 = [0.0, 0.0]


class LeaderConfig(_Model):
    """Leader initial state (3)."""

    p0: Vec2
    v0: Vec2 = [0.0, 0.0]
    a0: Vec2 = [0.0, 0.0]


class FollowerInit(_Model):
    """Seeded random initial follower positions."""

    distribution: Literal["uniform_box", "uniform_disk", "normal"]
    box: Box = [[-5.0, 5.0], [-5.0, 5.0]]
    radius: PosFloat = 5.0
    center: Vec2 = [0.0, 0.0]
    seed: NonNegInt = 0


class FollowersConfig(_Model):
    """Followers (4): count M and initial states (exactly one of ``p0`` / ``init``)."""

    count: PosInt
    p0: Optional[list[Vec2]] = None
    init: Optional[FollowerInit] = None
    v0: FollowerVec = [0.0, 0.0]
    a0: FollowerVec = [0.0, 0.0]


class TopologyConfig(_Model):
    """Follower graph a_ij and pinning a_i0 (Assumption 2.1)."""

    kind: Literal[_topo.KINDS]  # type: ignore[valid-type]
    params: dict[str, Any] = {}
    edges: Optional[list[Annotated[list[Int], Field(min_length=2, max_length=2)]]] = None
    pinned: Pinned = [1]
    _built: Any = PrivateAttr(default=None)


class TargetObserverConfig(_Model):
    """Gains of the target observer (9); "paper": alpha_i = beta_i = i (section 5)."""

    alpha: Gain = "paper"
    beta: Gain = "paper"


class LeaderObserverConfig(_Model):
    """Gains of the leader observer (16); "paper": gamma_i = kappa_i = 0.5 i (section 5)."""

    gamma: Gain = "paper"
    kappa: Gain = "paper"
    printed_plus_r: bool = False  # docs/model.md erratum 2: the printed "+ r a^_i" of (16)


class ObserverInitError(_Model):
    """Observer states start at the truth plus ``error`` times a vector uniform in the unit disk,
    drawn per follower, or (``shared: true``) once for all followers: then the followers start in
    consensus with each other and all of the error is their common offset from the truth."""

    error: NonNegFloat
    seed: NonNegInt = 0
    shared: bool = False


class ObserversConfig(_Model):
    target: TargetObserverConfig = Field(default_factory=TargetObserverConfig)
    leader: LeaderObserverConfig = Field(default_factory=LeaderObserverConfig)
    init: _union({"zero": Literal["zero"], "error": ObserverInitError},  # type: ignore[valid-type]
                 _tagger(zero=lambda v: isinstance(v, str), error=_is_map),
                 "'zero' or {error: E, seed: S, shared: false}") = "zero"


class ControllerConfig(_Model):
    """Sliding-mode controller (18)-(21): radius l, leader angle theta0, gains k1..k3, sigma."""

    l: PosFloat = 2.0
    theta0: Num = math.pi / 5
    k1: AgentNum = 2.0
    k2: AgentNum = 3.0
    k3: AgentNum = 5.0
    sigma: AgentPos = 1.0


class IntegrationConfig(_Model):
    dt: PosFloat = 1e-4
    t_final: PosFloat = 30.0
    record_interval: PosInt = 100
    # auto: explicit Euler only where its estimated chattering band is well below
    # metrics.settle_tol, else implicit (ti_encircle.scheme_choice; docs/model.md)
    scheme: Literal["auto", "explicit", "implicit"] = "auto"
    backend: Literal["taichi", "numpy"] = "taichi"
    substep_limit: Annotated[Num, Field(gt=0, le=2)] = 0.5
    max_substeps: PosInt = 100000
    launch: Literal["auto", "fused_loop", "per_step"] = "auto"
    precision: Literal["f64", "f32"] = "f64"
    arch: Literal["cpu", "cuda", "vulkan", "auto"] = "cpu"
    implicit_tol: PosFloat = 1e-12
    implicit_max_sweeps: PosInt = 1000
    implicit_omega: Union[Literal["auto"], Annotated[Num, Field(gt=0, lt=2)]] = "auto"
    implicit_solver: Literal["newton_cg", "gauss_seidel"] = "newton_cg"


class MetricsConfig(_Model):
    """Tolerances of the settling times (docs/model.md, "Metrics")."""

    settle_tol: PosFloat = 1e-2
    # a settling time counts only if the error then stays below its tolerance this long before
    # t_final (s); auto: 10 % of t_final
    min_dwell: Union[Literal["auto"], PosFloat] = "auto"
    formation_distance_tol: PosFloat = 0.05  # m: max_i | |p_i - p_T| - l |
    formation_angle_tol_deg: PosFloat = 1.0  # deg: max_i |slot angle error|

    def dwell(self, t_final: float) -> float:
        """The minimum dwell in seconds for a horizon ``t_final`` (s)."""
        return 0.1 * float(t_final) if self.min_dwell == "auto" else float(self.min_dwell)


class OutputConfig(_Model):
    dir: str = "out"


class EnsemblePerturb(_Model):
    """How ensemble members differ (each member draws its own values)."""

    observer_error: Optional[list[PosFloat]] = None  # [lo, hi] m: magnitude drawn log-uniformly
    follower_offset: Optional[Annotated[Num, Field(ge=0)]] = None  # m: uniform disk around p0


class EnsembleConfig(_Model):
    """A batch of B members sharing the graph and gains, advanced together in one kernel."""

    size: PosInt
    seed: NonNegInt = 0
    perturb: EnsemblePerturb = Field(default_factory=EnsemblePerturb)


def _size(v):
    from .memory import parse_size

    try:
        return parse_size(v)
    except ValueError as exc:
        raise PydanticCustomError("bad_size", str(exc)) from None


class LimitsConfig(_Model):
    """Resource limits: ``max_memory`` (e.g. ``16GiB``) is the most a run may plan to use
    (default: 90% of the memory available when it is validated); see :mod:`ti_encircle.memory`."""

    max_memory: Optional[Annotated[int, BeforeValidator(_size)]] = None


class ScenarioConfig(_Model):
    """A whole scenario. Build it with :func:`load_config`, which also runs the cross checks."""

    model: ModelSection = Field(default_factory=ModelSection)
    target: TargetConfig = Field(default_factory=TargetConfig)
    leader: LeaderConfig
    followers: FollowersConfig
    topology: TopologyConfig
    observers: ObserversConfig = Field(default_factory=ObserversConfig)
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    integration: IntegrationConfig = Field(default_factory=IntegrationConfig)
    metrics: MetricsConfig = Field(default_factory=MetricsConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)
    ensemble: Optional[EnsembleConfig] = None
    limits: Optional[LimitsConfig] = None
    _source: Optional[str] = PrivateAttr(default=None)

    @property
    def n_followers(self) -> int:
        """M."""
        return self.followers.count

    @property
    def n_agents(self) -> int:
        """N = M + 1."""
        return self.followers.count + 1

    @property
    def source(self) -> str | None:
        """Where the configuration was read from (file path or ``"<dict>"``)."""
        return self._source

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict, topology params resolved; ``load_config`` accepts it back.

        Returns
        -------
        dict
        """
        out = self.model_dump(mode="json", exclude_none=True)
        init = out.get("followers", {}).get("init")
        if init is not None:  # keep only the fields the distribution uses, so it loads back
            unused = ("radius", "center") if init["distribution"] == "uniform_box" else ("box",)
            for key in unused:
                init.pop(key, None)
        return out


# per-kind generator parameters (validated after the schema; defaults from topology.default_params)
class _NoParams(_Model):
    pass


class _GridParams(_Model):
    rows: Optional[PosInt] = None
    cols: Optional[PosInt] = None


class _ErdosRenyiParams(_Model):
    p: Optional[Annotated[Num, Field(ge=1e-15, le=1)]] = None  # below, 1 - p rounds to 1
    seed: NonNegInt = 0


class _WattsStrogatzParams(_Model):
    k: Optional[Annotated[Int, Field(ge=2)]] = None
    p: Optional[Annotated[Num, Field(ge=0, le=1)]] = None
    seed: NonNegInt = 0


class _BarabasiAlbertParams(_Model):
    m: Optional[PosInt] = None
    seed: NonNegInt = 0


class _RandomGeometricParams(_Model):
    radius: Optional[PosFloat] = None
    seed: NonNegInt = 0


_PARAMS = {"grid": _GridParams, "erdos_renyi": _ErdosRenyiParams,
           "watts_strogatz": _WattsStrogatzParams, "barabasi_albert": _BarabasiAlbertParams,
           "random_geometric": _RandomGeometricParams}


# ----------------------------------------------------------------------------- error wording
def _models_in(tp) -> list[type[BaseModel]]:
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    return [m for a in typing.get_args(tp) for m in _models_in(a)]


def _model_at(root: type[BaseModel], keys: Sequence[str]) -> type[BaseModel] | None:
    cls = root
    for k in keys:
        nxt = [m for m in _models_in(cls.model_fields[k].annotation)] if k in cls.model_fields else []
        if not nxt:
            return None
        cls = nxt[0]
    return cls


def _path(loc: Sequence, prefix: str = "") -> str:
    out = prefix
    for x in loc:
        if isinstance(x, int):
            out += f"[{x}]"
        elif not str(x).startswith("~"):
            out += ("." if out else "") + str(x)
    return out or "<root>"


def _show(v) -> str:
    return show(v, 60)


def _valid_keys(cls) -> str:
    return ", ".join(cls.model_fields) if cls is not None and cls.model_fields else "none"


_MISSING_HINT = {
    "leader": "give the leader section with at least p0: [x, y]",
    "leader.p0": "give the leader's initial position [x, y], m",
    "followers": "give the followers section with count and p0 or init",
    "followers.count": "give the number of followers M",
    "topology": f"give the topology section with kind (one of {', '.join(_topo.KINDS)})",
    "topology.kind": f"give one of {', '.join(_topo.KINDS)}",
    "followers.init.distribution": "give uniform_box, uniform_disk or normal",
}


def _message(err: dict, root: type[BaseModel], prefix: str) -> str:
    """Reword one pydantic error as 'path: what was wrong, what to do'."""
    typ, loc, val, ctx = err["type"], tuple(err["loc"]), err.get("input"), err.get("ctx") or {}
    keys = [x for x in loc if isinstance(x, str) and not x.startswith("~")]
    path = _path(loc, prefix)
    vec2 = bool({"p0", "v0", "a0", "center"} & set(keys[-1:])) and (
        typ == "list_type" or 2 in (ctx.get("min_length"), ctx.get("max_length")))
    if typ == "extra_forbidden":
        cls = _model_at(root, keys[:-1])
        msg = f"unknown key (valid keys: {_valid_keys(cls)})"
        close = difflib.get_close_matches(keys[-1], list(cls.model_fields) if cls else [], n=1)
        return f"{path}: {msg}" + (f"; did you mean {close[0]!r}?" if close else "")
    if typ == "missing":
        hint = _MISSING_HINT.get(_path(loc))
        if _model_at(root, keys[:-1]) is GainLevels:
            hint = "a per-level gain needs all of p, v and a"
        return f"{path}: required key is missing" + (f"; {hint}" if hint else "")
    if typ in ("bool_not_number", "bool_not_int"):
        return f"{path}: {err['msg']}"
    if typ in ("float_type", "float_parsing"):
        return f"{path}: expected a number, got {_show(val)}"
    if typ in ("int_type", "int_parsing", "int_from_float"):
        return f"{path}: expected a whole number, got {_show(val)}"
    if typ == "finite_number":
        return f"{path}: must be a finite number, got {val}"
    if typ in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op, bound = {"greater_than": (">", "gt"), "greater_than_equal": (">=", "ge"),
                     "less_than": ("<", "lt"), "less_than_equal": ("<=", "le")}[typ]
        return f"{path}: must be {op} {ctx[bound]}, got {_show(val)}"
    if typ == "literal_error":
        choices = ", ".join(re.findall(r"'([^']*)'", str(ctx.get("expected", ""))))
        if keys[-2:] == ["topology", "kind"] or keys == ["kind"]:
            return f"{path}: unknown topology kind {_show(val)} (valid kinds: {choices})"
        if "~paper" in loc:
            return (f"{path}: unknown gain {_show(val)}; give 'paper', a number > 0, a list of one "
                    "number > 0 per follower, or {p:, v:, a:}")
        return f"{path}: invalid value {_show(val)} (valid values: {choices})"
    if vec2:
        n = ctx.get("actual_length")
        got = f"{n} value{'s' * (n != 1)}" if n is not None else _show(val)
        return f"{path}: expected a 2-vector [x, y], got {got}"
    if typ in ("too_short", "too_long"):
        n, want = ctx.get("actual_length"), ctx.get("min_length", ctx.get("max_length"))
        return f"{path}: expected {want} items, got {n}"
    if typ == "list_type":
        return f"{path}: expected a list, got {_show(val)}"
    if typ in ("model_type", "dict_type", "model_attributes_type"):
        cls = _model_at(root, keys)
        return f"{path}: expected a mapping with keys ({_valid_keys(cls)}), got {_show(val)}"
    if typ in ("bool_type", "bool_parsing"):
        return f"{path}: expected true or false, got {_show(val)}"
    if typ == "string_type":
        return f"{path}: expected a string, got {_show(val)}"
    if typ == "bad_form":
        return f"{path}: {err['msg']}, got {_show(val)}"
    msg = re.sub(r"^(Value error|Assertion failed), ", "", err["msg"])
    return f"{path}: {msg}"


def _translate(exc: ValidationError, root: type[BaseModel], prefix: str = "") -> list[str]:
    return [_message(e, root, prefix) for e in exc.errors(include_url=False)]


# ----------------------------------------------------------------------------- cross checks
def _gain_errors(path: str, gain, m: int) -> list[str]:
    if isinstance(gain, GainLevels):
        return [e for lv in ("p", "v", "a") for e in _gain_errors(f"{path}.{lv}", getattr(gain, lv), m)]
    if isinstance(gain, list) and len(gain) != m:
        return [f"{path}: {len(gain)} values given, need one per follower ({m}) or a single number"]
    return []


def _check_followers(f: FollowersConfig) -> list[str]:
    errs, m = [], f.count
    if f.p0 is not None and f.init is not None:
        errs.append("followers: give either p0 (explicit positions) or init (a random layout), "
                    "not both")
    elif f.p0 is None and f.init is None:
        errs.append("followers: give p0 (one [x, y] per follower) or init (a random layout, "
                    "e.g. {distribution: uniform_box})")
    if f.p0 is not None and len(f.p0) != m:
        errs.append(f"followers.p0: {len(f.p0)} positions given for followers.count = {m}; "
                    "give exactly one [x, y] per follower, or a seeded layout instead: "
                    "followers.p0=null plus followers.init, e.g. --set followers.p0=null --set "
                    "'followers.init={distribution: uniform_disk, radius: 20, seed: 1}'")
    for name in ("v0", "a0"):
        v = getattr(f, name)
        if v and isinstance(v[0], list) and len(v) != m:
            errs.append(f"followers.{name}: {len(v)} vectors given for followers.count = {m}; "
                        "give one [x, y] for all or one per follower")
    if f.init is not None:
        ini, given = f.init, f.init.model_fields_set
        for i, (lo, hi) in enumerate(ini.box):
            if not lo < hi:
                errs.append(f"followers.init.box[{i}]: needs min < max, got [{lo:g}, {hi:g}]")
            elif not math.isfinite(hi - lo):
                errs.append(f"followers.init.box[{i}]: the width max - min of [{lo:g}, {hi:g}] "
                            "overflows; use a box within about +-1e307 m")
        if ini.distribution == "uniform_box" and given & {"radius", "center"}:
            errs.append("followers.init: radius/center are not used by distribution uniform_box "
                        "(it uses box); remove them")
        if ini.distribution != "uniform_box" and "box" in given:
            errs.append(f"followers.init.box: only used by distribution uniform_box (distribution "
                        f"is {ini.distribution}); remove it or use radius and center")
    return errs


def _check_controller(c: ControllerConfig, n: int) -> list[str]:
    errs = []
    for name in ("k1", "k2", "k3", "sigma"):
        v = getattr(c, name)
        if isinstance(v, list) and len(v) != n:
            errs.append(f"controller.{name}: {len(v)} values given, need one per agent "
                        f"(N = {n}: leader first, then {n - 1} followers) or a single number")
    if errs:
        return errs
    ks = [c.k1, c.k2, c.k3]
    if not any(isinstance(k, list) for k in ks):
        reason = hurwitz_reason(*ks)
        return [f"controller: {reason}"] if reason else []
    rows = [[k[i] if isinstance(k, list) else k for k in ks] for i in range(n)]
    bad = [(i, r) for i, r in ((i, hurwitz_reason(*row)) for i, row in enumerate(rows)) if r]
    errs = [f"controller: agent {i} ({'leader' if i == 0 else f'follower {i}'}): {r}"
            for i, r in bad[:5]]
    if len(bad) > 5:
        errs.append(f"controller: ... and {len(bad) - 5} more agents with non-Hurwitz gains")
    return errs


def _check_topology(t: TopologyConfig, m: int, build: bool = True) -> list[str]:
    errs = []
    if t.kind == "edges" and t.edges is None:
        errs.append("topology.edges: required for kind 'edges'; give a list of [i, j] follower "
                    "pairs, e.g. [[1, 2], [2, 3]]")
    if t.kind != "edges" and t.edges is not None:
        errs.append(f"topology.edges: only used by kind 'edges' (kind is {t.kind!r}); remove it or "
                    "set kind: edges")
    for n, (i, j) in enumerate(t.edges or []):
        for x in (i, j):
            if not 1 <= x <= m:
                errs.append(f"topology.edges[{n}]: follower {x} does not exist ({m} followers)")
        if i == j:
            errs.append(f"topology.edges[{n}]: self loop [{i}, {j}]; the follower graph has no "
                        "self loops (a_ii = 0)")
    params = dict(t.params)
    cls = _PARAMS.get(t.kind, _NoParams)
    try:
        given = cls.model_validate(params)
    except ValidationError as exc:
        for e in _translate(exc, cls, "topology.params"):
            if "unknown key" in e:
                e = e.replace("unknown key", f"unknown parameter for kind {t.kind!r}")
                e = e.replace("valid keys", "valid parameters")
            errs.append(e)
        given = None
    if not build:  # refused by the memory estimate: build nothing of M's size
        return errs
    if given is not None:
        p = {k: v for k, v in given.model_dump().items() if v is not None}
        if t.kind == "grid":
            r, c = p.get("rows"), p.get("cols")
            if r is None and c is None:
                r, c = _topo._square_factors(m)
            elif r is None or c is None:
                known = r or c
                if m % known:
                    errs.append(f"topology.params: grid with {'rows' if r else 'cols'} = {known} "
                                f"does not divide followers.count = {m}")
                r, c = (r, m // known) if r else (m // known, c)
            elif r * c != m:
                errs.append(f"topology.params: grid rows*cols = {r}*{c} = {r * c} must equal "
                            f"followers.count = {m}")
            p.update(rows=r, cols=c)
        p = {**_topo.default_params(t.kind, m), **p}
        if t.kind == "watts_strogatz" and not (p["k"] % 2 == 0 and 2 <= p["k"] < m):
            errs.append(f"topology.params.k: watts_strogatz needs an even k with 2 <= k < M = {m}, "
                        f"got {p['k']}")
        if t.kind == "barabasi_albert" and not 1 <= p["m"] < m:
            errs.append(f"topology.params.m: barabasi_albert needs 1 <= m < M = {m}, got {p['m']}")
        t.params = p
    errs += _topo.check_pinned(t.pinned, m)
    if not errs:  # Assumption 2.1: connected follower graph (pinning checked above)
        built = _topo.build_edges(t.kind, m, t.params, t.edges)
        msg = _topo.connectivity_error(m, built[0], t.kind, t.params)
        if msg:
            errs.append(msg)
        t._built = ((m, t.kind, repr(t.params), repr(t.edges)), built)
    return errs


#: Most outer steps of a run: t_final / dt must stay below 2^53 (exact in float64).
MAX_STEPS = 2**53


def _check_integration(g: IntegrationConfig) -> list[str]:
    errs = []
    ratio = g.t_final / g.dt
    if g.dt > g.t_final:
        errs.append(f"integration.dt: {g.dt:g} s exceeds t_final = {g.t_final:g} s")
    elif not ratio <= MAX_STEPS:
        errs.append(f"integration.t_final: t_final/dt = {number(ratio)} steps (t_final = "
                    f"{g.t_final:g} s, dt = {g.dt:g} s) is past the limit of {number(MAX_STEPS)} "
                    "steps; use a shorter t_final or a larger dt")
    # a whole number of steps, up to float64 rounding of t_final/dt (a few ulps of the ratio)
    elif abs(ratio - round(ratio)) > max(1e-9, 64 * 2.0**-52 * ratio):
        k = max(1, round(ratio))
        errs.append(f"integration.t_final: {g.t_final:.12g} s is not a whole number of steps of "
                    f"dt = {g.dt:g} s ({ratio:.6f} steps); choose t_final = k*dt, e.g. "
                    f"{k * g.dt:.12g}")
    if g.dt * g.record_interval > g.t_final:
        errs.append(f"integration.record_interval: dt*record_interval = {g.dt * g.record_interval:g}"
                    f" s exceeds t_final = {g.t_final:g} s; nothing would be recorded between the "
                    "first and last step")
    return errs


def _check_precision_arch(g: IntegrationConfig) -> list[str]:
    """``integration.precision`` and ``integration.arch`` against the scheme and backend."""
    errs = []
    if g.precision == "f32" and g.scheme in ("implicit", "auto"):
        picked = " (scheme auto may pick it)" if g.scheme == "auto" else ""
        errs.append("integration.precision: f32 is available for the explicit scheme only (the "
                    f"implicit solve{picked} stops at changes below implicit_tol = "
                    f"{g.implicit_tol:g}, far below float32's resolution); use precision f64, or "
                    "set integration.scheme: explicit")
    if g.backend == "numpy":
        if g.precision == "f32":
            errs.append("integration.precision: the numpy reference runs in float64 only; use "
                        "precision f64 or backend taichi")
        if g.arch != "cpu":
            errs.append(f"integration.arch: '{g.arch}' applies to the taichi backend; the numpy "
                        "reference runs on the CPU (use arch cpu or backend taichi)")
    return errs


def _check_ensemble(e: EnsembleConfig | None) -> list[str]:
    if e is None:
        return []
    errs = []
    oe = e.perturb.observer_error
    if oe is not None and (len(oe) != 2 or oe[0] > oe[1]):
        errs.append(f"ensemble.perturb.observer_error: give [lo, hi] with 0 < lo <= hi (m), got {oe}")
    return errs


def _memory_check(sec: dict[str, Any]) -> str | None:
    """The memory estimate's refusal (see :mod:`ti_encircle.memory`), before anything is built."""
    from .memory import estimate_memory, memory_error

    f, t, g = sec.get("followers"), sec.get("topology"), sec.get("integration")
    if f is None or t is None or g is None or not g.t_final / g.dt <= MAX_STEPS:
        return None
    ens, lim = sec.get("ensemble"), sec.get("limits")
    est = estimate_memory(f.count, t.kind, t.params, t.edges, n_steps=round(g.t_final / g.dt),
                          record_interval=g.record_interval,
                          batch=ens.size if ens is not None else 1, backend=g.backend,
                          scheme=g.scheme, solver=g.implicit_solver)
    return memory_error(est, lim.max_memory if lim is not None else None)


def _cross_checks(sec: dict[str, Any], build: bool = True) -> list[str]:
    errs = []
    f = sec.get("followers")
    if f is not None:
        errs += _check_followers(f)
        m = f.count
        if "observers" in sec:
            o = sec["observers"]
            for path, g in (("observers.target.alpha", o.target.alpha),
                            ("observers.target.beta", o.target.beta),
                            ("observers.leader.gamma", o.leader.gamma),
                            ("observers.leader.kappa", o.leader.kappa)):
                errs += _gain_errors(path, g, m)
        if "controller" in sec:
            errs += _check_controller(sec["controller"], m + 1)
        if "topology" in sec:
            errs += _check_topology(sec["topology"], m, build)
    if "integration" in sec:
        errs += _check_integration(sec["integration"])
        mt = sec.get("metrics")
        if mt is not None and mt.min_dwell != "auto" and mt.min_dwell >= sec["integration"].t_final:
            errs.append(f"metrics.min_dwell: {mt.min_dwell:g} s is not shorter than integration.t_final"
                        f" = {sec['integration'].t_final:g} s, so nothing could count as settled; "
                        "use a shorter dwell (or auto: 10 % of t_final)")
        errs += _check_precision_arch(sec["integration"])
    errs += _check_ensemble(sec.get("ensemble"))
    return errs


# ----------------------------------------------------------------------------- loading
def _read_yaml(path: str) -> Any:
    """A YAML file, read with the limits of :mod:`ti_encircle.safe_yaml`."""
    return read_yaml_file(path)


_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")
_KEY = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*|\[\d+\])*")


def _apply_override(raw: dict, key: str, value: Any, text: str) -> str | None:
    """Set ``raw[a][b][i]... = value``; returns an error message or None."""
    tokens = [(m.group(1), m.group(2)) for m in _TOKEN.finditer(key)]
    if not _KEY.fullmatch(key):
        return (f"{show(key, 40) if key else '<empty>'}: bad override path in {show(text, 50)}; use "
                "a.b.c=value or a.b[2]=value")
    node: Any = raw
    for depth, (name, idx) in enumerate(tokens):
        last = depth == len(tokens) - 1
        here = _path([n if n is not None else int(i) for n, i in tokens[: depth + 1]])
        if name is not None:
            if not isinstance(node, dict):
                return f"{here}: override {show(text, 50)} sets a key inside a {type(node).__name__}"
            if last:
                node[name] = copy.deepcopy(value)  # later overrides must not edit the caller's value
            else:
                node = node.setdefault(name, {} if tokens[depth + 1][0] is not None else [])
        else:
            i = int(idx)
            if not isinstance(node, list) or i >= len(node):
                return f"{here}: override {show(text, 50)}: no such list entry"
            if last:
                node[i] = copy.deepcopy(value)
            else:
                node = node[i]
    return None


def _parse_overrides(overrides) -> tuple[list[tuple[str, Any, str]], list[str]]:
    items, errs = [], []
    if isinstance(overrides, Mapping):
        check_structure(dict(overrides), "overrides")
        return [(k, v, f"{k}={show(v, 40)}") for k, v in overrides.items()], errs
    if isinstance(overrides, str):
        overrides = [overrides]
    for text in overrides:
        key, eq, val = str(text).partition("=")
        if not eq:
            errs.append(f"{key.strip()[:40] or '<override>'}: override {show(text, 50)} has no '='; use "
                        "a.b.c=value")
            continue
        where = f"{key.strip()}: override {show(text, 50)}"
        try:
            items.append((key.strip(), load_yaml_text(val, where) if val.strip() else None, text))
        except ConfigError as exc:
            errs += exc.errors
    return items, errs


def load_config(source: str | os.PathLike | Mapping[str, Any],
                overrides: Sequence[str] | Mapping[str, Any] = ()) -> ScenarioConfig:
    """Load, override, validate and cross-check a scenario configuration.

    Parameters
    ----------
    source : str, os.PathLike or mapping
        A YAML file path, or the configuration as a dict (not modified).
    overrides : sequence of str or mapping, optional
        ``"a.b.c=value"`` strings (value parsed as YAML, list entries as ``a.b[2]=...``) or a
        mapping ``{"a.b.c": value}``; applied before validation. Unknown keys are reported like any
        other unknown key.

    Returns
    -------
    ScenarioConfig
        Validated; ``topology.params`` resolved to the values actually used.

    Raises
    ------
    ConfigError
        With every problem found, each ``"yaml.path: message"``.
    """
    if isinstance(source, Mapping):
        check_structure(source, "<dict>")
        src, raw = "<dict>", copy.deepcopy(dict(source))
    else:
        src = os.fspath(source)
        raw = _read_yaml(src)
        if raw is None:
            raise ConfigError([f"{src}: the file is empty; a scenario needs at least leader, "
                               "followers and topology"], source=src)
    if not isinstance(raw, dict):
        raise ConfigError([f"<root>: expected a mapping of sections, got {type(raw).__name__}"],
                          source=src)
    items, errs = _parse_overrides(overrides)
    for key, value, text in items:
        e = _apply_override(raw, key, value, text)
        if e:
            errs.append(e)
    cfg = None
    try:
        cfg = ScenarioConfig.model_validate(raw)
        sections = {name: getattr(cfg, name) for name in ScenarioConfig.model_fields}
    except ValidationError as exc:
        errs += _translate(exc, ScenarioConfig)
        bad = {e["loc"][0] for e in exc.errors() if e["loc"]}
        sections = {}
        for name, info in ScenarioConfig.model_fields.items():
            if name in bad or (name not in raw and info.is_required()):
                continue
            cls = _models_in(info.annotation)[0]
            sections[name] = cls.model_validate(raw[name]) if name in raw else info.get_default(
                call_default_factory=True)
    mem = _memory_check(sections)
    errs += _cross_checks(sections, build=mem is None)
    if mem is not None:
        errs.append(mem)
    if items:  # say which errors an override caused
        keys = {_path([m.group(1) or int(m.group(2)) for m in _TOKEN.finditer(k)]): t
                for k, _, t in items}
        errs = [next((f"{e} (from override {show(t, 50)})" for k, t in keys.items()
                      if "override" not in e and (e.startswith(k + ":") or e.startswith(k + ".") or e.startswith(k + "["))),
                     e) for e in errs]
    if errs:
        raise ConfigError(errs, source=src)
    cfg._source = src
    return cfg


def validate_config(source: str | os.PathLike | Mapping[str, Any],
                    overrides: Sequence[str] | Mapping[str, Any] = ()) -> ScenarioConfig:
    """Same as :func:`load_config` (used by ``ti-encircle validate``).

    Parameters
    ----------
    source, overrides
        See :func:`load_config`.

    Returns
    -------
    ScenarioConfig
    """
    return load_config(source, overrides)
