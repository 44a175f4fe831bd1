"""Studies of many runs: the results of a sweep as tables.

- :func:`load_results` -- a sweep folder's ``results.json`` as a ``pandas.DataFrame``;
- :func:`load_case_timeseries` -- the arrays a sweep kept for one case (``keep: timeseries``).

Needs the optional extra ``tables`` (pandas) for the DataFrame.
"""

from .loading import load_case_timeseries, load_results

__all__ = ["load_results", "load_case_timeseries"]
