"""Running the CLI from a test: forked from a process that imported it (forked_cli), in
the background line by line (Run), or refused in this process (refuse_here)."""

import contextlib
import io
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from helpers import forked_cli
from helpers.processes import processes_mentioning, stop
from helpers.scheduling import flocked

REPO = Path(__file__).resolve().parent.parent.parent


# A failed run's bag never holds every step's messages (the answer to its last state never
# came), so its recorder waits out drain_timeout (5 s) for messages still on the way, then
# closes the bag. Tests of how a run failed give it 1 s: a message here takes milliseconds.
QUICK_DRAIN_PARAM = "metrics_recorder:drain_timeout=1.0"
QUICK_DRAIN = ("-p", QUICK_DRAIN_PARAM)

# Flat references on every axis: a run that hovers where the paper's steps are not what
# a test is about (a firmware or a slow node on a loaded wall clock).
HOVER = tuple(arg for axis in ("roll", "pitch", "yaw", "altitude")
              for arg in ("-p", f"quad_plant:reference_{axis}=[0.0,0.0]"))


def run_python(*argv: str, cwd: Path | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    """What python ARGV does in cwd (default: here), forked from a process that imported
    the CLIs (forked_cli: without the 0.5 to 0.9 CPU-s of a fresh interpreter's start)."""
    child = forked_cli.Python(*argv, cwd=Path.cwd() if cwd is None else cwd)
    try:
        out, err = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop(child)
        raise
    return subprocess.CompletedProcess(child.args, child.returncode, out, err)


def run_cli(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    """What python run_scenario.py ARGS does, run from the repository (run_python)."""
    return run_python(str(REPO / "run_scenario.py"), *args, cwd=REPO, timeout=timeout)


def refuse_here(*args: str) -> subprocess.CompletedProcess:
    """What python run_scenario.py ARGS prints and exits with, for input it must refuse
    before it starts anything: its main() in this process, without the 0.5 CPU-s of a
    fresh interpreter and its imports. Input that it would run is an AssertionError,
    never a run; its signal handlers, sys.path, environment and folder are put back.
    test_tools.py still types every kind of refusal as a user does."""
    from quadsil.cli import run as cli

    def started(*_: Any, **__: Any) -> int:
        raise AssertionError(f"run_scenario.py {' '.join(args)} was accepted: it would start a run")

    saved = ({sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)},
             list(sys.path), dict(os.environ), os.getcwd(), cli.task.run_and_print, cli.run_paper_grid)
    stdout, stderr = io.StringIO(), io.StringIO()
    try:
        os.chdir(REPO)
        cli.task.run_and_print = cli.run_paper_grid = started
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            try:
                code = cli.main(list(args))
            except SystemExit as end:  # argparse's own refusals
                code = end.code
    finally:
        handlers, sys.path[:], env, cwd, cli.task.run_and_print, cli.run_paper_grid = saved
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        os.environ.clear()
        os.environ.update(env)
        os.chdir(cwd)
    return subprocess.CompletedProcess(["run_scenario.py", *args], code,
                                       stdout.getvalue(), stderr.getvalue())


def finished_run(runs_dir: Path, name: str, *args: str) -> Path:
    """Run once per session, in whichever worker asks first, and return its folder; the
    run must have exited 0. A name stands for one set of arguments."""
    out = runs_dir / name
    asked = json.dumps(args)
    with flocked(runs_dir / f"{name}.lock"):  # another worker may be running it: wait
        done = runs_dir / f"{name}.args"
        if done.exists():
            assert done.read_text() == asked, f"run {name} was made with {done.read_text()}"
            return out
        shutil.rmtree(out, ignore_errors=True)  # what a failed attempt left
        result = run_cli(*args, "--out", str(out))
        assert result.returncode == 0, result.stderr + result.stdout
        assert not processes_mentioning(str(out)), "a process of the run outlived it"
        done.write_text(asked)
    return out


class Run:
    """run_scenario.py in the background, with its output readable line by line: forked
    as run_cli's, or typed (typed=True), a fresh interpreter as a user starts it."""

    def __init__(self, out: Path, *args: str, typed: bool = False) -> None:
        self.out = out
        self.stdout_rest = ""  # what the CLI printed after the last wait_for, once finished
        script, args = REPO / "run_scenario.py", (*args, "--out", str(out))
        self.proc = (subprocess.Popen([sys.executable, str(script), *args], cwd=REPO, text=True,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE)
                     if typed else forked_cli.Python(str(script), *args, cwd=REPO))

    def wait_for(self, text: str, timeout: float = 60.0) -> None:
        """Block until the CLI prints a line containing text."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.proc.stdout], [], [], deadline - time.monotonic())
            line = self.proc.stdout.readline() if ready else ""
            if text in line:
                return
            if ready and line == "":
                raise AssertionError(f"CLI ended before {text!r}: {self.proc.stderr.read()}")
        raise AssertionError(f"no {text!r} within {timeout} s")

    def pid_of(self, module: str) -> int:
        for entry in processes_mentioning(str(self.out)):
            pid, cmdline = entry.split(": ", 1)
            if f"-m {module} " in cmdline:
                return int(pid)
        raise AssertionError(f"no {module} process for {self.out}")

    def finish(self, timeout: float = 60.0) -> tuple[int, str]:
        try:
            self.stdout_rest, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            stop(self.proc)  # the test still fails
            self.proc.communicate()
            raise
        return self.proc.returncode, err
