"""What the bridge reports of a flight: packet rates and the firmware's clock rate.

Plain Python: the node hands it its counters and clock samples at the end of the run.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence


def median_slope(xs: Sequence[float], ys: Sequence[float]) -> float | None:
    """Theil-Sen slope dy/dx: the median of the slopes of all pairs with distinct x.

    One late sample (an MSP answer queued behind a busy executor, a plant catching up
    after an overrun) moves the endpoints' slope by its lateness over the run's length,
    5 to 10 % in a 4 s run; it moves the median hardly at all. None with under 2 points.
    """
    slopes = [(ys[j] - ys[i]) / (xs[j] - xs[i])
              for i in range(len(xs)) for j in range(i + 1, len(xs)) if xs[j] != xs[i]]
    return statistics.median(slopes) if slopes else None


def flight_report(counts: dict[str, int], wall: float,
                  clock_samples: Sequence[tuple[float, float, float]]) -> dict:
    """Packet rates over ``wall`` s of flight, and the firmware's clock rate.

    ``clock_samples`` are (wall s, simulated s, firmware s) triples taken in flight. The
    firmware's rate against the wall clock is what the bridge sets (packets.StateClock);
    against simulated time it also carries the plant's lag behind the wall clock.
    """
    out: dict = {"state_packets": counts["state"], "motor_packets": counts["motor"],
                 "commands": counts["commands"], "states_answered": counts["answered"]}
    if wall > 0:
        out["state_rate_hz"] = round(counts["state"] / wall, 1)
        out["command_rate_hz"] = round(counts["commands"] / wall, 1)
        out["motor_rate_hz"] = round(counts["flight_motor"] / wall, 1)
    walls, sims, fws = ([sample[i] for sample in clock_samples] for i in range(3))
    for key, xs in (("firmware_time_per_wall_time", walls), ("firmware_time_per_sim_time", sims)):
        slope = median_slope(xs, fws)
        if slope is not None:
            out[key] = round(slope, 4)
    out["clock_samples"] = len(clock_samples)
    return out
