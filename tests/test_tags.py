"""Run tags (--tag KEY=VALUE) and how the statistics read a campaign run's coordinates."""

import pytest

from run_analysis.statistics import coordinates
from quadsil.cli.run import parse_tags
from quadsil.scenario.files import ScenarioError


def test_tags_are_yaml_scalars_by_name():
    assert parse_tags(["scale=2", "injection=actuator", "ok=true", "gain=0.5"]) == {
        "scale": 2, "injection": "actuator", "ok": True, "gain": 0.5}


@pytest.mark.parametrize("text", ["noequals", "=1", "1x=2", "x=.nan", "x=[1, 2]", "x=.inf"])
def test_a_bad_tag_is_one_line_naming_it(text):
    with pytest.raises(ScenarioError, match=r"--tag .*expected KEY=VALUE"):
        parse_tags([text])


def test_a_tag_given_twice_is_refused():
    with pytest.raises(ScenarioError, match="--tag x: given twice"):
        parse_tags(["x=1", "x=2"])


def test_coordinates_come_from_the_tags_and_only_old_runs_need_their_folder_name():
    tagged = {"tags": {"scale": 0.5, "injection": "sensor"}}
    assert coordinates(tagged, "pid_white_x2_actuator_seed0") == (0.5, "sensor")
    assert coordinates({}, "pid_white_x2_actuator_seed0") == (2.0, "actuator")
