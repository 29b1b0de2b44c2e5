"""Monte Carlo campaigns: a spec file, its runs, and the backends that execute them.

A run is one complete `run_scenario.py` graph in its own process group and ROS domain;
both backends call the same ``execute_run`` (a local thread pool that waits on run
processes, or a Dask cluster whose workers run them where they are). A run whose folder
holds a closed bag and a manifest with status "finished" is done and never run again.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import yaml

from metrics_recorder.bag import BAG_DIR, read_manifest
from quadsil import scenario as scenarios
from quadsil import topics

REPO = Path(__file__).resolve().parent.parent
INJECTIONS = ("actuator", "sensor", "both")


@dataclass(frozen=True)
class RunSpec:
    controller: str
    noise: str
    scale: float
    injection: str
    seed: int

    @property
    def name(self) -> str:
        return f"{self.controller}_{self.noise}_x{self.scale:g}_{self.injection}_seed{self.seed}"


@dataclass
class CampaignSpec:
    path: Path
    controllers: list[str]
    noises: list[str]
    scales: list[float]
    injections: list[str]
    seeds: list[int]
    duration: float
    band: float = 2.0
    params: list[str] = field(default_factory=list)

    def runs(self) -> list[RunSpec]:
        return [RunSpec(c, n, s, i, seed) for c in self.controllers for n in self.noises
                for s in self.scales for i in self.injections for seed in self.seeds]

    def arguments(self, run: RunSpec, run_dir: Path) -> list[str]:
        """run_scenario.py's arguments for one run."""
        base = scenarios.build(run.noise, run.controller)
        power = [p * run.scale ** 2 for p in base.value(topics.NOISE_NODE, "power")]
        sensor = [p * run.scale ** 2 for p in base.value(topics.NOISE_NODE, "sensor_power")]
        args = [run.noise, run.controller, "--seed", str(run.seed),
                "--duration", repr(self.duration), "--out", str(run_dir), "--band", repr(self.band),
                "--no-metrics",
                "-p", f"noise_injector:power={power}", "-p", f"noise_injector:sensor_power={sensor}",
                "-p", f"noise_injector:injection={run.injection}"]
        for p in self.params:
            args += ["-p", p]
        return args


def _list(data: dict, key: str, path: Path, kind: type) -> list:
    value = data.get(key)
    if not isinstance(value, list) or not value or not all(isinstance(v, kind) for v in value):
        raise scenarios.ScenarioError(f"{path}: {key}: expected a non-empty list of "
                                      f"{kind.__name__}, got {value!r}")
    return value


