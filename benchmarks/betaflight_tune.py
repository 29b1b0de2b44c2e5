"""Betaflight on the OS4 model without ROS: how the gains in betaflight.yaml were found.

python benchmarks/betaflight_tune.py [--rate 100] [--duration 8] [-p NAME=VALUE ...] [--grid]

One process steps the plant's own model (quad_plant.model, RK4 at 1 ms) in lockstep with
the firmware's lockstep build, through the bridge's own code (betaflight_bridge.session:
the same configuration, arming and packets as the graph): the answer to each state drives
the model over the next period, from the paper's steps at t = 1 s. It prints the step
metrics per axis (project metrics, 2 % band) and whether the vehicle flipped. --grid tries
a set of ANGLE strengths and rate P gains and prints one line each. The same gains give
the same line, digit for digit, on any machine. Nothing is asserted; the firmware's ports
are fixed, so each flight's firmware gets a network namespace of its own where the
machine allows one.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from betaflight_bridge import config, firmware, lockstep, packets, pilot, session  # noqa: E402
from betaflight_bridge.link import StateLink  # noqa: E402
from run_analysis.metrics import axis_metrics  # noqa: E402
from quad_plant import model  # noqa: E402
from quad_contract.vehicle import QuadParams, wrench_from_rotor_speeds  # noqa: E402
from quad_contract import frames  # noqa: E402
from quadsil.scenario.files import SCENARIO_DIR, parse_yaml  # noqa: E402

STEP_AT = 1.0
REFERENCE = (0.1, 0.1, 0.1, 1.0)  # roll, pitch, yaw rad; altitude m (common.yaml's steps)


def scenario_gains() -> dict:
    """The bridge's parameters as betaflight.yaml sets them, over the specs' defaults."""
    cfg = {p.name: p.default for p in config.BRIDGE_PARAMS}
    text = (SCENARIO_DIR / "controllers" / "betaflight.yaml").read_text()
    cfg.update(parse_yaml(text)["controller"]["ros__parameters"])
    return cfg


def boot(cfg: dict, work: Path) -> tuple[firmware.Firmware, StateLink, lockstep.PacketClock]:
    """A configured lockstep firmware, armed at hover at rest, as the bridge brings it up."""
    vehicle = QuadParams()
    fw = firmware.Firmware(firmware.resolve_binary(cfg[config.BINARY], lockstep=True), work,
                           work / "bf.log", isolated=config.isolated("auto"))
    p = pilot.Pilot(cfg[config.P + "angle_limit"], cfg[config.P + "yaw_rate_max"],
                    cfg[config.P + "yaw_gain"], tuple(cfg[config.P + "altitude_gains"]),
                    dict(mass=vehicle.mass, gravity=vehicle.gravity,
                         thrust_coeff=vehicle.thrust_coeff,
                         max_rotor_speed=vehicle.max_rotor_speed))
    link = StateLink(p, cfg[config.P + "origin"], vehicle.gravity)
    clock = lockstep.PacketClock()
    session.configure(fw, link, config.cli_lines(cfg), True, work)
    session.arm(fw, link, clock, cfg[config.P + "answer_timeout"])
    return fw, link, clock


def fly(cfg: dict, rate: float, duration: float) -> dict:
    """One flight; the step metrics per axis, the flip time (or None) and the wall pace."""
    vehicle = QuadParams()
    period, substeps = 1.0 / rate, round(1000 / rate)
    work = Path(tempfile.mkdtemp(prefix="bftune_"))
    s = np.zeros(model.STATE_SIZE)
    rows, flipped = [], None
    t0 = time.monotonic()
    fw = None
    try:
        fw, link, clock = boot(cfg, work)
        for k in range(round(duration * rate) + 1):
            t = k * period
            ref = REFERENCE if t >= STEP_AT else (0.0, 0.0, 0.0, 0.0)
            q = frames.euler_to_quaternion(*s[6:9])
            pose = (*s[0:3], *q)
            twist = (*frames.world_to_body(s[3:6], *s[6:9]),
                     *frames.euler_rates_to_body_rates(s[6], s[7], s[9], s[10], s[11]))
            answer, _ = session.fly_state(fw, link, clock, t, pose, twist, ref,
                                          cfg[config.P + "answer_timeout"])
            w = packets.outputs_to_rotor_speeds(answer.outputs, vehicle.max_rotor_speed)
            u = wrench_from_rotor_speeds(np.array(w), vehicle)
            rows.append([t, *s[6:9], s[2], *u])
            s, _ = model.step(s, u, vehicle, 0.001, substeps)
            if max(abs(s[6]), abs(s[7])) > np.pi / 2:
                flipped = t
                break
    finally:
        if fw is not None:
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
    parser.add_argument("--duration", type=float, default=8.0, help="simulated s")
    parser.add_argument("-p", action="append", default=[], metavar="NAME=VALUE",
                        help="a bridge parameter without its prefix, e.g. angle_p_gain=30")
    parser.add_argument("--grid", action="store_true", help="try the grid of gains")
    args = parser.parse_args()
    base = scenario_gains()
    for item in args.p:
        name, _, value = item.partition("=")
        base[config.P + name] = parse_yaml(value)
    for overrides in (GRID if args.grid else [{}]):
        cfg = {**base, **overrides}
        result = fly(cfg, args.rate, args.duration)
        print(json.dumps({"gains": {k.removeprefix(config.P): v for k, v in overrides.items()},
                          "rate_hz": args.rate, **result}),
              flush=True)


if __name__ == "__main__":
    main()
