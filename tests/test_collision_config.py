"""``vehicle``, ``safety`` and ``controller.l: {slot_spacing: d}`` in the scenario (issue #11).

The schema's messages (YAML paths), the ring radius l = N d / (2 pi), the slot-gap and safety
checks, and that the warnings reach ``validate`` and a run's warnings.
"""

from __future__ import annotations

import copy
import math

import pytest

from ti_encircle.config import SlotSpacing, load_config, read_yaml
from ti_encircle.features.proximity.config import (check_collision_config, collision_warnings,
                                                   interaction_radius, proximity_enabled,
                                                   ring_radius, sections_of, slot_gap)
from ti_encircle.errors import ConfigError

PAPER = read_yaml("configs/paper.yaml")


def _cfg(**sections):
    raw = copy.deepcopy(PAPER)
    for key, val in sections.items():
        if isinstance(val, dict) and isinstance(raw.get(key), dict):
            raw[key] = {**raw[key], **val}
        else:
            raw[key] = val
    return load_config(raw)


def test_slot_spacing_radius_and_gap():
    # N agents on the ring, leader included: slot angles 2 pi i / N, i = 0..M
    assert ring_radius(SlotSpacing(slot_spacing=0.4), 201) == pytest.approx(201 * 0.4 / (2 * math.pi))
    assert ring_radius(2.0, 201) == 2.0
    assert slot_gap(2.0, 5) == pytest.approx(2 * 2.0 * math.sin(math.pi / 5))
    assert math.isinf(slot_gap(2.0, 1))
    # the arc is d; the chord a little less
    l_m = ring_radius(SlotSpacing(slot_spacing=1.0), 6)
    assert slot_gap(l_m, 6) == pytest.approx(6 / math.pi * math.sin(math.pi / 6))


def test_slot_spacing_is_resolved_and_round_trips():
    cfg = _cfg(controller={"l": {"slot_spacing": 0.4}})
    n = cfg.n_agents
    assert cfg.controller.l == pytest.approx(n * 0.4 / (2 * math.pi))
    assert cfg.controller.slot_spacing == 0.4
    back = cfg.to_dict()
    assert back["controller"]["l"] == {"slot_spacing": 0.4}
    again = load_config(back)
    assert again.controller.l == cfg.controller.l
    plain = _cfg()
    assert plain.controller.slot_spacing is None and plain.to_dict()["controller"]["l"] == 2.0
    assert "vehicle" not in plain.to_dict() and "safety" not in plain.to_dict()
    assert not proximity_enabled(plain)
    assert proximity_enabled(_cfg(vehicle={"radius": 0.1}))
    assert proximity_enabled(_cfg(safety={"radius": 0.4, "gain": 1.0}))


def test_slots_closer_than_two_radii_warn():
    ok = sections_of(_cfg())
    assert check_collision_config(ok, 5, r=5.6956, sigma_min=1.0) == ([], [])
    errs, warns = check_collision_config(ok, 201, r=5.6956, sigma_min=1.0)
    assert errs == [] and len(warns) == 1
    assert warns[0].startswith("controller.l: neighbouring slots are 0.06252 m apart")
    assert "{slot_spacing: 0.4}" in warns[0]
    spaced = sections_of(_cfg(controller={"l": {"slot_spacing": 0.4}}))
    n = 5
    assert check_collision_config(spaced, n, r=5.6956, sigma_min=1.0) == ([], [])


def test_the_warning_reaches_a_scenario_with_many_followers():
    cfg = _cfg(followers={"count": 200, "p0": None,
                          "init": {"distribution": "uniform_box", "seed": 1}},
               topology={"kind": "ring", "pinned": [1]})
    warns = collision_warnings(cfg)
    assert len(warns) == 1 and warns[0].startswith("controller.l: neighbouring slots are 0.06252 m")
    cfg = _cfg(followers={"count": 200, "p0": None,
                          "init": {"distribution": "uniform_box", "seed": 1}},
               topology={"kind": "ring", "pinned": [1]},
               controller={"l": {"slot_spacing": 0.4}})
    assert collision_warnings(cfg) == []


def test_safety_checks():
    s = sections_of(_cfg(safety={"radius": 0.25, "gain": 1.0}))
    assert s.safety.cap == 1.0 and interaction_radius(s.vehicle, s.safety) == 0.25
    with pytest.raises(ConfigError) as exc:
        _cfg(safety={"radius": 0.15, "gain": 1.0})
    assert exc.value.errors[0].startswith("safety.radius: 0.15 m is not above two vehicle radii")
    s = sections_of(_cfg(safety={"radius": 0.5, "gain": 1.0, "max_accel": 0.1}))
    errs, warns = check_collision_config(s, 5, r=5.6956, sigma_min=1.0)
    assert errs == [] and len(warns) == 1
    assert warns[0].startswith("controller.sigma: 1 exceeds r x the repulsion's bound")
    assert interaction_radius(s.vehicle, s.safety) == 0.5
    # d_s above the slot gap: neighbours on their slots still repel
    s = sections_of(_cfg(safety={"radius": 0.5, "gain": 1.0},
                         controller={"l": {"slot_spacing": 0.4}}))
    errs, warns = check_collision_config(s, 5, r=5.6956, sigma_min=1.0)
    # (and l = 5 x 0.4 / 2 pi = 0.318 m puts every slot inside the target's safety disk: issue 26)
    assert errs == [] and len(warns) == 2
    assert warns[0].startswith("controller.l: the slots lie l = 0.3183 m from the target, inside "
                               "its safety disk (safety.radius + vehicle.radius = 0.5 + 0.1 = 0.6 m")
    assert warns[1].startswith("safety.radius: 0.5 m exceeds the gap between neighbouring slots")
    # without the target as an obstacle, the disk does not matter
    s = sections_of(_cfg(safety={"radius": 0.5, "gain": 1.0, "avoid_target": False},
                         controller={"l": {"slot_spacing": 0.4}}))
    assert len(check_collision_config(s, 5, r=5.6956, sigma_min=1.0)[1]) == 1


@pytest.mark.parametrize("data, message", [
    ({"vehicle": {"radius": 0}}, "vehicle.radius: must be > 0, got 0"),
    ({"vehicle": {"radus": 0.1}}, "vehicle.radus: unknown key (valid keys: radius, max_accel, r, state_noise); did you mean "
                                  "'radius'?"),
    ({"safety": {"radius": 0.4}}, "safety.gain: required key is missing"),
    ({"safety": {"radius": 0.4, "gain": 1, "max_accel": -1}},
     "safety.max_accel: must be > 0, got -1"),
    ({"controller": {"l": [2]}}, "controller.l: expected a ring radius in m (a number > 0) or "
                                 "{slot_spacing: d} (neighbouring slots d m apart), got [2]"),
    ({"controller": {"l": {"slot_spacing": -1}}}, "controller.l.slot_spacing: must be > 0, got -1"),
    ({"controller": {"l": {"spacing": 1}}}, "controller.l.spacing: unknown key (valid keys: "
                                            "slot_spacing)"),
])
def test_config_messages(data, message):
    with pytest.raises(ConfigError) as exc:
        _cfg(**data)
    assert any(e.startswith(message) for e in exc.value.errors), exc.value.errors
