"""helpers.ci_skips: a skip is a failure under CI=true, and only there (core)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

HELPERS = Path(__file__).resolve().parent

SKIPPING = """
import pytest

def test_needs_an_extra():
    pytest.skip("the extra is not installed")

@pytest.mark.xfail(reason="known")
def test_known_failure():
    assert False
"""


def pytest_in(tmp_path: Path, ci: str | None) -> subprocess.CompletedProcess:
    (tmp_path / "test_skipping.py").write_text(SKIPPING)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = os.pathsep.join([str(HELPERS), env.get("PYTHONPATH", "")])
    if ci is not None:
        env["CI"] = ci
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "helpers.ci_skips", "-p",
                           "no:cacheprovider", "-q", "test_skipping.py"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("ci", ["true", None])
def test_a_skip_fails_only_under_ci_true_and_an_xfail_stays(tmp_path, ci):
    done = pytest_in(tmp_path, ci)
    if ci == "true":
        assert done.returncode == 1, done.stdout
        assert "skipped under CI=true" in done.stdout and "the extra is not installed" in done.stdout
        assert "1 failed, 1 xfailed" in done.stdout
    else:
        assert done.returncode == 0, done.stdout
        assert "1 skipped, 1 xfailed" in done.stdout
