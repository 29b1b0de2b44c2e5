"""Which test files test which module: the table in tests/README.md, built from imports.

python tests/module_map.py > tests/README.md   (test_module_map.py checks it is current)
"""

from __future__ import annotations

import ast
import collections
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("quad_contract", "quad_plant", "quad_controllers", "noise_injector",
            "metrics_recorder", "betaflight_bridge", "px4_bridge", "run_analysis", "quadsil")
HEAD = """# Tests, by the module they test

The tests are named by behaviour (`test_reliability.py`: what a fault does to a run), so
this table, built from their imports (`python tests/module_map.py > tests/README.md`;
`test_module_map.py` checks it is current), finds a module's tests. A module no test
imports is tested through what runs it: the nodes (`*.node`) and the CLIs through the
`graph` tests, which start the real processes (`pytest -m graph`); the core tests run
without them (`pytest -m "not graph"`).

| module | test files that import it |
|---|---|
"""


def modules() -> list[str]:
    names = []
    for package in PACKAGES:
        for path in sorted((REPO / package).rglob("*.py")):
            parts = path.relative_to(REPO).with_suffix("").parts
            if parts[-1] not in ("__init__", "__main__"):
                names.append(".".join(parts))
    return names


def importers(known: list[str]) -> dict[str, set[str]]:
    found = collections.defaultdict(set)
    for test in sorted((REPO / "tests").glob("test_*.py")):
        for node in ast.walk(ast.parse(test.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            else:
                continue
            for name in names:
                if name in known:
                    found[name].add(test.name)
    return found


def table() -> str:
    known = modules()
    users = importers(known)
    rows = [f"| `{m}` | {', '.join(f'`{t}`' for t in sorted(users[m])) or 'through the graph'} |"
            for m in known]
    return HEAD + "\n".join(rows) + "\n"


if __name__ == "__main__":
    print(table(), end="")
