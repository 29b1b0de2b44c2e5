"""Flight stacks declare themselves (quadsil.scenario.stacks): scenario code asks each
stack's declaration, never its name."""

import sys
from types import SimpleNamespace

import pytest

from quad_contract import px4_types, topics
from quad_contract.params import Param
from quad_contract.stepping import LOCKSTEP
from quadsil.scenario import stacks
from quadsil.scenario.files import NODE_SPECS, ScenarioError, build, controller_reads


@pytest.mark.parametrize("name", sorted(topics.FLIGHT_STACKS))
def test_every_stack_declares_the_interface_and_its_params_reach_the_controller_spec(name):
    declaration = stacks.declaration(name)
    assert [hasattr(declaration, part) for part in stacks.INTERFACE] == [True] * 3
    own = [p.name for p in stacks.params_of(name)]
    assert own and set(own) <= set(NODE_SPECS[topics.CONTROLLER_NODE])
    assert all(controller_reads(name, key) for key in own)
    other = next(n for n in topics.FLIGHT_STACKS if n != name)
    assert not any(controller_reads(name, p.name) for p in stacks.params_of(other))


def test_a_px4_run_without_px4_msgs_built_is_refused_naming_the_command(monkeypatch):
    monkeypatch.setattr(px4_types, "installed", lambda: False)
    with pytest.raises(ScenarioError, match="install-px4-msgs") as refused:
        build("none", "px4")
    assert str(refused.value).startswith("controller 'px4': PX4's message types")


def test_a_stack_of_its_own_package_is_asked_through_its_declaration(tmp_path, monkeypatch):
    """A third stack: its package and its record, and no line of scenario code."""
    package = tmp_path / "toy_bridge"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "config.py").write_text(
        "from quad_contract.params import Param\n"
        "PARAMS = [Param('toy.port', 7000, 'its fixed port')]\n"
        "def scenario_fault(value, clock_mode, real_time_factor):\n"
        "    return '' if value('toy.port') > 1024 else f'toy: port {value(\"toy.port\")}'\n"
        "def shares_ports(value):\n"
        "    return True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(topics.FLIGHT_STACKS, "toy", topics.FlightStack(
        "toy_bridge", (), "toy/report.json", "toy.run_dir", fixed_ports=True))
    values = {"toy.port": 80}

    def scenario(controller):
        return SimpleNamespace(controller=controller, value=lambda node, name: values[name],
                               clock_mode=lambda: LOCKSTEP, named=lambda key: 1.0)
    assert stacks.params_of("toy") == [Param("toy.port", 7000, "its fixed port")]
    assert stacks.scenario_fault(scenario("toy")) == "toy: port 80"
    values["toy.port"] = 7000
    assert stacks.scenario_fault(scenario("toy")) == ""
    assert stacks.takes_turns(scenario("toy")) and not stacks.takes_turns(scenario("pid"))
    assert stacks.scenario_fault(scenario("pid")) == ""
    sys.modules.pop("toy_bridge.config", None)
    sys.modules.pop("toy_bridge", None)


def test_no_module_of_quadsil_names_a_flight_stack_in_its_code():
    """Scenario code asks the declarations; a name in a branch would need editing again."""
    import ast
    from helpers.cli import REPO
    found = []
    for path in sorted((REPO / "quadsil").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare) and any(
                    isinstance(c, ast.Constant) and c.value in topics.FLIGHT_STACKS
                    for c in [node.left, *node.comparators]):
                found.append(f"{path.relative_to(REPO)}:{node.lineno}")
    assert found == []
