"""Where a campaign's runs execute: ``LocalPool`` (this machine, each run forked from
this process, or a fresh interpreter where forking is not safe) or ``DaskCluster``
(each worker starts a fresh interpreter for a run, ``run_in_worker``, and returns its
folder, or writes it into a shared ``out``)."""

from __future__ import annotations

import dataclasses
import io
import os
import shutil
import signal
import subprocess
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator
from quad_contract.runfolder import ENGINE_GRAPH, read_manifest
from quad_contract import signals
from quadsil.graph import children, forking
from quadsil.scenario.files import ScenarioError
from quadsil.campaigns.task import (BatchTask, command, in_process, record_end, run_task,
                                   runs_of, title)
from quadsil.graph.children import RUN_MARK
from quadsil.campaigns.task import RunTask


SCHEDULER_TIMEOUT = 10.0   # s to reach a Dask scheduler (Dask's own 30 s, then a traceback)


Task = RunTask | BatchTask


def run_in_worker(task: Task) -> list[dict[str, Any]]:
    """Run one task in a fresh interpreter and summarise its folders (a Dask worker's job).

    A simulated run or a batch too, as the local pool runs it where it cannot fork: a
    worker computes tasks in a thread of its own, where no alarm can bound a law that
    sleeps (the campaign hung), and a law that crashes or forks would take the worker
    along or outlive the task. A fresh interpreter costs about a second a task."""
    if in_process(task):
        child = _LocalRun(task)   # a worker runs threads: never forked from it
        child.proc.wait()
        return child.summaries()
    began = time.monotonic()
    env = dict(os.environ, QUADSIL_DIE_WITH_PARENT="1")
    # In the caller's folder, where plug-in laws import from, as for a single run.
    proc = subprocess.run(command(task), input=task.to_json(),
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    return [summarise(task.run_dir, proc.returncode, proc.stderr, began)]


def _run_dirs(task: Task) -> list[str]:
    return [run.run_dir for run in runs_of(task)]


def _moved(task: Task, here: Path) -> Task:
    """task with each run folder in here (by its name)."""
    if isinstance(task, BatchTask):
        return BatchTask(tuple(_moved(run, here) for run in task.runs))
    return dataclasses.replace(task, run_dir=str(here / Path(task.run_dir).name))


def run_in_worker_and_return(task: Task) -> dict[str, Any]:
    """Run one task in a folder of this worker's own and return its folders with the summaries.

    For clusters without a shared file system: the runs write into a temporary folder
    on the worker (its Dask local directory), which is packed (tar, every byte as
    written), removed, and sent back; the client unpacks each at its run_dir. Dask
    retries the task of a worker that dies mid-run; the retry starts in a new folder.
    """
    here = Path(tempfile.mkdtemp(prefix="quadsil-run-", dir=_worker_directory()))
    try:
        summaries = run_in_worker(_moved(task, here))
        packing = time.monotonic()
        archive = io.BytesIO()
        with tarfile.open(fileobj=archive, mode="w") as tar:
            tar.add(here, arcname=".")
        for summary, run_dir in zip(summaries, _run_dirs(task)):
            summary.update(run_dir=run_dir, pack_s=time.monotonic() - packing)
        return {"summaries": summaries, "archive": archive.getvalue()}
    finally:
        shutil.rmtree(here, ignore_errors=True)


def _worker_directory() -> str | None:
    try:
        from dask.distributed import get_worker
        return get_worker().local_directory
    except (ImportError, ValueError):  # not on a Dask worker: the system's temp folder
        return None


def unpack_run(returned: dict[str, Any]) -> list[dict[str, Any]]:
    """Store each returned run folder at its run_dir, whole or not at all; the summaries."""
    began = time.monotonic()
    summaries = returned["summaries"]
    incoming = Path(summaries[0]["run_dir"]).with_name(
        f".incoming-{Path(summaries[0]['run_dir']).name}")
    shutil.rmtree(incoming, ignore_errors=True)
    incoming.mkdir(parents=True)
    try:
        with tarfile.open(fileobj=io.BytesIO(returned["archive"]), mode="r") as tar:
            tar.extractall(incoming, filter="data")
        for summary in summaries:
            run_dir = Path(summary["run_dir"])
            shutil.rmtree(run_dir, ignore_errors=True)
            os.replace(incoming / run_dir.name, run_dir)
            summary["unpack_s"] = time.monotonic() - began
    finally:
        shutil.rmtree(incoming, ignore_errors=True)
    return summaries


def summarise(run_dir: str, returncode: int, stderr: str, began: float) -> dict[str, Any]:
    """What a campaign reports of one ended run."""
    try:
        manifest = read_manifest(Path(run_dir))
    except (OSError, ValueError):
        manifest = {}
    last = stderr.strip().splitlines()[-1:] or [""]
    error = last[0] if returncode else ""
    if not error and manifest.get("status", "failed") == "failed":   # a crash, recorded
        error = str(manifest.get("error", ""))
    return {"run_dir": run_dir, "status": manifest.get("status", "failed"),
            "returncode": returncode, "error": error, "wall_s": time.monotonic() - began,
            "strays": list(manifest.get("strays_killed", []))}


def _crash_text(code: int, stderr: str) -> str:
    """Why an in-process task's process ended before its runs did."""
    if code < 0:
        try:
            return f"its process was killed by {signal.Signals(-code).name} before the run ended"
        except ValueError:
            return f"its process was killed by signal {-code} before the run ended"
    last = stderr.strip().splitlines()[-1:] or [""]
    return (f"its process exited with code {code} before the run ended"
            + (f": {last[0]}" if last[0] else ""))


class _LocalRun:
    """One task, forked from this process when it can be (see LocalPool)."""

    def __init__(self, task: Task) -> None:
        self.task = task
        self.run_dirs = _run_dirs(task)
        self.began = time.monotonic()
        self.stderr = tempfile.TemporaryFile()
        if forking.fork_is_safe():
            with open(os.devnull, "wb") as devnull:
                self.proc = forking.fork_call(
                    lambda: run_task(task), title(task), "quadsil",
                    stdout_fd=devnull.fileno(), stderr_fd=self.stderr.fileno(),
                    new_session=False)
        else:
            with tempfile.TemporaryFile() as given:   # read at its start; a pipe would block us
                given.write(task.to_json().encode())
                given.seek(0)
                # Marked in its environment too: a program it starts keeps that, not its
                # title (children.marked).
                mark = {RUN_MARK: self.run_dirs[0]} if in_process(task) else {}
                self.proc = subprocess.Popen(
                    command(task), stdin=given, stdout=subprocess.DEVNULL,
                    stderr=self.stderr, env=dict(os.environ, QUADSIL_DIE_WITH_PARENT="1",
                                                 **mark))
        self.pidfd = os.pidfd_open(self.proc.pid)

    def exited(self) -> bool:
        return self.proc.poll() is not None

    def summaries(self) -> list[dict[str, Any]]:
        os.close(self.pidfd)
        self.stderr.seek(0)
        err = self.stderr.read().decode(errors="replace")
        self.stderr.close()
        code = self.proc.wait()
        if in_process(self.task):
            record_end(self.task, _crash_text(code, err),
                             children.end(children.marked(self.run_dirs[0])))
        if len(self.run_dirs) == 1:
            return [summarise(self.run_dirs[0], code, err, self.began)]
        # A batch: each run's own error is in its manifest (record_end wrote one for each
        # run a crash of the batch left without).
        return [summarise(run_dir, code, "", self.began) for run_dir in self.run_dirs]


class LocalPool:
    """Runs in parallel on this machine, up to jobs at once.

    This process imports what a run needs once and forks every run from that image
    (each run then forks its nodes), which saves each run the start of five fresh
    interpreters; results are the same as for a run started by hand.
    """

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs

    def map(self, todo: list[Task]) -> Iterator[list[dict[str, Any]]]:
        """Each task's summaries (a list: a batch has one per run), as each ends."""
        _preload_runs(todo)
        pending, live = list(todo), []
        try:
            with signals.interrupts_deferred():  # not raised inside waitpid, see there
                while pending or live:
                    while pending and len(live) < self.jobs:
                        live.append(_LocalRun(pending.pop(0)))
                    children.wait_any(live, 0.2)
                    signals.check_interrupt()
                    for ended in [r for r in live if r.exited()]:
                        live.remove(ended)
                        yield ended.summaries()
        except BaseException:
            for child in live:  # each closes its bag and stops its nodes
                child.proc.send_signal(signal.SIGINT)
            for child in live:
                child.proc.wait()
            raise


def _preload_runs(todo: list[Task]) -> None:
    """Import what a forked run runs: the orchestrator and the nodes' code, or the closed
    loop of a simulated run or a batch."""
    graph = [t for t in todo if isinstance(t, RunTask) and t.engine == ENGINE_GRAPH]
    if len(graph) < len(todo):
        from quad_plant import jit
        from quadsil.engines import batch, closed_loop  # noqa: F401
        from run_analysis import reader  # noqa: F401
        jit.warm()   # compiled once here, not in every forked batch
    if graph:
        from quadsil.graph import orchestrator  # (a forked task runs it)
        forking.preload(orchestrator.NODE_MODULES.values())


class DaskCluster:
    """Runs as Dask tasks: each task is one complete graph on the worker that takes it.

    By default each worker runs in a folder of its own and returns the run folder to
    this process, which stores it under the campaign's folder (no shared file system
    needed). shared_out: the workers write into the campaign's folder themselves, which
    must then be a path every worker can write and this machine can read.
    """

    def __init__(self, address: str, shared_out: bool = False,
                 timeout: float = SCHEDULER_TIMEOUT) -> None:
        from dask.distributed import Client
        try:
            self.client = Client(address, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as err:
            raise ScenarioError(
                f"scheduler {address}: no Dask scheduler answered within "
                f"{timeout:g} s ({type(err).__name__})") from None
        self.jobs = sum(self.client.nthreads().values())
        self.shared_out = shared_out

    def map(self, todo: list[Task]) -> Iterator[list[dict[str, Any]]]:
        """Each task's summaries (a list: a batch has one per run), as each ends."""
        from dask.distributed import as_completed as dask_completed
        job = run_in_worker if self.shared_out else run_in_worker_and_return
        futures = [self.client.submit(job, task, pure=False) for task in todo]
        for future in dask_completed(futures):
            returned = future.result()
            yield returned if self.shared_out else unpack_run(returned)

    def close(self) -> None:
        self.client.close()
