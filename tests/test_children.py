"""quadsil.graph.children: which processes a run's nodes left behind (core)."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadsil.graph import children

TITLED = "import setproctitle, sys, time; setproctitle.setproctitle(sys.argv[1]); time.sleep(60)"


def _titled(title: str) -> subprocess.Popen:
    """A process whose title (what ps shows) is title, as a fork of a node keeps its own."""
    proc = subprocess.Popen([sys.executable, "-c", TITLED, title])
    deadline = time.monotonic() + 30
    while not (children.proc_file(proc.pid, "cmdline") or b"").startswith(title.encode()):
        assert time.monotonic() < deadline, "the process did not take its title"
        time.sleep(0.01)   # polling its title, not a guess at how long it takes
    return proc


@pytest.fixture
def another_runs_node(tmp_path):
    """A node of another run whose folder has the same last name: .../other/run."""
    other = tmp_path / "other" / "run"
    proc = _titled(f"python -m quad_plant --ros-args --params-file {other}/params.yaml")
    yield proc, other
    proc.kill()
    proc.wait()


def test_a_run_named_by_a_relative_path_finds_only_its_own_strays(another_runs_node, tmp_path,
                                                                   monkeypatch):
    """quadsil.run(out="run") looked for "run/params.yaml" in every command line: the
    orchestrator killed the nodes of another run whose folder ended in /run."""
    proc, other = another_runs_node
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    assert proc.pid not in children.strays(Path("run"))
    assert proc.pid not in children.strays(tmp_path / "x" / "other" / "run")   # a longer path
    assert proc.pid in children.strays(other)
    other.mkdir(parents=True)
    monkeypatch.chdir(other.parent)
    assert proc.pid in children.strays(Path("run"))   # the same folder, named relatively


def test_a_process_with_the_run_s_log_folder_in_its_environment_is_a_stray(tmp_path):
    run = tmp_path / "run"
    env = dict(os.environ, ROS_LOG_DIR=f"{run}/logs/ros")
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], env=env)
    try:
        deadline = time.monotonic() + 30
        while proc.pid not in children.strays(run):
            assert time.monotonic() < deadline, "its environment was never seen"
            time.sleep(0.01)   # polling /proc until the process has exec'd
        assert proc.pid not in children.strays(tmp_path / "elsewhere" / "run")
    finally:
        proc.kill()
        proc.wait()
