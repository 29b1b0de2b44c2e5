"""The Betaflight bridge's core (no ROS, no firmware): packet layouts, frames, sticks, CLI.

Each frame test states what sitl.c does with the field, so a wrong sign fails here
before it flips a vehicle (the first bridge sent the attitude unchanged and ANGLE mode
pushed the pitch away).
"""

import math
import os
import re
import socket
import struct
import subprocess
import sys

import pytest

from betaflight_bridge import config, firmware, netns, packets, pilot, report, uart
from quad_contract import frames

G = 9.81
ORIGIN = (47.0, 8.0, 400.0)


def level_packet(**kw):
    args = dict(timestamp=1.0, rates_flu=(0.0, 0.0, 0.0), specific_force_flu=(0.0, 0.0, G),
                q_xyzw=(0.0, 0.0, 0.0, 1.0), velocity_enu=(0.0, 0.0, 0.0),
                position_enu=(0.0, 0.0, 0.0), origin=ORIGIN)
    args.update(kw)
    return packets.unpack_fdm(packets.fdm_packet(**args))


def test_packet_sizes_are_sitl_s_structs():
    assert packets.FDM.size == 144          # 18 doubles
    assert packets.RC.size == 40            # a double and 16 uint16
    assert packets.SERVO.size == 16         # 4 floats
    assert len(packets.rc_packet(0.0, [1500] * 4)) == 40


def test_level_at_rest_sends_minus_one_g_on_z():
    """sitl.c sets the accelerometer to minus each field; level it must read +1 g up."""
    assert level_packet()["acceleration"] == pytest.approx((0.0, 0.0, -G))


def test_rates_go_as_frd_which_sitl_turns_back_into_flu():
    p = level_packet(rates_flu=(0.1, 0.2, 0.3))["rates"]
    assert p == pytest.approx((0.1, -0.2, -0.3))
    gyro = (p[0], -p[1], -p[2])             # sitl.c: x, -y, -z
    assert gyro == pytest.approx((0.1, 0.2, 0.3))


def firmware_euler(q_wxyz):
    """Betaflight's Euler angles of a quaternion, with the SIMULATOR rMat (imu.c)."""
    w, x, y, z = q_wxyz
    r00 = 1 - 2 * (y * y + z * z)
    r10 = -2 * (x * y + w * z)     # negated in the SIMULATOR build
    r20 = -2 * (x * z - w * y)     # negated in the SIMULATOR build
    r21, r22 = 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    roll = math.atan2(r21, r22)
    pitch = math.pi / 2 - math.acos(-r20)
    yaw = -math.atan2(r10, r00)
    return roll, pitch, yaw


@pytest.mark.parametrize("euler", [(0.1, 0.0, 0.0), (0.0, 0.1, 0.0), (0.0, 0.0, 0.1),
                                   (0.2, -0.15, 1.0), (-0.3, 0.25, -2.0)])
def test_the_firmware_reads_the_bench_attitude(euler):
    q = frames.euler_to_quaternion(*euler)
    sent = level_packet(q_xyzw=q)["quaternion"]
    assert firmware_euler(sent) == pytest.approx(euler, abs=1e-9)
    # The bench's quaternion unchanged would read with the pitch negated.
    x, y, z, w = q
    assert firmware_euler((w, x, y, z))[1] == pytest.approx(-euler[1], abs=1e-9)


def test_specific_force_of_a_tilted_hover_and_a_climb():
    # Rolled by phi and holding altitude: the body feels g along its own z and a side
    # component, R^T (0, 0, g).
    phi = 0.3
    f = packets.specific_force_body((0.0, 0.0, 0.0), phi, 0.0, 0.0, G)
    assert f == pytest.approx((0.0, G * math.sin(phi), G * math.cos(phi)))
    # Level, climbing at 2 m/s^2: 2 + g on z.
    assert packets.specific_force_body((0.0, 0.0, 2.0), 0.0, 0.0, 0.0, G)[2] == pytest.approx(G + 2)


def test_pressure_and_position_of_the_virtual_sensors():
    assert packets.isa_pressure(0.0) == pytest.approx(101325.0)
    # ISA: about 12 Pa per metre near the ground, lower higher up
    assert packets.isa_pressure(0.0) - packets.isa_pressure(1.0) == pytest.approx(12.0, abs=0.2)
    p = level_packet(position_enu=(0.0, 111.32, 1.0))
    lon, lat, alt = p["position"]
    assert (lon, alt) == pytest.approx((8.0, 401.0))
    assert lat - 47.0 == pytest.approx(0.001, rel=1e-3)   # 111 m north is 0.001 degree
    assert p["pressure"][0] == pytest.approx(packets.isa_pressure(401.0))


