"""Shared fixtures: every process a test starts stays on loopback, in its own domain."""

import contextlib
import fcntl
import functools
import hashlib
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
from typing import Any, Callable

import pytest

import forked_cli
from quad_contract import threads
from quadsil import testing
from quadsil.graph import domains
from quadsil.scenario import law_probe
from quadsil.graph import shm

REPO = Path(__file__).resolve().parent.parent

# Anything this test process itself starts stays on loopback, away from the default domain.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "101")
if os.environ.get("PYTEST_XDIST_WORKER"):  # gw0, gw1, ...: each worker a domain of its own
    os.environ["ROS_DOMAIN_ID"] = str(101 + int(os.environ["PYTEST_XDIST_WORKER"][2:]))
os.environ.pop("ROS_STATIC_PEERS", None)


# Tests marked `alone` fly a Betaflight firmware on the wall clock: with another worker's
# runs beside them on the same 2 cores at the same priority, a 60 s hover once fell 50 m
# before its interrupt came (1238 of 2549 steps stale). A flight shuts the gate, then takes
# the room whole once the tests in it have left. Meanwhile the other workers' tests go on
# outside the room under SCHED_IDLE, with every process they start: they get a core only
# while the flight's processes leave it free, which is most of the time (a flight takes
# about 0.15 of the 2 cores), so the other worker no longer waits out the flights (about
# 35 s of each suite). Where a process cannot leave SCHED_IDLE again (neither root nor an
# RLIMIT_NICE of 20), they wait at the gate instead.
SESSION = os.environ.get("PYTEST_XDIST_TESTRUNUID")  # the same in every worker of a session


def pytest_configure(config):
    """Compiled modules kept in pytest's cache, for the tests and the processes they start.

    This machine sets PYTHONDONTWRITEBYTECODE, so every worker compiled the test modules
    (their rewritten asserts) and ours in each session: 2 s of each worker's collection.
    Each run's CLI compiled ours again too, 0.13 CPU-s of a run's 2.7. The prefix keeps
    the bytecode out of the source tree, as that setting does; the processes the tests
    start write and read it there, as a default Python would beside the sources. Without
    the cache plug-in (-p no:cacheprovider), nothing changes.
    """
    if sys.dont_write_bytecode and getattr(config, "cache", None) is not None:
        prefix = str(config.cache.mkdir("pycache"))
        sys.pycache_prefix, sys.dont_write_bytecode = prefix, False
        os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
        os.environ["PYTHONPYCACHEPREFIX"] = prefix


def pytest_unconfigure(config):
    forked_cli.stop_server()


@contextlib.contextmanager
def _flocked(path: Path, kind: int = fcntl.LOCK_EX):
    """Hold flock(kind) on path (created if need be) for the block, across processes; yields
    whether it is held, which only a kind with LOCK_NB can make False (another holds it)."""
    with open(path, "a") as f:
        try:
            fcntl.flock(f, kind)
        except BlockingIOError:
            yield False
        else:
            yield True  # closing the file releases the lock


def _session_lock(config, name: str, kind: int):
    # xdist gives each worker a basetemp ROOT/popen-gwN: ROOT is the session's, and pytest
    # removes it in time like any other.
    return _flocked(Path(config.option.basetemp).parent / f"{name}.lock", kind)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Around a test's setup (its module fixtures too), call and teardown."""
    if SESSION is None:  # one process: every test is alone already
        return (yield)
    alone = item.get_closest_marker("alone") is not None
    with contextlib.ExitStack() as held:
        if alone:
            held.enter_context(_session_lock(item.config, "gate", fcntl.LOCK_EX))
            held.enter_context(_session_lock(item.config, "room", fcntl.LOCK_EX))
        else:
            held.enter_context(_in_room_or_yielding(item.config))
        return (yield)


@contextlib.contextmanager
def _in_room_or_yielding(config):
    """In the room beside other such tests while the gate is open; while a flight holds it,
    under SCHED_IDLE outside the room (or through the gate once it opens, where this
    process could not come back from SCHED_IDLE)."""
    with contextlib.ExitStack() as held:
        if not can_leave_sched_idle():
            with _session_lock(config, "gate", fcntl.LOCK_EX):
                pass  # through the gate, which a flight keeps shut
            held.enter_context(_session_lock(config, "room", fcntl.LOCK_SH))
        else:
            with _session_lock(config, "gate", fcntl.LOCK_SH | fcntl.LOCK_NB) as open_gate:
                if open_gate:   # in the room before a flight can shut the gate
                    held.enter_context(_session_lock(config, "room", fcntl.LOCK_SH))
            if not open_gate:
                held.enter_context(scheduled_idle())
        yield


@contextlib.contextmanager
def scheduled_idle():
    """This process and every process it has started yield the CPU, as SCHED_IDLE, to
    those at the normal policy for the block; so do the processes they start meanwhile."""
    set_tree_policy(os.SCHED_IDLE)
    try:
        yield
    finally:
        set_tree_policy(os.SCHED_OTHER)


