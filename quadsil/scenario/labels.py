"""A run's labels against what its nodes loaded (pure): no label may say one thing while
a node ran another.

Each node logs its parameters as it starts (``parameters: NAME=VALUE ...``, values as
Python literals, in RUN/logs/NODE.log). The manifest's noise, controller, seed,
duration and clock come from the scenario; ``mismatch`` compares them with those lines.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path
from typing import Any, Mapping

from quadsil.scenario.run_keys import RUN_KEYS

# manifest key -> (node, its parameter)
LABELLED = {key.label: (key.node, key.name) for key in RUN_KEYS if key.label}
_VALUE = r"('[^']*'|[^ ]+)"


def logged_parameters(logs: Path, node: str) -> str:
    """The node's ``parameters:`` line without its prefix ('' when its log has none)."""
    try:
        lines = (logs / f"{node}.log").read_text(errors="replace").splitlines()
    except OSError:
        return ""
    return next((ln[len("parameters:"):] for ln in lines if ln.startswith("parameters: ")), "")


def loaded(logs: Path) -> dict[str, Any]:
    """manifest key -> the value its node logged having loaded (keys whose line is absent,
    such as a flight stack's law, are left out)."""
    lines = {node: logged_parameters(logs, node) for node, _ in LABELLED.values()}
    out = {}
    for key, (node, name) in LABELLED.items():
        found = re.search(rf"(?:^| ){re.escape(name)}={_VALUE}(?: |$)", lines[node])
        if found:
            out[key] = ast.literal_eval(found.group(1))
    return out


def mismatch(manifest: Mapping[str, Any], nodes: Mapping[str, Any]) -> str:
    """'' when every label the nodes logged equals the manifest's, else the first that does not."""
    for key, value in nodes.items():
        label = manifest.get(key)
        if label != value:
            node, name = LABELLED[key]
            return (f"the manifest's {key} is {label!r}, but {node} ran with {name}={value!r}")
    return ""
