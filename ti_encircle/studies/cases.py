"""Many runs of one study: their keys, and every case validated before the first runs.

- :func:`case_key` -- the hash of a resolved configuration (what runs, not where it writes);
- :func:`experiment_key` -- the hash of a study's case keys in order;
- :func:`validate_cases` -- build every case's configuration, collecting every problem at once,
  each said once with the cases it concerns (or "every case");
- :func:`duplicate_lines` -- cases whose resolved configuration is another's.

``ti-encircle sweep`` and ``compare`` expand their cases differently (axes or a list times seeds;
topologies times seeds) and hand the builders to :func:`validate_cases`.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from ..errors import ConfigError

__all__ = ["canonical", "case_key", "experiment_key", "validate_cases", "problem_lines",
           "duplicate_lines"]


def canonical(obj) -> bytes:
    """``obj`` as canonical JSON bytes (sorted keys, no spaces, no NaN)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


#: Configuration keys added after studies were recorded, left out of :func:`case_key` at their
#: default so that those studies' keys (and their resumes) are unchanged: (section, key, default).
NEW_DEFAULTS = (("controller", "leader_feedforward", False),  # issue 28
                ("controller", "law", "song2022"), ("controller", "linear", None),  # issue 30
                ("vehicle", "max_accel", None))


def case_key(cfg) -> str:
    """Hash of a resolved configuration: SHA-256 of ``to_dict()`` as canonical JSON (16 hex).

    The ``output`` and ``limits`` sections are left out: they say where ``ti-encircle run`` writes
    and how much memory it may plan, not what runs; so are the keys of :data:`NEW_DEFAULTS` at
    their default.
    """
    d = cfg.to_dict()
    d.pop("output", None)
    d.pop("limits", None)
    for section, key, default in NEW_DEFAULTS:  # keys of the studies recorded before them
        sec = d.get(section) or {}
        if sec.get(key, default) == default:
            sec.pop(key, None)
    return hashlib.sha256(canonical(d)).hexdigest()[:16]


def experiment_key(keys: Sequence[str]) -> str:
    """Hash of a study: SHA-256 of its cases' keys in order (16 hex)."""
    return hashlib.sha256(canonical(list(keys))).hexdigest()[:16]


def validate_cases(builders: Iterable[tuple[str, Callable[[], Any]]]) -> tuple[list, dict[str, list[str]], int]:
    """Call every builder, keeping what each returns and every ConfigError's problems.

    Parameters
    ----------
    builders : iterable of (label, callable)
        ``callable()`` returns the case (e.g. its validated configuration) or raises ConfigError.

    Returns
    -------
    built : list of (label, value)
        The cases that validated, in order.
    problems : dict
        Each problem (a line of a ConfigError) -> the labels of the cases it concerns, in order.
    n : int
        How many cases there were.
    """
    built, problems, n = [], {}, 0
    for label, build in builders:
        n += 1
        try:
            built.append((label, build()))
        except ConfigError as exc:
            for e in exc.errors:
                problems.setdefault(e, []).append(label)
    return built, problems, n


def problem_lines(problems: dict[str, list[str]], n: int, every: str = "every case: ",
                  sep: str = "; ", shown: int = 4) -> list[str]:
    """One line per problem: ``every`` + it where it concerns all ``n`` > 1 cases, else the first
    ``shown`` labels (joined by ``sep``, the rest counted) before it."""
    lines = []
    for e, where in problems.items():
        if len(where) == n and n > 1:
            lines.append(f"{every}{e}")
        else:
            more = f"{sep}... ({len(where) - shown} more)" if len(where) > shown else ""
            lines.append(f"{sep.join(where[:shown])}{more}: {e}")
    return lines


def duplicate_lines(labelled_keys: Iterable[tuple[str, str]]) -> list[str]:
    """``label: the same resolved configuration as label0`` for each repeated key."""
    first: dict[str, str] = {}
    lines = []
    for label, key in labelled_keys:
        if key in first:
            lines.append(f"{label}: the same resolved configuration as {first[key]}")
        first.setdefault(key, label)
    return lines
