"""Each axis's first step measured again by hand, sample by sample, to check the
report's cells against something other than run_analysis.metrics itself.

The definitions are the ones run_analysis/metrics.py's docstring states (rise 10 % to 90 %, overshoot
beyond the reference in percent of the step, settling into a band held 0.5 s to the
segment's end); the code shares none of run_analysis's.
"""

from __future__ import annotations

import math

HOLD = 0.5  # s in the band before the segment ends, at the least


def _crossing(t, r, level, start=0):
    """The first time from sample start on that r reaches level, interpolated."""
    for i in range(start, len(r)):
        if r[i] >= level:
            if i == start:
                return t[i]
            return t[i - 1] + (level - r[i - 1]) / (r[i] - r[i - 1]) * (t[i] - t[i - 1])
    return math.nan


def first_step(t, y, reference, band):
    """(rise time s, overshoot %, settling time s) of the first step in reference."""
    k = next(i for i in range(1, len(reference)) if reference[i] != reference[i - 1])
    end = next((i for i in range(k + 1, len(reference)) if reference[i] != reference[i - 1]),
               len(reference))
    t0, y0, y1 = t[k], y[k], reference[k]
    ts = [float(t[i] - t0) for i in range(k, end)]
    r = [float((y[i] - y0) / (y1 - y0)) for i in range(k, end)]
    low = _crossing(ts, r, 0.1)
    start = next((i for i, s in enumerate(ts) if s >= low), len(ts)) if low == low else len(ts)
    high = _crossing(ts, r, 0.9, start) if start < len(ts) else math.nan
    rise = high - low
    overshoot = max(0.0, max(r) - 1.0) * 100.0 if rise == rise else math.nan
    last_out = max((i for i, v in enumerate(r) if abs(v - 1.0) > band), default=None)
    if last_out is None:
        settling = 0.0
    elif last_out == len(r) - 1:
        settling = math.nan
    else:
        e0, e1 = abs(r[last_out] - 1.0), abs(r[last_out + 1] - 1.0)
        edge = ts[last_out] + (e0 - band) / (e0 - e1) * (ts[last_out + 1] - ts[last_out])
        settling = edge if ts[-1] - edge >= HOLD else math.nan
    return rise, overshoot, settling


def first_steps(run, band=0.02):
    """axis -> (rise time, overshoot, settling time) of a run (run_analysis.reader.RunData)."""
    return {axis: first_step(run.t, *run.axis(axis), band)
            for axis in ("roll", "pitch", "yaw", "altitude")}
