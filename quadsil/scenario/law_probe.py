"""A plug-in law tried in a process of its own before anything of the run starts.

The scenario needs a plug-in's PARAMS (to check its gains) and one command at rest
(``quad_controllers.laws.check_output``). Importing a user's module or calling its
``compute`` in the orchestrator let a law hang the run for ever (a sleep), end it with
exit 0 and no word (``sys.exit(0)``, ``os._exit(0)``), print a traceback
(KeyboardInterrupt), or leave a forked child behind. Here each of those ends the probe,
bounded in time, with one line naming the law; the orchestrator never imports it.

The probe is ``python -m quadsil.scenario.law_probe FD``: it reads requests as JSON
lines on stdin and answers as JSON lines on file descriptor FD (the law may print on
stdout). It is a child subreaper, so every process the law starts, even one that left
its session, stays its descendant, and is killed and named before it answers.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import os
import select
import signal
import subprocess
import sys
import time
from typing import Any, Callable

from quad_controllers.laws import LawError, check_output, load_law
from quad_contract.vehicle import quad_params
from quad_contract import signals
from quad_contract.params import Param, ParamError

IMPORT_TIMEOUT = 60.0  # s of wall time for the module's import (heavy frameworks are slow)
COMMAND_TIMEOUT = 10.0  # s of wall time for the law's construction and first command
BACKSTOP = 5.0  # s beyond a phase's timeout before the probe's process group is killed
_PR_SET_CHILD_SUBREAPER = 36


class LawProbe:
    """The probe process of one plug-in law (parent side); use it as a context manager."""

    def __init__(self, law: str, command_timeout: float = COMMAND_TIMEOUT) -> None:
        self.law = law
        self.command_timeout = command_timeout
        read_fd, write_fd = os.pipe()
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", __name__, str(write_fd)], stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, pass_fds=(write_fd,),
                start_new_session=True, preexec_fn=signals.die_with_parent)
        finally:
            os.close(write_fd)
        self.replies = os.fdopen(read_fd, "rb", buffering=0)
        self.buffer = b""
        self.law_params: list[Param] | None = None

    def __enter__(self) -> "LawProbe":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def params(self) -> list[Param]:
        """The law's PARAMS, once its module has been imported and its interface checked."""
        if self.law_params is None:
            reply = self._ask({"law": self.law, "timeout": IMPORT_TIMEOUT}, IMPORT_TIMEOUT,
                              f"importing {self.law.partition(':')[0]!r}")
            self.law_params = [_param_from_json(p) for p in reply["params"]]
        return self.law_params

    def first_command(self, gains: dict[str, Any], vehicle: dict[str, Any]) -> None:
        """Make the law with gains and the vehicle's parameters and ask for one command."""
        self._ask({"gains": gains, "vehicle": vehicle, "timeout": self.command_timeout},
                  self.command_timeout, "its first command at rest")

    def close(self) -> None:
        """End the probe: it kills what the law started, then exits; SIGKILL if it hangs."""
        if self.proc.poll() is None:
            self.proc.terminate()  # the probe's handler ends the law's phase (an interrupt)
            try:
                self.proc.stdin.close()
            except OSError:
                pass
            try:
                self.proc.wait(BACKSTOP)
            except subprocess.TimeoutExpired:
                _kill_group(self.proc.pid)
                self.proc.wait()
        self.replies.close()

    def _ask(self, request: dict[str, Any], timeout: float, doing: str) -> dict[str, Any]:
        try:
            self.proc.stdin.write((json.dumps(request) + "\n").encode())
            self.proc.stdin.flush()
        except OSError:
            pass  # it has ended already: _reply says how
        reply = self._reply(timeout + BACKSTOP, doing)
        if "error" in reply:
            raise LawError(reply["error"] if reply.get("named")
                             else f"plug-in law {self.law!r}: {reply['error']}")
        return reply

    def _reply(self, timeout: float, doing: str) -> dict[str, Any]:
        deadline = time.monotonic() + timeout
        while b"\n" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                _kill_group(self.proc.pid)
                raise LawError(f"plug-in law {self.law!r}: {doing} did not end within "
                               f"{timeout:g} s")
            ready = select.select([self.replies], [], [], min(left, 0.1))[0]
            signals.check_interrupt()  # a Ctrl-C does not wait for the law's timeout
            if not ready:
                continue
            chunk = self.replies.read(65536)
            if not chunk:
                raise LawError(f"plug-in law {self.law!r}: {doing} ended its process "
                                 f"({_how_it_ended(self.proc)}) without a word")
            self.buffer += chunk
        line, _, self.buffer = self.buffer.partition(b"\n")
        return json.loads(line)