def test_motor_order_under_quadp_is_the_os4_rotor_order():
    # servo fields: [0] motor 2 (right, OS4 rotor 2), [1] motor 3 (left, 4),
    # [2] motor 4 (front, 3), [3] motor 1 (rear, 1)
    data = struct.pack("<4f", 0.2, 0.4, 0.3, 0.1)
    assert packets.motor_outputs(data) == pytest.approx((0.1, 0.2, 0.3, 0.4))
    assert packets.motor_outputs(struct.pack("<4f", -1, 2, 0.5, 0.5)) == (0.5, 0.0, 0.5, 1.0)
    assert packets.outputs_to_rotor_speeds((0.1, 0.5, 1.0, 0.0), 1000.0) == (100.0, 500.0, 1000.0, 0.0)


def test_sticks_and_throttle_channels():
    assert packets.stick(0.0) == 1500 and packets.stick(1.0) == 2000 and packets.stick(-2) == 1000
    assert packets.throttle_channel(0.222) == 1222
    channels = struct.unpack("<d16H", packets.rc_packet(3.0, [1600, 900, 2500]))[1:]
    assert channels[:3] == (1600, 1000, 2000) and channels[3:] == (1000,) * 13


def test_hover_throttle_matches_what_the_firmware_gave():
    """Measured on the real firmware: stick 1200 us gave output 0.203 = 0.055 + 0.945
    (1200 - 1050) / 950; hover output is sqrt(m g / 4 b) / w_max = 0.2258."""
    # within 2 us of the stick: the output it reports has a resolution of 0.001 (1 us)
    assert config.stick_for_output(0.203) == pytest.approx(0.200, abs=2e-3)
    assert config.hover_throttle(0.65, 9.81, 3.13e-5, 1000.0) == pytest.approx(0.2216, abs=1e-3)


def make_pilot(**kw):
    return pilot.Pilot(60.0, 200.0, kw.get("yaw_gain", 3.0), (6.0, 0.5, 5.0),
                       dict(mass=0.65, gravity=9.81, thrust_coeff=3.13e-5, max_rotor_speed=1000.0))


def test_pilot_sticks_for_the_paper_s_steps():
    p = make_pilot()
    ch = p.channels(1.0, (0.1, 0.1, 0.0, 0.0), (0, 0, 0, 0, 0))
    assert ch[0] == ch[1] == round(1500 + 500 * 0.1 / math.radians(60))
    assert ch[2] == 1000 and ch[4] == 1000 and ch[5] == 2000   # disarmed, throttle low, ANGLE
    p.arm_switch = p.flying = True
    ch = p.channels(1.0, (0.0, 0.0, 0.1, 0.0), (0, 0, 0, 0, 0))
    # a yaw error of +0.1 rad asks for +0.3 rad/s counter-clockwise: the stick goes left
    assert ch[3] == round(1500 - 500 * math.degrees(0.3) / 200.0)
    assert ch[4] == 2000
    assert ch[2] == round(1000 + 1000 * config.hover_throttle(0.65, 9.81, 3.13e-5, 1000.0))


def test_pilot_altitude_loop_climbs_for_a_positive_error():
    p = make_pilot()
    p.arm_switch = p.flying = True
    hover = p.channels(0.0, (0, 0, 0, 0.0), (0, 0, 0, 0, 0))[2]
    climb = p.channels(0.002, (0, 0, 0, 1.0), (0, 0, 0, 0, 0))[2]
    sink = p.channels(0.004, (0, 0, 0, -1.0), (0, 0, 0, 0, 0))[2]
    assert sink < hover < climb


def test_cli_lines_set_the_mixer_modes_and_gains():
    cfg = {p.name: p.default for p in config.BRIDGE_PARAMS}
    cfg[config.P + "pid_roll"] = [40.0, 70.0, 25.0, 0.0]
    cfg[config.P + "cli"] = ["set gyro_lpf1_static_hz = 200", ""]
    lines = config.cli_lines(cfg)
    for line in ("mixer QUADP", "set yaw_motors_reversed = ON", "aux 0 0 0 1700 2100 0 0",
                 "aux 1 1 1 1700 2100 0 0", "set angle_limit = 60", "set p_roll = 40",
                 "set f_roll = 0", "set roll_rc_rate = 67", "set roll_srate = 67",
                 "set roll_expo = 0", "set yaw_srate = 20", "set pwr_on_arm_grace = 0",
                 "set gyro_lpf1_static_hz = 200"):
        assert line in lines
    assert "" not in lines
    # the scenario's own lines come last, so that they can undo any of the bridge's
    assert lines[-1] == "set gyro_lpf1_static_hz = 200"


