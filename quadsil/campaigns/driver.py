"""Monte Carlo campaigns: running a spec's runs on a backend, and resuming.

A run is one complete graph in its own ROS domain (or, with engine simulate, the same
closed loop computed in one process), described as data (``RunTask``: the
scenario built and checked once, before any run starts, ``campaign_spec``) and run by a
backend (``backends``: this machine, or Dask). ``run_tasks`` is the one loop that runs tasks
on a backend and reports each; `run_scenario.py all all` uses it too. A run whose folder
holds a closed bag (or its arrays) and a manifest with status "finished" is done and
never run again.
"""

from __future__ import annotations

import math
import shutil
import time
from collections import Counter
from pathlib import Path
from typing import Callable

from quad_contract.runfolder import (BAG_DIR, ENGINE_BATCH, ENGINE_GRAPH, MANIFEST, SIGNALS_FILE,
                                     engine_of, read_manifest)
from quad_contract.topics import STATUS_DIVERGED, STATUS_FINISHED
from quadsil.scenario.stacks import takes_turns
from quadsil.campaigns.campaign_spec import CampaignSpec
from quadsil.scenario import run_keys
from quadsil.scenario.files import ScenarioError
from quadsil.campaigns.task import BatchTask, RunTask, runs_of


def is_done(run_dir: Path, engine: str = ENGINE_GRAPH) -> bool:
    """A manifest of engine that says finished, and its data: a closed bag (the graph's)
    or the arrays (simulate's and batch's)."""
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


def run_tasks(todo: list[RunTask | BatchTask], backend, progress: Callable[[str], None] = print) -> int:
    """Run the tasks on backend, report each as it ends; returns how many did not finish."""
    runs = [run for task in todo for run in runs_of(task)]
    total = len(runs)
    names = {run.run_dir: run.name for run in runs}
    stacks = sorted({t.scenario.controller for t in runs if takes_turns(t.scenario)})
    if stacks and backend.jobs > 1:
        progress(f"{', '.join(stacks)} runs take turns on each machine: a firmware's ports "
                 f"are fixed (UDP 9002-9004, TCP 5761), so the other jobs wait for them")
    counts: Counter = Counter()
    began = time.monotonic()
    for summaries in backend.map(todo):
        for summary in summaries:
            # A diverged run is a result (the controller lost the vehicle), not a failure.
            status = summary["status"]
            counts["diverged" if status == STATUS_DIVERGED else
                   "finished" if status == STATUS_FINISHED else "failed"] += 1
        done = sum(counts.values())
        elapsed = time.monotonic() - began
        eta = elapsed / done * (total - done)
        tally = (f"running {min(backend.jobs, len(todo))}, failed {counts['failed']}, "
                 f"diverged {counts['diverged']}, ETA {eta:.0f} s")
        if len(summaries) == 1:
            summary = summaries[0]
            note = f" ({summary['error']})" if summary["status"] != STATUS_FINISHED else ""
            progress(f"[{done}/{total}] {names[summary['run_dir']]}: {summary['status']}{note} "
                     f"in {summary['wall_s']:.1f} s; {tally}")
        else:
            progress(f"[{done}/{total}] a batch of {len(summaries)} runs in "
                     f"{summaries[0]['wall_s']:.1f} s, {done / elapsed:.1f} runs/s; {tally}")
            _report_unfinished(summaries, names, progress)
        for line in sorted({line for s in summaries for line in s.get("strays", [])}):
            progress(f"  note: killed a process the runs left behind: {line}")
    return counts["failed"] + counts["diverged"]


def _report_unfinished(summaries: list[dict], names: dict[str, str],
                       progress: Callable[[str], None], most: int = 5) -> None:
    """A batch's runs that did not finish, the first few by name."""
    unfinished = [s for s in summaries if s["status"] != STATUS_FINISHED]
    for summary in unfinished[:most]:
        note = f" ({summary['error']})" if summary["error"] else ""
        progress(f"  {names[summary['run_dir']]}: {summary['status']}{note}")
    if len(unfinished) > most:
        progress(f"  and {len(unfinished) - most} more; each run's manifest.json says why")


def batches(todo: list[RunTask], jobs: int, chunk: int | None = None) -> list[BatchTask]:
    """The batch engine's tasks: runs that share a batch key, in batches of at most chunk
    runs (batch.chunk_size by default), and one for each job where there are fewer runs:
    a batch's cost is mostly NumPy's calls, the same for 6 runs or 600."""
    from quadsil.engines import batch

    groups: dict = {}
    for task in todo:
        groups.setdefault(batch.batch_key(task.scenario), []).append(task)
    out = []
    for group in groups.values():
        most = chunk or batch.chunk_size(group[0].scenario)
        size = max(1, min(most, math.ceil(len(todo) / jobs)))
        count = math.ceil(len(group) / size)   # even batches: 10 runs in 3, 3, 4, not 4, 4, 2
        bounds = [len(group) * i // count for i in range(count + 1)]
        out += [BatchTask(tuple(group[a:b])) for a, b in zip(bounds, bounds[1:])]
    return out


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
    if spec.engine == ENGINE_BATCH:
        todo = batches(todo, backend.jobs)
        _note_runs_by_run(todo, progress)
    failed = run_tasks(todo, backend, progress)
    return {"ran": len(todo), "skipped": skipped, "failed": failed + kept_failed}


def _note_runs_by_run(todo: list[BatchTask], progress: Callable[[str], None]) -> None:
    """One line for each law the batch engine asks run by run (it has no BATCHED)."""
    from quadsil.engines.batch import runs_by_run
    from quad_controllers.laws import load_law

    for law in sorted({run.scenario.named(run_keys.LAW) for t in todo for run in t.runs}):
        if runs_by_run(load_law(law)):
            progress(f"law {law} has no BATCHED = True: the batch engine asks it run by run, "
                     f"as fast as simulate (quad_controllers.base.ControlLaw)")
