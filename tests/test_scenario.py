"""Scenario parsing details users meet."""

import pytest

from quadsil.scenario.files import ScenarioError, build, parse_yaml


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


def hostile_files(tmp_path):
    import os

    digits = tmp_path / "digits.yaml"
    digits.write_text("quad_plant:\n  ros__parameters:\n    mass: " + "9" * 5000 + "\n")
    nested = tmp_path / "nested.yaml"
    nested.write_text("a: " + "[" * 5000 + "]" * 5000 + "\n")
    big = tmp_path / "big.yaml"
    big.write_text("# a comment\n" * 200_000)     # 2.4 MB
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    return [(digits, "5000 digits"), (nested, "nested too deeply"),
            (big, "larger than 1 MiB"), (fifo, "not a regular file"),
            ("/dev/zero", "not a regular file")]


def test_a_hostile_scenario_file_is_one_line_and_never_hangs(tmp_path):
    """Each gave a traceback, a hang, or read without end (issue 25)."""
    from quadsil.scenario.files import read_yaml_file

    for path, says in hostile_files(tmp_path):
        with pytest.raises(ScenarioError) as err:
            read_yaml_file(path)
        assert str(err.value).startswith(f"{path}: ") and says in str(err.value), err.value
        assert "\n" not in str(err.value)


def test_a_hostile_param_value_is_one_line():
    from quadsil.scenario.files import parse_param

    for value, says in (("9" * 5000, "5000 digits"), ("[" * 5000, "nested too deeply")):
        with pytest.raises(ScenarioError, match=says):
            parse_param(f"quad_plant:mass={value}")


def test_nesting_is_refused_past_its_bound_before_yaml_reads_it():
    """PyYAML took 3 s to refuse 5000 nested brackets (quadratic in the depth)."""
    from quadsil.scenario.files import MAX_FLOW_DEPTH, parse_param

    deep = MAX_FLOW_DEPTH + 1
    with pytest.raises(ScenarioError, match="nested too deeply"):
        parse_param(f"quad_plant:mass={'[' * deep}{']' * deep}")
    assert parse_param(f"quad_plant:mass={'[' * MAX_FLOW_DEPTH}1{']' * MAX_FLOW_DEPTH}")[2]


def test_nothing_changes_a_scenario_or_overrides_it_was_given(tmp_path):
    """_write_params added the recorder's bookkeeping to the scenario it was given, and the
    campaign scaled its noise in place (issue 27)."""
    import copy

    from quad_contract import topics
    from quadsil.graph import orchestrator
    from quadsil.scenario import run_keys
    from quadsil.campaigns.campaign_spec import scaled_noise

    overrides = {topics.PLANT_NODE: {"mass": 0.7}}
    named = {run_keys.SEED: 3, run_keys.DURATION: 2.0}
    before = copy.deepcopy((overrides, named))
    scenario = build("brown", "pid", overrides, named=named)
    assert (overrides, named) == before
    assert scenario.named(run_keys.SEED) == 3 and scenario.named(run_keys.DURATION) == 2.0
    sections = copy.deepcopy(scenario.sections)
    orchestrator._write_params(scenario, tmp_path, {"noise": "brown"})
    louder = scaled_noise(scenario, 2.0)
    assert scenario.sections == sections
    noise = topics.NOISE_NODE
    assert louder.value(noise, "power") == [4 * p for p in scenario.value(noise, "power")]
    assert "run_dir" in (tmp_path / "params.yaml").read_text()


def test_the_manifest_labels_and_the_run_naming_refusal_come_from_one_list():
    from quadsil.scenario import labels, run_keys
    from quadsil.scenario.files import RUN_NAMING

    assert set(RUN_NAMING) == {key.name for key in run_keys.RUN_KEYS}
    assert labels.LABELLED == {"noise": ("noise_injector", "color"),
                               "controller": ("controller", "law"),
                               "seed": ("noise_injector", "seed"),
                               "duration_s": ("quad_plant", "duration"),
                               "clock_mode": ("quad_plant", "clock_mode")}


