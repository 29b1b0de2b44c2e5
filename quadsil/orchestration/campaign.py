"""Monte Carlo campaigns: a spec file, its runs, and the backends that execute them.

A run is one complete graph in its own ROS domain, described as data (``RunTask``: the
scenario built and checked once, before any run starts) and run by one of two backends:
``LocalPool`` (this machine, runs forked from this process) or ``DaskCluster`` (each
worker starts a fresh interpreter for it, ``execute_run``). ``drive`` is the one loop
that runs tasks on a backend and reports each; `run_scenario.py all all` uses it too.
A run whose folder holds a closed bag and a manifest with status "finished" is done
and never run again.
"""

from __future__ import annotations

import dataclasses
import io
import itertools
import json
import math
import os
import shutil
import signal
import subprocess
import tarfile
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator


from quad_contract.runfolder import BAG_DIR, read_manifest
from run_analysis.metrics import DEFAULT_BAND, band_from_percent
from quad_contract import signals, topics
from quadsil.orchestration import children, forking, run_keys
from quadsil.orchestration import scenario as scenarios
from quadsil.orchestration import task as tasks
from quadsil.orchestration.orchestrator import takes_turns
from quadsil.orchestration.task import RunTask

INJECTIONS = ("actuator", "sensor", "both")


# What a sweep may not set: the spec's own keys set them for every run.
SET_BY_SPEC = {f"{topics.NOISE_NODE}:seed": "seeds", f"{topics.NOISE_NODE}:injection": "injections",
               f"{scenarios.SHARED}:duration": "duration", f"{topics.NOISE_NODE}:power": "scales"}


@dataclass(frozen=True)
class RunSpec:
    controller: str
    noise: str
    scale: float
    injection: str
    seed: int
    point: tuple[tuple[str, Any], ...] = ()  # the swept parameters' values: (NODE:NAME, value)

    @property
    def name(self) -> str:
        swept = "".join(f"_{coordinate_text(key, value)}" for key, value in self.point)
        return (f"{self.controller}_{self.noise}_x{self.scale:g}_{self.injection}{swept}"
                f"_seed{self.seed}")


def coordinate_text(key: str, value: Any) -> str:
    """A swept coordinate as a folder name takes it: quad_plant.mass=0.52."""
    node, _, name = key.partition(":")
    node = "shared" if node == scenarios.SHARED else node
    text = json.dumps(value, separators=(",", ":")) if isinstance(value, list) else (
        f"{value:g}" if isinstance(value, float) else str(value))
    return f"{node}.{name}={text}".replace("/", "_")


@dataclass
class CampaignSpec:
    path: Path
    controllers: list[str]
    noises: list[str]
    scales: list[float]
    injections: list[str]
    seeds: list[int]
    duration: float
    band: float = DEFAULT_BAND  # a fraction; the spec's band: is in percent
    params: dict[str, dict[str, Any]] = field(default_factory=dict)  # overrides, parsed once
    sweep: dict[str, list[Any]] = field(default_factory=dict)  # NODE:NAME -> its values

    @property
    def swept(self) -> list[str]:
        return list(self.sweep)

    def runs(self) -> list[RunSpec]:
        points = [tuple(zip(self.sweep, values)) for values in
                  itertools.product(*self.sweep.values())]
        return [RunSpec(c, n, s, i, seed, point) for c in self.controllers for n in self.noises
                for s in self.scales for i in self.injections for point in points
                for seed in self.seeds]

    def task(self, run: RunSpec, run_dir: Path) -> RunTask:
        """The run as data: its scenario built and checked here, with the noise scaled."""
        overrides = {section: dict(values) for section, values in self.params.items()}
        for key, value in run.point:
            section, _, name = key.partition(":")
            overrides.setdefault(section, {})[name] = value
        overrides.setdefault(topics.NOISE_NODE, {})["injection"] = run.injection
        scenario = scenarios.build(run.noise, run.controller, overrides,
                                   named={run_keys.DURATION: self.duration, run_keys.SEED: run.seed})
        return RunTask(scaled_noise(scenario, run.scale), str(run_dir),
                       {"scale": run.scale, "injection": run.injection, **dict(run.point)})


