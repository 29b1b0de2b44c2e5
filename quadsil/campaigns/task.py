"""One run of a campaign as data, and running it: here, forked, or in a fresh interpreter.

A ``RunTask`` holds the scenario already built and checked (once, before any run of the
campaign starts), the run folder, its tags and how long to wait for an external
controller, and its engine: the graph of ROS processes (a bag), or ``simulate``, the
same closed loop computed in one process (``simulate_run``: RUN/signals.npz, no ROS).
A ``BatchTask`` is runs of the batch engine computed together (``simulate_batch``),
each written as simulate writes its own. ``run_task`` runs either in this process;
``command`` is the fresh interpreter that does the same (``python -m
quadsil.campaigns.task -``, the task's JSON on its stdin; for Dask workers);
``title`` is what ``ps`` shows for it.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from quad_contract import signals, topics
from quad_contract.runfolder import ENGINE_GRAPH, ENGINE_SIMULATE, write_manifest
from quadsil.graph.children import RUN_MARK
from quadsil.errors import RunError
from quadsil.scenario.files import Scenario


@dataclass(frozen=True)
class RunTask:
    scenario: Scenario
    run_dir: str
    tags: dict[str, Any] = field(default_factory=dict)
    wait: float = 60.0
    label: str = ""  # how progress lines name it; the run folder's name by default
    engine: str = ENGINE_GRAPH  # or ENGINE_SIMULATE, ENGINE_BATCH

    @property
    def name(self) -> str:
        return self.label or Path(self.run_dir).name

    def to_json(self) -> str:
        s = self.scenario
        return json.dumps({"noise": s.noise, "controller": s.controller,
                           "files": [str(f) for f in s.files], "sections": s.sections,
                           "run_dir": self.run_dir, "tags": self.tags, "wait": self.wait,
                           "label": self.label, "engine": self.engine})

    @classmethod
    def from_json(cls, text: str) -> "RunTask":
        data = json.loads(text)
        scenario = Scenario(data["noise"], data["controller"], [Path(f) for f in data["files"]],
                            data["sections"])
        return cls(scenario, data["run_dir"], data["tags"], data["wait"], data["label"],
                   data["engine"])


def title(task: RunTask | BatchTask) -> list[str]:
    """The command line ps shows for the run: the CLI call it stands for."""
    if isinstance(task, BatchTask):
        return ["quadsil", "batch", f"{len(task.runs)} runs", task.runs[0].run_dir]
    return ["python", "-m", "quadsil", task.scenario.noise, task.scenario.controller,
            "--out", task.run_dir]


def command(task: RunTask | BatchTask) -> list[str]:
    """A fresh interpreter that runs task (where this process may not fork); it reads the
    task's JSON on its stdin (a batch of 225 runs is more than an argument may hold)."""
    return [sys.executable, "-m", "quadsil.campaigns.task", "-", first_run_dir(task)]  # ps


def run_task(task: RunTask | BatchTask) -> int:
    """Run the task here; the exit code of the CLI (0, 1, 130), its messages on stderr."""
    signals.handle_interrupts()
    if in_process(task):   # what it starts is found by this after it ends (children.marked)
        os.environ[RUN_MARK] = first_run_dir(task)
    if isinstance(task, BatchTask):
        errors = [e for e in simulate_batch(task).values() if e]
        for error in errors[:3]:
            print(f"error: {error}", file=sys.stderr)
        return 1 if errors else 0
    if task.engine == ENGINE_SIMULATE:
        error = simulate_run(task)
        if error:
            print(f"error: {error}", file=sys.stderr)
        return 1 if error else 0
    return run_and_print(task.scenario, Path(task.run_dir), wait=task.wait, tags=task.tags)


def in_process(task: RunTask | BatchTask) -> bool:
    """A task of an engine that computes its runs in one process (simulate, batch)."""
    return isinstance(task, BatchTask) or task.engine != ENGINE_GRAPH


def runs_of(task: RunTask | BatchTask) -> tuple[RunTask, ...]:
    """The runs a task computes: a batch's, or the one."""
    return task.runs if isinstance(task, BatchTask) else (task,)


