"""Faults, interrupts, divergence, isolation and determinism, through the real CLI."""

import json
import os
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from helpers.cli import QUICK_DRAIN, REPO, Run, finished_run, run_cli, run_python
from helpers.processes import processes_mentioning, said_within, start_in_free_domain, stop
from run_analysis.reader import load_run, raw_messages
from quadsil import testing
from quad_contract import locks, topics
from quad_contract import shm

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI

LONG = ("--duration", "120")  # long enough to be stepping when the fault hits


def fault(tmp_path: Path, module: str, sig: int, *args: str) -> tuple[Run, int, str]:
    """Start a long run, send sig to one node's process once it is stepping, let it end."""
    run = Run(tmp_path / "run", *args, *LONG)
    run.wait_for("stepping (")
    os.kill(run.pid_of(module), sig)
    code, err = run.finish()
    return run, code, err


def manifest(out: Path) -> dict:
    return json.loads((out / "manifest.json").read_text())


def assert_clean_end(out: Path) -> None:
    """Nothing left running, a readable bag, a manifest that says why."""
    assert not processes_mentioning(str(out))
    assert (out / "bag" / "metadata.yaml").is_file()
    data = raw_messages(out / "bag")
    states = data.get(topics.STATE, [])
    assert [t for t, _ in states] == [k * 10_000_000 for k in range(len(states))]


@pytest.mark.parametrize("node, module", [
    ("controller", "quad_controllers"), ("noise_injector", "noise_injector"),
    ("quad_plant", "quad_plant")])
def test_a_node_killed_mid_run_ends_the_run_cleanly(tmp_path, node, module):
    before = shm.segments()
    run, code, err = fault(tmp_path, module, signal.SIGKILL, "brown", "pid")
    # The killed node's Fast DDS segments (14-18 files in /dev/shm) went with the run.
    assert dead_segments_since(before) == []
    assert code == 1
    # Which node, and why: it was "exited with code -9: network: ROS_DOMAIN_ID=...".
    assert err.strip().splitlines()[-1].startswith(f"error: {node} was killed by SIGKILL")
    assert manifest(run.out)["status"] == "failed"
    assert node in manifest(run.out)["failure"]
    assert_clean_end(run.out)


def test_a_hung_controller_is_named_after_the_lockstep_timeout(tmp_path):
    run, code, err = fault(tmp_path, "quad_controllers", signal.SIGSTOP, "brown", "pid",
                           "-p", "quad_plant:lockstep_timeout=1.5", *QUICK_DRAIN)
    assert code == 1
    assert "no command for t =" in err and "within 1.5 s" in err
    assert "silent: controller" in err
    m = manifest(run.out)
    assert m["status"] == "failed" and m["silent"].startswith("silent: controller")
    assert_clean_end(run.out)


def test_a_hung_plant_is_caught_by_the_orchestrators_heartbeat_watch(tmp_path):
    run, code, err = fault(tmp_path, "quad_plant", signal.SIGSTOP, "none", "pid",
                           "-p", "quad_plant:lockstep_timeout=1.0")
    assert code == 1
    assert "quad_plant stopped stepping at t = " in err and "for 6 s" in err
    assert manifest(run.out)["status"] == "failed"
    assert_clean_end(run.out)


# Steps the plant may make while the recorder is stopped: with nothing holding it, the
# writers' histories (depth 1000) fill first.
STARVED_AHEAD = 1100
STARVED_RUN_S = 20  # 2000 steps: room for the plant to run STARVED_AHEAD past where it was


