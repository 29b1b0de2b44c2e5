"""Each law's loop around hover, linearised: gain and phase margins and crossovers (pure).

python -m quadsil linearize LAW [--csv FILE]

The loop is the lockstep loop exactly as it runs, sampled: the state x_k at t_k, the
law's command u_k for it, held over one control period T (a zero-order hold). Around
hover (level, at the altitude reference, every rate zero) each axis is its own loop: the
paper's Eqs. 17-22 reduce to a double integrator q'' = u / J (J = m for the altitude's
U1, Ix, Iy, Iz for U2..U4), discretised exactly with the hold.

The law is taken as it is, as a black box: its response to a small impulse on the
measured angle (or altitude), on its rate, and on the reference, one step at a time
after a few steps at hover (a PID's integrator needs a previous stamp). A response
that settles to a constant c is an integrator: c / (1 - z^-1) plus the rest. So a law
with memory (the PID's integral) is linearised as well as a static one.

Broken at the plant's input, the loop is L(z) = -(C_q(z) P_q(z) + C_r(z) P_r(z)),
C the law's responses to the measured angle and rate, P the plant's from u to them; the
closed loop from the reference to the angle is T(z) = C_ref(z) P_q(z) / (1 + L(z)), on
z = exp(j w T) up to the Nyquist frequency. python-control users: ``loop`` gives
L(e^{j w T}) to compare with control.frequency_response of their own model.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from quad_contract.params import resolve
from quad_contract.references import Reference
from quad_contract.vehicle import VEHICLE_PARAMS, QuadParams, quad_params
from quad_controllers.base import measurement_from_state
from quad_controllers.laws import LAWS, load_law

AXES = ("roll", "pitch", "yaw", "altitude")
CHANNEL = {"altitude": 0, "roll": 1, "pitch": 2, "yaw": 3}
# The state's index of each axis's angle (or altitude) and of its rate.
STATE_INDEX = {"roll": (6, 9), "pitch": (7, 10), "yaw": (8, 11), "altitude": (2, 5)}
PROBE = 1e-6          # rad or m: small enough for a linear answer, large for rounding
PROBE_STEPS = 600     # steps of each impulse response (6 s at 100 Hz)
WARM_UP = 3           # steps at hover before the impulse
HOVER_ALTITUDE = 1.0  # m


@dataclass(frozen=True)
class AxisResponse:
    """One axis's law as responses to impulses: finite part h, integrator gain c."""

    h: np.ndarray   # (n,) the response minus its final value
    c: float        # its final value: an integrator's gain per step (0 for none)

    def at(self, z: np.ndarray) -> np.ndarray:
        """The law's transfer function at the points z."""
        powers = z[:, None] ** -np.arange(len(self.h))[None, :]
        return powers @ self.h + self.c / (1.0 - 1.0 / z)


@dataclass(frozen=True)
class Margins:
    """Gain margin (dB, at the phase crossover) and phase margin (deg, at the gain
    crossover); inf where the curve never crosses."""

    gain_margin_db: float
    phase_crossover_hz: float
    phase_margin_deg: float
    gain_crossover_hz: float


def responses(law_factory: Callable[[], Any], period: float, steps: int = PROBE_STEPS
              ) -> dict[str, dict[str, AxisResponse]]:
    """{axis: {"q": C_q, "rate": C_r, "reference": C_ref}} of a law around hover."""
    out: dict[str, dict[str, AxisResponse]] = {axis: {} for axis in AXES}
    base = _probe(law_factory, None, None, period, steps)
    for axis in AXES:
        q, rate = STATE_INDEX[axis]
        for name, index, ref_axis in (("q", q, None), ("rate", rate, None),
                                      ("reference", None, axis)):
            u = _probe(law_factory, index, ref_axis, period, steps)
            out[axis][name] = _split((u - base)[:, CHANNEL[axis]] / PROBE)
    return out


def _probe(law_factory: Callable[[], Any], index: int | None, ref_axis: str | None,
           period: float, steps: int) -> np.ndarray:
    """(steps, 4): a fresh law's commands after WARM_UP steps at hover, with a PROBE
    impulse on state index or on the reference of ref_axis at the first step after."""
    law = law_factory()
    hover = np.zeros(12)
    hover[2] = HOVER_ALTITUDE
    out = np.empty((steps, 4))
    for k in range(WARM_UP + steps):
        s = hover.copy()
        ref = {"altitude": HOVER_ALTITUDE}
        if k == WARM_UP and index is not None:
            s[index] += PROBE
        if k == WARM_UP and ref_axis is not None:
            ref[ref_axis] = ref.get(ref_axis, 0.0) + PROBE
        u = np.asarray(law.compute(measurement_from_state(k * period, s), Reference(**ref)),
                       float)
        if k >= WARM_UP:
            out[k - WARM_UP] = u
    return out


