"""How a run ended, from the plant's end report and what reached the bag (pure, no rclpy).

The recorder calls these when the plant reports the end and again until every message
is in (or its drain time runs out); tests drive them with plain dicts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from quad_plant.stepping import LOCKSTEP
from quadsil.contract import topics

STATUS_INTERRUPTED = "interrupted"
STATUS_INCOMPLETE = "incomplete"

# Outside lockstep only the plant's own topics carry one message per step; the command
# path carries what the controller sent: every command the plant received came as one
# injector answer (noise and applied) to one command, so the bag holds at least as many
# of each (a controller may send more after the end).
PER_STEP_TOPICS = (topics.CLOCK, topics.REFERENCE, topics.STATE, topics.ROTOR_SPEEDS,
                   topics.STEP_TIMING, topics.STATE_MEASURED, topics.STATE_NOISE)
PER_COMMAND_TOPICS = (topics.WRENCH_COMMAND, topics.WRENCH_NOISE, topics.WRENCH_APPLIED)


@dataclass(frozen=True)
class EndReport:
    """The plant's /quad/run_status, as the recorder reads it."""

    ok: bool
    message: str
    steps: int              # states published
    sim_time_ns: int
    values: Mapping[str, str]

    @classmethod
    def from_values(cls, ok: bool, message: str, values: Mapping[str, str]) -> "EndReport":
        return cls(ok, message, int(values.get("steps", 0)), int(values.get("sim_time_ns", 0)),
                   dict(values))

    def as_dict(self) -> dict:
        return {"ok": self.ok, "message": self.message, "steps": self.steps,
                "sim_time_ns": self.sim_time_ns}


def expected_counts(end: EndReport, recorded: list[str], clock_mode: str) -> dict[str, int]:
    """How many messages each recorded topic must hold for the run to be complete."""
    if clock_mode == LOCKSTEP:
        return {t: end.steps for t in recorded if t != topics.RUN_STATUS}
    answered = (int(end.values.get("commands_received", 0))
                + int(end.values.get("commands_refused", 0)))
    out = {t: end.steps for t in recorded if t in PER_STEP_TOPICS}
    out.update({t: answered for t in recorded if t in PER_COMMAND_TOPICS})
    return out


def complete(counts: Mapping[str, int], expected: Mapping[str, int]) -> bool:
    return all(counts.get(t, 0) >= n for t, n in expected.items())


def run_status(end: EndReport, is_complete: bool) -> str:
    """finished only for a good end report with every message in the bag."""
    if end.message.startswith(topics.STATUS_DIVERGED):
        return topics.STATUS_DIVERGED
    if end.message.startswith(topics.STATUS_STALE):
        return topics.STATUS_STALE
    if not end.ok:
        return topics.STATUS_FAILED
    return topics.STATUS_FINISHED if is_complete else STATUS_INCOMPLETE


def silent_node(counts: Mapping[str, int], last_state_ns: int | None) -> str:
    """Which lockstep node's answer is missing: the first link of the chain behind the state."""
    states = counts.get(topics.STATE, 0)
    for topic, node in topics.CHAIN:
        if topic in counts and counts[topic] < states:
            t = (last_state_ns or 0) * 1e-9
            return f"silent: {node} (no {topic} for the state at t = {t:.3f} s)"
    return ""


COUNT_KEYS = ("commands_received", "commands_refused", "commands_ignored", "stale_steps",
              "overruns")
SECONDS_KEYS = ("command_age_mean_s", "command_age_max_s", "lateness_p50_s", "lateness_p99_s",
                "lateness_max_s")


def timing_summary(end: EndReport | None, clock_mode: str) -> dict | None:
    """The manifest's timing block: the plant's counts as numbers; null values are NaN."""
    if end is None:
        return None
    out: dict = {"clock_mode": clock_mode, "steps": end.steps}
    if clock_mode == LOCKSTEP:  # every step applied the command stamped with it
        out.update(commands_received=end.steps, stale_steps=0,
                   commands_refused=int(end.values.get("commands_refused", 0)),
                   commands_ignored=int(end.values.get("commands_ignored", 0)))
        return out
    for key in COUNT_KEYS + SECONDS_KEYS:
        if key in end.values:
            value = float(end.values[key])
            out[key] = None if value != value else (int(value) if key in COUNT_KEYS else value)
    return out


def timing_line(timing: dict | None) -> str:
    """One line on how the run kept time, for the metrics output ('' for old manifests)."""
    if not timing:
        return ""
    mode, steps = timing["clock_mode"], timing["steps"]
    refused = (f", {timing.get('commands_refused', 0)} non-finite refused, "
               f"{timing.get('commands_ignored', 0)} off-step ignored")
    if mode == LOCKSTEP:
        return f"timing: lockstep, {steps} steps, each with the command of its stamp" + refused

    def ms(key: str) -> str:
        value = timing.get(key)
        return "-" if value is None else f"{value * 1e3:.2f}"

    stale = timing["stale_steps"]
    line = (f"timing: {mode}, {steps} steps, {timing['commands_received']} commands, "
            f"{stale} stale ({100 * stale / max(steps, 1):.1f} %), command age mean "
            f"{ms('command_age_mean_s')} ms max {ms('command_age_max_s')} ms")
    if mode != "stepped":
        line += (f", lateness p50 {ms('lateness_p50_s')} p99 {ms('lateness_p99_s')} max "
                 f"{ms('lateness_max_s')} ms, {timing['overruns']} overruns")
    return line + refused