def test_a_starved_recorder_loses_nothing(tmp_path):
    """A recorder that cannot run for a while (a loaded machine): the plant waits for it.

    Before the recorder's window, the writers' histories (1000 messages) overflowed while
    it was stopped, and the run ended incomplete. The recorder stays stopped until the
    plant is seen held, or has run far enough that a history would have overflowed.
    """
    # The watcher is in the domain before the run starts: started once the run had its
    # domain, on a loaded machine it first saw the plant at step 1558, and later at 1004.
    domain, watch = start_in_free_domain("listening", "tests/plant_watch.py",
                                         str(STARVED_AHEAD))
    run = None
    try:
        run = Run(tmp_path / "run", "white", "pid", "--duration", str(STARVED_RUN_S),
                  "--domain-id", str(domain))
        run.wait_for("stepping (")
        seen = said_within(watch, 60)
        recorder = run.pid_of("metrics_recorder")
        os.kill(recorder, signal.SIGSTOP)
        said = said_within(watch, 60) if seen[:1] == ["seen"] else []
        os.kill(recorder, signal.SIGCONT)
        code, err = run.finish()
    finally:
        stop(watch)
        if run is not None:
            stop(run.proc)  # only where a step above failed: it stops its nodes
    steps = STARVED_RUN_S * 100 + 1  # t = 0 .. duration, every 10 ms
    assert seen[:1] == ["seen"], f"the watcher said {seen}"
    assert int(seen[1]) + STARVED_AHEAD < steps, f"seen at {seen[1]}: too late to tell"
    assert said[:2] == ["held", "at"], said  # not "ran to", nor "ended at"
    assert code == 0, err
    m = manifest(run.out)
    assert m["status"] == "finished"
    counts = {t: len(seq) for t, seq in raw_messages(run.out / "bag").items()}
    assert counts[topics.STATE] == counts[topics.CLOCK] == steps
    assert counts[topics.WRENCH_APPLIED] == counts[topics.WRENCH_COMMAND] == steps
    assert_clean_end(run.out)


def test_a_hung_recorder_is_named_within_the_lockstep_timeout(tmp_path):
    run = Run(tmp_path / "run", "none", "pid", *LONG, "-p", "quad_plant:lockstep_timeout=1.5")
    run.wait_for("stepping (")
    os.kill(run.pid_of("metrics_recorder"), signal.SIGSTOP)
    began = time.monotonic()
    code, err = run.finish()
    assert code == 1
    assert "metrics_recorder has recorded nothing past t = " in err and "for 1.5 s" in err
    # The plant stops within its window and waits 1.5 s; the drain timeout (15 s) is not
    # waited for, whatever the duration.
    assert time.monotonic() - began < 10.0
    assert manifest(run.out)["status"] == "failed"
    assert_clean_end(run.out)


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 130)])
def test_interrupting_the_orchestrator_closes_the_bag(tmp_path, sig, status):
    run = Run(tmp_path / "run", "white", "backstepping", *LONG)
    run.wait_for("stepping (")
    run.proc.send_signal(sig)
    code, err = run.finish()
    assert code == status and "interrupted" in err
    assert manifest(run.out)["status"] == "interrupted"
    assert_clean_end(run.out)
    # Every message the recorder received is in the closed bag (it may be none, if the
    # interrupt beat the first step).
    counts = {t: len(seq) for t, seq in raw_messages(run.out / "bag").items()}
    assert {t: n for t, n in manifest(run.out)["message_counts"].items() if n} == counts


def dead_segments_since(before: set[str]) -> list[str]:
    """The Fast DDS segments in /dev/shm made since before whose owner is dead."""
    return [name for name in shm.segments() - before
            if not locks.held(shm.SHM_DIR / (name + shm.LOCK_SUFFIX))]


def segments_held_by(pids: list[int]) -> set[str]:
    """The Fast DDS segments whose lock files these processes hold open."""
    names = set()
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            try:
                target = os.readlink(fd)
            except OSError:   # closed meanwhile
                continue
            if target.startswith(f"{shm.SHM_DIR}/") and target.endswith(shm.LOCK_SUFFIX):
                names.add(Path(target).name[:-len(shm.LOCK_SUFFIX)])
    return names & shm.segments()


