"""The named base scenarios of ti_encircle.config.scenarios: the same configurations as the YAML files."""

from __future__ import annotations

import pytest

from ti_encircle.config import scenarios
from ti_encircle.studies import compare
from ti_encircle.config import load_config

from conftest import CONFIGS


@pytest.mark.parametrize("make,name", [(scenarios.paper, "paper.yaml"), (scenarios.paper_line, "paper_line.yaml")])
def test_named_scenario_validates_to_the_yaml_files_configuration(make, name):
    # every validated field (model_dump; ``==`` on the models would also compare the private
    # topology cache config validation keeps today, arrays that cannot be compared with ==)
    a, b = load_config(make()), load_config(CONFIGS / name)
    assert type(a) is type(b) and a.model_dump() == b.model_dump()
    assert a.to_dict() == b.to_dict()


def test_every_call_is_a_fresh_dict():
    a = scenarios.paper()
    a["followers"]["p0"][0][0] = 99.0
    a["observers"]["target"]["alpha"] = 1.0
    assert scenarios.paper()["followers"]["p0"][0][0] == 4.0
    assert scenarios.paper()["observers"]["target"]["alpha"] == "paper"
    b = scenarios.compare_base()
    b["followers"]["init"]["seed"] = 7
    assert scenarios.COMPARE_CHANGES["followers.init"]["seed"] == 0
    assert compare.paper_base()["followers"]["init"]["seed"] == 0


def test_compare_base_is_the_paper_with_the_documented_changes():
    base = load_config(scenarios.compare_base()).to_dict()
    paper = load_config(CONFIGS / "paper.yaml").to_dict()
    changed = {key.split(".")[0] for key in scenarios.COMPARE_CHANGES} | {"output"}
    for section in paper:
        if section not in changed:
            assert base[section] == paper[section], section
    assert base["followers"].get("p0") is None and base["followers"]["init"]["distribution"] == "uniform_box"
    assert base["integration"]["dt"] == 1e-2 and base["observers"]["leader"]["kappa"] == 20.0


@pytest.mark.parametrize("m,kind", [(8, "ring"), (40, "random_geometric"), (300, "random_geometric")])
def test_random_swarm_validates_with_sqrt_m_pinned(m, kind):
    cfg = load_config(scenarios.random_swarm(m, kind))
    assert cfg.followers.count == m and cfg.topology.kind == kind
    assert cfg.to_dict()["topology"]["pinned"] == {"evenly_spaced": int(m ** 0.5)}


def test_with_changes_sets_and_removes_dotted_keys():
    d = scenarios.with_changes(scenarios.paper(), {"followers.p0": None, "integration.dt": 0.5,
                                                   "new.section.key": 1})
    assert "p0" not in d["followers"] and d["integration"]["dt"] == 0.5 and d["new"] == {"section": {"key": 1}}
