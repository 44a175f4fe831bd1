"""Scenario configuration: typed schema, YAML loading, overrides and cross-field checks.

Every model forbids unknown keys. :func:`load_config` gathers every problem it finds (schema errors
from pydantic, reworded, and the cross-field checks: list lengths, Assumption 2.1, the Hurwitz
condition of Theorem 4.1, ...) into one :class:`~ti_encircle.errors.ConfigError` whose ``errors``
are ``"yaml.path: message"`` strings, e.g. ``"followers.p0[2]: expected a 2-vector [x, y], got 3
values"``.

The modules, in the order a scenario passes through them: :mod:`.safe_yaml` (bounded, strict YAML
reading), :mod:`.loading` (:func:`load_config`, overrides), :mod:`.fields`, :mod:`.scenario`,
:mod:`.run`, :mod:`.collisions` and :mod:`.schema` (the pydantic models), :mod:`.wording` (pydantic's errors reworded
with YAML paths) and :mod:`.checks` (the cross-field checks).
"""

from __future__ import annotations

from ..errors import ConfigError
from .checks import MAX_STEPS
from .collisions import RingRadius, SafetyConfig, SlotSpacing, VehicleConfig
from .fields import (INT_LIMIT, AgentNum, AgentPos, Box, FollowerVec, Gain, GainLevels, Int,
                     LevelGain, NonNegFloat, NonNegInt, Num, PinCount, PinRule, Pinned, PosFloat,
                     PosInt, StrictModel, Vec2)
from .loading import load_config, parse_overrides, read_yaml, validate_config
from .run import (EnsembleConfig, EnsemblePerturb, IntegrationConfig, LimitsConfig, MetricsConfig,
                  OutputConfig)
from .scenario import (ControllerConfig, FollowerInit, FollowersConfig, LeaderConfig,
                       LeaderObserverConfig, ModelSection, ObserverInitError, ObserversConfig,
                       TargetConfig, TargetObserverConfig, TopologyConfig)
from .schema import ScenarioConfig
from .wording import translate_errors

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
