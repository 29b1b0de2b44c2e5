"""Betaflight in lockstep without the firmware: the answer packet, the packet clock, the
arming sequence, the watchdog, the settings cache and the install step (core)."""

import math
import shutil
import subprocess
import sys

import pytest

from betaflight_bridge import firmware, lockstep, packets, settings_cache, uart
from betaflight_bridge.firmware import FirmwareError
from quadsil import betaflight_lockstep_build as build

ARMED, NOT_ARMED = 1, 0
CALIB = 1 << uart.ARMING_DISABLE_FLAGS.index("CALIB")


def answer_bytes(stamp, servo=(0.1, 0.2, 0.3, 0.4), flags=ARMED, disabled=0,
                 attitude=(0, 0, 0), debug=(0,) * 8, rc=(0.0, 0.0, 0.0, 1000.0)) -> bytes:
    return lockstep.ANSWER.pack(*servo, stamp, flags, disabled, *attitude, *debug, *rc)


def test_an_answer_unpacks_in_the_benchs_rotor_order_and_frame():
    data = answer_bytes(2.5, attitude=(100, -50, 3590), debug=tuple(range(8)),
                        rc=(48.0, -3.0, 1.5, 1180.0), disabled=CALIB)
    answer = lockstep.parse_answer(data)
    # servo field i drives OS4 rotor ROTOR_OF_SERVO_FIELD[i]
    assert answer.outputs == packets.motor_outputs(data[:16])
    assert answer.outputs[packets.ROTOR_OF_SERVO_FIELD[0] - 1] == pytest.approx(0.1)
    assert answer.stamp == 2.5 and answer.armed and answer.arming_disabled == ("CALIB",)
    roll, pitch, yaw = answer.attitude
    assert roll == pytest.approx(math.radians(10.0)) and pitch == pytest.approx(math.radians(-5.0))
    assert yaw == pytest.approx(math.radians(-1.0))   # heading 359 deg is yaw -1 deg
    assert answer.debug == tuple(range(8)) and answer.rc_command == (48.0, -3.0, 1.5, 1180.0)


def test_a_stock_builds_16_byte_packet_is_not_an_answer():
    with pytest.raises(FirmwareError, match="16-byte motor packet.*lockstep binary"):
        lockstep.parse_answer(packets.SERVO.pack(0.1, 0.2, 0.3, 0.4))


def test_the_packet_clock_rests_then_runs_with_simulated_time():
    clock = lockstep.PacketClock()
    rest = [clock.rest() for _ in range(3)]
    assert rest == [0.01, 0.02, 0.03]
    assert clock.flight(0.0) == pytest.approx(0.04)   # one rest period after the last
    assert clock.flight(0.001) == pytest.approx(0.041)
    with pytest.raises(ValueError, match="not after"):
        clock.flight(0.001)
    with pytest.raises(ValueError, match="before the run"):
        clock.rest()


def arm(answers):
    sequence = lockstep.ArmingSequence()
    said = [sequence.update(lockstep.parse_answer(a)) for a in answers]
    return sequence, said


def test_the_arming_sequence_waits_for_calibration_then_switches_arms_and_settles():
    period = lockstep.REST_PERIOD
    answers = [answer_bytes(period, flags=NOT_ARMED, disabled=CALIB),
               answer_bytes(2 * period, flags=NOT_ARMED),          # arming allowed
               answer_bytes(3 * period, flags=NOT_ARMED),          # switch on, not yet armed
               answer_bytes(4 * period)]                            # armed
    settle = round(lockstep.HOVER_SETTLE / period)
    answers += [answer_bytes((4 + k) * period) for k in range(1, settle + 1)]
    sequence, said = arm(answers)
    assert said[0] == (False, False)   # switch off while calibrating
    assert said[1] == (True, False) and said[2] == (True, False)
    assert said[3] == (True, True)     # armed: throttle to hover
    assert sequence.armed_at == pytest.approx(4 * period) and sequence.ready
    assert sequence.states == len(answers)
    shorter, _ = arm(answers[:-1])
    assert not shorter.ready           # one state short of HOVER_SETTLE


def test_a_firmware_that_never_allows_arming_is_named_with_its_flags():
    with pytest.raises(FirmwareError, match=r"did not arm within 30 s .*CALIB"):
        arm([answer_bytes(lockstep.ARM_TIMEOUT + 0.01, flags=NOT_ARMED, disabled=CALIB)])


def test_a_disarm_before_the_run_is_an_error():
    with pytest.raises(FirmwareError, match="disarmed at 0.03 s"):
        arm([answer_bytes(0.01, flags=NOT_ARMED), answer_bytes(0.02),
             answer_bytes(0.03, flags=NOT_ARMED)])


