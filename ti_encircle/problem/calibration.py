"""The coefficients of the time estimate (:mod:`.estimate`): where they are read from.

:func:`load_calibration` takes the first of

1. the file named by the environment variable ``TI_ENCIRCLE_CALIBRATION``;
2. this machine's calibration, ``ti_encircle/calibration.json`` under ``XDG_CONFIG_HOME``
   (default ``~/.config``), which ``ti-encircle bench --calibrate`` writes;
3. the default shipped with the package (``ti_encircle/data/calibration.json``, measured on the
   project's 2-core development machine; ``docs/estimate.md``).

A calibration file is JSON: ``{"format": 1, "coefficients": {name: value, ...}, "machine": ...,
"measured": ...}``. Every coefficient is a finite number >= 0 (seconds, or seconds per item);
one missing from a file is taken from the default, and a file that is not a calibration is refused
with a message naming it and the bad entry.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

__all__ = ["Calibration", "load_calibration", "default_calibration", "user_calibration_path",
           "write_calibration", "ENV_CALIBRATION", "FORMAT"]

ENV_CALIBRATION = "TI_ENCIRCLE_CALIBRATION"
FORMAT = 1
_CACHE: dict = {}


@dataclass
class Calibration:
    """Coefficients of the time estimate and where they came from.

    Attributes
    ----------
    coefficients : dict of str to float or dict
        Seconds, seconds per step, per agent-step, per record, ...; ``compile_fresh_s`` is a dict
        of seconds per kernel instance (``explicit-plain``, ``implicit-full``, ``default``, ...).
    source : str
        ``"default"``, or the file read.
    machine : dict
        What ``bench --calibrate`` recorded about the machine.
    """

    coefficients: dict
    source: str = "default"
    machine: dict = field(default_factory=dict)


def user_calibration_path() -> Path:
    """``$XDG_CONFIG_HOME/ti_encircle/calibration.json`` (default ``~/.config/...``)."""
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(base) / "ti_encircle" / "calibration.json"


def _read(path, where: str) -> dict:
    from ..errors import ConfigError

    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError([f"{where}: cannot read the calibration file {path}: {exc.strerror or exc}"]) from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError([f"{where}: {path} is not a JSON calibration file ({exc}); rerun "
                           "ti-encircle bench --calibrate or remove it"]) from None
    if not isinstance(data, dict) or not isinstance(data.get("coefficients"), dict):
        raise ConfigError([f"{where}: {path} has no 'coefficients' mapping; rerun ti-encircle "
                           "bench --calibrate or remove it"])
    return data


def _check(coef: dict, path, where: str) -> None:
    from ..errors import ConfigError

    bad = []
    for k, v in coef.items():
        vals = v.items() if isinstance(v, dict) else [(None, v)]
        for sub, x in vals:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
                bad.append(f"{k}{'.' + str(sub) if sub else ''} = {str(x)[:30]!r}")
    if bad:
        raise ConfigError([f"{where}: {path}: coefficients must be finite numbers >= 0: "
                           + ", ".join(bad[:5]) + "; rerun ti-encircle bench --calibrate"])


def default_calibration() -> Calibration:
    """The calibration shipped with the package."""
    if "default" not in _CACHE:
        text = resources.files("ti_encircle").joinpath("data/calibration.json").read_text("utf-8")
        data = json.loads(text)
        _CACHE["default"] = Calibration(data["coefficients"], "default", data.get("machine", {}))
    d = _CACHE["default"]
    return Calibration(json.loads(json.dumps(d.coefficients)), d.source, dict(d.machine))


def load_calibration() -> Calibration:
    """The calibration in force (see the module's docstring).

    Raises
    ------
    ConfigError
        The file named by ``TI_ENCIRCLE_CALIBRATION`` (or this machine's) is not a calibration.
    """
    env = os.environ.get(ENV_CALIBRATION)
    if env:
        path, where = Path(env), ENV_CALIBRATION
    else:
        path, where = user_calibration_path(), "calibration"
        if not path.is_file():
            return default_calibration()
    key = (str(path), path.stat().st_mtime_ns if path.is_file() else None)
    if _CACHE.get("file", (None,))[0] == key:
        return _CACHE["file"][1]
    data = _read(path, where)
    _check(data["coefficients"], path, where)
    cal = default_calibration()
    for k, v in data["coefficients"].items():
        if isinstance(v, dict) and isinstance(cal.coefficients.get(k), dict):
            cal.coefficients[k].update(v)
        else:
            cal.coefficients[k] = v
    cal.source, cal.machine = str(path), dict(data.get("machine", {}))
    _CACHE["file"] = (key, cal)
    return cal


def write_calibration(path, coefficients: dict, machine: dict, measured: str, cases: list) -> Path:
    """Write a calibration file atomically; returns its path."""
    from ..results.files import atomic_write_bytes

    _check(coefficients, path, "bench --calibrate")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    doc = {"format": FORMAT, "measured": measured, "machine": machine,
           "coefficients": coefficients, "cases": cases}
    atomic_write_bytes(p, (json.dumps(doc, indent=1) + "\n").encode())
    _CACHE.pop("file", None)
    return p