def test_a_killed_orchestrator_takes_its_nodes_along_and_the_bag_is_closed(tmp_path):
    run = Run(tmp_path / "run", "white", "pid", *LONG)
    run.wait_for("stepping (")
    pids = [run.pid_of(m) for m in
            ("quad_plant", "quad_controllers", "noise_injector", "metrics_recorder")]
    owned = segments_held_by([run.proc.pid, *pids])
    assert len(owned) >= 5   # a participant each
    run.proc.kill()  # SIGKILL: no handler runs; the kernel's PR_SET_PDEATHSIG must act
    run.proc.communicate()
    assert not testing.kill_survivors(pids, 30), "a node outlived its orchestrator by 30 s"
    assert manifest(run.out)["status"] == "interrupted"
    assert_clean_end(run.out)
    # The orchestrator's own participant left 2 files in /dev/shm: its nodes remove
    # them as they leave, since it cannot.
    assert not owned & shm.segments()


def test_a_run_killed_whole_is_named_dead_by_info_and_recovered(tmp_path):
    """SIGKILL to the orchestrator and its four nodes at once: the manifest says running
    for ever; info tells a dead run from a live one by its run lock."""
    run = Run(tmp_path / "run", "white", "pid", *LONG)
    run.wait_for("stepping (")
    [partial] = (run.out / "bag").glob("*.mcap")
    deadline = time.monotonic() + 60
    while partial.stat().st_size < 400_000:   # two one-second chunks on disk
        assert time.monotonic() < deadline, "the recorder wrote no chunks"
        time.sleep(0.05)  # polling the file's size, not a synchronisation
    pids = [run.pid_of(m) for m in
            ("quad_plant", "quad_controllers", "noise_injector", "metrics_recorder")]
    owned = segments_held_by([run.proc.pid, *pids])
    assert len(owned) >= 5   # a participant each
    for pid in [run.proc.pid, *pids]:
        os.kill(pid, signal.SIGKILL)
    run.proc.communicate()
    assert not testing.kill_survivors(pids, 30)
    assert manifest(run.out)["status"] == "running"
    # Nobody of the run was left to remove its 10 files in /dev/shm: the next run does.
    next_run = run_cli("none", "pid", "--duration", "0.1", "--out", str(tmp_path / "next"))
    assert next_run.returncode == 0, next_run.stderr
    assert not owned & shm.segments()
    shown = run_python("-m", "run_analysis", "info", str(run.out))
    assert shown.returncode == 2
    [line] = shown.stderr.strip().splitlines()
    assert "says running, but no process holds its run lock" in line
    assert f"python -m metrics_recorder recover {run.out}" in line
    recovered = run_python("-m", "metrics_recorder", "recover", str(run.out))
    assert recovered.returncode == 0, recovered.stderr
    assert len(raw_messages(run.out / "bag")[topics.STATE]) >= 200


def test_a_killed_recorder_is_reported_and_its_bag_recovered(tmp_path):
    run = Run(tmp_path / "run", "white", "backstepping", *LONG)
    run.wait_for("stepping (")
    [partial] = (run.out / "bag").glob("*.mcap")
    deadline = time.monotonic() + 60
    while partial.stat().st_size < 2.5 * 2**20:  # two 1 MiB chunks on disk
        assert time.monotonic() < deadline, "the recorder wrote no chunks"
        time.sleep(0.05)
    os.kill(run.pid_of("metrics_recorder"), signal.SIGKILL)
    code, err = run.finish()
    assert code == 1 and "metrics_recorder was killed" in err and "recover" in err
    assert not processes_mentioning(str(run.out))
    result = run_python("-m", "metrics_recorder", "recover", str(run.out))
    assert result.returncode == 0, result.stderr
    data = raw_messages(run.out / "bag")
    states = [t for t, _ in data[topics.STATE]]
    assert len(states) > 1000
    assert states == [k * 10_000_000 for k in range(len(states))]
    assert manifest(run.out)["status"] == "recovered"
    assert (run.out / "bag.partial").is_dir()


