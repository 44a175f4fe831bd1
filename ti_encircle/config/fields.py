"""Field types of the scenario schema: numbers without bools, bounded whole numbers, 2-vectors,
tagged unions that say which forms are valid, gains and pinning rules, and :class:`StrictModel`.

A union here is tagged by a test on the raw value (:func:`tagger`), so pydantic reports one error
("expected 'paper', a number > 0 or ...") instead of one per member it tried.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Annotated, Literal, Optional, Union

from pydantic import (AllowInfNan, BaseModel, BeforeValidator, ConfigDict, Discriminator, Field,
                      Tag, model_validator)
from pydantic_core import PydanticCustomError

from ..core.messages import number

__all__ = ["INT_LIMIT", "Num", "PosFloat", "NonNegFloat", "Int", "PosInt", "NonNegInt", "Vec2",
           "Box", "LevelGain", "AgentNum", "AgentPos", "FollowerVec", "Gain", "PinCount", "Pinned",
           "StrictModel", "GainLevels", "PinRule", "tagger", "tagged_union", "num_str", "is_num",
           "is_word", "is_list", "is_map"]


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


def tagger(**tests):
    """Callable discriminator: the first tag whose test accepts the raw value (tags start '~')."""
    def tag(v):
        for name, test in tests.items():
            if test(v):
                return "~" + name
        return None
    return tag


def num_str(v) -> bool:
    """A string that spells a number ("1e-3": YAML 1.1 and JSON-ish sources hand these over)."""
    return isinstance(v, str) and _NUM_STR.fullmatch(v.strip()) is not None


def is_num(v):
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) or num_str(v)


def is_word(v):
    return isinstance(v, str) and not num_str(v)


def is_list(v):
    return isinstance(v, (list, tuple))


def is_map(v):
    return isinstance(v, (Mapping, BaseModel))


def tagged_union(options: dict, tagger, what: str):
    """Tagged union (no pydantic 'try every member' errors); ``what`` describes the valid forms."""
    members = tuple(Annotated[t, Tag("~" + k)] for k, t in options.items())
    return Annotated[Union[members], Discriminator(tagger, custom_error_type="bad_form",
                                                   custom_error_message=f"expected {what}")]


LevelGain = tagged_union({"paper": Literal["paper"], "scalar": PosFloat, "list": list[PosFloat]},
                         tagger(paper=is_word, scalar=is_num, list=is_list),
                         "'paper', a number > 0 or a list of one number > 0 per follower")
AgentNum = tagged_union({"scalar": Num, "list": list[Num]}, tagger(scalar=is_num, list=is_list),
                        "a number or a list of one number per agent (leader first)")
AgentPos = tagged_union({"scalar": PosFloat, "list": list[PosFloat]},
                        tagger(scalar=is_num, list=is_list),
                        "a number > 0 or a list of one number > 0 per agent (leader first)")
FollowerVec = tagged_union({"one": Vec2, "each": list[Vec2]},
                           tagger(each=lambda v: is_list(v) and len(v) > 0 and is_list(v[0]),
                                   one=is_list),
                           "[x, y] for every follower or a list of one [x, y] per follower")


class StrictModel(BaseModel):
    """A pydantic model that refuses unknown keys (every section, and sweep experiments), and
    refuses changes after validation.

    A configuration is checked as a whole (cross-field checks, the memory estimate), so setting one
    field of a loaded one (``cfg.integration.dt = float("nan")``, ``cfg.followers.count = 10**7``)
    would bypass every check: it raises :class:`~ti_encircle.errors.ConfigError`, pointing at
    :meth:`ScenarioConfig.replace`, which validates the changed configuration again.
    """

    model_config = ConfigDict(extra="forbid")

    def __setattr__(self, name, value):
        if name in type(self).model_fields:
            from ..errors import ConfigError

            raise ConfigError([f"{type(self).__name__}.{name}: a validated configuration cannot be "
                               "changed in place (that would bypass its checks and the memory "
                               "estimate); make a changed copy with cfg.replace({'section.key': "
                               "value}), which validates it again, or load_config(source, "
                               "overrides)"])
        super().__setattr__(name, value)


def set_validated(model: BaseModel, name: str, value) -> None:
    """Set a field while a model is being validated (a resolved value; never after)."""
    BaseModel.__setattr__(model, name, value)


class GainLevels(StrictModel):
    """One gain per level of (9)/(16): p, v, a."""

    p: LevelGain
    v: LevelGain
    a: LevelGain


Gain = tagged_union({"paper": Literal["paper"], "scalar": PosFloat, "list": list[PosFloat],
                     "levels": GainLevels},
                    tagger(paper=is_word, scalar=is_num, list=is_list, levels=is_map),
                    "'paper', a number > 0, a list of one number > 0 per follower, or {p:, v:, a:}")


PinCount = tagged_union({"sqrt": Literal["sqrt"], "count": NonNegInt},
                        tagger(sqrt=lambda v: v == "sqrt",
                                count=lambda v: not isinstance(v, str) or num_str(v)),
                        "a whole number >= 0 or sqrt (round(sqrt(M)))")


class PinRule(StrictModel):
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


Pinned = tagged_union({"list": list[Int], "rule": PinRule}, tagger(list=is_list, rule=is_map),
                      "a list of follower numbers or one of {first: k}, {evenly_spaced: k}, "
                      "{highest_degree: k} (k a count or sqrt)")