def _how_it_ended(proc: subprocess.Popen) -> str:
    code = proc.wait()
    if code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit code {code}"


def _kill_group(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _param_from_json(fields: dict[str, Any]) -> Param:
    if fields.get("choices") is not None:
        fields["choices"] = tuple(fields["choices"])
    return Param(**fields)


# The probe process's side.

class _Deadline(BaseException):
    """The phase's time is up (SIGALRM); a BaseException, so no law's `except Exception` eats it."""


def _on_alarm(signum, frame) -> None:
    raise _Deadline


def descendants(pid: int) -> list[int]:
    """Every live descendant of process pid, parents before their children (Linux /proc)."""
    found, todo = [], [pid]
    while todo:
        parent = todo.pop()
        try:
            tasks = os.listdir(f"/proc/{parent}/task")
        except OSError:
            continue
        for task in tasks:
            try:
                with open(f"/proc/{parent}/task/{task}/children") as f:
                    kids = [int(k) for k in f.read().split()]
            except OSError:
                continue
            found += kids
            todo += kids
    return found


def _kill_descendants() -> list[int]:
    """SIGKILL and reap what this process's law started; their pids."""
    killed = []
    for _ in range(10):  # a dying parent's children come to us (subreaper): look again
        pids = descendants(os.getpid())
        if not pids:
            break
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for pid in pids:
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:
                pass
        killed += [p for p in pids if p not in killed]
    return killed


def _answer(out, reply: dict[str, Any]) -> None:
    out.write((json.dumps(reply) + "\n").encode())
    out.flush()


def _phase(doing: str, timeout: float, work: Callable[..., Any], *args: Any) -> dict[str, Any]:
    """work(*args) within timeout s: {"result": its return}, or {"error": what went wrong}."""
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        reply = {"result": work(*args)}
    except _Deadline:
        reply = {"error": f"{doing} did not end within {timeout:g} s"}
    except ParamError as err:  # the law's interface, named by quad_controllers.laws
        reply = {"error": str(err), "named": True}
    except SystemExit as err:
        reply = {"error": f"{doing} called sys.exit({err.code!r})"}
    except BaseException as err:  # KeyboardInterrupt and the rest: the law's, named
        reply = {"error": f"{doing} raised {type(err).__name__}"
                          + (f": {err}" if str(err) else "")}
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    started = _kill_descendants()
    if started and "error" not in reply:
        reply = {"error": f"{doing} started {len(started)} process(es) "
                          f"(pid {', '.join(map(str, started))}), killed now; a law must "
                          f"not start processes: they would outlive the run"}
    return reply


def main(argv: list[str]) -> int:
    ctypes.CDLL(None).prctl(_PR_SET_CHILD_SUBREAPER, 1)
    signal.signal(signal.SIGALRM, _on_alarm)
    signal.signal(signal.SIGTERM, _on_alarm)  # LawProbe.close(): end the phase, clean up
    try:
        _serve(os.fdopen(int(argv[0]), "wb", buffering=0))
    except _Deadline:
        pass
    finally:
        _kill_descendants()
    return 0


def _serve(out) -> None:
    """Answer each request line on stdin, until it closes."""
    name, law = "", None
    for line in sys.stdin.buffer:
        request = json.loads(line)
        if "law" in request:
            name = request["law"]
            reply = _phase(f"importing {name.partition(':')[0]!r}", request["timeout"],
                           load_law, name)
            law = reply.pop("result", None)
            if law is not None:
                reply["params"] = [dataclasses.asdict(p) for p in law.PARAMS]
        else:
            reply = _phase("its first command at rest", request["timeout"], check_output,
                           name, law, request["gains"], quad_params(request["vehicle"]))
            reply.pop("result", None)
        _answer(out, reply)


if __name__ == "__main__":
    signals.exit_now(main(sys.argv[1:]))
