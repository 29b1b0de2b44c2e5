"""The flight stacks that fly in the controller's place, asked through their declarations.

Each stack declares itself twice, in its own package's terms: a record in
``quad_contract.topics.FLIGHT_STACKS`` (its bridge's module, its topics, its report, its
fixed ports, what joins from outside) and its bridge's ``config`` module (``PARAMS``,
``scenario_fault``, ``shares_ports``). Nothing here names a stack: adding one touches its
own package and its record.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any, Protocol

from quad_contract import topics
from quad_contract.params import Param

INTERFACE = ("PARAMS", "scenario_fault", "shares_ports")   # what each bridge's config has


class Scenario(Protocol):
    """What the stacks ask of a scenario (quadsil.scenario.files.Scenario has it)."""
    controller: str

    def value(self, node: str, name: str) -> Any: ...
    def clock_mode(self) -> str: ...
    def named(self, key: Any) -> Any: ...


def declaration(name: str) -> ModuleType:
    """The config module of stack name's bridge (its side of the interface)."""
    return importlib.import_module(f"{topics.FLIGHT_STACKS[name].program}.config")


def params_of(name: str) -> list[Param]:
    """The bridge node's own parameters of stack name."""
    return declaration(name).PARAMS


def all_params() -> list[Param]:
    """Every stack's bridge parameters (the controller node's spec holds them all)."""
    return [p for name in topics.FLIGHT_STACKS for p in params_of(name)]


def scenario_fault(scenario: Scenario) -> str:
    """What stops a run of scenario's flight stack ('' when nothing, or no stack flies)."""
    if scenario.controller not in topics.FLIGHT_STACKS:
        return ""
    from quadsil.scenario import run_keys

    return declaration(scenario.controller).scenario_fault(
        lambda name: scenario.value(topics.CONTROLLER_NODE, name), scenario.clock_mode(),
        scenario.named(run_keys.REAL_TIME_FACTOR))


def takes_turns(scenario: Scenario) -> bool:
    """A run whose flight firmware has fixed ports on this machine's network: its runs
    take turns."""
    stack = topics.FLIGHT_STACKS.get(scenario.controller)
    if stack is None or not stack.fixed_ports:
        return False
    return declaration(scenario.controller).shares_ports(
        lambda name: scenario.value(topics.CONTROLLER_NODE, name))
