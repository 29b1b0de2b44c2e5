"""When the plant advances and which command it holds: the clock modes (pure, no rclpy).

The plant owns simulated time. A rule object decides, from the commands that reach the
plant (stamp, value, wall arrival time) and the wall clock, when step k ends and which
command is applied during it. The plant node and ``quadsil.engines.closed_loop`` both step
through these rules; nothing here reads a clock itself, so every case is testable.

- ``lockstep`` (default): step k ends when the command stamped t_k arrives. Deterministic:
  the same scenario and seed give the same bag on any machine.
- ``stepped``: after publishing the state of step k the plant waits, at most
  ``command_wait`` s of wall time, for a command that arrives after that state; it then
  applies the newest command it holds (zero-order hold, whatever its stamp). For
  controllers driven by a timer on /clock.
- ``wallclock``: step k ends at wall time t0 + (k + 1) control_period / real_time_factor;
  the newest command is applied (zero-order hold). For stacks on their own clock.

In the last two, each step's timing quality is recorded (``StepRow``): how many new
commands came in the step, the age of the one applied, whether it was stale (nothing new),
and how late the step started against the plant's own wall schedule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

from quad_contract.params import Param

LOCKSTEP, STEPPED, WALLCLOCK = "lockstep", "stepped", "wallclock"
CLOCK_MODES = (LOCKSTEP, STEPPED, WALLCLOCK)

CLOCK_MODE_PARAM = Param(
    "clock_mode", LOCKSTEP, "how the plant advances simulated time: lockstep (each step "
    "waits for the command stamped with it; deterministic), stepped (one control period "
    "per command that arrives after the state, zero-order hold; for timer-driven "
    "controllers on /clock) or wallclock (paced by the wall clock, zero-order hold; for "
    "stacks on their own clock)", choices=CLOCK_MODES)

STEPPING_PARAMS = [
    CLOCK_MODE_PARAM,
    Param("real_time_factor", 1.0, "wallclock mode: simulated seconds per wall-clock second",
          strictly_positive=True, high=10.0),
    Param("command_wait", 0.25, "stepped mode: wall-clock seconds each period waits for a "
          "new command before it holds the last one", "s", strictly_positive=True, high=60.0),
    Param("max_stale_fraction", 0.5, "stepped and wallclock modes: a run whose fraction of "
          "steps without a new command exceeds this ends as stale, not finished",
          low=0.0, high=1.0),
]

# Verdicts on an arrived command.
ACCEPTED, IGNORED, REFUSED = "accepted", "ignored", "refused"

Command = Sequence[float]  # (U1, U2, U3, U4)
NO_COMMAND = (0.0, 0.0, 0.0, 0.0)  # held by a stepped or paced plant before any command


def finite(u: Command) -> bool:
    """True when every field is a finite number (NaN and inf are never applied)."""
    return all(math.isfinite(v) for v in u)


@dataclass(frozen=True)
class StepRow:
    """Timing of one step (non-lockstep modes): what /quad/step_timing carries."""

    commands_received: int   # new valid commands that arrived during the step
    command_age: float       # s of simulated time since the applied command arrived (nan: none yet)
    stale: bool              # no new command during the step: the last one was held
    lateness: float          # s of wall time the step began after its schedule (wallclock)


@dataclass
class TimingSummary:
    """Totals over a run, for the end report and the manifest."""

    steps: int = 0
    commands_received: int = 0
    commands_refused: int = 0    # non-finite
    commands_ignored: int = 0    # lockstep: a stamp that is not the current step's
    stale_steps: int = 0
    overruns: int = 0            # wallclock: a step that began after the next one was due
    ages: list[float] = field(default_factory=list)
    lateness: list[float] = field(default_factory=list)

    def add(self, row: StepRow, period_wall: float) -> None:
        self.steps += 1
        self.stale_steps += row.stale
        if not math.isnan(row.command_age):
            self.ages.append(row.command_age)
        self.lateness.append(row.lateness)
        self.overruns += row.lateness > period_wall

    @property
    def stale_fraction(self) -> float:
        return self.stale_steps / self.steps if self.steps else 0.0

    def as_values(self) -> dict[str, str]:
        """Key/value strings for the plant's end report (diagnostic_msgs/KeyValue)."""
        ages, late = sorted(self.ages), sorted(self.lateness)
        return {
            "commands_received": str(self.commands_received),
            "commands_refused": str(self.commands_refused),
            "commands_ignored": str(self.commands_ignored),
            "stale_steps": str(self.stale_steps),
            "command_age_mean_s": f"{sum(ages) / len(ages):.6g}" if ages else "nan",
            "command_age_max_s": f"{ages[-1]:.6g}" if ages else "nan",
            "overruns": str(self.overruns),
            "lateness_p50_s": f"{percentile(late, 50):.6g}",
            "lateness_p99_s": f"{percentile(late, 99):.6g}",
            "lateness_max_s": f"{late[-1]:.6g}" if late else "nan",
        }


