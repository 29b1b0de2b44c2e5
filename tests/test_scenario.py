"""Scenario parsing details users meet."""

import pytest

from quadsil.orchestration.scenario import ScenarioError, build, parse_yaml


def test_exponent_floats_without_a_dot_are_numbers_as_in_ros():
    assert parse_yaml("[4e-06, 1.0e-6, 1e3, 2, .5]") == [4e-06, 1e-6, 1000.0, 2, 0.5]
    assert isinstance(parse_yaml("7"), int) and parse_yaml("word") == "word"


def test_a_seed_beyond_ross_64_bit_integers_is_refused_before_anything_starts():
    with pytest.raises(ScenarioError, match="ROS integer parameters are 64-bit"):
        build("white", "pid", {"noise_injector": {"seed": 2 ** 63}})
    assert build("white", "pid", {"noise_injector": {"seed": 2 ** 63 - 1}}).value(
        "noise_injector", "seed") == 2 ** 63 - 1


def test_a_command_line_shared_value_wins_over_a_node_section_from_a_file():
    scenario = build("white", "pid", {"/**": {"seed": 3}})   # the noise file sets seed: 0
    assert scenario.value("noise_injector", "seed") == 3
    assert scenario.sections["noise_injector"]["seed"] == 3  # what the node reads in ROS
    assert build("white", "pid").value("noise_injector", "seed") == 0
