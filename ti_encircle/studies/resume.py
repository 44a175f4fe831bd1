"""A resumable study's folder: its own files, a manifest naming the study, one row per case.

:func:`prepare_folder` checks that an output folder is empty, or holds this study's results (the
manifest's ``experiment_key``), and returns the rows found there for the caller to check
(:mod:`ti_encircle.studies.trust`); ``force`` removes the study's own files, and only those.
:func:`persist_rows` rewrites the rows (JSON with digests, and CSV) atomically after each case, so
an interrupt loses at most the case in flight and a rerun skips the finished case keys.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path

from ..errors import ConfigError
from ..results.files import atomic_write_bytes, write_json
from .tabulate import columns, csv_text

__all__ = ["MANIFEST", "RESULTS_JSON", "RESULTS_CSV", "RESULTS_MD", "TIMESERIES_DIR", "read_json",
           "prepare_folder", "persist_rows"]

#: The files of a sweep's folder: its manifest (the experiment and its key), the rows as JSON
#: (with their digests), CSV and Markdown, and the folder of kept time series (``<case_key>.npz``).
MANIFEST = "sweep.json"
RESULTS_JSON = "results.json"
RESULTS_CSV = "results.csv"
RESULTS_MD = "results.md"
TIMESERIES_DIR = "timeseries"


def read_json(path: Path):
    """The JSON in ``path``, or None where it is missing or unreadable."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def prepare_folder(out: Path, key: str, force: bool, manifest: str, own: Iterable[str],
                   results_json: str, own_dir: str | None = None) -> tuple[list, dict | None, list[str]]:
    """Check ``out`` for the study ``key``; return the rows found, their digests and warnings.

    Parameters
    ----------
    out : Path
    key : str
        The study's key (:func:`ti_encircle.studies.experiment_key`).
    force : bool
        Remove the study's own files (``own``, the ``.npz`` in ``own_dir``, temporary files) and
        start over.
    manifest, results_json : str
        File names of the manifest and the rows.
    own : iterable of str
        The file names the study writes.

    Raises
    ------
    ConfigError
        ``out`` holds another study or other files (and not ``force``), or is not a folder.
    """
    if not out.exists():
        return [], None, []
    if not out.is_dir():
        raise ConfigError([f"--out: {out} exists and is not a directory"])
    entries = [p for p in out.iterdir() if not p.name.startswith(".")]
    found = read_json(out / manifest) if (out / manifest).exists() else None
    own = set(own)
    if force:
        for p in entries:
            if p.name in own and p.is_file():
                p.unlink()
        if own_dir is not None and (out / own_dir).is_dir():  # e.g. the kept time series, ours alone
            for p in (out / own_dir).iterdir():
                if p.is_file() and p.suffix in (".npz", ".tmp"):
                    p.unlink()
        for p in out.iterdir():  # temporary files an interrupted write left behind
            if p.name.startswith(".") and p.name.endswith(".tmp") and p.is_file():
                p.unlink()
        return [], None, []
    if not entries:
        return [], None, []
    if not isinstance(found, dict) or "experiment_key" not in found:
        raise ConfigError([f"--out: {out} is not empty and holds no sweep manifest ({manifest}); "
                           "choose another directory, or add --force to write there (only the "
                           "sweep's own files are replaced)"])
    if found["experiment_key"] != key:
        raise ConfigError([f"--out: {out} holds the results of a different experiment "
                           f"({found.get('experiment_file', '?')}, key "
                           f"{found['experiment_key']}; this one is {key}); choose another "
                           "directory, or add --force to discard those results and start over"])
    from .trust import read_results

    return read_results(out / results_json, manifest_found=True)


def persist_rows(out: Path, key: str, rows: Sequence[dict], results_json: str, results_csv: str) -> None:
    """Rewrite the rows (in ``case_index`` order) as JSON, with their digests, and as CSV."""
    from .trust import row_digests

    rows = sorted(rows, key=lambda r: r["case_index"])
    write_json(out / results_json, {"experiment_key": key, "n_rows": len(rows),
                                    "columns": columns(rows), "rows": rows,
                                    "row_digests": row_digests(rows)})
    atomic_write_bytes(out / results_csv, csv_text(rows).encode())
