"""The domain lease (quadsil.graph.domains): exclusive, and blind to the environment."""

import os
import socket
import subprocess
import sys
import textwrap
import time

import pytest

from quadsil.graph import domains

HOLDER = textwrap.dedent("""
    import sys
    from quadsil.graph import domains
    with domains.DomainLease(int(sys.argv[1])):
        print("held", flush=True)
        sys.stdin.read()  # until the test closes our stdin
""")


def test_a_domain_held_by_a_run_with_another_tmpdir_is_refused(tmp_path):
    # The lock used to live in $TMPDIR: a second run with another TMPDIR shared the domain.
    domain = 97
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(domain)], text=True,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              env=dict(os.environ, TMPDIR=str(tmp_path)))
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(RuntimeError, match="ROS_DOMAIN_ID 97 is in use by another run"):
            with domains.DomainLease(domain):
                pass
    finally:
        holder.communicate("", timeout=30)
    with domains.DomainLease(domain) as held:  # freed once its holder is gone
        assert held == domain


def test_a_picked_domain_has_no_participant_in_it():
    # A participant holds its discovery port: pretend one sits in every domain but one.
    with domains.DomainLease() as free:
        pass
    held = []
    for domain in domains.DOMAIN_RANGE:
        if domain != free:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                sock.bind(("0.0.0.0", domains.discovery_port(domain, 1)))
            except OSError:  # already held by something on this machine: just as good
                sock.close()
                continue
            held.append(sock)
    try:
        assert domains.participant_port_in_use(free) is None
        assert all(domains.participant_port_in_use(d) is not None
                   for d in domains.DOMAIN_RANGE if d != free)
        for _ in range(5):
            with domains.DomainLease() as picked:
                assert picked == free
    finally:
        for sock in held:
            sock.close()


def test_the_discovery_port_is_the_rtps_one():
    # Domain 0, participant 0: 7410, the port every ROS 2 user sees in a capture.
    assert domains.discovery_port(0, 0) == 7410
    assert domains.discovery_port(57, 0) == 21660  # checked against a live rclpy node


def test_only_new_segments_of_dead_owners_are_removed(tmp_path):
    import fcntl
    from quad_contract import shm

    def segment(name):
        (tmp_path / name).write_bytes(b"\0" * 64)
        (tmp_path / (name + "_el")).write_bytes(b"")
        return tmp_path / (name + "_el")

    segment("fastrtps_00000000000000aa")                   # there before the run
    before = shm.segments(tmp_path)
    segment("fastrtps_00000000000000bb")                   # a killed node's
    alive = os.open(segment("fastrtps_00000000000000cc"), os.O_RDWR)
    fcntl.flock(alive, fcntl.LOCK_EX)                      # a live participant's
    (tmp_path / "fastrtps_port7411").write_bytes(b"")      # a port: left alone
    try:
        assert shm.remove_dead(before, tmp_path, min_age=0.0) == 1
    finally:
        os.close(alive)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fastrtps_00000000000000aa", "fastrtps_00000000000000aa_el",
        "fastrtps_00000000000000cc", "fastrtps_00000000000000cc_el", "fastrtps_port7411"]


def test_a_segment_whose_lock_was_just_made_is_not_judged(tmp_path):
    # Its maker takes the lock a moment after making it: unheld then is not dead.
    from quad_contract import shm
    for name in ("fastrtps_00000000000000dd", "fastrtps_00000000000000ee"):
        (tmp_path / name).write_bytes(b"\0" * 64)
        (tmp_path / (name + "_el")).write_bytes(b"")
    old = time.time() - 2 * shm.MIN_AGE
    os.utime(tmp_path / "fastrtps_00000000000000dd_el", (old, old))
    assert shm.remove_dead(shm_dir=tmp_path) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fastrtps_00000000000000ee", "fastrtps_00000000000000ee_el"]


def test_only_empty_ports_of_the_domain_that_no_process_has_open_are_removed(tmp_path):
    from quadsil.graph import shm_ports as shm

    for name, size in (("fastrtps_port17171", 0),      # domain 39: a dead creator's
                       ("fastrtps_port17173", 0),      # domain 39: being created (open)
                       ("fastrtps_port17175", 52400),  # domain 39: a finished port
                       ("fastrtps_port17171_el", 0),   # its lock file, empty by design
                       ("fastrtps_port7411", 0)):      # domain 0: not this run's
        (tmp_path / name).write_bytes(b"\0" * size)
    creating = os.open(tmp_path / "fastrtps_port17173", os.O_RDWR)
    try:
        assert shm.remove_unfinished_ports(39, tmp_path) == 1
    finally:
        os.close(creating)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fastrtps_port17171_el", "fastrtps_port17173", "fastrtps_port17175",
        "fastrtps_port7411"]


def test_a_turn_waits_for_its_holder_says_so_once_and_follows_it():
    import threading

    name = f"quadsil-test-turn-{os.getpid()}"
    said, order = [], []
    first = domains.claim(name)
    assert first is not None and domains.claim(name) is None

    def second():
        with domains.turn(name, lambda: said.append("waiting"), poll=0.01):
            order.append("second")

    thread = threading.Thread(target=second)
    thread.start()
    while not said:  # it has found the name held
        thread.join(0.01)
    order.append("first ends")
    first.close()
    thread.join(5)
    assert said == ["waiting"] and order == ["first ends", "second"]
    again = domains.claim(name)  # released after the block
    assert again is not None
    again.close()


@pytest.mark.graph  # starts a ROS process
def test_a_free_domain_given_to_a_process_of_the_user_s_is_never_picked_by_a_run(monkeypatch):
    """helpers.processes.start_in_free_domain holds the domain until the process is in it: a test
    that let it go first had a Dask worker's run pick it meanwhile. A thread picks domains
    as runs do; none may hold the domain once the helper has claimed it."""
    import threading

    from helpers.processes import start_in_free_domain, stop

    me, claimed = threading.get_ident(), []
    enter = domains.DomainLease.__enter__

    def recording_enter(lease):
        domain = enter(lease)
        if threading.get_ident() == me:
            claimed.append(time.monotonic())  # the helper's claim
        return domain

    monkeypatch.setattr(domains.DomainLease, "__enter__", recording_enter)
    held, done = [], threading.Event()

    def pick_as_runs_do():
        while not done.is_set():
            with domains.DomainLease() as domain:
                held.append((time.monotonic(), domain))  # while it holds it

    picker = threading.Thread(target=pick_as_runs_do)
    picker.start()
    proc = None
    try:
        domain, proc = start_in_free_domain("listening", "tests/plant_watch.py", "1")
        for _ in range(200):  # and after: its participant keeps the pickers away
            with domains.DomainLease() as other:
                assert other != domain
    finally:
        done.set()  # before the process goes: then its domain is free again (CI at
        picker.join()  # 0131cc9 saw it picked there)
        if proc is not None:
            stop(proc)
    after = [d for t, d in held if t > claimed[0]]
    assert len(after) > 100 and domain not in after
