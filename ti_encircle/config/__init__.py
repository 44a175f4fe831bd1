"""Scenario configuration: typed schema, YAML loading, overrides and cross-field checks.

Every model forbids unknown keys. :func:`load_config` gathers every problem it finds (schema errors
from pydantic, reworded, and the cross-field checks: list lengths, Assumption 2.1, the Hurwitz
condition of Theorem 4.1, ...) into one :class:`~ti_encircle.errors.ConfigError` whose ``errors``
are ``"yaml.path: message"`` strings, e.g. ``"followers.p0[2]: expected a 2-vector [x, y], got 3
values"``.

The modules, in the order a scenario passes through them: :mod:`.safe_yaml` (bounded, strict YAML
reading), :mod:`.loading` (:func:`load_config`, overrides), :mod:`.fields`, :mod:`.scenario`,
:mod:`.run` and :mod:`.schema` (the pydantic models, with the features' sections from
``ti_encircle/features/<name>/config.py``), :mod:`.wording` (pydantic's errors reworded with YAML
paths) and :mod:`.checks` (the cross-field checks). The names below are imported on first access:
a feature's config section imports :mod:`.fields`, and the schema imports the sections.
"""

from __future__ import annotations

import importlib as _importlib

#: where each name of the package is defined (imported on first access)
_HOMES = {
    "ConfigError": "..errors",
    "MAX_STEPS": ".checks",
    "RingRadius": "..features.proximity.config", "SafetyConfig": "..features.proximity.config",
    "SlotSpacing": "..features.proximity.config", "VehicleConfig": "..features.proximity.config",
    "INT_LIMIT": ".fields", "AgentNum": ".fields", "AgentPos": ".fields", "Box": ".fields",
    "FollowerVec": ".fields", "Gain": ".fields", "GainLevels": ".fields", "Int": ".fields",
    "LevelGain": ".fields", "NonNegFloat": ".fields", "NonNegInt": ".fields", "Num": ".fields",
    "PinCount": ".fields", "PinRule": ".fields", "Pinned": ".fields", "PosFloat": ".fields",
    "PosInt": ".fields", "StrictModel": ".fields", "Vec2": ".fields",
    "load_config": ".loading", "parse_overrides": ".loading", "read_yaml": ".loading",
    "validate_config": ".loading",
    "EnsembleConfig": ".run", "EnsemblePerturb": ".run", "IntegrationConfig": ".run",
    "LimitsConfig": ".run", "MetricsConfig": ".run", "OutputConfig": ".run",
    "ControllerConfig": ".scenario", "FollowerInit": ".scenario", "FollowersConfig": ".scenario",
    "LeaderConfig": ".scenario", "LeaderObserverConfig": ".scenario", "ModelSection": ".scenario",
    "ObserverInitError": ".scenario", "ObserversConfig": ".scenario", "TargetConfig": ".scenario",
    "TargetObserverConfig": ".scenario", "TopologyConfig": ".scenario",
    "ScenarioConfig": ".loading",
    "translate_errors": ".wording",
}

__all__ = [
    "ScenarioConfig", "load_config", "validate_config", "parse_overrides", "read_yaml", "translate_errors",
    "StrictModel", "ConfigError", "FollowerInit", "GainLevels", "PinRule", "ModelSection",
    "TargetConfig", "LeaderConfig", "FollowersConfig", "TopologyConfig", "TargetObserverConfig",
    "LeaderObserverConfig", "ObserverInitError", "ObserversConfig", "ControllerConfig",
    "IntegrationConfig", "MetricsConfig", "OutputConfig", "EnsemblePerturb", "EnsembleConfig",
    "LimitsConfig", "Num", "PosFloat", "NonNegFloat", "Int", "PosInt", "NonNegInt", "Vec2", "Box",
    "LevelGain", "AgentNum", "AgentPos", "FollowerVec", "Gain", "PinCount", "Pinned", "INT_LIMIT",
    "MAX_STEPS", "VehicleConfig", "SafetyConfig", "SlotSpacing", "RingRadius",
]


def __getattr__(name: str):
    """Import a name's module on first access."""
    if name in _HOMES:
        return getattr(_importlib.import_module(_HOMES[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