def _split(h: np.ndarray) -> AxisResponse:
    """A response into its finite part and the constant it settles to (an integrator)."""
    tail = h[-len(h) // 4:]
    c = float(np.mean(tail)) if np.ptp(tail) <= 1e-6 * max(1.0, np.max(np.abs(h))) else 0.0
    return AxisResponse(h - c, c)


def plant(axis: str, vehicle: QuadParams, period: float, z: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray]:
    """P_q(z), P_rate(z) of the hover double integrator q'' = u / J, held over period."""
    inertia = {"altitude": vehicle.mass, "roll": vehicle.inertia_x,
               "pitch": vehicle.inertia_y, "yaw": vehicle.inertia_z}[axis]
    T = period
    # x+ = [[1, T], [0, 1]] x + [T^2/2, T] u / J: (zI - A)^-1 B by hand.
    d = (z - 1.0) ** 2
    p_q = (T ** 2 / 2 * (z - 1.0) + T * T) / d / inertia
    p_rate = T * (z - 1.0) / d / inertia
    return p_q, p_rate


def loop(law_responses: dict[str, AxisResponse], axis: str, vehicle: QuadParams,
         period: float, frequency_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """L and T of an axis at the frequencies (Hz): the loop broken at the plant's input,
    and the closed loop from the reference to the axis."""
    z = np.exp(1j * 2 * math.pi * np.asarray(frequency_hz) * period)
    p_q, p_rate = plant(axis, vehicle, period, z)
    L = -(law_responses["q"].at(z) * p_q + law_responses["rate"].at(z) * p_rate)
    T = law_responses["reference"].at(z) * p_q / (1.0 + L)
    return L, T


def margins(frequency_hz: np.ndarray, L: np.ndarray) -> Margins:
    """Gain and phase margins of a loop L sampled on increasing frequencies (Hz).

    The first gain crossover (|L| falls through 1) and the first phase crossover (the
    unwrapped phase falls through -180 deg), each interpolated between samples."""
    f = np.asarray(frequency_hz, float)
    magnitude_db = 20 * np.log10(np.abs(L))
    phase = np.degrees(np.unwrap(np.angle(L)))
    # Start within (-360, 0]: a loop with k integrators starts near -90 k deg.
    phase -= 360.0 * math.ceil(phase[0] / 360.0)
    gm, f180 = math.inf, math.inf
    i = _crossing(phase, -180.0)
    if i is not None:
        f180 = _interp(f, phase, -180.0, i)
        gm = -float(np.interp(f180, f[i:i + 2], magnitude_db[i:i + 2]))
    pm, fc = math.inf, math.inf
    i = _crossing(magnitude_db, 0.0)
    if i is not None:
        fc = _interp(f, magnitude_db, 0.0, i)
        pm = 180.0 + float(np.interp(fc, f[i:i + 2], phase[i:i + 2]))
    return Margins(gm, f180, pm, fc)


def _crossing(y: np.ndarray, level: float) -> int | None:
    """The first i with y[i] >= level > y[i + 1] (a fall through level)."""
    falls = np.flatnonzero((y[:-1] >= level) & (y[1:] < level))
    return int(falls[0]) if len(falls) else None


def _interp(x: np.ndarray, y: np.ndarray, level: float, i: int) -> float:
    return float(x[i] + (level - y[i]) * (x[i + 1] - x[i]) / (y[i + 1] - y[i]))


def frequencies(period: float, count: int = 2000) -> np.ndarray:
    """Log-spaced Hz from 0.01 Hz to just under the Nyquist frequency."""
    return np.logspace(-2, math.log10(0.499 / period), count)


def linearize(law: str, period: float = 0.01, gains: dict[str, Any] | None = None,
              vehicle: QuadParams | None = None) -> dict[str, dict[str, Any]]:
    """Margins and curves of every axis of a law around hover.

    law: a built-in law's name or a plug-in's package.module:ClassName; gains and vehicle
    its own (the defaults: Tables 1-4). Returns {axis: {"margins": Margins, "frequency_hz",
    "loop", "closed_loop"}}."""
    law_class = load_law(law)
    gains = resolve(law_class.PARAMS, gains or {})
    vehicle = vehicle or quad_params({p.name: p.default for p in VEHICLE_PARAMS})
    table = responses(lambda: law_class(gains, vehicle), period)
    f = frequencies(period)
    out = {}
    for axis in AXES:
        L, T = loop(table[axis], axis, vehicle, period, f)
        out[axis] = {"margins": margins(f, L), "frequency_hz": f, "loop": L, "closed_loop": T}
    return out


def model_csv(result: dict[str, dict[str, Any]]) -> str:
    """The closed loops' curves as CSV: axis, frequency_hz, magnitude_db, phase_deg (what
    python -m run_analysis bode --model draws beside its estimate)."""
    lines = ["axis,frequency_hz,magnitude_db,phase_deg"]
    for axis, r in result.items():
        phase = np.degrees(np.unwrap(np.angle(r["closed_loop"])))
        for f, t, ph in zip(r["frequency_hz"], r["closed_loop"], phase):
            lines.append(f"{axis},{f:.6g},{20 * math.log10(abs(t)):.6g},{ph:.6g}")
    return "\n".join(lines) + "\n"


def margins_table(law: str, result: dict[str, dict[str, Any]]) -> str:
    """A Markdown table of each axis's margins."""
    def num(v: float, unit: str) -> str:
        return "∞" if not math.isfinite(v) else f"{v:.3g} {unit}"
    lines = [f"{law}, linearised at hover (lockstep loop, zero-order hold):", "",
             "| axis | gain margin | at | phase margin | at |", "|---|---|---|---|---|"]
    for axis, r in result.items():
        m = r["margins"]
        lines.append(f"| {axis} | {num(m.gain_margin_db, 'dB')} | "
                     f"{num(m.phase_crossover_hz, 'Hz')} | {num(m.phase_margin_deg, 'deg')} | "
                     f"{num(m.gain_crossover_hz, 'Hz')} |")
    return "\n".join(lines)


def run_model(run_dir: Path) -> tuple[str, dict[str, dict[str, Any]]] | None:
    """The linearised loop of the law a run flew, from its params.yaml: (law, result), or
    None for a run whose controller is not a law in this process (external, a flight
    stack)."""
    import yaml

    from quad_contract import topics

    params = yaml.safe_load((Path(run_dir) / "params.yaml").read_text()) or {}
    shared = params.get("/**", {}).get("ros__parameters", {})
    controller = {**shared, **params.get(topics.CONTROLLER_NODE, {}).get("ros__parameters", {})}
    plant = {**shared, **params.get(topics.PLANT_NODE, {}).get("ros__parameters", {})}
    law = controller.get("law")
    if not law:
        return None
    law_class = load_law(law)
    gains = {p.name: controller[p.name] for p in law_class.PARAMS if p.name in controller}
    vehicle = quad_params({p.name: plant.get(p.name, p.default) for p in VEHICLE_PARAMS})
    return law, linearize(law, float(plant.get("control_period", 0.01)), gains, vehicle)


def bode_main(argv: list[str] | None = None) -> int:
    """python -m quadsil bode RUN: run_analysis's estimate with the run's own law's
    linearised closed loop beside it."""
    from run_analysis.cli import bode

    parser = argparse.ArgumentParser(prog="python -m quadsil bode",
                                     description="a chirp run's frequency response beside "
                                                 "its law's linearised model")
    parser.add_argument("run", type=Path)
    parser.add_argument("--out", type=Path, help="folder (default RUN/bode)")
    parser.add_argument("--segment", type=float, default=None, metavar="S",
                        help="s per Welch segment (python -m run_analysis bode's)")
    parser.add_argument("--taper", choices=("hann", "boxcar"), default="hann",
                        help="each segment's window (boxcar for a multisine in whole periods)")
    args = parser.parse_args(argv)
    try:
        from quad_contract.runfolder import run_folder
        run = run_folder(args.run)
        out = args.out or run / "bode"
        model = run_model(run)
        model_path = None
        if model is not None:
            out.mkdir(parents=True, exist_ok=True)
            model_path = out / "model.csv"
            model_path.write_text(model_csv(model[1]))
        lines = bode(run, out, model_path, args.segment, args.taper)
    except (OSError, ValueError, ImportError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    note = (f"model: {model[0]} linearised at hover, {model_path}" if model
            else "model: none (the run's controller is not a law of this process)")
    print("\n".join([*lines, note]))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m quadsil linearize",
                                     description="gain and phase margins of a law's loops "
                                                 "around hover")
    parser.add_argument("law", help=f"{', '.join(LAWS)} or a plug-in package.module:Class")
    parser.add_argument("--csv", type=Path, help="write the closed loops' curves here "
                                                 "(for python -m run_analysis bode --model)")
    parser.add_argument("--control-period", type=float, default=0.01, help="s (0.01)")
    args = parser.parse_args(argv)
    try:
        if not 0 < args.control_period <= 1.0:
            raise ValueError(f"--control-period {args.control_period:g}: expected > 0 and "
                             f"<= 1 s")
        result = linearize(args.law, args.control_period)
    except (ValueError, ImportError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(margins_table(args.law, result))
    if args.csv:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        args.csv.write_text(model_csv(result))
        print(f"closed-loop curves: {args.csv}")
    return 0
