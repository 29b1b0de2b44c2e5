"""One firmware's life, without ROS: configure it, arm it in lockstep, answer states.

The bridge node and benchmarks/betaflight_tune.py both go through these, so a flight in
the benchmark is the graph's flight less the graph.
"""

from __future__ import annotations

import contextlib
import threading
from pathlib import Path
from typing import Iterator, Sequence

from betaflight_bridge import firmware, lockstep, settings_cache, uart
from betaflight_bridge.link import StateLink

CONFIGURE_STEP = 0.001  # s of firmware time per rest state while the lockstep build configures


def configure(fw: firmware.Firmware, link: StateLink, lines: list[str], in_lockstep: bool,
              work: Path) -> str:
    """The CLI lines, ``diff all`` and ``save`` (which ends the process), all kept in
    work/cli.txt; a line the firmware refused (a name it does not have, a value out of
    its range) raises FirmwareRefused, since the firmware would fly without it. Settings
    that the same binary made from the same lines are copied instead (settings_cache).
    Returns what was done, for the report: "configured (DIGEST)" or "kept (DIGEST)"."""
    session = lines + ["diff all", "save"]
    digest = settings_cache.key(fw.binary, session)
    if settings_cache.restore(digest, work):
        return f"kept ({digest})"
    fw.start(lockstep=in_lockstep)
    with time_moving(fw, link, in_lockstep):
        transcript = fw.cli(session)
    (work / "cli.txt").write_text("\n".join(["# sent:", *session,
                                             "# the firmware answered:", transcript]))
    fw.wait_exit(10.0)   # save reboots: SITL exits
    refused = uart.refused_lines(transcript, session)
    if refused:
        raise firmware.FirmwareRefused(f"the firmware refused CLI line {'; '.join(refused)}")
    settings_cache.store(digest, work)
    return f"configured ({digest})"


@contextlib.contextmanager
def time_moving(fw: firmware.Firmware, link: StateLink, in_lockstep: bool) -> Iterator[None]:
    """In lockstep, rest states CONFIGURE_STEP apart for the block, each sent once the one
    before was answered: the firmware's CLI answers only while its clock moves."""
    if not in_lockstep:
        yield
        return
    done = threading.Event()

    def feed() -> None:
        stamp = 0.0
        while not done.is_set() and fw.running():
            stamp = round(stamp + CONFIGURE_STEP, 9)
            fw.send(*link.at_rest(stamp)[:2])
            fw.receive(0.1)

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    try:
        yield
    finally:
        done.set()
        feeder.join()


def arm(fw: firmware.Firmware, link: StateLink, clock: lockstep.PacketClock,
        answer_timeout: float, stop: threading.Event | None = None
        ) -> lockstep.ArmingSequence | None:
    """Boot the configured lockstep build and arm it at rest (lockstep.ArmingSequence),
    the throttle at hover once armed; None when stop was set first."""
    fw.start(lockstep=True)
    sequence = lockstep.ArmingSequence()
    while not sequence.ready:
        if stop is not None and stop.is_set():
            return None
        stamp = clock.rest()
        fw.send(*link.at_rest(stamp)[:2])
        link.pilot.arm_switch, link.pilot.flying = sequence.update(
            answer(fw, stamp, answer_timeout))
    return sequence


def answer(fw: firmware.Firmware, stamp: float, timeout: float) -> lockstep.Answer:
    """The lockstep build's answer to the state stamped stamp (lockstep.await_answer)."""
    return lockstep.await_answer(fw.receive, fw.ended, stamp, timeout)


def fly_state(fw: firmware.Firmware, link: StateLink, clock: lockstep.PacketClock, t: float,
              pose: Sequence[float], twist: Sequence[float],
              reference: tuple[float, float, float, float], timeout: float
              ) -> tuple[lockstep.Answer, list[int]]:
    """Send the plant's state at simulated time t s; the firmware's answer and the RC
    channels it was sent."""
    stamp = clock.flight(t)
    state, rc, channels = link.sample(t, pose, twist, reference, stamp)
    fw.send(state, rc)
    return answer(fw, stamp, timeout), channels