def percentile(sorted_values: Sequence[float], q: float) -> float:
    """The q-th percentile (nearest rank) of already sorted values; nan when empty."""
    if not sorted_values:
        return math.nan
    rank = max(1, math.ceil(q / 100 * len(sorted_values)))
    return sorted_values[rank - 1]


class StepRule:
    """What the three modes share: the step counter, the held command, the totals.

    ``offer`` takes every command that reaches the plant and says whether to step now;
    ``due`` says how many steps the wall clock asks for now; ``apply`` hands out the
    command for step k and moves to k + 1; ``silence`` tells a stalled controller.
    Times are wall-clock seconds (time.monotonic()).
    """

    mode = ""

    def __init__(self, period_ns: int, timeout: float) -> None:
        self.period_ns = period_ns
        self.timeout = timeout
        self.k = 0
        self.totals = TimingSummary()
        self.last_progress = 0.0

    def start(self, now: float) -> None:
        """The state of step 0 is out at wall time now."""
        self.last_progress = now

    def offer(self, stamp_ns: int, u: Command, now: float) -> str:
        raise NotImplementedError

    def due(self, now: float) -> int:
        """Steps the wall clock asks for now (0 in lockstep)."""
        return 0

    def apply(self, now: float) -> tuple[Command, StepRow]:
        raise NotImplementedError

    def silence(self, now: float) -> str:
        """A failure text once no command has come for timeout s of wall time, else ''."""
        if now - self.last_progress <= self.timeout:
            return ""
        return (f"failed: no new command for {self.timeout:g} s of wall time at "
                f"t = {self.k * self.period_ns * 1e-9:.3f} s (nothing on /quad/wrench_applied; "
                f"is a controller publishing /quad/wrench_command?)")

    def end_message(self, max_stale_fraction: float) -> str:
        """'' for a run whose timing was good enough, else the stale verdict."""
        t = self.totals
        if t.stale_fraction <= max_stale_fraction:
            return ""
        return (f"stale: {t.stale_steps} of {t.steps} steps ({100 * t.stale_fraction:.1f} %) "
                f"had no new command (limit {100 * max_stale_fraction:g} %)")