def set_tree_policy(policy: int) -> None:
    """Every thread of this process and of its live descendants to the scheduling policy."""
    for pid in [os.getpid(), *law_probe.descendants(os.getpid())]:
        try:
            tids = os.listdir(f"/proc/{pid}/task")
        except OSError:
            continue  # ended meanwhile
        for tid in tids:
            with contextlib.suppress(OSError):
                os.sched_setscheduler(int(tid), policy, os.sched_param(0))


@functools.cache
def can_leave_sched_idle() -> bool:
    """Whether a process of this user can go from SCHED_IDLE back to the normal policy
    (root, or an RLIMIT_NICE of 20), tried once in a child."""
    probe = ("import os; p = os.sched_param(0); os.sched_setscheduler(0, os.SCHED_IDLE, p); "
             "os.sched_setscheduler(0, os.SCHED_OTHER, p)")
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


def processes_mentioning(text: str) -> list[str]:
    """Command lines of live processes that contain text (e.g. a run folder)."""
    return [f"{pid}: {line}" for pid, line in testing.command_lines(text).items()
            if pid != os.getpid()]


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
             list(sys.path), dict(os.environ), os.getcwd(), cli.task.run_one, cli.run_all)
    stdout, stderr = io.StringIO(), io.StringIO()
    try:
        os.chdir(REPO)
        cli.task.run_one = cli.run_all = started
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            try:
                code = cli.main(list(args))
            except SystemExit as end:  # argparse's own refusals
                code = end.code
    finally:
        handlers, sys.path[:], env, cwd, cli.task.run_one, cli.run_all = saved
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        os.environ.clear()
        os.environ.update(env)
        os.chdir(cwd)
    return subprocess.CompletedProcess(["run_scenario.py", *args], code,
                                       stdout.getvalue(), stderr.getvalue())


@pytest.fixture(scope="session")
def runs_dir(tmp_path_factory) -> Path:
    """Runs that tests share, in the session's root, so that every worker sees the same."""
    base = tmp_path_factory.getbasetemp()  # under xdist, ROOT/popen-gwN
    out = (base.parent if SESSION else base) / "runs"
    out.mkdir(exist_ok=True)
    return out


def finished_run(runs_dir: Path, name: str, *args: str) -> Path:
    """Run once per session, in whichever worker asks first, and return its folder; the
    run must have exited 0. A name stands for one set of arguments."""
    out = runs_dir / name
    asked = json.dumps(args)
    with _flocked(runs_dir / f"{name}.lock"):  # another worker may be running it: wait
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


def kept(cache, key: str, inputs: bytes, compute: Callable[[], Any]) -> Any:
    """compute(), kept in pytest's cache under key and a digest of inputs (cache None:
    computed each time). For a slow outside reference (rosidl's parser, scipy.signal)
    whose JSON result is a function of inputs alone: a fresh clone, as in CI, or any
    changed input computes it again."""
    digest = hashlib.sha256(inputs).hexdigest()
    entry = cache.get(key, None) if cache is not None else None
    if entry and entry.get("inputs") == digest:
        return entry["value"]
    value = compute()
    if cache is not None:
        cache.set(key, {"inputs": digest, "value": value})
    return value


@pytest.fixture
def result_cache(request):
    """pytest's cache for kept(); None with -p no:cacheprovider."""
    return getattr(request.config, "cache", None)


@pytest.fixture(autouse=True)
def close_figures():
    """Figure tests replace figures.save (which closes a figure) to look at what was drawn:
    close whatever they left open, so figures do not pile up across the suite."""
    yield
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None:
        pyplot.close("all")


@pytest.fixture(autouse=True)
def no_dds_thread_left_in_this_process():
    """A test that makes a ROS participant in the pytest process does it in a child
    (in_forked_child): Fast DDS keeps a watchdog thread (dds.shm.wdog) for the rest of
    the process, after which this process may not fork, and the runs of the later tests
    in it (quadsil.run, quadsil.campaign) start every node as a fresh interpreter."""
    before = threads.dds_threads()
    yield
    left = threads.dds_threads() - before
    assert not left, f"this test left DDS threads in the pytest process: {sorted(left)}"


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


@pytest.fixture(scope="session", autouse=True)
def no_shared_memory_left_behind():
    """Remove the Fast DDS segments (/dev/shm) that processes killed by the tests left:
    a run removes its own nodes', but a watcher or a user's node that a test kills
    (stop(), after its grace) leaves 2 files, for ever; a whole suite left 442 segments. Only segments
    made meanwhile whose owner is dead go (shm.remove_dead), so another worker's or
    another program's live ones stay."""
    before = shm.segments()
    yield
    shm.remove_dead(before)
