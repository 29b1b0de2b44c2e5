"""Tools that behave: --help of every node, the inspector's usage, strict JSON, bad bands."""

import json
import subprocess
import sys

import pytest

from helpers.cli import REPO, finished_run, run_cli

pytestmark = pytest.mark.graph  # starts the CLI and node modules as processes

NODE_MODULES = {"quad_plant": "reference_altitude", "quad_controllers": "backstepping.a",
                "noise_injector": "sample_time", "metrics_recorder": "drain_timeout",
                "px4_bridge": "px4.offboard_loss_timeout"}


def python(*args, timeout=30):
    return subprocess.run([sys.executable, *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("module", sorted(NODE_MODULES))
def test_a_node_help_prints_its_parameters_and_joins_no_domain(module):
    # metrics_recorder's bare --help is the inspector's; with --ros-args it is the node's.
    extra = ["--ros-args"] if module == "metrics_recorder" else []
    result = python("-m", module, "--help", *extra)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage: python -m ")
    assert NODE_MODULES[module] in result.stdout
    assert "network:" not in result.stdout      # rclpy never started: no domain joined


@pytest.mark.parametrize("package", ["run_analysis", "metrics_recorder"])
def test_the_inspector_without_a_command_says_so_not_a_recorder_error(package):
    result = python("-m", package)
    assert result.returncode == 2
    assert result.stderr == ("error: the following arguments are required: command "
                             f"(see python -m {package} --help)\n")
    assert "run_dir" not in result.stderr + result.stdout


def test_the_recorders_tools_send_an_analysis_command_to_the_analysis():
    result = python("-m", "metrics_recorder", "metrics", "RUN")
    assert result.returncode == 2
    assert result.stderr == "error: metrics is the analysis's: python -m run_analysis metrics RUN\n"


@pytest.mark.parametrize("argv", [
    ["-m", "metrics_recorder", "bogus"], ["-m", "run_analysis", "metrics", "x", "--band"],
    ["run_campaign.py", "x", "--jobs", "abc"], ["run_campaign.py"]])
def test_every_usage_error_is_one_line_exit_2(argv):
    """argparse's usage block came first, 4 to 5 lines (issue 25)."""
    result = python(*argv)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith("error: ") and line.endswith("--help)")


def test_metrics_json_is_strict_json_with_null_for_missing_metrics(runs_dir):
    run = finished_run(runs_dir, "short_pid", "none", "pid", "--duration", "2")
    result = python("-m", "run_analysis", "metrics", str(run), "--json")
    assert result.returncode == 0, result.stderr

    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    rows = json.loads(result.stdout, parse_constant=refuse)
    assert any(row["settling_time"] is None for row in rows)  # 2 s is too short to settle


@pytest.mark.parametrize("band", ["0", "nan", "-5", "inf", "51"])
def test_a_bad_band_is_one_line_exit_2_everywhere(tmp_path, band):
    out = tmp_path / "run"
    result = run_cli("none", "pid", "--band", band, "--out", str(out), timeout=60)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"error: --band {float(band)!r}: expected a settling band")
    assert not out.exists()
    inspect = python("-m", "run_analysis", "report", str(tmp_path), "--band", band)
    assert inspect.returncode == 2 and "expected a settling band" in inspect.stderr


def test_an_unknown_controller_names_every_kind_of_choice(tmp_path):
    result = run_cli("none", "pidd", "--out", str(tmp_path / "run"), timeout=60)
    assert result.returncode == 2
    assert "did you mean 'pid'" in result.stderr
    assert "all, external, or a plug-in law package.module:ClassName" in result.stderr


@pytest.mark.parametrize("command, out, says", [
    ("plot", "a_file", "file exists"),
    ("report", "/sys/quadsil-report", "/sys/quadsil-report"),
])
def test_an_analysis_out_that_cannot_be_written_is_one_line_exit_2(runs_dir, tmp_path, command,
                                                                    out, says):
    """plot --out a file and report --out where nothing can be written gave tracebacks."""
    run = finished_run(runs_dir, "short_pid", "none", "pid", "--duration", "2")
    if out == "a_file":
        out = tmp_path / out
        out.write_text("")
    result = python("-m", "run_analysis", command, str(run), "--out", str(out))
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith("error: ") and says in line, line