class Lockstep(StepRule):
    """Step k ends when the command stamped t_k arrives; any other stamp is ignored."""

    mode = LOCKSTEP

    def __init__(self, period_ns: int, timeout: float) -> None:
        super().__init__(period_ns, timeout)
        self.held: Command | None = None
        self.pending = False
        self.refused: Command | None = None   # a non-finite command for the current step

    def offer(self, stamp_ns: int, u: Command, now: float) -> str:
        if not finite(u):
            self.totals.commands_refused += 1
            if stamp_ns == self.k * self.period_ns and not self.pending:
                self.refused = u
            return REFUSED
        if stamp_ns != self.k * self.period_ns or self.pending:
            self.totals.commands_ignored += 1
            return IGNORED
        self.totals.commands_received += 1
        self.held, self.pending = u, True
        return ACCEPTED

    def due(self, now: float) -> int:
        return int(self.pending)

    def apply(self, now: float) -> tuple[Command, StepRow]:
        self.k += 1
        self.pending = False
        self.refused = None
        self.last_progress = now
        return self.held, StepRow(1, 0.0, False, 0.0)

    def silence(self, now: float) -> str:
        if self.refused is not None:   # its one answer, refused: no other will come
            values = ", ".join(f"{v:g}" for v in self.refused)
            return (f"failed: the command for t = {self.k * self.period_ns * 1e-9:.3f} s was "
                    f"refused as non-finite ({values}); lockstep takes one command per state")
        if now - self.last_progress <= self.timeout:
            return ""
        return (f"failed: no command for t = {self.k * self.period_ns * 1e-9:.3f} s "
                f"within {self.timeout:g} s")


class _HeldCommand(StepRule):
    """Zero-order hold of the newest valid command, with its arrival in simulated time."""

    def __init__(self, period_ns: int, timeout: float) -> None:
        super().__init__(period_ns, timeout)
        self.newest: Command | None = None
        self.newest_arrived = math.nan   # s, simulated time at the newest command's arrival
        self.new_count = 0               # valid commands since the last latch

    def sim_time(self, now: float) -> float:
        raise NotImplementedError

    def offer(self, stamp_ns: int, u: Command, now: float) -> str:
        if not finite(u):
            self.totals.commands_refused += 1
            return REFUSED
        self.totals.commands_received += 1
        self.newest, self.newest_arrived = u, self.sim_time(now)
        self.new_count += 1
        self.last_progress = now
        return ACCEPTED

    def _latch(self) -> tuple[Command | None, float, int]:
        """The command to hold from here on: the newest, when it came, how many were new."""
        latched = (self.newest, self.newest_arrived, self.new_count)
        self.new_count = 0
        return latched

    def _advance(self, latched: tuple[Command | None, float, int], lateness: float,
                 period_wall: float) -> tuple[Command, StepRow]:
        u, arrived, new = latched
        age = self.k * self.period_ns * 1e-9 - arrived  # nan before the first command
        row = StepRow(new, max(age, 0.0) if u is not None else math.nan, new == 0, lateness)
        self.totals.add(row, period_wall)
        self.k += 1
        return (u if u is not None else NO_COMMAND), row


class SteppedSimTime(_HeldCommand):
    """Step k ends at the first command after the state of step k, or after command_wait s."""

    mode = STEPPED

    def __init__(self, period_ns: int, timeout: float, command_wait: float) -> None:
        super().__init__(period_ns, timeout)
        self.command_wait = command_wait
        self.state_out_at = 0.0

    def start(self, now: float) -> None:
        super().start(now)
        self.state_out_at = now

    def sim_time(self, now: float) -> float:
        return self.k * self.period_ns * 1e-9  # /clock stands still while the plant waits

    def due(self, now: float) -> int:
        return int(self.new_count > 0 or now - self.state_out_at >= self.command_wait)

    def apply(self, now: float) -> tuple[Command, StepRow]:
        out = self._advance(self._latch(), 0.0, math.inf)
        self.state_out_at = now
        return out


class WallPaced(_HeldCommand):
    """Step k runs from wall time t0 + k P to t0 + (k + 1) P, P = period / real_time_factor.

    The command held at the start of step k is applied for all of it (a zero-order hold
    that latches at each period's start, as a DAC does), so no command acts on simulated
    time before it arrived; the price is up to one period of delay, recorded as its age.
    """

    mode = WALLCLOCK

    def __init__(self, period_ns: int, timeout: float, real_time_factor: float) -> None:
        super().__init__(period_ns, timeout)
        self.rtf = real_time_factor
        self.t0 = 0.0
        self.latched: tuple[Command | None, float, int] = (None, math.nan, 0)

    @property
    def period_wall(self) -> float:
        return self.period_ns * 1e-9 / self.rtf

    def start(self, now: float) -> None:
        super().start(now)
        self.t0 = now
        self.latched = self._latch()

    def scheduled(self, k: int) -> float:
        """Wall time at which step k begins (and step k - 1 ends)."""
        return self.t0 + k * self.period_wall

    def sim_time(self, now: float) -> float:
        return (now - self.t0) * self.rtf

    def due(self, now: float) -> int:
        """Steps whose end has passed; more than one means the plant is catching up."""
        return max(0, math.floor((now - self.t0) / self.period_wall) - self.k)

    def apply(self, now: float) -> tuple[Command, StepRow]:
        out = self._advance(self.latched, now - self.scheduled(self.k + 1), self.period_wall)
        self.latched = self._latch()
        return out


