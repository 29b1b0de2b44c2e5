"""Shared fixtures: every process a test starts stays on loopback, in its own domain."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from quadsil import processes

REPO = Path(__file__).resolve().parent.parent

# Anything this test process itself starts stays on loopback, away from the default domain.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "101")
os.environ.pop("ROS_STATIC_PEERS", None)


def processes_mentioning(text: str) -> list[str]:
    """Command lines of live processes that contain text (e.g. a run folder)."""
    return [f"{pid}: {line}" for pid, line in processes.command_lines(text).items()
            if pid != os.getpid()]


def run_cli(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    """python run_scenario.py ARGS, as a user types it."""
    return subprocess.run([sys.executable, str(REPO / "run_scenario.py"), *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="session")
def runs_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("runs")


def finished_run(runs_dir: Path, name: str, *args: str) -> Path:
    """Run once per session and return its folder; the run must have exited 0."""
    out = runs_dir / name
    if not out.exists():
        result = run_cli(*args, "--out", str(out))
        assert result.returncode == 0, result.stderr + result.stdout
        assert not processes_mentioning(str(out)), "a process of the run outlived it"
    return out
