"""tests/README.md: how the suite runs, and which test files test which module (built
from their imports).

python tests/module_map.py > tests/README.md   (test_module_map.py checks it is current)
"""

from __future__ import annotations

import ast
import collections
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("quad_contract", "quad_plant", "quad_controllers", "noise_injector",
            "metrics_recorder", "betaflight_bridge", "px4_bridge", "run_analysis", "quadsil")
HEAD = """# The tests

```sh
python -m pytest                  # everything: core tests and graph tests
python -m pytest -m "not graph"   # the core tests only, in seconds: no ROS process
```

**Core and graph.** Core tests call the functional core directly (dynamics, laws, noise,
metrics, the rules). `graph` tests start the real multi-process graph through the CLI or
the API and assert on what lands in the bag.

**Workers.** pytest runs a worker per core, at most four (pytest-xdist, a test file to
each at a time; `-n 0` for one process). Every run claims a ROS domain of its own, on
loopback (`conftest.py` sets both for the pytest process too).

**Where things live.** `conftest.py` holds fixtures and loads the hooks of three plug-ins
in `helpers/`; what tests import is in `helpers/` too:

- `helpers/cli.py`: running the CLI: `run_cli`, `run_python`, `Run` (in the
  background), `refuse_here`, `finished_run` (once per session);
- `helpers/processes.py`: a test's processes: `start_in_domain`, `stop`,
  `processes_mentioning`, `in_forked_child`;
- `helpers/forked_cli.py`: a fork server per worker that has imported the CLIs once, so
  the tests' runs start as a campaign's do;
- `helpers/cache.py`: `kept`, a slow outside reference (rosidl's parser, scipy.signal)
  kept in `.pytest_cache/` under a digest of its inputs;
- `helpers/by_hand.py`: step metrics recomputed by hand, to check the report against;
- `helpers/scheduling.py` (plug-in): tests marked `alone` (a firmware or a timer on the
  wall clock) get the CPU to themselves, the others go on under SCHED_IDLE;
- `helpers/ci_skips.py` (plug-in): under `CI=true` a skipped test fails, since CI
  installs every extra;
- `helpers/session.py` (plug-in): compiled modules kept in `.pytest_cache/`, for the
  tests and the processes they start.

**Adding a test.** Name it by the behaviour it checks, in the file of that behaviour;
mark it `graph` if it starts a process of ROS. A test that needs a ROS participant in the
pytest process makes it in a forked child (`in_forked_child`): Fast DDS keeps a thread for
the rest of a process that had one, after which its runs could not fork their nodes.

## Tests, by the module they test

The tests are named by behaviour (`test_reliability.py`: what a fault does to a run), so
this table, built from their imports (`python tests/module_map.py > tests/README.md`;
`test_module_map.py` checks it is current), finds a module's tests. A module no test
imports is tested through what runs it: the nodes (`*.node`) and the CLIs through the
`graph` tests.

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