class FakeWall:
    """A wall clock that moves only as the watchdog waits on recv."""

    def __init__(self, packets_at=()):
        self.t = 0.0
        self.packets = dict(packets_at)   # wall time -> packet

    def now(self):
        return self.t

    def recv(self, seconds):
        due = [t for t in self.packets if t <= self.t + seconds]
        if due:
            self.t = max(self.t, min(due))
            return self.packets.pop(min(due))
        self.t += seconds
        return None


def test_the_watchdog_takes_the_answer_to_its_state():
    wall = FakeWall({0.3: answer_bytes(1.25)})
    answer = lockstep.await_answer(wall.recv, lambda: "", 1.25, timeout=5.0, now=wall.now)
    assert answer.stamp == 1.25 and wall.t == pytest.approx(0.3)


def test_the_watchdog_names_a_firmware_that_stops_answering_after_its_timeout():
    wall = FakeWall()
    with pytest.raises(FirmwareError, match=r"did not answer the state stamped 1.250 s "
                                            r"within 2 s \(wall clock\)"):
        lockstep.await_answer(wall.recv, lambda: "", 1.25, timeout=2.0, now=wall.now)
    assert 2.0 <= wall.t < 2.1


def test_the_watchdog_names_a_dead_firmware_at_once():
    wall = FakeWall()
    with pytest.raises(FirmwareError, match="exited with code -9 before it answered"):
        lockstep.await_answer(wall.recv, lambda: "exited with code -9", 1.25, timeout=60.0,
                              now=wall.now)
    assert wall.t <= 0.05


def test_the_watchdog_refuses_an_answer_to_another_state():
    wall = FakeWall({0.0: answer_bytes(1.0)})
    with pytest.raises(FirmwareError, match="stamped 1.000000 s when 1.250000 s was due"):
        lockstep.await_answer(wall.recv, lambda: "", 1.25, timeout=5.0, now=wall.now)


def test_settings_are_kept_per_binary_and_session_and_restored_whole(tmp_path):
    binary = tmp_path / "sitl"
    binary.write_bytes(b"firmware")
    session = ["set a = 1", "diff all", "save"]
    key = settings_cache.key(binary, session)
    assert key != settings_cache.key(binary, ["set a = 2", "diff all", "save"])
    work, other, root = tmp_path / "work", tmp_path / "other", tmp_path / "cache"
    work.mkdir(), other.mkdir()
    assert not settings_cache.restore(key, other, root)
    (work / "eeprom.bin").write_bytes(b"\x01" * 32)
    (work / "cli.txt").write_text("# sent:")
    settings_cache.store(key, work, root)
    settings_cache.store(key, work, root)   # a second run keeping the same: no error
    assert settings_cache.restore(key, other, root)
    assert (other / "eeprom.bin").read_bytes() == b"\x01" * 32
    assert [p.name for p in root.iterdir()] == [key]   # no staged leftovers
    binary.write_bytes(b"another firmware")
    assert settings_cache.key(binary, session) != key


def test_install_without_the_firmware_source_is_one_line_and_exit_2(monkeypatch, capsys):
    monkeypatch.setattr(firmware, "firmware_source", lambda: None)
    assert build.main([]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install -e '.[betaflight]'" in err


def test_install_names_a_missing_build_tool(monkeypatch, capsys, tmp_path):
    (tmp_path / build.PATCHED_FILE).parent.mkdir(parents=True)
    (tmp_path / build.PATCHED_FILE).write_text("")
    monkeypatch.setattr(firmware, "firmware_source", lambda: tmp_path)
    monkeypatch.setattr(shutil, "which", lambda tool: None if tool == "patch" else "/bin/x")
    assert build.main([]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing patch" in err


def test_install_takes_no_arguments(capsys):
    assert build.main(["--fast"]) == 2
    assert "unexpected argument '--fast'" in capsys.readouterr().err


@pytest.mark.skipif(firmware.firmware_source() is None, reason="betaflight not installed")
def test_the_patch_applies_to_the_installed_source_and_keeps_the_stock_path(tmp_path):
    source = firmware.firmware_source()
    target = tmp_path / build.PATCHED_FILE
    target.parent.mkdir(parents=True)
    shutil.copy(source / build.PATCHED_FILE, target)
    done = subprocess.run(["patch", "-p1", "--dry-run", "--batch", "-i", str(build.PATCH)],
                          cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    text = build.PATCH.read_text()
    assert "GPL-3.0-or-later" in text.split("--- a/")[0]   # the licence heads the patch
    assert f'getenv("{firmware.LOCKSTEP_ENV}")' in text


@pytest.mark.skipif(firmware.firmware_source() is None, reason="betaflight not installed")
def test_the_installed_lockstep_binary_is_built_from_this_patch():
    """The README's test command builds it; a stale build would fly an older patch."""
    assert build.built(firmware.firmware_source()), \
        f"run {sys.executable} -m quadsil {build.NAME}"
