"""One run of a campaign as data, and running it: here, forked, or in a fresh interpreter.

A ``RunTask`` holds the scenario already built and checked (once, before any run of the
campaign starts), the run folder, its tags and how long to wait for an external
controller. ``run`` runs it in this process; ``command`` is the fresh interpreter that
does the same (``python -m quadsil.orchestration.task TASK_JSON``, for Dask workers);
``title`` is what ``ps`` shows for it.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from quadsil.contract import signals
from quadsil.orchestration.scenario import Scenario


@dataclass(frozen=True)
class RunTask:
    scenario: Scenario
    run_dir: str
    tags: dict[str, Any] = field(default_factory=dict)
    wait: float = 60.0
    label: str = ""  # how progress lines name it; the run folder's name by default

    @property
    def name(self) -> str:
        return self.label or Path(self.run_dir).name

    def to_json(self) -> str:
        s = self.scenario
        return json.dumps({"noise": s.noise, "controller": s.controller,
                           "files": [str(f) for f in s.files], "sections": s.sections,
                           "run_dir": self.run_dir, "tags": self.tags, "wait": self.wait,
                           "label": self.label})

    @classmethod
    def from_json(cls, text: str) -> "RunTask":
        data = json.loads(text)
        scenario = Scenario(data["noise"], data["controller"], [Path(f) for f in data["files"]],
                            data["sections"])
        return cls(scenario, data["run_dir"], data["tags"], data["wait"], data["label"])


def title(task: RunTask) -> list[str]:
    """The command line ps shows for the run: the CLI call it stands for."""
    return ["python", "-m", "quadsil", task.scenario.noise, task.scenario.controller,
            "--out", task.run_dir]


def command(task: RunTask) -> list[str]:
    """A fresh interpreter that runs task (where this process may not fork)."""
    return [sys.executable, "-m", "quadsil.orchestration.task", task.to_json()]


def run(task: RunTask) -> int:
    """Run the task here; the exit code of the CLI (0, 1, 130), its messages on stderr."""
    from quadsil.orchestration.cli import run_one

    signals.handle_interrupts()
    return run_one(task.scenario, Path(task.run_dir), wait=task.wait, tags=task.tags)


def main() -> int:
    if os.environ.pop("QUADSIL_DIE_WITH_PARENT", None):  # a campaign's run: end with it
        signals.die_with_parent()
    return run(RunTask.from_json(sys.argv[1]))


if __name__ == "__main__":
    signals.exit_now(main())