def test_divergence_ends_the_run_early_and_says_when(tmp_path):
    out = tmp_path / "run"
    result = run_cli("none", "backstepping", "--duration", "15", "--out", str(out),
                     "-p", "/**:max_rotor_speed=200")  # below the 226 rad/s hover speed
    assert result.returncode == 1
    assert "run diverged at t = " in result.stderr and "altitude" in result.stderr
    m = manifest(out)
    assert m["status"] == "diverged" and 0 < m["ended_at_s"] < 15
    run = load_run(out)
    assert run.t[-1] == pytest.approx(m["ended_at_s"])
    assert run.position[-1, 2] < -50 < run.position[-2, 2]
    metrics = run_python("-m", "run_analysis", "metrics", str(out))
    assert metrics.returncode == 0 and "diverged at t = " in metrics.stdout
    assert not processes_mentioning(str(out))


def test_concurrent_runs_equal_sequential_ones(runs_dir, tmp_path):
    args = ("brown", "backstepping", "--duration", "3", "--seed", "4")
    sequential = raw_messages(finished_run(runs_dir, "brown_a", *args) / "bag")
    # The sequential run was forked (helpers.cli.run_cli), these two are typed as a user
    # types them: the fast path of the tests' runs and its plain twin give the same bag.
    runs = [Run(tmp_path / f"c{i}", *args, typed=True) for i in range(2)]
    for run in runs:
        code, err = run.finish(timeout=120)
        assert code == 0, err
    domains = {manifest(run.out)["ros_domain_id"] for run in runs}
    assert len(domains) == 2
    for run in runs:
        assert raw_messages(run.out / "bag") == sequential


def test_a_different_seed_changes_the_noise_and_nothing_else(runs_dir):
    a = finished_run(runs_dir, "brown_a", "brown", "backstepping", "--duration", "3", "--seed", "4")
    b = finished_run(runs_dir, "brown_seed5", "brown", "backstepping", "--duration", "3",
                     "--seed", "5")
    pa, pb = raw_messages(a / "bag"), raw_messages(b / "bag")
    assert pa[topics.REFERENCE] == pb[topics.REFERENCE]
    assert pa[topics.CLOCK] == pb[topics.CLOCK]
    assert pa[topics.WRENCH_NOISE] != pb[topics.WRENCH_NOISE]

    def params(run_dir):
        sections = yaml.safe_load((run_dir / "params.yaml").read_text())
        recorder = sections[topics.RECORDER_NODE]["ros__parameters"]
        del recorder["run_dir"], recorder["run_info"]
        return sections

    pa_params, pb_params = params(a), params(b)
    noise = (pa_params[topics.NOISE_NODE]["ros__parameters"],
             pb_params[topics.NOISE_NODE]["ros__parameters"])
    assert (noise[0].pop("seed"), noise[1].pop("seed")) == (4, 5)
    assert pa_params == pb_params


def test_without_noise_the_seed_changes_nothing(runs_dir):
    a = finished_run(runs_dir, "none_s1", "none", "pid", "--duration", "1", "--seed", "1")
    b = finished_run(runs_dir, "none_s2", "none", "pid", "--duration", "1", "--seed", "2")
    assert raw_messages(a / "bag") == raw_messages(b / "bag")


def test_the_single_threaded_executor_gives_the_same_bag(runs_dir):
    args = ("brown", "backstepping", "--duration", "3", "--seed", "4")
    events = raw_messages(finished_run(runs_dir, "brown_a", *args) / "bag")
    single = raw_messages(finished_run(runs_dir, "brown_single", *args,
                                       "-p", "/**:executor=single") / "bag")
    assert single == events


# A network namespace of the test's own (unshare -rn) with one interface besides lo: a veth
# pair, up, with an IPv4 address and the multicast route, which is all rclpy's default
# discovery range (SUBNET) needs to multicast on it (a bare rclpy node there sent
# thousands of packets in 2 s). Its peer is in the same namespace: nothing leaves it.
SEALED_SUBNET = """set -e
sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1
ip link set lo up
ip link add v0 type veth peer name v1
ip addr add 10.9.9.1/24 dev v0
ip link set v1 up
ip link set v0 up
ip route add 224.0.0.0/4 dev v0
sent() { awk -F'[: ]+' '$2 == "v0" {print $11}' /proc/net/dev; }
before=$(sent)
"$@" >&2
echo "$before $(sent)"
"""


