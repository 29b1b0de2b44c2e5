"""How a run ended, from the plant's end report and what reached the bag (pure, no rclpy).

The recorder calls these when the plant reports the end and again until every message
is in (or its drain time runs out); tests drive them with plain dicts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from quad_contract.stepping import LOCKSTEP
from quad_contract import topics

STATUS_INTERRUPTED = "interrupted"
STATUS_INCOMPLETE = "incomplete"

# s of wall time the plant has to report its end once a node has exited: a controller
# that leaves after its last command (or the plant after its end report) is seen to exit
# before that report is taken, on a loaded machine.
EXIT_GRACE_S = 3.0
WAIT, AFTER_END, FAILED = "wait", "after end", "failed"


def early_exit(exited_for: float, end_ok: bool | None) -> str:
    """What a node's exit, seen before the plant's end report, means for the run.

    Parameters
    ----------
    exited_for : float
        s of wall time since the exit was seen.
    end_ok : bool or None
        The plant's end report since: True a normal end, False a failed one (diverged,
        stale, a controller's failure), None none yet.

    Returns
    -------
    str
        AFTER_END: the node left after its part was done (the recorder's count decides);
        FAILED: the exit ended the run (a failed end, or none within EXIT_GRACE_S); WAIT
        for the report.
    """
    if end_ok is not None:
        return AFTER_END if end_ok else FAILED
    return FAILED if exited_for > EXIT_GRACE_S else WAIT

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
    if clock_mode == LOCKSTEP:   # a flight stack's own topics follow its own pace
        return {t: end.steps for t in recorded
                if t != topics.RUN_STATUS and t not in topics.FLIGHT_STACK_TOPICS}
    answered = (int(end.values.get("commands_received", 0))
                + int(end.values.get("commands_refused", 0)))
    out = {t: end.steps for t in recorded if t in PER_STEP_TOPICS}
    out.update({t: answered for t in recorded if t in PER_COMMAND_TOPICS})
    return out


def complete(counts: Mapping[str, int], expected: Mapping[str, int]) -> bool:
    return all(counts.get(t, 0) >= n for t, n in expected.items())


@dataclass
class SourceCheck:
    """Who published into the run, from the graph and from each sample (pure).

    A run whose recorded topics had a publisher from outside the run, two publishers of
    commands, samples from a second writer or more samples than steps is contaminated:
    something other than the run's own nodes may have changed it. rclpy (Jazzy) does not
    give a sample's publisher, so a sample is tied to its writer by the writer's RTPS
    sequence number, which rises by one with each sample it sends.
    expected: topic -> the node that must be its only publisher ('' for any one node).
    """

    expected: Mapping[str, str]
    publishers: dict[str, dict[str, str]] = field(default_factory=dict)  # topic: {gid: node}
    last_seq: dict[str, int] = field(default_factory=dict)
    seq_backwards: dict[str, int] = field(default_factory=dict)

    def saw_publishers(self, topic: str, endpoints: list[tuple[str, str]]) -> None:
        """endpoints: (gid, node name) of each publisher the graph shows on topic now."""
        seen = self.publishers.setdefault(topic, {})
        for gid, node in endpoints:
            if node or gid not in seen:  # a name learnt later replaces ''
                seen[gid] = node

    def saw_sample(self, topic: str, sequence_number: int) -> None:
        last = self.last_seq.get(topic)
        if last is not None and sequence_number <= last:
            self.seq_backwards[topic] = self.seq_backwards.get(topic, 0) + 1
        self.last_seq[topic] = sequence_number

    def reasons(self, counts: Mapping[str, int], exact_counts: Mapping[str, int]) -> list[str]:
        """One line per topic that was tampered with; [] for a clean run.

        exact_counts: topics whose count is exact (one per step), so a surplus is foreign.
        """
        out = []
        for topic, seen in sorted(self.publishers.items()):
            want = self.expected.get(topic)
            names = sorted({node or "an unnamed node" for node in seen.values()})
            foreign = [n for n in names if want and n != want]
            if foreign:
                out.append(f"{topic} had a publisher from outside the run: {', '.join(foreign)}")
            elif len(seen) > 1:  # e.g. the same controller started twice
                every = sorted(node or "an unnamed node" for node in seen.values())
                out.append(f"{topic} had {len(seen)} publishers: {', '.join(every)}")
        for topic, n in sorted(self.seq_backwards.items()):
            out.append(f"{topic} had samples of a second writer ({n} out of sequence)")
        for topic, n in sorted(exact_counts.items()):
            if counts.get(topic, 0) > n:
                out.append(f"{topic} had {counts[topic] - n} samples more than the {n} steps")
        return out


def exact_counts(expected: Mapping[str, int], clock_mode: str, end: EndReport) -> dict[str, int]:
    """The most each topic may hold, where that is exact: all topics in lockstep, the
    plant's own otherwise. A lockstep run that failed waiting for a command had already
    sent the next step's reference."""
    out = {t: n for t, n in expected.items() if clock_mode == LOCKSTEP or t in PER_STEP_TOPICS}
    if clock_mode == LOCKSTEP and not end.ok and topics.REFERENCE in out:
        out[topics.REFERENCE] += 1
    return out


def run_status(end: EndReport, is_complete: bool, contamination: list[str] | None = None) -> str:
    """finished only for a good end report with every message in the bag and nothing foreign."""
    if contamination:
        return topics.STATUS_CONTAMINATED
    if end.message.startswith(topics.STATUS_DIVERGED):
        return topics.STATUS_DIVERGED
    if end.message.startswith(topics.STATUS_STALE):
        return topics.STATUS_STALE
    if not end.ok:
        return topics.STATUS_FAILED
    return topics.STATUS_FINISHED if is_complete else STATUS_INCOMPLETE


def end_reason(manifest: Mapping) -> str:
    """Why a run ended as it did, from its manifest ('' if nothing says).

    Contamination first (its first reason, and how many more), then a failure the plant
    did not report (a killed node, a full disk), then the plant's own end report.
    """
    reasons = manifest.get("contamination") or []
    if reasons:
        more = f" (and {len(reasons) - 1} more, see manifest.json)" if len(reasons) > 1 else ""
        return reasons[0] + more
    return manifest.get("failure") or (manifest.get("plant_report") or {}).get("message") or ""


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


def loops_line(manifest: Mapping) -> str:
    """Who closed each axis's loop when a flight stack flew the run ('' otherwise): the
    bridge closes the ones its firmware has no reference for, and says so next to the
    numbers."""
    loops = (manifest.get("flight_stack") or {}).get("axis_loops")
    if not loops:
        return ""
    return "loops: " + "; ".join(f"{axis}: {how}" for axis, how in loops.items())