def scaled_noise(scenario: scenarios.Scenario, scale: float) -> scenarios.Scenario:
    """A copy of scenario with the noise RMS of every channel times scale (power: scale^2)."""
    sections = {name: dict(values) for name, values in scenario.sections.items()}
    section = sections.setdefault(topics.NOISE_NODE, {})
    for name in ("power", "sensor_power"):
        value = [p * scale ** 2 for p in scenario.value(topics.NOISE_NODE, name)]
        try:
            section[name] = scenarios.NODE_SPECS[topics.NOISE_NODE][name].check(value)
        except ValueError as err:
            raise scenarios.ScenarioError(f"scale {scale:g}: {topics.NOISE_NODE}: {name}: "
                                          f"{err}") from None
    return dataclasses.replace(scenario, sections=sections)


def _list(data: dict, key: str, path: Path, kind: str) -> list:
    """A non-empty list without repeats; kind 'name' (text) or 'number' (finite, not a bool)."""
    value = data.get(key)

    def fits(v: Any) -> bool:
        if kind == "name":
            return isinstance(v, str) and bool(v)
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    if not isinstance(value, list) or not value or not all(fits(v) for v in value):
        raise scenarios.ScenarioError(f"{path}: {key}: expected a non-empty list of "
                                      f"{'names' if kind == 'name' else 'finite numbers'}, "
                                      f"got {value!r}")
    repeated = sorted({str(v) for v in value if value.count(v) > 1})
    if repeated:  # the second run of the same name was refused, and the campaign said finished
        raise scenarios.ScenarioError(f"{path}: {key}: {', '.join(repeated)} given twice")
    return value


def _seeds(data: dict, path: Path) -> list[int]:
    """seeds: N (seeds 0..N-1) or a list of distinct integers >= 0."""
    seeds = data.get("seeds")
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise scenarios.ScenarioError(f"{path}: seeds: expected a count >= 1 or a list of "
                                          f"seeds, got {seeds}")
        return list(range(seeds))
    values = _list(data, "seeds", path, "number")
    if not all(isinstance(v, int) and v >= 0 for v in values):
        raise scenarios.ScenarioError(f"{path}: seeds: expected integers >= 0, got {values}")
    return values


def _sweep(data: dict, path: Path, controllers: list[str], noise: str) -> dict[str, list[Any]]:
    """sweep: {NODE:NAME: [values]}: each key a known parameter, each list non-empty, of one
    type, without repeats, and every value in the parameter's range."""
    sweep = data.get("sweep") or {}
    if not isinstance(sweep, dict):
        raise scenarios.ScenarioError(f"{path}: sweep: expected NODE:NAME: [values, ...], "
                                      f"got {sweep!r}")
    for key, values in sweep.items():
        where = f"{path}: sweep: {key}"
        if key in SET_BY_SPEC:
            raise scenarios.ScenarioError(f"{where}: set by the spec's {SET_BY_SPEC[key]}: key")
        section, sep, name = str(key).partition(":")
        scenarios.refuse_run_naming({section: {name: None}}, f"{path}: sweep")
        if not (sep and section and name):
            raise scenarios.ScenarioError(f"{where}: expected NODE:NAME (NODE one of "
                                          f"{', '.join([scenarios.SHARED, *scenarios.NODE_SPECS])})")
        if not isinstance(values, list) or not values:
            raise scenarios.ScenarioError(f"{where}: expected a non-empty list of values, "
                                          f"got {values!r}")
        kinds = {_kind(v) for v in values}
        if len(kinds) > 1:
            raise scenarios.ScenarioError(f"{where}: values of mixed types {values!r}; give "
                                          f"all numbers, all lists or all names")
        if len({json.dumps(v) for v in values}) < len(values):
            raise scenarios.ScenarioError(f"{where}: a value is given twice in {values!r}")
        for value, controller in itertools.product(values, controllers):
            try:
                scenarios.build(noise, controller, {section: {name: value}})
            except scenarios.ScenarioError as err:
                text = str(err).replace("command line: ", "", 1)
                raise scenarios.ScenarioError(f"{path}: sweep: {text}") from None
    return {str(k): list(v) for k, v in sweep.items()}


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "number"
    return type(value).__name__


SCHEDULER_TIMEOUT = 10.0   # s to reach a Dask scheduler (Dask's own 30 s, then a traceback)
MAX_SCALE = 1e3            # noise scales: a thousand times the scenario's rms at most
MAX_RUNS = 5000            # a campaign beyond this needs max_runs (--max-runs) to say so
# Controllers a campaign cannot run by itself: their controller joins from outside.
NEEDS_OUTSIDE = (topics.EXTERNAL_CONTROLLER,
                 *(name for name, stack in topics.FLIGHT_STACKS.items() if stack.outside))


