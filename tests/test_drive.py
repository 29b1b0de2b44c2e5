"""The campaign's progress line counts what each run became (core: a stand-in backend)."""

from pathlib import Path

from quadsil.campaigns.driver import run_tasks
from quadsil.scenario.files import Scenario
from quadsil.campaigns.task import RunTask


class Backend:
    jobs = 1

    def __init__(self, statuses):
        self.statuses = statuses

    def map(self, todo):
        for task, status in zip(todo, self.statuses):
            yield [{"run_dir": task.run_dir, "status": status, "wall_s": 1.0, "error": "why"}]


def test_the_progress_line_counts_diverged_runs_apart_from_failed_ones(tmp_path):
    """It counted a diverged run as failed (issue 26)."""
    todo = [RunTask(Scenario("white", "pid", [Path("x.yaml")]), str(tmp_path / f"r{i}"))
            for i in range(3)]
    lines = []
    assert run_tasks(todo, Backend(["finished", "diverged", "failed"]), lines.append) == 2
    assert "failed 0, diverged 0" in lines[-3]
    assert "failed 0, diverged 1" in lines[-2] and "failed 1, diverged 1" in lines[-1]
