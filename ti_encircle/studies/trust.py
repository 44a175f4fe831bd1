"""Which rows of a sweep's ``results.json`` a resumed sweep may keep.

A sweep resumes from ``results.json``. That file may have been edited by hand, truncated by a full
disk or deleted. :func:`read_results` reads it and says what it found (missing, unreadable,
``rows`` not a list); an unreadable file is kept aside as ``results.json.bad`` before the sweep
writes a new one. :func:`trusted_rows` keeps only the rows it can trust and names the others,
which the sweep then runs again:

- the row is a mapping whose ``case_key`` is one of the experiment's cases, given once;
- its digest matches the one written with it (``row_digests`` of ``results.json``: SHA-256 of the
  row as canonical JSON, ``case_index`` left out) -- a row edited by hand no longer matches, and a
  row without a digest (the digests deleted, or a row added) is not trusted either;
- a finished row (``status: ok``) holds its swept values and seed as the case has them, the
  counts of :data:`REQUIRED_NUMBERS` as finite numbers and the metrics of
  :data:`NUMBER_OR_NULL` as numbers or null (null: not finite when written, e.g. λmin(H) of a
  run whose every follower dropped out, or never settled); no other value is a string unless it
  is one of :data:`STRING_KEYS` (or under :data:`STRING_PREFIXES`), and no value is NaN or infinite;
- with ``keep: timeseries``, its file is ``timeseries/<case_key>.npz`` inside the folder (no other
  path is followed) and has the SHA-256 written in the row (``timeseries_sha256``): a truncated,
  replaced or deleted file is named and its case runs again.

A row that cannot be trusted is never a crash: whatever it holds, it is named and rerun.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .cases import canonical

__all__ = ["REQUIRED_NUMBERS", "STRING_KEYS", "row_digest", "row_digests", "read_results",
           "trusted_rows", "file_digest", "timeseries_problem"]

#: Entries a finished row must hold as finite numbers.
REQUIRED_NUMBERS = ("n_followers", "settle_tol", "wall_time.total_s")
#: Metrics that are a number or null (settling times: never settled; the others: not finite when
#: the row was written, e.g. λmin(H) with every follower dropped out).
NUMBER_OR_NULL = ("settling_time.target_observer", "settling_time.leader_observer",
                  "lambda_min_H", "lambda_max_H", "T1_max", "T2_max", "final.distance_error_max")
#: Where a kept time series may be, relative to the folder; the row's SHA-256 of the file.
TIMESERIES_KEY, TIMESERIES_DIGEST = "timeseries", "timeseries_sha256"
#: Row entries that are strings.
STRING_KEYS = ("case_key", "status", "error", "backend", "scheme", "topology.kind",
               "summary.topology.kind", "implicit.solver", "scheme_choice.requested",
               "scheme_choice.scheme", "scheme_choice.reason", "scheme_choice.meaning",
               "scheme_choice.label", "unsettled", "timeseries",
               "timeseries_sha256",
               # issue 28: whether each bound applies, and why (ti_encircle.problem.bound_checks)
               "bounds.T1_max.reason", "bounds.T1_max.input", "bounds.T2_max.reason",
               "bounds.T2_max.input")


#: Row entries under these prefixes may be strings (the communication report names its models;
#: the exchange its trigger, the slots their rule, the collisions the filter's method).
STRING_PREFIXES = ("communication.", "exchange.", "slots.", "collisions.", "feasibility.", "control.")


def file_digest(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes, read in pieces."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def timeseries_problem(row: Mapping, folder: Path, ts_dir: str) -> str | None:
    """What is wrong with a finished row's kept time series (None: its file is there, intact)."""
    key = row.get("case_key")
    want = f"{ts_dir}/{key}.npz"
    rel = row.get(TIMESERIES_KEY)
    if rel != want:  # only the case's own file, inside the folder, is ever read
        return (f"its time series is {'not named' if rel is None else repr(str(rel)[:60])}, not "
                f"{want}")
    path = folder / ts_dir / f"{key}.npz"
    if not path.is_file() or path.is_symlink():
        return f"its time series {want} is missing (or not a plain file)"
    digest = row.get(TIMESERIES_DIGEST)
    if not isinstance(digest, str):
        return f"its time series {want} has no digest ({TIMESERIES_DIGEST})"
    try:
        if file_digest(path) != digest:
            return f"its time series {want} does not match its digest (truncated or replaced)"
    except OSError as exc:
        return f"its time series {want} is unreadable ({exc.strerror or exc})"
    return None


def row_digest(row: Mapping[str, Any]) -> str:
    """SHA-256 (16 hex) of a row as canonical JSON, without ``case_index`` (set on every resume)."""
    return hashlib.sha256(canonical({k: v for k, v in row.items() if k != "case_index"})).hexdigest()[:16]


def row_digests(rows: Sequence[Mapping[str, Any]]) -> dict[str, str]:
    """``{case_key: digest}`` of the rows, as written into ``results.json``."""
    return {str(r["case_key"]): row_digest(r) for r in rows}