def test_cli_lines_go_out_in_order_in_batches_within_the_firmware_s_receive_ring():
    cfg = {p.name: p.default for p in config.BRIDGE_PARAMS}
    cfg[config.P + "cli"] = ["get angle_limit", "set gyro_lpf1_static_hz = 200"]
    lines = config.cli_lines(cfg) + ["diff all"]
    batches = uart.cli_batches(lines)
    assert [line for batch in batches for line in batch] == lines
    assert len(batches) < len(lines) / 5   # 34 lines, one at a time, took 2.5 s of a boot
    for batch in batches:
        assert sum(len(line) + 2 for line in batch) <= uart.BATCH_BYTES < 1400
        if len(batch) > 1:
            assert {line.split()[0] for line in batch} <= set(uart.BATCHED_COMMANDS)
    assert ["get angle_limit"] in batches and ["diff all"] in batches


def fake_cli_answer(sent: bytes, lose_at: int | None = None) -> bytes:
    """What Betaflight's CLI prints for lines it reads (each echoed after its prompt,
    then its answer and the next prompt); lose_at drops that byte of the input."""
    if lose_at is not None:
        sent = sent[:lose_at] + sent[lose_at + 1:]
    out = b""
    for line in sent.split(b"\r\n")[:-1]:
        out += line + b"\r\n" + line.split(b" ")[1] + b" set\r\n# "
    return out


@pytest.mark.parametrize("lose_at, then_close, says", [
    (None, False, ""),
    (3, False, "lost input: no echo of 'set p_roll = 30'"),  # its first line garbled
    (40, False, "did not answer 'set d_roll = 30' within 0.3 s"),  # its last: no end
    (40, True, "closed its CLI port")])
def test_a_batch_is_done_at_its_last_echo_and_lost_input_is_named(lose_at, then_close, says):
    batch = ["set p_roll = 30", "set i_roll = 53", "set d_roll = 30"]
    ours, firmwares = socket.socketpair()
    with ours, firmwares:
        sent = b"".join(line.encode() + b"\r\n" for line in batch)
        firmwares.sendall(fake_cli_answer(sent, lose_at))
        if lose_at is None:
            got = uart._until_echoed(ours, b"Entering CLI Mode\r\n# ", batch, 2.0)
            assert got.endswith(uart.PROMPT) and got.count(b" set\r\n") == 3
        else:
            if then_close:
                firmwares.close()
            with pytest.raises(firmware.FirmwareError, match=re.escape(says)):
                uart._until_echoed(ours, b"Entering CLI Mode\r\n# ", batch, 0.3)


# What Betaflight 4.6's CLI printed (cli.txt of a run, as cli_session returns it): a
# value out of range, a name it does not have, and lines it took around them.
REFUSING_TRANSCRIPT = (
    "\nEntering CLI Mode, type 'exit' to return, or 'help'\n\n# set yaw_expo = 0\n"
    "yaw_expo set to 0\n# set gyro_calib_duration = 25\n###ERROR IN set: INVALID VALUE###\n"
    "Allowed range: 50 - 3000\n\n# set nonsense = 3\n###ERROR IN set: INVALID NAME: "
    "nonsense = 3###\n\n# get angle_limit\nangle_limit = 60\n# diff all\n\n# version\n"
    "# Betaflight / SITL (SITL) 4.6.0\n# save\nsaving\n")


def test_the_cli_lines_the_firmware_refused_are_named_with_its_answer():
    sent = ["set yaw_expo = 0", "set gyro_calib_duration = 25", "set nonsense = 3",
            "get angle_limit", "diff all", "save"]
    assert uart.refused_lines(REFUSING_TRANSCRIPT, sent) == [
        "'set gyro_calib_duration = 25' (###ERROR IN set: INVALID VALUE### Allowed range: "
        "50 - 3000)",
        "'set nonsense = 3' (###ERROR IN set: INVALID NAME: nonsense = 3###)"]
    taken = REFUSING_TRANSCRIPT.replace("###ERROR IN set: INVALID VALUE###\nAllowed range: "
                                        "50 - 3000", "gyro_calib_duration set to 60")
    assert len(uart.refused_lines(taken, sent)) == 1   # "# version" is diff's, not a line
    assert uart.refused_lines(REFUSING_TRANSCRIPT, sent[:1]) == []