class RecorderWindow:
    """How far the plant may run ahead of what the recorder has taken (pure).

    The recorder is outside the lockstep chain: a starved recorder fell behind, the
    writers' histories (quad_contract.ros.LOCKSTEP_QOS, depth 1000) dropped what it had
    not taken yet, and the run ended incomplete (2 runs in 150 of a loaded campaign). So
    the recorder reports on /quad/recorded the newest step it holds, at least every
    ``RECORDED_EVERY`` steps, and the plant publishes the state of step k only while
    k - recorded <= ``steps``: a backlog of at most ``steps`` + 1 messages per topic,
    which every history keeps. Only the modes that may wait use it: a wallclock plant
    keeps its schedule.
    """

    def __init__(self, steps: int, period_ns: int, timeout: float) -> None:
        self.steps = steps
        self.period_ns = period_ns
        self.timeout = timeout
        self.recorded_k = -1      # the newest step the recorder reported holding
        self.blocked_since: float | None = None

    def record(self, stamp_ns: int) -> None:
        """The recorder holds every step up to the one stamped stamp_ns."""
        self.recorded_k = max(self.recorded_k, stamp_ns // self.period_ns)

    def allows(self, k: int, now: float) -> bool:
        """May the state of step k go out now? Remembers since when it may not."""
        if k - self.recorded_k <= self.steps:
            self.blocked_since = None
            return True
        if self.blocked_since is None:
            self.blocked_since = now
        return False

    def stalled(self, now: float) -> str:
        """A failure text once the plant has waited timeout s for the recorder, else ''."""
        if self.blocked_since is None or now - self.blocked_since <= self.timeout:
            return ""
        return (f"failed: metrics_recorder has recorded nothing past "
                f"t = {max(self.recorded_k, 0) * self.period_ns * 1e-9:.3f} s for "
                f"{self.timeout:g} s of wall time (is it stopped?); the plant waits for it "
                f"so that no message is lost")


def recorder_report(clock_ns: int, state_ns: int, reported_ns: int, every_ns: int) -> int | None:
    """What the recorder reports on /quad/recorded now, or None (its half of RecorderWindow).

    clock_ns, state_ns: the newest /clock and /quad/state the bag holds; reported_ns: the
    last report (-1 before the first). It reports once what it holds of both has moved
    every_ns past the last report. Counting states instead deadlocked: a /clock sample
    repaired late (one heartbeat, 0.1 s, is 200 steps) let the state count run out
    while the reported time stayed behind, and the blocked plant sent no more states.
    """
    held = min(clock_ns, state_ns)
    return held if held - reported_ns >= every_ns else None


def make_rule(mode: str, period_ns: int, timeout: float,
              real_time_factor: float = 1.0, command_wait: float = 0.25) -> StepRule:
    """The rule of a clock mode (one of CLOCK_MODES)."""
    if mode == LOCKSTEP:
        return Lockstep(period_ns, timeout)
    if mode == STEPPED:
        return SteppedSimTime(period_ns, timeout, command_wait)
    if mode == WALLCLOCK:
        return WallPaced(period_ns, timeout, real_time_factor)
    raise ValueError(f"unknown clock mode {mode!r} (valid: {', '.join(CLOCK_MODES)})")