def run_count(controllers: list, noises: list, scales: list, injections: list,
              seeds: list, sweep: dict[str, list]) -> int:
    """How many runs a spec means, before any is built."""
    return math.prod(map(len, (controllers, noises, scales, injections, seeds,
                               *sweep.values())))


def load_spec(spec: Path | str | dict, max_runs: int = MAX_RUNS) -> CampaignSpec:
    """Read and check a campaign spec (a file, or its keys as a dict); every run's
    scenario is built and checked too. A spec of more than max_runs runs is refused
    before anything is built, saying how many it means."""
    if isinstance(spec, dict):
        path, data = Path("campaign"), spec
    else:
        path = Path(spec)
        # As scenario files are read: 1e2 is a number, a key given twice is an error.
        data = scenarios.read_yaml_file(path, "campaign file")
    known = {"controllers", "noises", "scales", "injections", "seeds", "duration", "band",
             "params", "sweep"}
    if not isinstance(data, dict) or set(data) - known:
        extra = sorted(set(data) - known) if isinstance(data, dict) else data
        raise scenarios.ScenarioError(f"{path}: unknown keys {extra} (valid: {', '.join(sorted(known))})")
    seeds = _seeds(data, path)
    scales = [float(s) for s in _list(data, "scales", path, "number")]
    if any(not 0 <= s <= MAX_SCALE for s in scales):
        raise scenarios.ScenarioError(f"{path}: scales: expected numbers from 0 to "
                                      f"{MAX_SCALE:g}, got {scales}")
    injections = _list(data, "injections", path, "name")
    if set(injections) - set(INJECTIONS):
        raise scenarios.ScenarioError(f"{path}: injections: expected {', '.join(INJECTIONS)}, "
                                      f"got {injections}")
    duration = data.get("duration", 20.0)
    if (not isinstance(duration, (int, float)) or isinstance(duration, bool)
            or not math.isfinite(duration) or duration <= 0):
        raise scenarios.ScenarioError(f"{path}: duration: expected a number > 0, got {duration!r}")
    try:
        band = band_from_percent(data.get("band"), f"{path}: band")
    except ValueError as err:
        raise scenarios.ScenarioError(str(err)) from None
    texts = data.get("params") or []
    if not isinstance(texts, list) or not all(isinstance(t, str) for t in texts):
        raise scenarios.ScenarioError(f"{path}: params: expected a list of NODE:NAME=VALUE, "
                                      f"got {texts!r}")
    params: dict[str, dict[str, Any]] = {}
    for text in texts:
        section, name, value = scenarios.parse_param(text)
        params.setdefault(section, {})[name] = value
    scenarios.refuse_run_naming(params, f"{path}: params")
    for section, values in params.items():
        if "injection" in values:   # each run's own, from injections: (it was ignored)
            raise scenarios.ScenarioError(f"{path}: params: {section}:injection is set by the "
                                          f"spec's injections: key")
    controllers = _list(data, "controllers", path, "name")
    outside = [c for c in controllers if c in NEEDS_OUTSIDE]
    if outside:
        raise scenarios.ScenarioError(f"{path}: controllers: {outside[0]} waits for a "
                                      f"controller from outside each run, which a campaign "
                                      f"does not bring; run it with run_scenario.py NOISE "
                                      f"{outside[0]}")
    noises = _list(data, "noises", path, "name")
    sweep_lists = data.get("sweep") if isinstance(data.get("sweep"), dict) else {}
    count = run_count(controllers, noises, scales, injections, seeds,
                      {k: v for k, v in sweep_lists.items() if isinstance(v, list)})
    if count > max_runs:
        raise scenarios.ScenarioError(f"{path}: {count} runs; more than {max_runs} must be "
                                      f"asked for (--max-runs {count}, or max_runs= in Python)")
    sweep = _sweep(data, path, controllers, noises[0])
    spec = CampaignSpec(path, controllers, noises, scales, injections, seeds, float(duration),
                        band, params, sweep)
    for run in spec.runs():  # each run's scenario, as it will run: duration, seed, scale
        try:
            spec.task(run, Path(run.name))
        except scenarios.ScenarioError as err:
            raise scenarios.ScenarioError(f"{path}: run {run.name}: {err}") from None
    return spec