def test_msp_frames_both_ways():
    assert uart.msp_request(150) == b"$M<\x00\x96\x96"
    payload = uart.rtc_payload(1_000_000_000, 250)
    frame = uart.msp_request(246, payload)
    assert frame[3] == 6 and frame[-1] == (6 ^ 246 ^ payload[0] ^ payload[1] ^ payload[2]
                                           ^ payload[3] ^ payload[4] ^ payload[5])
    reply = b"$M>" + bytes([2, 7, 1, 2, 2 ^ 7 ^ 1 ^ 2]) + b"rest"
    assert uart.msp_parse(reply) == (7, b"\x01\x02", b"rest")
    assert uart.msp_parse(reply[:6]) is None
    with pytest.raises(firmware.FirmwareError):
        uart.msp_parse(b"$M>" + bytes([2, 7, 1, 2, 0]))
    with pytest.raises(firmware.FirmwareError):
        uart.msp_parse(b"$M!" + bytes([0, 7, 7]))


def test_status_ex_and_rtc_payloads():
    flags = (1 << 12) | (1 << 9)  # CALIB, BOOTGRACE
    payload = (struct.pack("<HHHIBHBBB", 125, 0, 0x21, 1, 0, 10, 4, 0, 0)
               + struct.pack("<BI", 29, flags) + b"\x00")
    status = uart.parse_status_ex(payload)
    assert status.armed and status.pid_cycle_us == 125
    assert status.arming_disabled == ["BOOTGRACE", "CALIB"]
    rtc = struct.pack("<HBBBBBH", 2001, 9, 9, 1, 46, 40, 500)
    assert uart.parse_rtc(rtc) == pytest.approx(1_000_000_000.5)


def test_state_clock_never_gives_the_firmware_a_rate_to_estimate():
    clock = packets.StateClock()
    stamps = [clock.next() for _ in range(3)]
    assert min(b - a for a, b in zip(stamps, stamps[1:])) >= 0.02  # sitl.c: rate only < 20 ms


def test_a_missing_binary_names_the_extra(tmp_path):
    with pytest.raises(firmware.FirmwareError, match="not an executable"):
        firmware.resolve_binary(str(tmp_path / "nope"))


def test_a_betaflight_run_s_folder_is_bookkeeping_not_set_up(tmp_path):
    from run_analysis.runs import setup_of

    (tmp_path / "params.yaml").write_text(
        "controller:\n  ros__parameters:\n    betaflight.run_dir: /somewhere/run7\n"
        "    betaflight.yaw_gain: 3.0\n")
    assert setup_of(tmp_path) == {"controller:betaflight.yaw_gain": 3.0}


def test_the_metrics_output_says_who_closed_each_loop():
    from quad_contract.status import loops_line

    assert loops_line({"status": "finished"}) == ""
    line = loops_line({"flight_stack": {"axis_loops": pilot.AXIS_LOOPS}})
    assert line.startswith("loops: roll: betaflight ANGLE") and "yaw: bridge heading" in line


def test_the_report_says_what_a_flight_stack_s_rows_are(tmp_path):
    from run_analysis.report import flight_stack_disclosures
    from run_analysis.runs import FoundRun

    manifest = {"noise": "brown", "controller": "betaflight",
                "flight_stack": {"axis_loops": pilot.AXIS_LOOPS}}
    law = FoundRun(tmp_path, {"noise": "brown", "controller": "pid"}, {})
    [line] = flight_stack_disclosures([FoundRun(tmp_path, manifest, {}), law])
    assert "Betaflight 4.6" in line and "yaw: bridge heading loop" in line
    assert "not reproducible" in line   # a manifest from before the lockstep build: wall clock
    assert flight_stack_disclosures([law]) == []
    locked = {**manifest, "flight_stack": {**manifest["flight_stack"], "clock": "lockstep"}}
    [line] = flight_stack_disclosures([FoundRun(tmp_path, locked, {})])
    assert "in lockstep" in line and "not reproducible" not in line
    mixed = [FoundRun(tmp_path, locked, {}), FoundRun(tmp_path, manifest, {})]
    assert "not reproducible" in flight_stack_disclosures(mixed)[0]


PROBE = """
import socket, sys
port = int(sys.argv[1])
motors = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
motors.bind(("127.0.0.1", port))          # taken outside: free in here
tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
tx.sendto(b"x", ("127.0.0.1", port))      # loopback is up in here
print(motors.recv(8).decode())
"""


