"""The shipped configs are valid, and the two copies of the study design agree."""

from pathlib import Path

import pytest

from commsim.commands.study import study_list
from commsim.sweep import expand, load_sweep_config

REPO = Path(__file__).resolve().parents[1]


def test_study_design_copies_are_the_same_sweep():
    shipped = load_sweep_config(REPO / "analysis" / "data" / "study_design.toml")
    config = load_sweep_config(REPO / "configs" / "study_design.toml")
    assert shipped.identity() == config.identity()
    assert [t.seed for t in expand(shipped)] == [t.seed for t in expand(config)]


@pytest.mark.parametrize("path", sorted((REPO / "configs").glob("**/*.toml")),
                         ids=lambda p: p.stem)
def test_every_shipped_config_validates(path):
    config = load_sweep_config(path)
    assert expand(config)


def test_every_study_is_listed_with_a_description():
    studies = study_list()
    assert set(studies) == {"loss", "latency", "bottleneck", "uav_failure", "combined"}
    assert all(len(text) > 20 for text in studies.values())