def read_results(path: Path, manifest_found: bool) -> tuple[list, dict | None, list[str]]:
    """The rows and digests of ``results.json``, and what was wrong with the file.

    Parameters
    ----------
    path : pathlib.Path
        ``results.json`` of the sweep's directory.
    manifest_found : bool
        The directory holds this experiment's manifest (so ``results.json`` was written too).

    Returns
    -------
    rows : list
        As found (unchecked: see :func:`trusted_rows`).
    digests : dict or None
        ``row_digests`` (None when the file had none).
    warnings : list of str
    """
    if not path.exists():
        if manifest_found:
            return [], None, [f"{path} is missing (deleted?): no finished case is known, so every "
                              "case runs again"]
        return [], None, []
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:
        bad = path.with_name(path.name + ".bad")
        try:
            os.replace(path, bad)
            kept = f"; the file is kept as {bad.name}"
        except OSError:
            kept = ""
        why = ("not valid JSON (truncated?)" if isinstance(exc, (ValueError, RecursionError))
               else f"unreadable ({exc})")
        return [], None, [f"{path} is {why}{kept}: no finished case is known, so every case runs "
                          "again"]
    if not isinstance(data, dict):
        return [], None, [f"{path}: expected a JSON object with rows, got {type(data).__name__}; "
                          "every case runs again"]
    rows = data.get("rows")
    if not isinstance(rows, list):
        return [], None, [f"{path}: 'rows' is {type(rows).__name__}, not a list; every case runs "
                          "again"]
    digests = data.get("row_digests")
    warns = []
    if digests is not None and not isinstance(digests, dict):
        warns.append(f"{path}: 'row_digests' is not a mapping; the rows are checked by their "
                     "contents alone")
        digests = None
    return rows, digests, warns


def _finite_everywhere(v, depth: int = 0) -> bool:
    if isinstance(v, float):
        return math.isfinite(v)
    if depth > 8:
        return False
    if isinstance(v, list):
        return all(_finite_everywhere(x, depth + 1) for x in v)
    return True


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _problem(row: Mapping, case, swept: Sequence[str]) -> str | None:
    if row.get("status") not in ("ok", "failed"):
        return f"status is {str(row.get('status'))[:20]!r}, not 'ok' or 'failed'"
    if row["status"] == "failed":
        return None  # failed rows run again anyway
    for k in swept:
        if k in row and row[k] != case.values.get(k):
            return f"{k} is {str(row[k])[:30]}, the case has {str(case.values.get(k))[:30]}"
    if row.get("seed") != case.seed:
        return f"seed is {str(row.get('seed'))[:20]}, the case has {case.seed}"
    for k in REQUIRED_NUMBERS:
        if not _is_number(row.get(k)):
            return f"{k} is {'missing' if k not in row else repr(row[k])[:30]}, not a finite number"
    for k in NUMBER_OR_NULL:
        if k not in row or not (row[k] is None or _is_number(row[k])):
            return f"{k} is {'missing' if k not in row else repr(row[k])[:30]}, not a number or null"
    for k, v in row.items():
        if not _finite_everywhere(v):
            return f"{str(k)[:40]} is not a finite number (NaN or infinity)"
        if isinstance(v, str) and k not in STRING_KEYS and k not in swept and not str(k).startswith(
                STRING_PREFIXES):
            return f"{k} is the string {v[:30]!r}, not a number"
        if isinstance(v, (dict,)):
            return f"{k} is a mapping, not a value"
    return None


def trusted_rows(rows: list, digests: Mapping[str, str] | None, cases: Mapping[str, Any],
                 swept: Sequence[str], folder: Path | None = None,
                 ts_dir: str | None = None) -> tuple[list[dict], list[str]]:
    """The rows a resumed sweep keeps, and a warning for each one it does not.

    Parameters
    ----------
    rows : list
        From :func:`read_results`.
    digests : mapping or None
        ``row_digests`` from the same file.
    cases : mapping of str to SweepCase
        The experiment's cases by ``case_key``.
    swept : sequence of str
        The swept keys.
    folder, ts_dir : Path and str, optional
        With ``keep: timeseries``: the sweep's folder and its time-series folder; a finished row
        is kept only with its file intact (:func:`timeseries_problem`).

    Returns
    -------
    kept : list of dict
    warnings : list of str
        One per row left out: which row (its position and case), what was wrong, that it reruns.
    """
    kept: dict[str, dict] = {}
    warns: list[str] = []
    for n, row in enumerate(rows):
        where = f"results.json rows[{n}]"
        if not isinstance(row, dict):
            warns.append(f"{where} is {type(row).__name__}, not a row; ignored")
            continue
        key = row.get("case_key")
        if not isinstance(key, str):
            warns.append(f"{where}: case_key is {type(key).__name__}, not a case key; ignored "
                         "(its case, if any, runs again)")
            continue
        if key not in cases:
            continue  # a case the experiment no longer has (the manifest matched): drop quietly
        label = cases[key].label
        if key in kept:
            warns.append(f"{where} ({label}): the case has two rows; both are dropped and it "
                         "runs again")
            kept[key] = None  # type: ignore[assignment]
            continue
        try:
            why = _untrusted(row, key, digests, cases[key], swept, folder, ts_dir)
        except (TypeError, ValueError, KeyError, AttributeError, RecursionError) as exc:
            why = f"unreadable ({type(exc).__name__})"
        if why:
            warns.append(f"{where} ({label}): {why}; it runs again")
            kept[key] = None  # type: ignore[assignment]
            continue
        kept[key] = row
    return [r for r in kept.values() if r is not None], warns


def _untrusted(row: dict, key: str, digests, case, swept, folder, ts_dir) -> str | None:
    """Why a row is not kept (None: kept)."""
    if digests is None or key not in digests:
        return "it has no digest (row_digests), so it cannot be checked"
    try:
        mine = row_digest(row)
    except ValueError:
        return "it holds a value that is not strict JSON (NaN or infinity)"
    if digests[key] != mine:
        return "edited after it was written (its digest does not match)"
    why = _problem(row, case, swept)
    if why is None and folder is not None and ts_dir is not None and row.get("status") == "ok":
        why = timeseries_problem(row, folder, ts_dir)
    return why