@pytest.mark.skipif(not netns.available(), reason="no right to make network namespaces here")
def test_a_firmware_s_namespace_has_its_own_ports_and_loopback(tmp_path):
    # A port held out here, as another run's bridge holds 9002 (any free one: 9002 itself
    # may be a Betaflight run's of another test).
    held = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    held.bind(("127.0.0.1", 0))
    port = held.getsockname()[1]
    try:
        done = subprocess.run(netns.command([sys.executable, "-c", PROBE, str(port)]),
                              cwd=tmp_path,
                              capture_output=True, text=True, timeout=30)
    finally:
        held.close()
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "x"


def test_the_namespace_launcher_runs_by_path_so_an_uninstalled_clone_finds_it():
    """The firmware starts in its run folder; ``-m betaflight_bridge.netns`` found the
    package there only when it was installed (a bare clone's run failed to boot)."""
    argv = netns.command(["prog"])
    assert argv[-1] == "prog" and "-m" not in argv
    assert os.path.samefile(argv[argv.index(sys.executable) + 1], netns.__file__)


# --- what the bridge reports of the firmware's clock ---------------------------------

def test_median_slope_is_exact_on_a_line_and_ignores_one_late_sample():
    xs = [0.1 * k for k in range(30)]
    assert report.median_slope(xs, [2.0 * x + 5.0 for x in xs]) == pytest.approx(2.0)
    # the last sample 0.3 s late (a 10 % endpoint error over 3 s, as CI saw: 1.0973)
    late = xs[:-1] + [xs[-1] - 0.3]
    assert (xs[-1] - xs[0]) / (late[-1] - late[0]) > 1.09
    assert report.median_slope(late, xs) == pytest.approx(1.0, abs=0.01)
    assert report.median_slope([1.0], [1.0]) is None
    assert report.median_slope([1.0, 1.0], [1.0, 2.0]) is None


def test_flight_report_gives_the_firmware_clock_against_wall_and_simulated_time():
    counts = dict(state=400, motor=900, commands=398, answered=397, flight_motor=800)
    # firmware on the wall clock; the plant falling 5 % behind it
    samples = [(10.0 + 0.1 * k, 0.095 * k, 1e9 + 0.1 * k) for k in range(30)]
    out = report.flight_report(counts, 4.0, samples)
    assert out["firmware_time_per_wall_time"] == pytest.approx(1.0, abs=1e-4)
    assert out["firmware_time_per_sim_time"] == pytest.approx(1 / 0.95, abs=1e-3)
    assert out["state_rate_hz"] == 100.0 and out["motor_rate_hz"] == 200.0
    assert out["clock_samples"] == 30
    assert "firmware_time_per_wall_time" not in report.flight_report(counts, 0.0, [])


class ClosedUnderItsSend:
    """A socket that the firmware's restart closes while a send is under way."""

    def __init__(self, fw: firmware.Firmware) -> None:
        self.fw = fw

    def sendto(self, data: bytes, address) -> int:
        self.fw._close_sockets()   # the main thread restarts the firmware meanwhile
        raise OSError(9, "Bad file descriptor")

    def close(self) -> None:
        pass


def test_a_send_the_restart_cuts_off_is_dropped_and_a_broken_socket_still_raises(tmp_path):
    """A restart closes the socket under the feeder thread: its send is dropped (the
    thread must not die on EBADF, or every later boot goes unfed), and a socket broken
    otherwise still raises."""
    fw = firmware.Firmware(tmp_path / "no_binary", tmp_path, tmp_path / "log")
    fw.send(b"state", b"rc")             # no socket yet: nothing
    fw.tx = ClosedUnderItsSend(fw)
    fw.send(b"state", b"rc")             # closed by the restart: dropped
    assert fw.tx is None
    broken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    broken.close()
    fw.tx = broken                       # closed, yet still the current one: an error
    with pytest.raises(OSError):
        fw.send(b"state", b"rc")


def test_a_cli_line_the_firmware_cannot_take_whole_is_named():
    assert config.cli_line_fault("set gyro_lpf1_static_hz = 200") == ""
    assert config.cli_line_fault("x" * config.CLI_LINE_MAX) == ""
    assert "256 characters, more than the 255" in config.cli_line_fault("x" * 256)
    assert "printable ASCII only" in config.cli_line_fault("set name = \u00e9t\u00e9")
    assert "'\\t'" in config.cli_line_fault("set\tname = x")