def first_run_dir(task: RunTask | BatchTask) -> str:
    return runs_of(task)[0].run_dir


def record_end(task: RunTask | BatchTask, why: str, strays: list[str]) -> None:
    """After an in-process task's process ended: each run it left without a manifest of
    an ended run is failed, saying why (its process crashed); the processes it left
    behind, killed, are named in every run's manifest."""
    from quad_contract.runfolder import read_manifest
    from quadsil.engines.closed_loop import manifest_labels

    for run in runs_of(task):
        try:
            manifest = read_manifest(Path(run.run_dir))
        except (OSError, ValueError):
            manifest = {}
        crashed = "status" not in manifest   # these engines write it once, at the run's end
        if crashed:
            Path(run.run_dir).mkdir(parents=True, exist_ok=True)
            manifest = {**manifest_labels(run.scenario, run.engine), "tags": dict(run.tags),
                        "status": topics.STATUS_FAILED, "error": why}
        if strays:
            manifest["strays_killed"] = strays
        if crashed or strays:
            write_manifest(Path(run.run_dir), manifest)


def simulate_run(task: RunTask) -> str:
    """The task's closed loop computed here (quadsil.simulate's), written as a run folder:
    params.yaml, signals.npz, then manifest.json (last: a folder without it is no run).
    Returns "" when the run finished or diverged, else why it failed (the manifest says
    so too)."""
    from quadsil.engines.closed_loop import simulate_scenario

    labels = _start_folder(task, _build_labels())
    began = time.perf_counter()
    try:
        data = simulate_scenario(task.scenario)
    except Exception as err:  # a plug-in law that raises: this run failed, not the campaign
        data = err
    return _end_folder(task, labels, data, {"wall_time_s": time.perf_counter() - began})


def _build_labels() -> dict[str, Any]:
    """What the code that computes a run is: the same for every run of a batch (git
    describe takes 10 to 30 ms, once per run was seconds a batch)."""
    from quadsil.scenario.describe import git_commit, versions
    return {"git_commit": git_commit(), "versions": versions()}


def _start_folder(task: RunTask, build: dict[str, Any]) -> dict[str, Any]:
    """The run folder with its params.yaml; the labels its manifest will carry."""
    from quadsil.engines.closed_loop import manifest_labels
    from quadsil.scenario.describe import tag_units

    run_dir = Path(task.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "params.yaml").write_text(task.scenario.to_yaml())
    return {**manifest_labels(task.scenario, task.engine), "tags": dict(task.tags),
            "tag_units": tag_units(dict(task.tags)), "params_file": "params.yaml", **build,
            "started_at": datetime.now(timezone.utc).isoformat()}


def _end_folder(task: RunTask, labels: dict[str, Any], data: Any, timing: dict[str, Any]) -> str:
    """signals.npz, then the manifest (data: the RunData, or the exception that failed the
    run); returns "" or why the run failed."""
    from run_analysis.reader import write_signals

    run_dir = Path(task.run_dir)
    if isinstance(data, Exception):
        error = f"{task.scenario.controller}: {type(data).__name__}: {data}"
        write_manifest(run_dir, {**labels, "status": topics.STATUS_FAILED, "error": error})
        return error
    write_signals(run_dir, data)
    write_manifest(run_dir, {**data.manifest, **labels, **timing})
    return ""


@dataclass(frozen=True)
class BatchTask:
    """Runs the batch engine computes together (they share a batch.batch_key)."""

    runs: tuple[RunTask, ...]

    def to_json(self) -> str:
        return json.dumps([json.loads(run.to_json()) for run in self.runs])

    @classmethod
    def from_json(cls, text: str) -> "BatchTask":
        return cls(tuple(RunTask.from_json(json.dumps(run)) for run in json.loads(text)))


