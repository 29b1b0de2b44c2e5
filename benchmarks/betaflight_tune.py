"""Betaflight on the OS4 model without ROS: how the gains in betaflight.yaml were found.

python benchmarks/betaflight_tune.py [--rate 500] [--delay-ms 4] [--duration 8]
                                     [-p NAME=VALUE ...] [--grid]

One process steps the plant's own model (quad_plant.model, RK4 at 1 ms) on the wall
clock, sends each state to the real firmware through the bridge's own packets
(betaflight_bridge.link.StateLink) and applies the motor outputs that came back
--delay-ms later (the graph's hops, measured with the graph's command age), from the
paper's steps at t = 1 s. It prints the step metrics per axis (project metrics, 2 %
band) and whether the vehicle flipped. --grid tries a set of ANGLE strengths and rate
P gains and prints one line each. Nothing is asserted; the firmware's ports are fixed,
so run it while no Betaflight run is going.
"""

from __future__ import annotations

import argparse
import json
import shutil
import socket
import sys
import tempfile
import time
from collections import deque
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from betaflight_bridge import config, firmware, packets, pilot  # noqa: E402
from betaflight_bridge.link import StateLink  # noqa: E402
from run_analysis.metrics import axis_metrics  # noqa: E402
from quad_plant import model  # noqa: E402
from quad_contract.vehicle import QuadParams, hover_input, wrench_from_rotor_speeds  # noqa: E402
from quad_contract import frames  # noqa: E402
from quadsil.orchestration.scenario import SCENARIO_DIR, parse_yaml  # noqa: E402

STEP_AT = 1.0
REFERENCE = (0.1, 0.1, 0.1, 1.0)  # roll, pitch, yaw rad; altitude m (common.yaml's steps)


def scenario_gains() -> dict:
    """The bridge's parameters as betaflight.yaml sets them, over the specs' defaults."""
    cfg = {p.name: p.default for p in config.BRIDGE_PARAMS}
    text = (SCENARIO_DIR / "controllers" / "betaflight.yaml").read_text()
    cfg.update(parse_yaml(text)["controller"]["ros__parameters"])
    return cfg


def boot(cfg: dict, work: Path) -> tuple[firmware.Firmware, firmware.Msp, socket.socket,
                                          socket.socket, StateLink]:
    """A configured, armed firmware at hover, fed at rest; as the bridge brings it up."""
    vehicle = QuadParams()
    fw = firmware.Firmware(firmware.resolve_binary(cfg[config.BINARY]), work, work / "bf.log")
    fw.start()
    fw.cli(config.cli_lines(cfg) + ["save"])
    fw.wait_exit(10.0)
    p = pilot.Pilot(cfg[config.P + "angle_limit"], cfg[config.P + "yaw_rate_max"],
                    cfg[config.P + "yaw_gain"], tuple(cfg[config.P + "altitude_gains"]),
                    dict(mass=vehicle.mass, gravity=vehicle.gravity,
                         thrust_coeff=vehicle.thrust_coeff,
                         max_rotor_speed=vehicle.max_rotor_speed))
    link = StateLink(p, cfg[config.P + "origin"], vehicle.gravity)
    for _ in range(6):  # a boot may hang (docs/flight_stacks.md, "Timing")
        fw.start()
        motors, tx = fw.motors, fw.tx
        motors.setblocking(False)
        msp = fw.msp()
        started, armed_at, next_poll = time.monotonic(), None, 0.0
        while True:
            send(tx, *link.at_rest()[:2])
            drain(motors)
            now = time.monotonic()
            if now >= next_poll:
                status = firmware.parse_status_ex(msp.ask(firmware.MSP_STATUS_EX))
                next_poll = now + 0.1
                p.arm_switch = p.arm_switch or not status.arming_disabled
                if status.armed and armed_at is None:
                    armed_at, p.flying = now, True
                if status.pid_cycle_us == 0 and now - started > 1.5:
                    break   # hung at boot: start it again
            if armed_at is not None and now - armed_at > 0.5:
                return fw, msp, motors, tx, link
            time.sleep(0.001)
        msp.close()
        fw.stop()
    raise SystemExit("the firmware did not boot")


def send(tx: socket.socket, state: bytes, rc: bytes) -> None:
    tx.sendto(state, (firmware.HOST, packets.STATE_PORT))
    tx.sendto(rc, (firmware.HOST, packets.RC_PORT))


def drain(sock: socket.socket) -> list[tuple[float, float, float, float]]:
    out = []
    try:
        while True:
            out.append(packets.motor_outputs(sock.recv(64)))
    except BlockingIOError:
        return out


