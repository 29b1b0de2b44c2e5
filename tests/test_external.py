"""Swapping the controller: an external node, plug-in laws, a broken plug-in."""

import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from helpers.cli import REPO, Run, finished_run, run_cli
from helpers.processes import domain_of, processes_mentioning
from run_analysis.reader import load_run

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI


def test_external_example_controller_runs_in_lockstep_and_equals_the_builtin_law(tmp_path,
                                                                                 runs_dir):
    out = tmp_path / "ext"
    run = Run(out, "none", "external", "--duration", "6.0", "--wait", "60")
    run.wait_for("waiting up to")
    domain = str(domain_of(out))
    env = dict(os.environ, ROS_DOMAIN_ID=domain, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    example = subprocess.Popen([sys.executable, str(REPO / "examples" / "external_controller.py")],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        code, err = run.finish(timeout=120)
        # It ends by itself when the plant reports the end of the run.
        assert example.wait(timeout=30) == 0
    finally:
        if example.poll() is None:
            example.send_signal(signal.SIGINT)
            example.wait(timeout=30)
    assert code == 0, err
    external = load_run(out)
    builtin = load_run(finished_run(runs_dir, "clean", "none", "backstepping",
                                    "--duration", "6.0"))
    assert len(external.t) == len(builtin.t) == 601
    assert np.all(np.isfinite(external.command))
    assert external.command == pytest.approx(builtin.command, rel=1e-9, abs=1e-9)
    assert external.euler == pytest.approx(builtin.euler, abs=1e-9)
    assert not processes_mentioning(str(out))


def test_no_external_controller_is_a_bounded_wait_and_a_clear_error(tmp_path):
    out = tmp_path / "ext"
    result = run_cli("none", "external", "--wait", "2", "--out", str(out), timeout=60)
    assert result.returncode == 1
    assert "no external controller connected within 2 s" in result.stderr
    assert "/quad/" in result.stderr and "missing" in result.stderr
    assert not processes_mentioning(str(out))


def test_plugin_law_loaded_by_module_path_drives_the_run(tmp_path):
    out = tmp_path / "pd"
    result = run_cli("none", "examples.pd_law:PDLaw", "--duration", "6", "--out", str(out),
                     "-p", "controller:pd.kp=[4.0,0.3,0.3,0.2]")
    assert result.returncode == 0, result.stderr
    run = load_run(out)
    late = run.t > 5.0
    for axis in ("roll", "pitch", "yaw", "altitude"):
        y, ref = run.axis(axis)
        assert np.max(np.abs(y[late] - ref[late])) < 0.02 * abs(ref[-1]), axis


@pytest.mark.parametrize("law, message", [
    ("no_such_package.law:Law", "cannot import 'no_such_package.law': ModuleNotFoundError"),
    ("examples.pd_law:Missing", "has no class 'Missing'"),
    ("json:JSONDecoder", "does not implement the law interface: PARAMS"),
])
def test_broken_plugin_gets_a_clear_error_and_nothing_runs(tmp_path, law, message):
    out = tmp_path / "bad"
    result = run_cli("none", law, "--out", str(out), timeout=60)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert message in line and law in line and "command line" in line
    assert not out.exists()
