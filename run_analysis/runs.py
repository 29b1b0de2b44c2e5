"""Finding runs: one way for the report, the statistics and the API.

``find_runs`` searches a folder at any depth for the runs a report is made of (finished or
diverged, the newest of a run made twice) and ``setup_of`` reads a run's parameters,
which one report must share (``check_one_setup``). ``campaign_runs`` lists a campaign's
run folders, whatever their status, for its statistics and ``Table.runs_frame``.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from quad_contract import topics
from quad_contract.runfolder import MANIFEST, read_manifest

OURS = topics.OUR_NOISE_LEVEL
# Parameters the orchestrator sets per run (where the run's files go), not its set-up.
RUN_BOOKKEEPING = {f"{topics.CONTROLLER_NODE}:{stack.run_dir_param}"
                   for stack in topics.FLIGHT_STACKS.values()}
# Parameters that may differ between the runs of one report, and why.
VARYING = {"noise_injector:seed", "noise_injector:color"}



@dataclass(frozen=True)
class FoundRun:
    """A finished or diverged run the report covers, with its parameters (setup_of)."""

    run_dir: Path
    manifest: dict[str, Any]
    setup: dict[str, Any]

    @property
    def key(self) -> tuple[str, str, str]:
        """(noise level, noise, controller)."""
        m = self.manifest
        return str((m.get("tags") or {}).get(topics.NOISE_LEVEL_TAG, OURS)), m["noise"], m["controller"]

    @property
    def seed(self) -> int:
        """The run's noise seed (its manifest's)."""
        return self.manifest.get("seed")

    @property
    def diverged(self) -> bool:
        """Whether the plant ended the run diverged (a result: its metrics do not exist)."""
        return self.manifest.get("status") == "diverged"


REPORTED = ("finished", "diverged")  # a diverged run is a result: its metrics do not exist


def find_runs(root: Path) -> tuple[list[FoundRun], Counter]:
    """The runs a report is made of.

    Parameters
    ----------
    root : path
        Searched for run folders (their manifest.json) at any depth.

    Returns
    -------
    runs : list of FoundRun
        The finished and diverged runs, in (level, noise, controller, seed) order; where the
        same run was made twice (every parameter equal), the newest by its start time.
    skipped : collections.Counter
        The others, by status (``unreadable (FOLDER)`` for a manifest that cannot be read).
    """
    newest: dict[tuple, FoundRun] = {}
    skipped: Counter = Counter()
    for manifest_path in Path(root).rglob(MANIFEST):
        try:
            manifest = read_manifest(manifest_path.parent)
            status = manifest.get("status")
            setup = setup_of(manifest_path.parent) if status in REPORTED else {}
            run = FoundRun(manifest_path.parent, manifest, setup)
            key = run.key if status in REPORTED else ()   # KeyError: no noise or controller
        except (OSError, ValueError, yaml.YAMLError, AttributeError, KeyError, TypeError):
            # one unreadable run (a folder for its manifest, a list in it, a manifest of
            # {"status": "finished"} alone) is named, not fatal
            skipped[f"unreadable ({manifest_path.parent})"] += 1
            continue
        if status not in REPORTED:
            skipped[str(status)] += 1
            continue
        # The same run twice (every parameter equal): the newest counts. Runs that differ
        # in anything are all kept, for check_one_setup to name the difference.
        slot = key + (run.seed, json.dumps(run.setup, sort_keys=True))
        if slot not in newest or _started(run) > _started(newest[slot]):
            newest[slot] = run
    return sorted(newest.values(), key=lambda r: (r.key, r.seed)), skipped


def _started(run: FoundRun) -> str:
    return run.manifest.get("started_at", "")  # ISO 8601 in UTC: sorts as it reads


def setup_of(run_dir: Path) -> dict[str, Any]:
    """A run's parameters as NODE:NAME -> value.

    Parameters
    ----------
    run_dir : path
        The run folder; its params.yaml is read.

    Returns
    -------
    dict
        Every node's parameters but the recorder's own bookkeeping (and a flight stack's run
        folder).
    """
    params = yaml.safe_load((Path(run_dir) / "params.yaml").read_text()) or {}
    return {key: value for node, section in params.items() if node != "metrics_recorder"
            for name, value in (section.get("ros__parameters") or {}).items()
            if (key := f"{node}:{name}") not in RUN_BOOKKEEPING}


def setup_differences(runs: list[FoundRun]) -> list[str]:
    """The parameters that differ where they must not, within one report.

    The controller's parameters are compared between runs of the same controller, the
    noise's between runs of the same level that have noise, the rest between all runs.

    Parameters
    ----------
    runs : list of FoundRun
        The report's runs.

    Returns
    -------
    list of str
        ``NODE:NAME (VALUE in RUN, VALUE in RUN)`` for each; empty for one set-up.
    """

    def group(run: FoundRun, key: str) -> tuple:
        level, noise, controller = run.key
        if key.startswith("controller:"):
            return ("controller", controller)
        if key.startswith("noise_injector:"):
            return ("noise", level, noise == "none")
        return ("all",)

    seen: dict[tuple, tuple[Any, Path]] = {}
    found: dict[str, str] = {}
    for run in runs:
        for key, value in run.setup.items():
            if key in VARYING or key in found:
                continue
            slot = (key, *group(run, key))
            first = seen.setdefault(slot, (value, run.run_dir))
            if first[0] != value:
                found[key] = (f"{key} ({first[0]!r} in {first[1].name}, {value!r} in "
                              f"{run.run_dir.name})")
    return list(found.values())


def check_one_setup(runs: list[FoundRun], root: Path) -> None:
    """Refuse runs of more than one set-up.

    Parameters
    ----------
    runs : list of FoundRun
        The report's runs.
    root : path
        Their folder, for the message.

    Raises
    ------
    ValueError
        One line naming up to four differing parameters, with two of their values.
    """
    differences = setup_differences(runs)
    if differences:
        raise ValueError(
            f"the runs below {root} are not of one set-up; they differ in "
            + "; ".join(differences[:4]) + (f" and {len(differences) - 4} more"
                                             if len(differences) > 4 else "")
            + ". Report each set-up from a folder of its own (for a run_campaign.py folder: "
            "python -m run_analysis statistics FOLDER)")


def campaign_runs(root: Path) -> list[Path]:
    """A campaign's run folders: ROOT/runs/*, those with a manifest, by name.

    Parameters
    ----------
    root : path
        The campaign folder.

    Returns
    -------
    list of Path
        Every run folder that holds a manifest.json, whatever its status; empty when
        ROOT/runs does not exist.
    """
    runs = Path(root) / "runs"
    return [d for d in sorted(runs.iterdir()) if (d / MANIFEST).is_file()] if runs.is_dir() else []

