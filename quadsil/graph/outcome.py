"""A run's outcome as a value: what the orchestrator learnt, settled into the manifest once.

The recorder writes the run's manifest when it closes the bag; the orchestrator then knows
more: whether the recorder got that far, which nodes left after the end, what strays it
killed, the flight stack's own report, and whether the labels match what the nodes
loaded. ``Outcome`` collects those while the run ends; ``settled`` merges them into the
manifest read back once, by the rules below (pure: no process, no file), and the
orchestrator writes the result once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from quad_contract.status import STATUS_INTERRUPTED
from quadsil.scenario import labels
from quadsil.scenario.describe import STATUS_RUNNING

EXITED_AFTER_END = "exited_after_end"
STRAYS_KILLED = "strays_killed"
INTERRUPTED_TEXT = "interrupted (SIGINT or SIGTERM)"
UNREADABLE = "its manifest could not be read back after the run"
RECORDER_STOPPED = ("metrics_recorder stopped before the run ended (SIGINT or SIGTERM to "
                    "its process?); the bag holds what came before")


@dataclass
class Outcome:
    """What the orchestrator learnt of a run, filled in as it ends.

    error: why the run ended abnormally on the orchestrator's side (one line), if it did;
    interrupted: it was interrupted (SIGINT, SIGTERM) rather than failed;
    recorder_said, recorder_exit: the recorder's last log line and how it exited;
    exited_after_end: nodes other than the recorder seen gone once the plant had ended;
    strays_killed: processes the nodes left behind, killed;
    flight_stack: the bridge's report; offboard_node the PX4 node that flew, if any;
    labels_loaded: the labels' values that the nodes logged having loaded (labels.loaded).
    """

    error: str | None = None
    interrupted: bool = False
    recorder_said: str = ""
    recorder_exit: str = ""
    exited_after_end: list[str] = field(default_factory=list)
    strays_killed: list[str] = field(default_factory=list)
    flight_stack: dict[str, Any] | None = None
    labels_loaded: dict[str, Any] = field(default_factory=dict)

    def recorder_error(self, status: Any) -> str | None:
        """Why the run failed though nothing raised: the recorder never wrote its manifest
        (the early one is still there), or it was stopped itself."""
        if status == STATUS_RUNNING:
            said = self.recorder_said
            return (said.removeprefix("error: ") if said.startswith("error: ")
                    else f"{self.recorder_exit} before it wrote the manifest")
        if status == STATUS_INTERRUPTED:
            return RECORDER_STOPPED
        return None


def ending_error(manifest: dict[str, Any] | None, outcome: Outcome) -> str | None:
    """Why the run ended abnormally, in one line (None: it did not, as far as the
    orchestrator knows; the manifest's own status may still say failed)."""
    if outcome.error is not None:
        return outcome.error
    if manifest is None:
        return UNREADABLE
    return outcome.recorder_error(manifest.get("status"))


def settled(manifest: dict[str, Any] | None, outcome: Outcome, controller: str) -> dict[str, Any]:
    """The manifest as the run ended: the read-back one (None: unreadable) with the outcome.

    Parameters
    ----------
    manifest : dict or None
        The manifest read back after every node has ended; None if it could not be read.
    outcome : Outcome
        What the orchestrator learnt.
    controller : str
        The scenario's controller (a PX4 run is renamed after its node: ``px4:NODE``).

    Returns
    -------
    dict
        The manifest to write: status ``failed`` or ``interrupted`` with a ``failure``
        line if the run ended abnormally (ending_error) or its labels are wrong, and the
        notes.
    """
    out = dict(manifest) if manifest is not None else {"status": "failed", "bag": None}
    error = ending_error(manifest, outcome)
    if error is None and outcome.exited_after_end:
        out[EXITED_AFTER_END] = list(outcome.exited_after_end)
    if outcome.strays_killed:
        out[STRAYS_KILLED] = list(outcome.strays_killed)
    if outcome.flight_stack is not None:
        out["flight_stack"] = outcome.flight_stack
        node = outcome.flight_stack.get("offboard_node")
        if node:
            out["controller"] = f"{controller}:{node}"
    if error is not None:
        out["status"] = STATUS_INTERRUPTED if outcome.interrupted else "failed"
        out["failure"] = INTERRUPTED_TEXT if outcome.interrupted else error
    elif out.get("status") == "finished":
        wrong = labels.mismatch(out, outcome.labels_loaded)
        if wrong:   # a finished run whose labels differ from what its nodes loaded
            out.update(status="failed", failure=wrong)
    return out
