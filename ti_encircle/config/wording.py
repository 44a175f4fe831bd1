"""The pydantic errors reworded: ``"yaml.path: what was wrong, what to do"``.

:func:`translate_errors` turns a :class:`pydantic.ValidationError` into messages that name the
YAML path, quote the value (bounded, :func:`ti_encircle.core.messages.show`), list the valid keys or
values and suggest the closest key for a misspelt one.
"""

from __future__ import annotations

import difflib
import re
import typing
from collections.abc import Sequence

from pydantic import BaseModel, ValidationError

from ..core.messages import show
from ..topology import KINDS
from .fields import GainLevels

__all__ = ["translate_errors", "yaml_path", "models_in"]


def models_in(tp) -> list[type[BaseModel]]:
    """The pydantic models in a type annotation (through unions and Annotated), outermost first."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    return [m for a in typing.get_args(tp) for m in models_in(a)]


def _model_at(root: type[BaseModel], keys: Sequence[str],
              tags: Sequence[str] = ()) -> type[BaseModel] | None:
    cls = root
    for k in keys:
        nxt = [m for m in models_in(cls.model_fields[k].annotation)] if k in cls.model_fields else []
        if not nxt:
            return None
        # a union of models tagged by the model's name (``safety``: "~CbfSafetyConfig")
        named = [m for m in nxt if "~" + m.__name__ in tags]
        cls = named[0] if named else nxt[0]
    return cls


def yaml_path(loc: Sequence, prefix: str = "") -> str:
    """A pydantic error location as a YAML path, ``followers.p0[2]`` (union tags '~' left out)."""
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
    "topology": f"give the topology section with kind (one of {', '.join(KINDS)})",
    "topology.kind": f"give one of {', '.join(KINDS)}",
    "followers.init.distribution": "give uniform_box, uniform_disk, normal or jittered_grid",
}


def _message(err: dict, root: type[BaseModel], prefix: str) -> str:
    """Reword one pydantic error as 'path: what was wrong, what to do'."""
    typ, loc, val, ctx = err["type"], tuple(err["loc"]), err.get("input"), err.get("ctx") or {}
    keys = [x for x in loc if isinstance(x, str) and not x.startswith("~")]
    path = yaml_path(loc, prefix)
    vec2 = bool({"p0", "v0", "a0", "center", "constant", "amplitude", "phase", "u"} & set(keys[-1:])) and (
        typ == "list_type" or 2 in (ctx.get("min_length"), ctx.get("max_length")))
    if typ == "extra_forbidden":
        cls = _model_at(root, keys[:-1], [x for x in loc if str(x).startswith("~")])
        msg = f"unknown key (valid keys: {_valid_keys(cls)})"
        close = difflib.get_close_matches(keys[-1], list(cls.model_fields) if cls else [], n=1)
        return f"{path}: {msg}" + (f"; did you mean {close[0]!r}?" if close else "")
    if typ == "missing":
        hint = _MISSING_HINT.get(yaml_path(loc))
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
    if typ == "too_short" and keys[-1:] == ["piecewise"]:
        return f"{path}: give at least one knot, e.g. [{{t: 0.0, u: [0.1, 0.0]}}]"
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


def translate_errors(exc: ValidationError, root: type[BaseModel], prefix: str = "") -> list[str]:
    """Every error of ``exc`` as ``"yaml.path: what was wrong, what to do"``.

    Parameters
    ----------
    exc : pydantic.ValidationError
        From ``root.model_validate``.
    root : type of pydantic.BaseModel
        The model validated (names the valid keys of unknown-key errors).
    prefix : str
        Path of ``root`` in the document, e.g. ``"topology.params"``.

    Returns
    -------
    list of str
    """
    return [_message(e, root, prefix) for e in exc.errors(include_url=False)]
