"""The time limit: a run estimated (:mod:`.estimate`) above it is refused before it runs.

The limit in force (:func:`time_limit`) is ``--max-hours`` on the command line
(:func:`limit_override`), else ``limits.max_hours`` of the configuration, else the environment
variable ``TI_ENCIRCLE_MAX_HOURS``, else :data:`DEFAULT_MAX_HOURS`. :func:`check_time` estimates
a run and raises :class:`~ti_encircle.errors.ConfigError` above it, with a message that names the
key to change, the estimate, the limit and how to raise it (:func:`time_error`).
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator

from .estimate import TimeEstimate, estimate_time, format_duration

__all__ = ["DEFAULT_MAX_HOURS", "ENV_MAX_HOURS", "ANNOUNCE_AFTER_S", "parse_hours",
           "limit_override", "time_limit", "time_error", "config_hours", "check_time"]

#: The longest a run may be estimated to take without ``--max-hours`` / ``limits.max_hours``.
DEFAULT_MAX_HOURS = 24.0
#: Environment variable that sets the limit (hours) where neither the CLI nor the config does.
ENV_MAX_HOURS = "TI_ENCIRCLE_MAX_HOURS"
#: ``run`` and ``sweep`` print the estimate before a run estimated to take longer (s).
ANNOUNCE_AFTER_S = 60.0

_override: list[float] = []


def parse_hours(value) -> float:
    """Hours from a number (``"0.5"``, ``2``) or ``"90min"``, ``"2h"``, ``"3d"``, ``"45s"``.

    Raises
    ------
    ValueError
        Not a duration, or not finite and > 0.
    """
    if isinstance(value, bool):
        raise ValueError("expected a number of hours such as 2 or 90min, got a boolean")
    if isinstance(value, (int, float)):
        x = float(value)
    else:
        text = str(value).strip().lower()
        scale = 1.0
        for unit, f in (("min", 1 / 60), ("h", 1.0), ("d", 24.0), ("s", 1 / 3600)):
            if text.endswith(unit):
                text, scale = text[: -len(unit)].strip(), f
                break
        try:
            x = float(text) * scale
        except ValueError:
            raise ValueError(f"expected a number of hours such as 2, 0.5 or 90min, got "
                             f"{str(value)[:40]!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"a time limit must be a finite number of hours > 0, got {str(value)[:40]!r}")
    return x


@contextlib.contextmanager
def limit_override(hours: float | None) -> Iterator[None]:
    """Within the block, runs may be estimated up to ``hours`` (the CLI's ``--max-hours``); it
    wins over ``limits.max_hours`` and the environment. ``None``: no change."""
    if hours is None:
        yield
        return
    _override.append(float(hours))
    try:
        yield
    finally:
        _override.pop()


def time_limit(config_hours: float | None = None) -> tuple[float, str]:
    """The limit in force (hours) and where it comes from.

    Raises
    ------
    ConfigError
        ``TI_ENCIRCLE_MAX_HOURS`` is set to something that is not a number of hours.
    """
    if _override:
        return _override[-1], "--max-hours"
    if config_hours is not None:
        return float(config_hours), "limits.max_hours"
    env = os.environ.get(ENV_MAX_HOURS)
    if env not in (None, ""):
        from ..errors import ConfigError

        try:
            return parse_hours(env), ENV_MAX_HOURS
        except ValueError as exc:
            raise ConfigError([f"{ENV_MAX_HOURS}: {exc}"]) from None
    return DEFAULT_MAX_HOURS, "the default"


def time_error(est: TimeEstimate, config_hours: float | None = None, what: str = "this run") -> str | None:
    """The message refusing ``est`` under the limit in force, or None when it fits.

    It starts with the key to change and names the estimate, the limit and how to raise it.
    """
    hours, origin = time_limit(config_hours)
    if est.total <= hours * 3600.0:
        return None
    if est.batch > 1:
        key = "ensemble.size"
    elif est.parts["run"] >= 0.5 * est.total:
        key = "integration.dt"
    elif est.parts["recording"] + est.parts["output"] >= 0.5 * est.total:
        key = "integration.record_interval"
    else:
        key = "followers.count"
    todo = ("a larger integration.dt, a shorter integration.t_final, fewer followers"
            + (" or a smaller ensemble.size" if est.batch > 1 else "")
            + (" or a larger integration.record_interval" if key == "integration.record_interval" else ""))
    return (f"{key}: {what} is estimated to take {format_duration(est.total)} "
            f"({est.n_steps:,} steps of {est.n_agents:,} agents"
            + (f" x {est.batch:,} members" if est.batch > 1 else "") +
            f"; {est.describe()}), more than the limit of {format_duration(hours * 3600.0)} "
            f"({origin}); use {todo}, or raise the limit deliberately with --max-hours H "
            f"(limits.max_hours in the config, or the environment variable {ENV_MAX_HOURS})")


def config_hours(cfg) -> float | None:
    """``limits.max_hours`` of a configuration (None: not set)."""
    lim = getattr(cfg, "limits", None)
    return getattr(lim, "max_hours", None) if lim is not None else None


def check_time(cfg, topology=None, scheme: str | None = None, **kw) -> TimeEstimate:
    """Estimate a run and raise :class:`~ti_encircle.errors.ConfigError` above the limit.

    Returns
    -------
    TimeEstimate
    """
    from ..errors import ConfigError

    est = estimate_time(cfg, topology, scheme, **kw)
    err = time_error(est, config_hours(cfg))
    if err:
        raise ConfigError([err], source=getattr(cfg, "_source", None))
    return est

