"""Processes a test starts or looks for: on loopback, in a run's domain, never outliving it."""

import os
import select
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

from quadsil import testing
from quadsil.graph import domains

REPO = Path(__file__).resolve().parent.parent.parent


def processes_mentioning(text: str) -> list[str]:
    """Command lines of live processes that contain text (e.g. a run folder)."""
    return [f"{pid}: {line}" for pid, line in testing.command_lines(text).items()
            if pid != os.getpid()]


def domain_of(run_dir: Path) -> int:
    """The ROS_DOMAIN_ID a run claimed (from its params.yaml)."""
    import json
    import yaml
    sections = yaml.safe_load((run_dir / "params.yaml").read_text())
    return json.loads(sections["metrics_recorder"]["ros__parameters"]["run_info"])["ros_domain_id"]


def start_in_domain(run: Path | int, *argv: str, stdout: int = subprocess.DEVNULL,
                    env: dict[str, str] | None = None) -> subprocess.Popen:
    """A process of the user's (python ARGV) on loopback, in the domain of a run (its
    folder), or in a domain id a run is then started in (--domain-id). env replaces this
    process's environment as the base (default: it, with Fast DDS's own defaults)."""
    domain = run if isinstance(run, int) else domain_of(run)
    env = dict(os.environ if env is None else env, ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.Popen([sys.executable, *argv], cwd=REPO, env=env,
                            stdout=stdout, stderr=subprocess.PIPE, text=True)


def start_in_free_domain(ready: str, *argv: str) -> tuple[int, subprocess.Popen]:
    """A process (python ARGV) in a domain no run holds, once it prints the line READY;
    a run then joins that domain with --domain-id. The domain is held until the process
    is in it, whose DDS participant then keeps runs that pick a domain away: held only
    while choosing, a Dask worker's run picked it before the intruder was in it, and was
    contaminated by it.

    The process announces itself as the run's own processes do (domains.ros_env: the
    project's Fast DDS profile, every 0.5 s). With Fast DDS's defaults, the run's
    participants, which come later, learn of it only at its next announcement, every
    3 s, and a 20 s run lasted 2.3 s of wall time: a watcher started this way saw the
    plant during 2 of 8 such runs, and during 8 of 8 with the profile.
    """
    with domains.DomainLease() as domain:
        proc = start_in_domain(domain, *argv, stdout=subprocess.PIPE,
                               env=domains.ros_env(domain))
        said = said_within(proc, 60)
        if said != [ready]:
            stop(proc)
            raise AssertionError(f"{argv[0]} said {said}, not {ready!r}")
    return domain, proc


def said_within(proc: subprocess.Popen, timeout: float) -> list[str]:
    """The words of the next line proc prints; [] if none comes within timeout s."""
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    return proc.stdout.readline().split() if ready else []


def stop(proc: subprocess.Popen, grace: float = 30.0) -> None:
    """End a process of the test's if it is still there (it should have ended by itself):
    SIGINT, then SIGKILL after grace s. An interrupted CLI stops its own nodes, and kills
    one stuck where no Python runs: a noise_injector hung in Fast DDS's participant
    creation outlived a CLI killed outright by 80 min, since the SIGTERM that its death
    sends (PR_SET_PDEATHSIG) waits for Python's handler."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=30)


def in_forked_child(function: Callable[..., Any], *args: Any) -> Any:
    """function(*args) in a child forked from this process, its result pickled back (an
    exception there is an AssertionError here, with its repr)."""
    import pickle

    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        try:
            os.close(read_end)
            try:
                data = pickle.dumps((True, function(*args)))
            except BaseException as err:  # noqa: BLE001  (whatever it was, it goes back)
                data = pickle.dumps((False, repr(err)))
            with open(write_end, "wb") as out:
                out.write(data)
        finally:
            os._exit(0)
    os.close(write_end)
    with open(read_end, "rb") as received:
        data = received.read()
    os.waitpid(pid, 0)
    ok, value = pickle.loads(data)
    if not ok:
        raise AssertionError(value)
    return value