@pytest.mark.parametrize("line, says", [
    ("set " + "x" * 600 + " = 1", "608 characters, more than the 255"),
    ("set name = caf\u00e9", "printable ASCII only"),
])
def test_a_run_with_such_a_line_is_refused_before_anything_starts(line, says):
    """A 600-character line was cut by the firmware's 256-byte buffer: its echo was not the
    line, the firmware's ###ERROR went unseen, and the run ended finished (issue 42)."""
    from quadsil.scenario.files import ScenarioError, build
    with pytest.raises(ScenarioError) as refused:
        build("none", "betaflight", overrides={"controller": {config.CLI: [line]}})
    message = str(refused.value)
    assert message.startswith("controller: betaflight.cli: line 'set ") and says in message
    assert "\n" not in message and len(message) < 200


@pytest.mark.parametrize("origin, says", [
    ([10000.0, 8.0, 400.0], "latitude 10000 deg is not within -90 to 90"),
    ([47.0, -181.0, 400.0], "longitude -181 deg is not within -180 to 180"),
])
def test_an_origin_off_the_earth_is_refused_before_anything_starts(origin, says):
    """The virtual GPS took a latitude of 10000 deg (issue 42)."""
    from quadsil.scenario.files import ScenarioError, build
    assert config.origin_fault([47.0, 8.0, 400.0]) == ""
    with pytest.raises(ScenarioError, match=f"controller: betaflight.origin: {says}"):
        build("none", "betaflight", overrides={"controller": {config.ORIGIN: origin}})


# --- the firmware's log as it starts (boot_log) ---

def boot_log_of(tmp_path, *chunks: bytes):
    """A BootLog that read the chunks as the firmware wrote them, one look after each."""
    from betaflight_bridge.boot_log import BootLog
    path = tmp_path / "firmware.log"
    path.write_bytes(b"an earlier start's line\nbind port 5761 for UART1 failed!!\n")
    log = BootLog(path, path.stat().st_size)
    for chunk in chunks:
        with open(path, "ab") as f:
            f.write(chunk)
        log.read()
    return log


def test_the_boot_log_sees_the_serial_port_listen_in_a_line_written_in_two_parts(tmp_path):
    log = boot_log_of(tmp_path, b"[system]Init...\nbind port 57", b"61 for UART1\n")
    assert log.ready and not log.bind_failure   # the earlier start's line is not read
    assert log.last_line == "bind port 5761 for UART1"


@pytest.mark.parametrize("line, protocol, port", [
    (b"bind port 5761 for UART1 failed!!\n", "TCP", 5761),
    (b"[SITL] start UDP server @9003...-1\n", "UDP", 9003),
    (b"[SITL] start UDP server for RC input @9004...-1\n", "UDP", 9004)])
def test_the_boot_log_names_a_port_the_firmware_could_not_bind(tmp_path, line, protocol, port):
    log = boot_log_of(tmp_path, b"[SITL] start UDP server @9003...0\n", line)
    assert log.bind_failure == (f"the firmware could not bind {protocol} port {port} (its log: "
                                f"{line.decode().strip()!r}): another process holds it")
    assert not log.ready


def test_a_bound_port_is_no_failure(tmp_path):
    log = boot_log_of(tmp_path, b"[SITL] start UDP server @9003...0\n"
                                b"[SITL] start UDP server for RC input @9004...0\n")
    assert not log.bind_failure and log.quoted() == (
        "; its log's last line: '[SITL] start UDP server for RC input @9004...0'")


def test_the_boot_log_keeps_a_bounded_tail_of_garbage_and_quotes_it_printable(tmp_path):
    from betaflight_bridge.boot_log import CARRY, QUOTE
    log = boot_log_of(tmp_path, b"\x00\xff" * 5_000_000 + b"\n",
                      b"\x1b[31mred\x07 and more" * 40 + b"\n")
    assert len(log._carry) == 0 and log.offset > 10_000_000
    assert len(log.last_line) == QUOTE and log.last_line.endswith("...")
    assert log.last_line.startswith("?[31mred? and more") and log.last_line.isprintable()
    assert CARRY < 10_000   # what an unfinished line may keep
    log = boot_log_of(tmp_path, b"x" * 3 * CARRY)
    assert len(log._carry) == CARRY and log.last_line == ""


def test_the_boot_log_of_a_firmware_that_printed_nothing_quotes_nothing(tmp_path):
    log = boot_log_of(tmp_path)
    assert log.quoted() == "" and not log.ready
