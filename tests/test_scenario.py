"""Scenario parsing details users meet."""

from quadsil.orchestration.scenario import parse_yaml


def test_exponent_floats_without_a_dot_are_numbers_as_in_ros():
    assert parse_yaml("[4e-06, 1.0e-6, 1e3, 2, .5]") == [4e-06, 1e-6, 1000.0, 2, 0.5]
    assert isinstance(parse_yaml("7"), int) and parse_yaml("word") == "word"