def fly(cfg: dict, rate: float, delay: float, duration: float, sample: str = "last") -> dict:
    """One flight; the step metrics per axis, the flip time (or None) and the wall pace."""
    vehicle = QuadParams()
    period, substeps = 1.0 / rate, round(1000 / rate)
    work = Path(tempfile.mkdtemp(prefix="bftune_"))
    fw, msp, motors, tx, link = boot(cfg, work)
    s = np.zeros(model.STATE_SIZE)
    u = hover_input(vehicle)
    pending: deque = deque()          # (due wall time, wrench)
    rows, flipped = [], None
    t0 = time.monotonic()
    try:
        for k in range(round(duration * rate) + 1):
            t = k * period
            ref = REFERENCE if t >= STEP_AT else (0.0, 0.0, 0.0, 0.0)
            q = frames.euler_to_quaternion(*s[6:9])
            pose = (*s[0:3], *q)
            twist = (*frames.world_to_body(s[3:6], *s[6:9]),
                     *frames.euler_rates_to_body_rates(s[6], s[7], s[9], s[10], s[11]))
            arrived = drain(motors)   # answers to the state before (the period's last wins)
            send(tx, *link.sample(t, pose, twist, ref)[:2])
            if sample == "first":     # as the bridge did: the first packet after this state
                motors.settimeout(0.001)
                try:
                    arrived = [packets.motor_outputs(motors.recv(64))]
                except TimeoutError:
                    arrived = []
                motors.setblocking(False)
            now = time.monotonic()
            for outputs in arrived:
                w = packets.outputs_to_rotor_speeds(outputs, vehicle.max_rotor_speed)
                pending.append((now + delay, wrench_from_rotor_speeds(np.array(w), vehicle)))
            while pending and pending[0][0] <= now:
                u = pending.popleft()[1]
            rows.append([t, *s[6:9], s[2], *u])
            s, _ = model.step(s, u, vehicle, 0.001, substeps)
            if max(abs(s[6]), abs(s[7])) > np.pi / 2:
                flipped = t
                break
            time.sleep(max(t0 + (k + 1) * period - time.monotonic(), 0.0))
    finally:
        msp.close()
        fw.stop()   # its sockets too
        shutil.rmtree(work, ignore_errors=True)
    data = np.array(rows)
    out = {"flipped_at_s": flipped, "sim_per_wall": round(data[-1, 0] / (time.monotonic() - t0), 3)}
    for i, (axis, final) in enumerate(zip(("roll", "pitch", "yaw", "altitude"), REFERENCE)):
        reference = np.where(data[:, 0] >= STEP_AT, final, 0.0)
        metrics = axis_metrics(axis, data[:, 0], data[:, 1 + i], reference, data[:, 5 + i],
                               band=0.02)
        if metrics:
            m = metrics[0]
            out[axis] = {"overshoot_pct": round(m.overshoot, 1),
                         "settling_s": round(m.settling_time, 2),
                         "steady_state_error": round(m.steady_state_error, 4)}
    return out


# ANGLE strength x rate P and D, I kept at Betaflight's ratio to P (80 / 45).
GRID = [{config.P + "angle_p_gain": a, config.P + "pid_roll": [p, round(p * 80 / 45), d, 0.0],
         config.P + "pid_pitch": [p, round(p * 80 / 45), d, 0.0]}
        for a in (10.0, 20.0) for p, d in ((45.0, 30.0), (30.0, 30.0), (20.0, 20.0))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rate", type=float, default=100.0, help="state rate, Hz")
    parser.add_argument("--delay-ms", type=float, default=0.0,
                        help="command delay added to the firmware's answer, ms")
    parser.add_argument("--duration", type=float, default=8.0, help="simulated s")
    parser.add_argument("-p", action="append", default=[], metavar="NAME=VALUE",
                        help="a bridge parameter without its prefix, e.g. angle_p_gain=30")
    parser.add_argument("--grid", action="store_true", help="try the grid of gains")
    parser.add_argument("--sample", choices=("last", "first"), default="last",
                        help="the output applied for a state: the newest when the next state "
                             "is due (last), or the first packet after the state (first)")
    args = parser.parse_args()
    base = scenario_gains()
    for item in args.p:
        name, _, value = item.partition("=")
        base[config.P + name] = parse_yaml(value)
    for overrides in (GRID if args.grid else [{}]):
        cfg = {**base, **overrides}
        result = fly(cfg, args.rate, args.delay_ms / 1000, args.duration, args.sample)
        print(json.dumps({"gains": {k.removeprefix(config.P): v for k, v in overrides.items()},
                          "rate_hz": args.rate, "delay_ms": args.delay_ms, **result}),
              flush=True)


if __name__ == "__main__":
    main()
