"""Monte Carlo campaigns: running a spec's runs on a backend, and resuming.

A run is one complete graph in its own ROS domain (or, with engine simulate, the same
closed loop computed in one process), described as data (``RunTask``: the
scenario built and checked once, before any run starts, ``campaign_spec``) and run by a
backend (``backends``: this machine, or Dask). ``drive`` is the one loop that runs tasks
on a backend and reports each; `run_scenario.py all all` uses it too. A run whose folder
holds a closed bag (or its arrays) and a manifest with status "finished" is done and
never run again.
"""

from __future__ import annotations

import shutil
import time
from collections import Counter
from pathlib import Path
from typing import Callable

from quad_contract.runfolder import BAG_DIR, ENGINE_GRAPH, MANIFEST, SIGNALS_FILE, engine_of, read_manifest
from quad_contract.topics import STATUS_DIVERGED, STATUS_FINISHED
from quadsil.orchestration.orchestrator import takes_turns
from quadsil.orchestration.campaign_spec import CampaignSpec
from quadsil.orchestration.scenario import ScenarioError
from quadsil.orchestration.task import RunTask


def is_done(run_dir: Path, engine: str = ENGINE_GRAPH) -> bool:
    """A manifest of engine that says finished, and its data: a closed bag (the graph's)
    or the arrays (simulate's)."""
    data = BAG_DIR + "/metadata.yaml" if engine == ENGINE_GRAPH else SIGNALS_FILE
    try:
        manifest = read_manifest(run_dir)
    except (OSError, ValueError):
        return False
    return (manifest.get("status") == "finished" and engine_of(manifest) == engine
            and (Path(run_dir) / data).is_file())


def refuse_other_engines(runs_dir: Path, engine: str) -> None:
    """ScenarioError (one line) when runs_dir holds runs of another engine than engine: a
    campaign folder, and so its report, holds one engine's runs."""
    others: Counter = Counter()
    for manifest in Path(runs_dir).glob(f"*/{MANIFEST}"):
        try:
            other = engine_of(read_manifest(manifest.parent))
        except (OSError, ValueError):
            continue
        if other != engine:
            others[other] += 1
    if others:
        held = ", ".join(f"{n} of engine {name}" for name, n in sorted(others.items()))
        raise ScenarioError(f"{Path(runs_dir).parent}: holds runs {held}; a campaign folder "
                            f"holds one engine's runs, so that its report compares like "
                            f"with like: give engine {engine} a folder of its own")


def attempted(run_dir: Path) -> bool:
    """A run that ended on its own (failed, diverged, incomplete), not one cut short."""
    try:
        return read_manifest(run_dir).get("status") not in (None, "interrupted")
    except (OSError, ValueError):
        return False


def drive(todo: list[RunTask], backend, progress: Callable[[str], None] = print) -> int:
    """Run the tasks on backend, report each as it ends; returns how many did not finish."""
    total = len(todo)
    names = {task.run_dir: task.name for task in todo}
    stacks = sorted({t.scenario.controller for t in todo if takes_turns(t.scenario)})
    if stacks and backend.jobs > 1:
        progress(f"{', '.join(stacks)} runs take turns on each machine: a firmware's ports "
                 f"are fixed (UDP 9002-9004, TCP 5761), so the other jobs wait for them")
    done = failed = diverged = 0
    began = time.monotonic()
    for summary in backend.map(todo):
        done += 1
        # A diverged run is a result (the controller lost the vehicle), not a failure.
        diverged += summary["status"] == STATUS_DIVERGED
        failed += summary["status"] not in (STATUS_FINISHED, STATUS_DIVERGED)
        eta = (time.monotonic() - began) / done * (total - done)
        note = f" ({summary['error']})" if summary["status"] != STATUS_FINISHED else ""
        progress(f"[{done}/{total}] {names[summary['run_dir']]}: {summary['status']}{note} "
                 f"in {summary['wall_s']:.1f} s; running {min(backend.jobs, total - done)}, "
                 f"failed {failed}, diverged {diverged}, ETA {eta:.0f} s")
    return failed + diverged


def run_campaign(spec: CampaignSpec, out: Path, backend, retry_failed: bool = False,
                 progress: Callable[[str], None] = print) -> dict[str, int]:
    """Run what is missing; returns counts of done, skipped, failed.

    Every run's scenario is built and checked before the first one starts.
    """
    runs_dir = Path(out) / "runs"
    refuse_other_engines(runs_dir, spec.engine)
    runs_dir.mkdir(parents=True, exist_ok=True)
    todo, skipped, kept_failed = [], 0, 0
    for run in spec.runs():
        run_dir = runs_dir / run.name
        if is_done(run_dir, spec.engine):
            skipped += 1
            continue
        if run_dir.exists():
            if attempted(run_dir) and not retry_failed:
                kept_failed += 1
                continue
            shutil.rmtree(run_dir)
        todo.append(spec.task(run, run_dir))
    progress(f"{len(spec.runs())} runs: {skipped} already finished, {kept_failed} failed before "
             f"(kept; --retry-failed reruns them), {len(todo)} to run on {backend.jobs} at once")
    failed = drive(todo, backend, progress)
    return {"ran": len(todo), "skipped": skipped, "failed": failed + kept_failed}
