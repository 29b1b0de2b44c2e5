"""Imports point one way: nodes use the contract, the orchestration uses the nodes.

Read from the source files (ast), so a violation fails here before it tangles anything.
"""

import ast
from pathlib import Path

import pytest

from conftest import REPO

CONTRACT = "quadsil.contract"
ORCHESTRATION = "quadsil.orchestration"
NODE_PACKAGES = ("quad_plant", "quad_controllers", "noise_injector", "metrics_recorder")
SCRIPTS = ("run_scenario", "run_campaign")


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found |= {f"{node.module}.{alias.name}" for alias in node.names}
    return found


def modules_of(package: str) -> list[Path]:
    return sorted((REPO / package.replace(".", "/")).glob("*.py"))


def offending(paths: list[Path], forbidden: tuple[str, ...]) -> list[str]:
    return [f"{p.name} imports {m}" for p in paths for m in imported_modules(p)
            if any(m == f or m.startswith(f + ".") for f in forbidden)]


def test_the_contract_imports_no_node_package_and_no_orchestration():
    assert offending(modules_of(CONTRACT), (ORCHESTRATION, "quadsil.testing", *NODE_PACKAGES,
                                            *SCRIPTS)) == []


@pytest.mark.parametrize("package", NODE_PACKAGES)
def test_node_packages_import_no_orchestration(package):
    assert offending(modules_of(package), (ORCHESTRATION, "quadsil.testing", *SCRIPTS)) == []


def test_no_package_module_imports_a_top_level_script():
    packages = ("quadsil", CONTRACT, ORCHESTRATION, *NODE_PACKAGES)
    assert offending([p for pkg in packages for p in modules_of(pkg)], SCRIPTS) == []


def test_the_check_sees_a_violation(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from quadsil.orchestration import scenario\nimport run_scenario\n")
    assert len(offending([bad], (ORCHESTRATION, *SCRIPTS))) == 3