def test_a_run_from_a_shell_without_ros_settings_sends_nothing_off_loopback(tmp_path):
    # A user's shell has no ROS_AUTOMATIC_DISCOVERY_RANGE: rclpy's default (SUBNET) would
    # multicast from the orchestrator's own participant unless the run overrides it.
    if not shutil.which("unshare"):
        pytest.skip("needs unshare (util-linux) for a network namespace of its own")
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")}
    done = subprocess.run(["unshare", "-rn", "bash", "-c", SEALED_SUBNET, "sealed",
                           sys.executable, str(REPO / "run_scenario.py"), "none", "pid",
                           "--duration", "2", "--out", str(tmp_path / "run")],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    before, after = map(int, done.stdout.split())
    assert after - before == 0


def test_ros_logs_go_into_the_run_folder_not_the_home_folder(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_LOG_DIR", "ROS_HOME")}
    done = subprocess.run([sys.executable, str(REPO / "run_scenario.py"), "none", "pid",
                           "--duration", "1", "--out", str(tmp_path / "run")],
                          cwd=REPO, env=dict(env, HOME=str(home)), capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert list(home.rglob("*")) == []  # a 450-run campaign left 2,250 files in ~/.ros/log
    assert len(list((tmp_path / "run" / "logs" / "ros").glob("*.log"))) >= 5
    # Each node's log says what it ran with and how it ended (it held only the network
    # line and a memory line).
    logs = {f.stem: f.read_text().splitlines() for f in (tmp_path / "run" / "logs").glob("*.log")}
    plant = logs["quad_plant"]
    assert plant[1].startswith("parameters: ") and " duration=1.0 " in plant[1]
    assert plant[-2] == "ended: reported 'finished' after 101 states, exit code 0"
    assert logs["metrics_recorder"][-2] == "ended: run finished, exit code 0"
    assert all(lines[-2].startswith("ended: ") and lines[-2].endswith("exit code 0")
               for lines in logs.values())


def test_every_process_of_a_run_discovers_on_loopback_in_the_runs_domain(tmp_path):
    # A shell whose settings would break the rule: the run must override every one.
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="OFF", ROS_STATIC_PEERS="127.0.0.1",
               ROS_DOMAIN_ID="0")
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, str(REPO / "run_scenario.py"), "none", "pid",
                           "--duration", "1", "--out", str(out)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    domain = manifest(out)["ros_domain_id"]
    assert domain != 0
    for node in ("quad_plant", "controller", "noise_injector", "metrics_recorder"):
        first = (out / "logs" / f"{node}.log").read_text().splitlines()[0]
        assert first == (f"network: ROS_DOMAIN_ID={domain} "
                         "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_STATIC_PEERS="), node
    assert not processes_mentioning(str(out))


INTRUDED_S = 20  # s of simulated time: seconds of wall time for the intruder to be heard
# (it was 60: a minute of simulated time says nothing more).


# brown on /quad/wrench_command: the intruder's stamp-0 commands, behind the noise's
# current sample, crashed noise_injector and the run ended failed with nobody named.
@pytest.mark.parametrize("noise, topic", [("brown", topics.WRENCH_COMMAND),
                                          ("pink", topics.STATE)])
def test_a_publisher_from_outside_the_run_makes_it_contaminated(tmp_path, noise, topic):
    domain, intruder = start_in_free_domain("publishing", "tests/intruder.py", topic)
    try:
        out = tmp_path / "run"
        run = Run(out, noise, "pid", "--seed", "7", "--duration", str(INTRUDED_S),
                  "--domain-id", str(domain))
        # The run must have it in sight: on a loaded machine discovery can take seconds,
        # and an intruder that nobody heard from did not touch the run.
        ready, _, _ = select.select([intruder.stdout], [], [], 60)
        assert ready and intruder.stdout.readline().strip() == "matched"
        code, err = run.finish()
    finally:
        stop(intruder)
    assert code == 1, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("error: run contaminated: ")
    assert f"{topic} had a publisher from outside the run: intruder" in line
    m = manifest(out)
    assert m["status"] == "contaminated" and "intruder" in m["publishers"][topic]
    shown = run_python("-m", "run_analysis", "metrics", str(out), cwd=REPO)
    assert shown.stdout.startswith("note: run contaminated (") and "intruder" in shown.stdout
    assert not processes_mentioning(str(out))
    # The bag keeps what came in, the intruder's samples too: they are the evidence.
    assert manifest(out)["message_counts"][topic] > round(INTRUDED_S / 0.01) + 1


def test_recover_refuses_a_run_that_is_still_running(tmp_path):
    run = Run(tmp_path / "run", "white", "pid", *LONG)
    run.wait_for("stepping (")
    refused = run_python("-m", "metrics_recorder", "recover", str(run.out))
    os.kill(run.proc.pid, signal.SIGINT)
    code, _ = run.finish()
    assert refused.returncode == 2
    assert refused.stderr.strip() == (f"error: {run.out} is still running (its orchestrator or "
                                      f"recorder holds run.lock); recover a run once it has ended")
    # The bag was left alone: the interrupted run closed it, and it is whole.
    assert code == 130 and not (run.out / "bag.partial").exists()
    assert manifest(run.out)["status"] == "interrupted"
    assert_clean_end(run.out)


def test_a_recorder_stopped_by_sigterm_is_named_as_the_cause(tmp_path):
    run, code, err = fault(tmp_path, "metrics_recorder", signal.SIGTERM, "white", "pid")
    assert code == 1
    line = err.strip().splitlines()[-1]
    assert line.startswith("error: metrics_recorder stopped before the run ended"), line
    assert manifest(run.out)["status"] == "failed"
    assert manifest(run.out)["silent"] == ""  # it named the controller (issue 25)
    assert_clean_end(run.out)


@pytest.fixture
def tiny_disk(tmp_path, request):
    """A tmpfs of request.param bytes (needs root, as in CI here; skipped elsewhere)."""
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={request.param}", "tmpfs",
                           str(mount)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=True)


@pytest.mark.parametrize("tiny_disk", ["600k", "2500k"], indirect=True)
def test_a_full_disk_ends_the_run_with_a_manifest_and_the_reason(tiny_disk):
    """600 KiB fills after a few of the 1 s chunks are on disk; 2500 KiB after many."""
    out = tiny_disk / "run"
    done = run_cli("pink", "pid", "--duration", "60", "--out", str(out))
    assert done.returncode == 1, done.stderr
    line = done.stderr.strip().splitlines()[-1]
    assert "no space left on device" in line and str(out / "bag") in line, line
    assert "silent" not in line  # the recorder failed, not a node of the chain
    m = manifest(out)  # written at the start, so it is there with what the run was
    assert m["status"] == "failed" and m["noise"] == "pink" and m["seed"] == 0
    assert "no space left on device" in m["failure"]
    assert not processes_mentioning(str(out))
    # What reached the disk before it filled is recoverable, once there is room to write it.
    copy = tiny_disk.parent / "copy"
    shutil.copytree(out, copy)
    recovered = run_python("-m", "metrics_recorder", "recover", str(copy))
    # Chunks end at each simulated second, so even 600 KiB holds whole seconds (with
    # rosbags' 1 MiB chunks it held none: recover had nothing).
    assert recovered.returncode == 0, recovered.stderr
    states = [t for t, _ in raw_messages(copy / "bag")[topics.STATE]]
    assert len(states) >= 100 and states == [k * 10_000_000 for k in range(len(states))]


@pytest.mark.parametrize("tiny_disk", ["1600k"], indirect=True)
def test_a_disk_that_fills_at_the_last_flush_never_says_finished(tiny_disk):
    """A 10 s run fits its chunks into 1600 KiB but not the final flush and summary: it
    once ended finished over a bag that info refused."""
    out = tiny_disk / "run"
    done = run_cli("pink", "pid", "--duration", "10", "--out", str(out))
    m = manifest(out)
    assert m["status"] != "finished" and done.returncode == 1, (m["status"], done.stderr)
    assert "bag" in (m.get("failure") or "") or "space" in done.stderr
    assert not processes_mentioning(str(out))


def test_a_file_size_limit_ends_the_run_failed_naming_it(tmp_path):
    """ulimit -f 3000 (1536000 bytes) under a 10 s run (1.7 MB of bag): it ended exit 0,
    finished, with the bag cut at byte 1536000 (issue 25)."""
    import resource

    out = tmp_path / "run"
    limit = 1_536_000
    done = subprocess.run(
        [sys.executable, str(REPO / "run_scenario.py"), "pink", "pid", "--duration", "10",
         "--out", str(out)], cwd=REPO, capture_output=True, text=True, timeout=180,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)))
    m = manifest(out)
    assert done.returncode == 1 and m["status"] == "failed", (m["status"], done.stderr)
    assert f"could not write {out / 'bag' / 'bag.mcap'}: file too large" in m["failure"]
    assert (out / "bag" / "bag.mcap").stat().st_size <= limit
    assert not processes_mentioning(str(out))