def is_done(run_dir: Path) -> bool:
    """A closed bag and a manifest that says finished."""
    try:
        return (read_manifest(run_dir).get("status") == "finished"
                and (Path(run_dir) / BAG_DIR / "metadata.yaml").is_file())
    except (OSError, ValueError):
        return False


def attempted(run_dir: Path) -> bool:
    """A run that ended on its own (failed, diverged, incomplete), not one cut short."""
    try:
        return read_manifest(run_dir).get("status") not in (None, "interrupted")
    except (OSError, ValueError):
        return False


def execute_run(task: RunTask) -> dict[str, Any]:
    """Run one task in a fresh interpreter and summarise its folder (a Dask worker's job)."""
    began = time.monotonic()
    env = dict(os.environ, QUADSIL_DIE_WITH_PARENT="1")
    # In the caller's folder, where plug-in laws import from, as for a single run.
    proc = subprocess.run(tasks.command(task),
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    return summarise(task.run_dir, proc.returncode, proc.stderr, began)


def execute_run_and_return_it(task: RunTask) -> dict[str, Any]:
    """Run one task in a folder of this worker's own and return the folder with the summary.

    For clusters without a shared file system: the run writes into a temporary folder
    on the worker (its Dask local directory), which is packed (tar, every byte as
    written), removed, and sent back; the client unpacks it at task.run_dir. Dask
    retries the task of a worker that dies mid-run; the retry starts in a new folder.
    """
    here = Path(tempfile.mkdtemp(prefix="quadsil-run-", dir=_worker_directory()))
    try:
        local = dataclasses.replace(task, run_dir=str(here / Path(task.run_dir).name))
        summary = execute_run(local)
        packing = time.monotonic()
        archive = io.BytesIO()
        with tarfile.open(fileobj=archive, mode="w") as tar:
            tar.add(local.run_dir, arcname=".")
        summary.update(run_dir=task.run_dir, archive=archive.getvalue(),
                       pack_s=time.monotonic() - packing)
        return summary
    finally:
        shutil.rmtree(here, ignore_errors=True)


def _worker_directory() -> str | None:
    try:
        from dask.distributed import get_worker
        return get_worker().local_directory
    except (ImportError, ValueError):  # not on a Dask worker: the system's temp folder
        return None


def unpack_run(summary: dict[str, Any]) -> dict[str, Any]:
    """Store a returned run folder at its run_dir, whole or not at all; the summary without it."""
    summary = dict(summary)
    archive = summary.pop("archive")
    began = time.monotonic()
    run_dir = Path(summary["run_dir"])
    incoming = run_dir.with_name(f".incoming-{run_dir.name}")
    shutil.rmtree(incoming, ignore_errors=True)
    incoming.mkdir(parents=True)
    with tarfile.open(fileobj=io.BytesIO(archive), mode="r") as tar:
        tar.extractall(incoming, filter="data")
    shutil.rmtree(run_dir, ignore_errors=True)
    os.replace(incoming, run_dir)
    summary["unpack_s"] = time.monotonic() - began
    return summary


def summarise(run_dir: str, returncode: int, stderr: str, began: float) -> dict[str, Any]:
    """What a campaign reports of one ended run."""
    try:
        status = read_manifest(Path(run_dir)).get("status", "failed")
    except (OSError, ValueError):
        status = "failed"
    last = stderr.strip().splitlines()[-1:] or [""]
    return {"run_dir": run_dir, "status": status, "returncode": returncode,
            "error": last[0] if returncode else "", "wall_s": time.monotonic() - began}


class _LocalRun:
    """One run, forked from this process when it can be (see LocalPool)."""

    def __init__(self, task: RunTask) -> None:
        self.run_dir = task.run_dir
        self.began = time.monotonic()
        self.stderr = tempfile.TemporaryFile()
        if forking.fork_is_safe():
            with open(os.devnull, "wb") as devnull:
                self.proc = forking.fork_call(
                    lambda: tasks.run(task), tasks.title(task), "quadsil",
                    stdout_fd=devnull.fileno(), stderr_fd=self.stderr.fileno(),
                    new_session=False)
        else:
            self.proc = subprocess.Popen(
                tasks.command(task), stdout=subprocess.DEVNULL, stderr=self.stderr,
                env=dict(os.environ, QUADSIL_DIE_WITH_PARENT="1"))
        self.pidfd = os.pidfd_open(self.proc.pid)

    def exited(self) -> bool:
        return self.proc.poll() is not None

    def summary(self) -> dict[str, Any]:
        os.close(self.pidfd)
        self.stderr.seek(0)
        err = self.stderr.read().decode(errors="replace")
        self.stderr.close()
        return summarise(self.run_dir, self.proc.wait(), err, self.began)


class LocalPool:
    """Runs in parallel on this machine, up to jobs at once.

    This process imports what a run needs once and forks every run from that image
    (each run then forks its nodes), which saves each run the start of five fresh
    interpreters; results are the same as for a run started by hand.
    """

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs

    def map(self, todo: list[RunTask]) -> Iterator[dict[str, Any]]:
        _preload_runs()
        pending, live = list(todo), []
        try:
            with signals.interrupts_deferred():  # not raised inside waitpid, see there
                while pending or live:
                    while pending and len(live) < self.jobs:
                        live.append(_LocalRun(pending.pop(0)))
                    children.wait_any(live, 0.2)
                    signals.check_interrupt()
                    for run in [r for r in live if r.exited()]:
                        live.remove(run)
                        yield run.summary()
        except BaseException:
            for run in live:  # each closes its bag and stops its nodes
                run.proc.send_signal(signal.SIGINT)
            for run in live:
                run.proc.wait()
            raise


def _preload_runs() -> None:
    """Import the CLI, the orchestrator and the nodes' code, for forked runs."""
    from quadsil.orchestration import orchestrator  # noqa: F401  (a forked task runs it)
    forking.preload(orchestrator.NODE_MODULES.values())


class DaskCluster:
    """Runs as Dask tasks: each task is one complete graph on the worker that takes it.

    By default each worker runs in a folder of its own and returns the run folder to
    this process, which stores it under the campaign's folder (no shared file system
    needed). shared_out: the workers write into the campaign's folder themselves, which
    must then be a path every worker can write and this machine can read.
    """

    def __init__(self, address: str, shared_out: bool = False) -> None:
        from dask.distributed import Client
        try:
            self.client = Client(address, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as err:
            raise scenarios.ScenarioError(
                f"scheduler {address}: no Dask scheduler answered within "
                f"{SCHEDULER_TIMEOUT:g} s ({type(err).__name__})") from None
        self.jobs = sum(self.client.nthreads().values())
        self.shared_out = shared_out

    def map(self, todo: list[RunTask]) -> Iterator[dict[str, Any]]:
        from dask.distributed import as_completed as dask_completed
        job = execute_run if self.shared_out else execute_run_and_return_it
        futures = [self.client.submit(job, task, pure=False) for task in todo]
        for future in dask_completed(futures):
            summary = future.result()
            yield summary if self.shared_out else unpack_run(summary)

    def close(self) -> None:
        self.client.close()


def drive(todo: list[RunTask], backend, progress: Callable[[str], None] = print) -> int:
    """Run the tasks on backend, report each as it ends; returns how many did not finish."""
    total = len(todo)
    names = {task.run_dir: task.name for task in todo}
    stacks = sorted({t.scenario.controller for t in todo if takes_turns(t.scenario)})
    if stacks and backend.jobs > 1:
        progress(f"{', '.join(stacks)} runs take turns on each machine: a firmware's ports "
                 f"are fixed (UDP 9002-9004, TCP 5761), so the other jobs wait for them")
    done = failed = 0
    began = time.monotonic()
    for summary in backend.map(todo):
        done += 1
        failed += summary["status"] != "finished"
        eta = (time.monotonic() - began) / done * (total - done)
        note = f" ({summary['error']})" if summary["status"] != "finished" else ""
        progress(f"[{done}/{total}] {names[summary['run_dir']]}: {summary['status']}{note} "
                 f"in {summary['wall_s']:.1f} s; running {min(backend.jobs, total - done)}, "
                 f"failed {failed}, ETA {eta:.0f} s")
    return failed


def run_campaign(spec: CampaignSpec, out: Path, backend, retry_failed: bool = False,
                 progress: Callable[[str], None] = print) -> dict[str, int]:
    """Run what is missing; returns counts of done, skipped, failed.

    Every run's scenario is built and checked before the first one starts.
    """
    runs_dir = Path(out) / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    todo, skipped, kept_failed = [], 0, 0
    for run in spec.runs():
        run_dir = runs_dir / run.name
        if is_done(run_dir):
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
