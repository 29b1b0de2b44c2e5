"""One run's orchestrator in a forked child of the calling process (``quadsil.run``).

The orchestrator's own ROS participant leaves a thread behind when it is destroyed (Fast
DDS's shared-memory watchdog, ``dds.shm.wdog``, lives as long as the process). A process
with that thread may not fork (``forking.fork_is_safe``), so every later run in it
started its four nodes as fresh interpreters: about 1.5 s more start-up and 1 to 2 CPU-s
more per run of a study's loop. Run in a forked child, the participant and its thread
stay there, and the caller can fork each of its runs as the first.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path
from typing import Any, Callable

from quad_contract import signals
from quadsil.errors import RunError
from quadsil.graph import forking

MARK = "\x1equadsil "  # starts a line of the child's own messages on its stdout pipe


def run_in_child(scenario: Any, run_dir: Path, *, connect_timeout: float,
                 progress: Callable[[str], None] | None, domain_id_wanted: int | None,
                 tags: dict[str, Any]) -> None:
    """orchestrator.run_here in a forked child: the same progress lines, the same
    RunError (with run_dir), KeyboardInterrupt once the child has closed the run. Call
    only where forking.fork_is_safe()."""
    from quadsil.graph import orchestrator

    # Here, not in the child: this process keeps the import for its next run.
    forking.preload(orchestrator.node_modules(scenario).values())

    def child() -> int:
        signals.handle_interrupts()   # as the CLI's: a second SIGINT is only recorded

        def say(kind: str, text: str) -> None:
            print(MARK + json.dumps([kind, text]), flush=True)
        try:
            orchestrator.run_here(scenario, run_dir, connect_timeout=connect_timeout,
                                  progress=lambda text: say("progress", text),
                                  domain_id_wanted=domain_id_wanted, tags=tags)
        except RunError as err:
            say("error", str(err))
            return 1
        except KeyboardInterrupt:
            return 130
        return 0

    read_end, write_end = os.pipe()
    try:
        proc = forking.fork_call(child, ["python", "-m", "quadsil", scenario.noise,
                                         scenario.controller, "--out", str(run_dir)],
                                 "quadsil", stdout_fd=write_end, stderr_fd=2, new_session=False)
    finally:
        os.close(write_end)
    try:
        error = _relay(read_end, progress, proc)
    except BaseException:  # e.g. the progress callback raised: the run ends with it
        proc.send_signal(signal.SIGINT)
        _wait(proc)
        raise
    code = _wait(proc)
    if code == 130:
        raise KeyboardInterrupt
    if error is not None or code != 0:
        raise RunError(error or f"the run's orchestrator ended with exit code {code}", run_dir)


def _wait(proc: forking.ForkedProcess) -> int:
    """The child's exit code; an interrupt meanwhile goes on to it (which ends the run)."""
    while True:
        try:
            return proc.wait()
        except KeyboardInterrupt:
            proc.send_signal(signal.SIGINT)


def _relay(read_end: int, progress: Callable[[str], None] | None,
           proc: forking.ForkedProcess) -> str | None:
    """The child's stdout until it closes: progress to the callback, anything else to ours.
    An interrupt here waits for the child, which ends the run (it had the terminal's SIGINT
    too, or gets this one), and comes back as its exit code 130."""
    error = None
    with open(read_end, encoding="utf-8", errors="replace") as lines:
        while True:
            try:
                line = lines.readline()
            except KeyboardInterrupt:
                proc.send_signal(signal.SIGINT)
                continue
            if not line:
                return error
            if not line.startswith(MARK):
                sys.stdout.write(line)
                continue
            kind, text = json.loads(line[len(MARK):])
            if kind == "error":
                error = text
            elif progress is not None:
                progress(text)