def simulate_batch(batch: BatchTask) -> dict[str, str]:
    """The batch's runs computed together (quadsil.engines.batch), each written as
    simulate_run writes it. Returns each run folder's error ("" for finished or diverged)."""
    from quad_plant.jit import kernel_name
    from quadsil.engines.batch import simulate_scenarios

    build = _build_labels()
    labels = [_start_folder(task, build) for task in batch.runs]
    began = time.perf_counter()
    results = simulate_scenarios([task.scenario for task in batch.runs])
    wall = time.perf_counter() - began
    timing = {"wall_time_s": wall / len(batch.runs),
              "batch": {"runs": len(batch.runs), "wall_time_s": wall, "kernel": kernel_name()}}
    return {task.run_dir: _end_folder(task, start, data, timing)
            for task, start, data in zip(batch.runs, labels, results)}


NOTHING_STARTED = "interrupted before anything started; nothing was written"


def run_and_print(scenario: Scenario, run_dir: Path, *, wait: float = 60.0,
                  domain_id: int | None = None, band: float | None = None,
                  tags: dict[str, object] | None = None) -> int:
    """One scenario run in this process (run_scenario), as the CLI reports it: 0 finished,
    1 failed (why, on stderr), 130 interrupted.

    band: print the metrics table at that settling band (a fraction); None prints none.
    """
    from quadsil.graph.run import run_scenario  # rclpy's import is slow: not for --help

    try:
        print(f"running {scenario.noise} / {scenario.controller} -> {run_dir}", flush=True)
        result = run_scenario(scenario, run_dir, wait=wait, domain_id=domain_id,
                              progress=lambda text: print(text, flush=True),
                              tags=dict(tags or {}), in_this_process=True)
    except KeyboardInterrupt:
        print(f"interrupted; partial run in {run_dir}" if run_dir.exists() else NOTHING_STARTED,
              file=sys.stderr)
        return 130
    except RunError as err:
        print(f"error: {err} (logs: {run_dir / 'logs'})", file=sys.stderr)
        return 1
    print_summary(result)
    if band is not None:
        print_metrics(result.run_dir, result.manifest, band)
    return 0


def print_summary(result) -> None:
    """What the run wrote and how fast it ran (result: orchestrator.RunResult)."""
    m = result.manifest
    duration = m["duration_s"]
    print(f"bag: {result.run_dir / m['bag']}")
    print(f"manifest: {result.run_dir / 'manifest.json'}")
    print("messages: " + ", ".join(f"{t} {n}" for t, n in sorted(m["message_counts"].items())))
    print(f"simulated {duration:g} s in {result.wall_time:.2f} s wall "
          f"(real-time factor {duration / result.wall_time:.1f}x end to end, "
          f"{duration / result.stepping_time:.1f}x while stepping)")
    for text in m.get("exited_after_end", []):
        print(f"note: {text} after the plant's end; every message was recorded")
    for line in m.get("strays_killed", []):
        print(f"note: killed a process the run's nodes left behind: {line}")


def print_metrics(run_dir: Path, manifest: dict[str, Any], band: float) -> None:
    """The run's step metrics at a settling band of band (a fraction), over its window, and
    how it kept time."""
    from quad_contract.status import loops_line, timing_line
    from run_analysis import metrics
    from run_analysis.reader import load_run

    run = load_run(run_dir)
    if metrics.scored_as_steps(run):
        print(f"metrics (settling band {metrics.percent_text(band)}, held at least "
              f"{metrics.DEFAULT_HOLD:g} s to the end of each step's window: "
              f"{metrics.window_text({metrics.run_window(run)})}):")
        print(metrics.metrics_table(metrics.run_metrics(run, band=band)))
    else:
        print(f"tracking metrics (references: {metrics.reference_shape(run)}, the whole run):")
        print(metrics.tracking_table(metrics.tracking_metrics(run)))
    for line in (timing_line(manifest.get("timing")), loops_line(manifest)):
        if line:
            print(line)


def main() -> int:
    if os.environ.pop("QUADSIL_DIE_WITH_PARENT", None):  # a campaign's run: end with it
        signals.die_with_parent()
    text = sys.stdin.read() if sys.argv[1] == "-" else sys.argv[1]
    return run_task(BatchTask.from_json(text) if text.startswith("[") else RunTask.from_json(text))


if __name__ == "__main__":
    signals.exit_now(main())
