"""The house's floors, read from the source files (ast), lazy imports included.

    quad_contract                          the bottom: imports nothing of ours
    quad_plant, quad_controllers,          the nodes: each imports the bottom only
    noise_injector, metrics_recorder,
    betaflight_bridge, px4_bridge
    run_analysis                           the analysis of run folders: the bottom only
    quadsil                                the top: anything below, in floors of its own:
      quadsil.scenario                       a scenario as data
      quadsil.engines, quadsil.graph         the engines and one run's graph: the scenario
      quadsil.campaigns                      campaigns: the engines and the graph
      quadsil.api                            the Python API: all of these
      quadsil.cli                            the command lines: the API too
    run_scenario.py, run_campaign.py       entry scripts: nothing imports them

and no import cycle between modules. ``python benchmarks/layers.py`` draws it.
"""

import ast
from pathlib import Path

import pytest

from helpers.cli import REPO

BOTTOM = "quad_contract"
NODES = ("quad_plant", "quad_controllers", "noise_injector", "metrics_recorder",
         "betaflight_bridge", "px4_bridge")
ANALYSIS = "run_analysis"
TOP = "quadsil"
PACKAGES = (BOTTOM, *NODES, ANALYSIS, TOP)
SCRIPTS = ("run_scenario", "run_campaign")


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def our_modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in sorted((REPO / package).rglob("*.py")):
            found[module_name(path)] = path
    return found


def imports_of(path: Path, known: set[str]) -> set[str]:
    """Our modules that path imports, anywhere in it (a function's lazy import too)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{alias.name}" for alias in node.names]
            names = [n if n in known else node.module for n in names]
        else:
            continue
        for name in names:
            while name and name not in known and name.split(".")[0] in (*PACKAGES, *SCRIPTS):
                name = name.rpartition(".")[0]  # a name inside a module: the module
            if name in known or name in SCRIPTS:
                found.add(name)
    return found


def import_graph() -> dict[str, set[str]]:
    modules = our_modules()
    return {name: imports_of(path, set(modules)) for name, path in modules.items()}


def package_of(module: str) -> str:
    return module.split(".")[0]


def reaching_out(graph: dict[str, set[str]], package: str, allowed: tuple[str, ...]) -> list[str]:
    return sorted(f"{m} imports {t}" for m, targets in graph.items() if package_of(m) == package
                  for t in targets if package_of(t) not in (package, *allowed))


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_the_bottom_imports_nothing_of_ours(graph):
    assert reaching_out(graph, BOTTOM, ()) == []


@pytest.mark.parametrize("package", NODES)
def test_a_node_package_imports_the_bottom_only(graph, package):
    assert reaching_out(graph, package, (BOTTOM,)) == []


def test_the_analysis_imports_the_bottom_only(graph):
    assert reaching_out(graph, ANALYSIS, (BOTTOM,)) == []


# Each of quadsil's packages, with those of them it may import; quadsil's own modules
# (errors, version, the install helpers) are open to all.
TOP_FLOORS = {
    "scenario": (),
    "engines": ("scenario",),
    "graph": ("scenario",),
    "campaigns": ("scenario", "engines", "graph"),
    "api": ("scenario", "engines", "graph", "campaigns"),
    "cli": ("scenario", "engines", "graph", "campaigns", "api"),
}


def top_floor_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != TOP or len(parts) < 2:
        return None
    return parts[1] if parts[1] in TOP_FLOORS else None


def reaching_up(graph: dict[str, set[str]]) -> list[str]:
    """Imports from one of quadsil's floors into a floor it may not import."""
    return sorted(f"{m} imports {t}" for m, targets in graph.items() if top_floor_of(m)
                  for t in targets
                  if top_floor_of(t) not in (None, top_floor_of(m), *TOP_FLOORS[top_floor_of(m)]))


def test_quadsil_s_floors_import_only_those_below_them(graph):
    assert reaching_up(graph) == []


def test_every_package_of_quadsil_is_on_a_floor():
    """A package of quadsil's on no floor would escape the check above."""
    packages = {p.parent.name for p in (REPO / TOP).glob("*/__init__.py")}
    assert packages <= set(TOP_FLOORS), packages - set(TOP_FLOORS)


def test_the_floor_check_sees_a_package_reaching_up():
    bad = {"quadsil.scenario.files": {"quadsil.graph.topology", "quadsil.version"},
           "quadsil.cli.run": {"quadsil.api"}, "quadsil.api": {"quadsil.cli.run"}}
    assert reaching_up(bad) == ["quadsil.api imports quadsil.cli.run",
                                "quadsil.scenario.files imports quadsil.graph.topology"]


def test_nothing_imports_an_entry_script(graph):
    assert sorted(f"{m} imports {t}" for m, ts in graph.items() for t in ts if t in SCRIPTS) == []


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), or self-imports."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph.get(v, ()):
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle_between_modules(graph):
    assert cycles(graph) == []


def test_the_checks_see_a_violation_and_a_cycle():
    bad = {"quad_contract.a": {"quad_plant.model"}, "quad_plant.model": {"quad_contract.a"},
           "run_analysis.x": {"quadsil.api"}, "quadsil.api": {"run_analysis.x"}}
    assert reaching_out(bad, BOTTOM, ()) == ["quad_contract.a imports quad_plant.model"]
    assert reaching_out(bad, ANALYSIS, (BOTTOM,)) == ["run_analysis.x imports quadsil.api"]
    assert cycles(bad) == [["quad_contract.a", "quad_plant.model"],
                           ["quadsil.api", "run_analysis.x"]]


def test_every_module_is_on_a_floor():
    """A package that is on no floor would escape every check above."""
    ours = {p.parent.name for p in REPO.glob("*/__init__.py")} - {"tests", "benchmarks", "examples"}
    assert ours <= set(PACKAGES), ours - set(PACKAGES)


def test_the_contract_s_docstring_names_every_module_of_it():
    import quad_contract
    modules = {p.stem for p in (REPO / BOTTOM).glob("*.py") if p.stem != "__init__"}
    named = {m for m in modules if f"({m})" in quad_contract.__doc__.replace(", ", ") (")}
    assert modules - named == set()