def test_a_bag_deleted_during_the_run_ends_it_failed_naming_the_file(tmp_path):
    out = tmp_path / "run"
    # 5 s of simulated time: the bag goes at the first step, and the recorder finds it
    # gone when it closes the bag at the end (it was 20 s, which says nothing more).
    run = Run(out, "white", "pid", "--duration", "5")
    run.wait_for("stepping (")
    (out / "bag" / "bag.mcap").unlink()
    code, err = run.finish(timeout=120)
    m = manifest(out)
    assert code == 1 and m["status"] == "failed", (m["status"], err)
    assert "bag.mcap" in m["failure"] and "bag.mcap" in err.strip().splitlines()[-1]
    assert not processes_mentioning(str(out))


def _catches_sigterm(pid: int) -> bool:
    """Whether process pid has a handler for SIGTERM (/proc's SigCgt mask): the CLI's
    first statement installs one (Python's own start-up catches SIGINT, not SIGTERM)."""
    with open(f"/proc/{pid}/status") as f:
        caught = next(line for line in f if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) & (1 << (signal.SIGTERM - 1)))


def _children_mentioning(parent: int, text: str) -> list[int]:
    """The live children of a process whose command line contains text."""
    children = []
    for pid in testing.command_lines(text):
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == parent:
            children.append(pid)
    return children