def load_spec(path: Path) -> CampaignSpec:
    """Read and check a campaign spec; every run's scenario is checked too."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise scenarios.ScenarioError(f"{path}: campaign file not found") from None
    except yaml.YAMLError:
        raise scenarios.ScenarioError(f"{path}: not valid YAML") from None
    known = {"controllers", "noises", "scales", "injections", "seeds", "duration", "band", "params"}
    if not isinstance(data, dict) or set(data) - known:
        extra = sorted(set(data) - known) if isinstance(data, dict) else data
        raise scenarios.ScenarioError(f"{path}: unknown keys {extra} (valid: {', '.join(sorted(known))})")
    seeds = data.get("seeds")
    seeds = list(range(seeds)) if isinstance(seeds, int) and seeds > 0 else _list(data, "seeds", path, int)
    scales = [float(s) for s in _list(data, "scales", path, (int, float))]
    if any(s < 0 for s in scales):
        raise scenarios.ScenarioError(f"{path}: scales: expected numbers >= 0, got {scales}")
    injections = _list(data, "injections", path, str)
    if set(injections) - set(INJECTIONS):
        raise scenarios.ScenarioError(f"{path}: injections: expected {', '.join(INJECTIONS)}, "
                                      f"got {injections}")
    duration = data.get("duration", 20.0)
    if not isinstance(duration, (int, float)) or duration <= 0:
        raise scenarios.ScenarioError(f"{path}: duration: expected a number > 0, got {duration!r}")
    spec = CampaignSpec(path, _list(data, "controllers", path, str), _list(data, "noises", path, str),
                        scales, injections, seeds, float(duration), float(data.get("band", 2.0)),
                        list(data.get("params") or []))
    for c in spec.controllers:
        for n in spec.noises:
            scenarios.build(n, c)  # unknown names fail here, with a "did you mean"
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


_LIVE: set[subprocess.Popen] = set()  # this process's running runs, to interrupt them
_LIVE_LOCK = threading.Lock()


def execute_run(args: list[str], run_dir: str) -> dict[str, Any]:
    """Run one graph (on whatever machine calls this) and summarise its folder."""
    began = time.monotonic()
    env = dict(os.environ, QUADSIL_DIE_WITH_PARENT="1")
    # In the caller's folder, where plug-in laws import from, as for a single run.
    proc = subprocess.Popen([sys.executable, str(REPO / "run_scenario.py"), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    with _LIVE_LOCK:
        _LIVE.add(proc)
    try:
        _, err = proc.communicate()
    finally:
        with _LIVE_LOCK:
            _LIVE.discard(proc)
    try:
        status = read_manifest(Path(run_dir)).get("status", "failed")
    except (OSError, ValueError):
        status = "failed"
    last = err.strip().splitlines()[-1:] or [""]
    return {"run_dir": run_dir, "status": status, "returncode": proc.returncode,
            "error": last[0] if proc.returncode else "", "wall_s": time.monotonic() - began}


def interrupt_live_runs() -> None:
    """SIGINT every run this process started: each closes its bag and stops its nodes."""
    with _LIVE_LOCK:
        for proc in _LIVE:
            proc.send_signal(signal.SIGINT)


class LocalPool:
    """Runs in parallel on this machine, up to jobs at once (each its own process group)."""

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs

    def map(self, tasks: list[tuple[list[str], str]]) -> Iterator[dict[str, Any]]:
        pool = ThreadPoolExecutor(max_workers=self.jobs)
        try:
            futures = [pool.submit(execute_run, args, run_dir) for args, run_dir in tasks]
            for future in as_completed(futures):
                yield future.result()
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            interrupt_live_runs()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


class DaskCluster:
    """Runs as Dask tasks: each task is one complete graph on the worker that takes it."""

    def __init__(self, address: str) -> None:
        from dask.distributed import Client
        self.client = Client(address)
        self.jobs = sum(self.client.nthreads().values())

    def map(self, tasks: list[tuple[list[str], str]]) -> Iterator[dict[str, Any]]:
        from dask.distributed import as_completed as dask_completed
        futures = [self.client.submit(execute_run, args, run_dir, pure=False)
                   for args, run_dir in tasks]
        for future in dask_completed(futures):
            yield future.result()

    def close(self) -> None:
        self.client.close()


def run_campaign(spec: CampaignSpec, out: Path, backend, retry_failed: bool = False,
                 progress: Callable[[str], None] = print) -> dict[str, int]:
    """Run what is missing; returns counts of done, skipped, failed."""
    runs_dir = Path(out) / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    tasks, skipped, kept_failed = [], 0, 0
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
        tasks.append((spec.arguments(run, run_dir), str(run_dir)))
    total = len(tasks)
    progress(f"{len(spec.runs())} runs: {skipped} already finished, {kept_failed} failed before "
             f"(kept; --retry-failed reruns them), {total} to run on {backend.jobs} at once")
    done = failed = 0
    began = time.monotonic()
    for summary in backend.map(tasks):
        done += 1
        failed += summary["status"] != "finished"
        elapsed = time.monotonic() - began
        eta = elapsed / done * (total - done)
        note = f" ({summary['error']})" if summary["status"] != "finished" else ""
        progress(f"[{done}/{total}] {Path(summary['run_dir']).name}: {summary['status']}{note}; "
                 f"running {min(backend.jobs, total - done)}, failed {failed}, "
                 f"ETA {eta:.0f} s")
    return {"ran": done, "skipped": skipped, "failed": failed + kept_failed}
