"""Exception types raised by ti_encircle.

Every error a user can cause carries a message that says what was wrong, where (a YAML path, a time
step, an agent) and what to do. The CLI turns :class:`TiEncircleError` into exit code 2.
"""

from __future__ import annotations

from collections.abc import Iterable


class TiEncircleError(Exception):
    """Base class of all errors ti_encircle raises on purpose."""


class ConfigError(TiEncircleError, ValueError):
    """An invalid scenario or experiment configuration.

    Parameters
    ----------
    errors : iterable of str
        One message per problem (control characters escaped, :func:`ti_encircle.core.messages.one_line`), each starting with the YAML path it concerns,
        e.g. ``"topology.pinned[2]: follower 9 does not exist (4 followers)"``.
    source : str, optional
        Where the configuration came from (a file path, ``"<dict>"``).
    """

    def __init__(self, errors: Iterable[str] | str, source: str | None = None):
        from .core.messages import one_line

        if isinstance(errors, str):
            errors = [errors]
        # one line each: a key holding a newline or an escape code cannot forge a problem line
        self.errors: list[str] = [one_line(e) for e in errors]
        self.source = source
        where = f" ({one_line(source)})" if source else ""
        lines = "\n".join(f"  - {e}" for e in self.errors)
        super().__init__(f"invalid configuration{where}:\n{lines}")


class SimulationError(TiEncircleError, RuntimeError):
    """A run that cannot go on, e.g. a state that became non-finite."""


class OutputError(TiEncircleError, ValueError):
    """An output path that cannot be written (a file where a directory is needed, no permission)."""


class ResultsFormatError(TiEncircleError, ValueError):
    """A run folder that cannot be loaded: files missing, unreadable or of another format."""