def _wait_until(condition, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "the condition never held"
        time.sleep(0.005)  # polling the condition, not a guess at how long it takes


@pytest.mark.parametrize("inherited", [signal.SIG_DFL, signal.SIG_IGN])
def test_a_sigint_during_start_up_ends_it_with_nothing_written(tmp_path, inherited):
    # SIGINT while the CLI imported (0.05-0.2 s after launch) was lost when the shell had
    # it ignored (a background job) and the run completed with exit 0, or it raised at any
    # line, or the CLI printed "partial run in X" for an X that did not exist (issue 25).
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, str(REPO / "run_scenario.py"), "white", "pid",
                             "--out", str(out)], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, inherited))
    try:
        _wait_until(lambda: _catches_sigterm(proc.pid))  # its first statement has run
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        stop(proc)
    assert proc.returncode == 130
    assert err.strip() == "interrupted before anything started; nothing was written"
    assert not out.exists() and not processes_mentioning(str(out))


def test_a_sigint_while_a_plug_in_law_is_tried_does_not_wait_for_it(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, str(REPO / "run_scenario.py"), "none",
                             "tests.plugin_laws:SleepingLaw", "--out", str(out)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Its own probe: another worker's test may be trying a law meanwhile, and a SIGINT
        # sent when that one's probe appeared reached this CLI before its first statement.
        _wait_until(lambda: _children_mentioning(proc.pid, "law_probe"))
        probes = _children_mentioning(proc.pid, "law_probe")
        began = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        stop(proc)
    assert proc.returncode == 130 and time.monotonic() - began < 5.0  # the law sleeps 10 s
    assert err.strip() == "interrupted before anything started; nothing was written"
    assert not out.exists() and not any(testing.command_lines("law_probe").get(p) for p in probes)
