"""Studies of many runs: the core ``ti-encircle sweep``, ``compare`` and ``bench`` share, and the
results of a sweep as tables.

- :mod:`~ti_encircle.studies.cases` -- case keys and every case validated before the first runs;
- :mod:`~ti_encircle.studies.runner` -- the cases on an executor (in process or Dask), going on
  or stopping at a failure, skipping finished keys;
- :mod:`~ti_encircle.studies.resume` -- a resumable study's folder, one row per case written
  atomically;
- :mod:`~ti_encircle.studies.rows` -- one flattened metric row, the same names in every study;
- :mod:`~ti_encircle.studies.tabulate` -- CSV text, median/min/max, the "never" formatter;
- :func:`load_results` -- a sweep folder's ``results.json`` as a ``pandas.DataFrame``;
- :func:`load_case_timeseries` -- the arrays a sweep kept for one case (``keep: timeseries``).

Needs the optional extra ``tables`` (pandas) for the DataFrame.
"""

__all__ = ["load_results", "load_case_timeseries"]


def __getattr__(name: str):  # lazy: importing a module of the core does not load the readers
    if name in __all__:
        from . import loading

        return getattr(loading, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
