"""Loading a scenario: strict YAML reading, dotted overrides, validation and the cross checks,
every problem gathered into one :class:`~ti_encircle.errors.ConfigError`."""

from __future__ import annotations

import copy
import os
import re
from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import ValidationError

from ..errors import ConfigError
from ..core.messages import show
from .checks import cross_checks, memory_check
from .safe_yaml import check_structure, load_yaml_text, read_yaml_file
from .schema import ScenarioSections
from .wording import models_in, translate_errors, yaml_path

__all__ = ["read_yaml", "load_config", "validate_config", "parse_overrides"]



class ScenarioConfig(ScenarioSections):
    """A whole scenario. Build it with :func:`load_config`, which also runs the cross checks;
    :meth:`replace` makes a changed copy, checked again the same way."""

    def replace(self, overrides=(), **sections) -> "ScenarioConfig":
        """A copy with some values changed, validated again as a whole (every check and the
        memory estimate, as :func:`~ti_encircle.config.load_config`).

        Parameters
        ----------
        overrides : mapping or sequence of str
            ``{"integration.dt": 1e-3}`` or ``["integration.dt=1e-3"]``.
        **sections
            Whole sections, ``replace(integration={...})`` (merged into the overrides).

        Returns
        -------
        ScenarioConfig

        Raises
        ------
        ConfigError
            With every problem of the changed configuration.
        """
        from collections.abc import Mapping

        items = dict(overrides) if isinstance(overrides, Mapping) else None
        if items is None:
            new = load_config({**self.to_dict(), **sections}, list(overrides))
        else:
            new = load_config({**self.to_dict(), **sections}, items)
        new._source = self._source
        return new


def read_yaml(path: str | os.PathLike) -> Any:
    """A YAML file (scenario or experiment), read with the limits of
    :mod:`ti_encircle.config.safe_yaml`.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    object
        The document (None for an empty file).

    Raises
    ------
    ConfigError
        Unreadable, not UTF-8, too large or too deep, alias bombs, duplicate keys.
    """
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
        here = yaml_path([n if n is not None else int(i) for n, i in tokens[: depth + 1]])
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
    """``(key, value, text)`` of each override (values parsed as YAML), and the errors found."""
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


def parse_overrides(overrides: Sequence[str] | Mapping[str, Any]) -> dict[str, Any]:
    """``--set`` overrides as a mapping ``{"a.b.c": value}`` (values parsed as YAML).

    Raises
    ------
    ConfigError
        Every override without ``=`` or whose value is not readable YAML.
    """
    items, errs = _parse_overrides(overrides)
    if errs:
        raise ConfigError(errs, source="--set")
    return {key: value for key, value, _ in items}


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
        Validated; ``topology.params`` as given (the values a graph is built with:
        ``cfg.topology.resolved_params(M)``, also in ``cfg.to_dict()``).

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
        raw = read_yaml(src)
        if raw is None:
            raise ConfigError([f"{src}: the file is empty; a scenario needs at least leader, "
                               "followers and topology"], source=src)
    if not isinstance(raw, dict):
        raise ConfigError([f"<root>: expected a mapping of sections, got {type(raw).__name__}"],
                          source=src)
    if "base" in raw and ("axes" in raw or "cases" in raw):
        raise ConfigError([f"<root>: this is an experiment (base plus {'axes' if 'axes' in raw else 'cases'}), "
                           "not a scenario; run it with `ti-encircle sweep` (or ti_encircle.sweep() "
                           "from Python)"], source=src)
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
        errs += translate_errors(exc, ScenarioConfig)
        bad = {e["loc"][0] for e in exc.errors() if e["loc"]}
        sections = {}
        for name, info in ScenarioConfig.model_fields.items():
            if name in bad or (name not in raw and info.is_required()):
                continue
            if name not in raw:
                sections[name] = info.get_default(call_default_factory=True)
            elif raw[name] is None:  # an optional section set to null: absent
                sections[name] = None
            else:
                try:
                    sections[name] = models_in(info.annotation)[0].model_validate(raw[name])
                except ValidationError:  # reported above, under its own path
                    continue
    mem = memory_check(sections)
    errs += cross_checks(sections, build=mem is None)
    if mem is not None:
        errs.append(mem)
    if items:  # say which errors an override caused
        keys = {yaml_path([m.group(1) or int(m.group(2)) for m in _TOKEN.finditer(k)]): t
                for k, _, t in items}
        errs = [next((f"{e} (from override {show(t, 50)})" for k, t in keys.items()
                      if "override" not in e and e.startswith((k + ":", k + ".", k + "["))),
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