def test_a_node_seen_gone_after_the_end_is_noted_in_the_manifest_and_a_live_one_is_not():
    """The note of test_cli.py's stopped controller, without its race: there, the
    controller's exit is seen only if it comes before the recorder has closed the bag."""
    from types import SimpleNamespace

    from quad_contract import topics
    from quadsil.graph import orchestrator, outcome

    def child(name: str, returncode: int | None) -> SimpleNamespace:
        return SimpleNamespace(name=name, proc=SimpleNamespace(returncode=returncode),
                               exited=lambda: returncode is not None, last_log_line=lambda: "")

    nodes = [child(topics.CONTROLLER_NODE, 0), child(topics.NOISE_NODE, None),
             child(topics.RECORDER_NODE, 0)]
    seen = outcome.Outcome(exited_after_end=orchestrator.exits_after_the_end(nodes))
    manifest = outcome.settled({"status": "finished"}, seen, "backstepping")
    assert manifest[outcome.EXITED_AFTER_END] == ["controller exited with code 0"]
    assert manifest["status"] == "finished"


def test_a_text_typed_as_a_yaml_boolean_says_to_quote_it():
    """-p controller:betaflight.network_namespace=off said only 'expected one of auto, off,
    got False' (issue 42): YAML, as ROS reads it, makes a bare off a boolean."""
    with pytest.raises(ScenarioError) as refused:
        build("none", "betaflight",
                       overrides={"controller": {"betaflight.network_namespace": False}})
    assert "got False: YAML, as ROS reads it" in str(refused.value)
    assert "quote the text, e.g. 'off'" in str(refused.value)


def test_a_file_read_again_is_its_text_now_and_a_copy_each_time(tmp_path):
    # Parsed once per text (a campaign reads the same three files for every run).
    from quadsil.scenario.files import read_sections
    path = tmp_path / "plant.yaml"
    path.write_text("quad_plant:\n  ros__parameters:\n    mass: 0.7\n")
    first = read_sections(path)
    first["quad_plant"]["mass"] = 99.0
    assert read_sections(path) == {"quad_plant": {"mass": 0.7}}
    path.write_text("quad_plant:\n  ros__parameters:\n    mass: 0.8\n")
    assert read_sections(path) == {"quad_plant": {"mass": 0.8}}


def _safe_dump(scenario) -> str:
    import yaml
    sections = {k: {"ros__parameters": v} for k, v in scenario.sections.items()}
    return yaml.safe_dump(sections, sort_keys=True, default_flow_style=None)


@pytest.mark.parametrize("noise", ["brown", "none"])
@pytest.mark.parametrize("controller", ["pid", "lyapunov", "backstepping"])
def test_params_yaml_is_safe_dump_s_text(noise, controller):
    # to_yaml dumps each node's block once and remembers it; yaml.safe_dump of the whole
    # is its plain twin. The seeds and a long list wrapped across lines both pass through.
    for seed in (0, 1, 0):
        times = [0.5 * i for i in range(13)]
        scenario = build(noise, controller, {
            "quad_plant": {"reference_times": times, "reference_roll": [0.1] * 13,
                           "reference_pitch": [0.0] * 13, "reference_yaw": [0.0] * 13,
                           "reference_altitude": [1.0] * 13},
            "/**": {"mass": 0.7}, "noise_injector": {"seed": seed}})
        assert scenario.to_yaml() == _safe_dump(scenario)


def test_params_yaml_tells_values_apart_that_compare_equal():
    # 1, 1.0 and True are equal in Python and written apart in YAML: the remembered
    # blocks must not mix them up.
    import dataclasses
    scenario = build("brown", "pid")
    texts = []
    for value in (1, 1.0, True, 1, "1"):
        changed = dataclasses.replace(scenario, sections={
            **scenario.sections, "extra": {"value": value}})
        assert changed.to_yaml() == _safe_dump(changed)
        texts.append(changed.to_yaml())
    assert len(set(texts)) == 4
