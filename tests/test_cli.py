"""The command line as a user meets it: bad input, inspection, campaigns and reports."""

import csv
import json
import math

import pytest

from helpers.cli import finished_run, refuse_here, run_cli, run_python
from helpers.processes import processes_mentioning
from run_analysis.metrics import run_metrics
from run_analysis.reader import load_run
from helpers import by_hand
from quad_contract import topics

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI


@pytest.mark.parametrize("args, culprit, hint", [
    (["bron", "backstepping"], "'bron'", "did you mean 'brown'?"),
    (["brown", "backsteping"], "'backsteping'", "did you mean 'backstepping'?"),
    (["brown", "pid", "-p", "quad_plant:physics_step=0.003"], "not a multiple", "physics_step"),
    (["brown", "pid", "--duration", "-1"], "duration", "> 0"),
    # The keys that name a run have one way in (issue 25): these gave mislabelled runs.
    (["brown", "backstepping", "-p", "controller:law=pid"], "controller:law names the run",
     "the CONTROLLER argument"),
    (["brown", "pid", "-p", "noise_injector:color=white"], "noise_injector:color names the run",
     "the NOISE argument"),
    (["brown", "pid", "-p", "quad_plant:real_time_factor=2"], "real_time_factor names the run",
     "--real-time-factor"),
    (["brown", "pid", "-p", "noise_injector:power=[-1,0,0,0]"], "power", ">= 0"),
    (["brown", "pid", "-p", "quad_plant:reference_roll=[0.0,2.0]"], "reference_roll", "<= 0.5"),
    (["brown", "pid", "-p", "controller:pid.kq=[1,1,1,1]"], "'pid.kq'", "did you mean 'pid.kp'?"),
    (["brown", "pid", "-p", "quad_plant:mass=.nan"], "mass", "not finite"),
    (["brown", "pid", "-p", "quad_plant:mass=heavy"], "mass", "expected a number"),
    # Each of these started the nodes, or gave a traceback, before issue 16.
    (["white", "pid", "-p", "noise_injector:power=[1e308,1e308,1e308,1e308]"], "power",
     "<= 100"),
    (["none", "pid", "-p", "quad_plant:mass=1e9"], "mass", "<= 1000"),
    (["none", "tests.plugin_laws:ClashingLaw"], "its PARAMS mass", "the controller node's own"),
    (["none", "tests.plugin_laws:FiveValuesLaw"], "compute returned 5 values", "expected 4"),
    (["none", "tests.plugin_laws:TextLaw"], "compute returned ['6.4', '0', '0', '0']",
     "expected 4 numbers"),   # float() took the texts (issue 42)
    (["none", "tests.plugin_laws:RaisingLaw"], "a first command at rest raised", "ZeroDivision"),
    (["none", "tests.exiting_law:AnyLaw"], "called sys.exit(3)", "tests.exiting_law"),
    # tried in the orchestrator, these printed a traceback, or ended it with exit 0 (issue 25)
    (["none", "tests.plugin_laws:InterruptingLaw"], "'tests.plugin_laws:InterruptingLaw'",
     "raised KeyboardInterrupt"),
    (["none", "tests.plugin_laws:HardExitingLaw"], "'tests.plugin_laws:HardExitingLaw'",
     "ended its process (exit code 0)"),
    (["none", "pid", "--wait", "nan"], "--wait nan", "> 0"),
    (["none", "pid", "-p", "quad_plant:reference_times=[-1.0,1.0]"], "reference_times",
     "must be >= 0 s"),
    (["none", "pid", "-p", "quad_plant:use_sim_time=yes"], "use_sim_time",
     "the plant publishes /clock"),
    (["none", "pid", "-p", "/**:use_sim_time=true"], "use_sim_time",
     "the plant publishes /clock"),
])
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(tmp_path, args, culprit, hint):
    out = tmp_path / "run"
    if args[1].startswith("tests."):  # a plug-in law: probed in a process of its own
        result = run_cli(*args, "--out", str(out), timeout=60)
    else:
        result = refuse_here(*args, "--out", str(out))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and culprit in lines[0] and hint in lines[0], result.stderr
    assert not out.exists()
    assert not processes_mentioning(str(out))


@pytest.mark.parametrize("text, culprit, hint", [
    (None, "scenario file not found", ""),
    ("quad_plant: {ros__parameters: {mass: [0.65\n", "not valid YAML", "line"),
    ("quad_plant:\n  ros__parameters:\n    mas: 0.7\n", "unknown key 'mas'",
     "did you mean 'mass'?"),
    ("controller:\n  ros__parameters:\n    betaflight.binary: 3\n", "betaflight.binary",
     "expected a string"),
    # a key that names the run (issue 25): law, seed and duration have their own arguments
    ("controller:\n  ros__parameters:\n    law: pidd\n", "controller:law names the run",
     "the CONTROLLER argument"),
    ("quad_plant:\n  ros__parameters:\n    mass: 0.7\n    mass: 0.8\n", "duplicate key 'mass'",
     "line 4"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "not a text file", "UTF-8"),
    ("controller:\n  ros__parameters:\n    betaflight.nice: 1.5\n", "betaflight.nice",
     "an integer"),
    ("quad_plant:\n  ros__parameters:\n    control_period: .inf\n", "control_period",
     "not finite"),
    ("quad_plnat:\n  ros__parameters: {}\n", "unknown section 'quad_plnat'", "valid:"),
])
def test_bad_scenario_file_names_the_file_and_key(tmp_path, text, culprit, hint):
    path = tmp_path / "mine.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    elif text is not None:
        path.write_text(text)
    out = tmp_path / "run"
    result = refuse_here("brown", "pid", "--scenario", str(path), "--out", str(out))
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert str(path) in line and culprit in line and hint in line, line
    assert not out.exists()


def test_a_folder_given_as_scenario_is_one_line(tmp_path):
    result = run_cli("brown", "pid", "--scenario", str(tmp_path), "--out", str(tmp_path / "r"),
                     timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip() == f"error: {tmp_path}: is a folder; expected a scenario file (YAML)"


@pytest.mark.parametrize("make", ["dangling", "loop", "long"])
def test_an_output_path_that_is_a_symlink_or_too_long_is_one_line(tmp_path, make):
    out = tmp_path / ("x" * 300 if make == "long" else make)
    if make == "dangling":
        out.symlink_to(tmp_path / "nowhere")
    elif make == "loop":
        out.symlink_to(out)
    result = run_cli("none", "pid", "--out", str(out), timeout=60)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert ("longer than 255 bytes" if make == "long" else "exists already") in line, line
    assert not (tmp_path / "nowhere").exists()


def test_output_folder_that_cannot_be_created_is_refused(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    result = run_cli("none", "pid", "--out", str(blocker / "run"), timeout=60)
    assert result.returncode == 2 and "cannot be created" in result.stderr
    assert blocker.read_text() == ""


def test_unknown_name_lists_the_valid_choices(tmp_path):
    result = run_cli("green", "pid", "--out", str(tmp_path / "x"), timeout=60)
    assert result.returncode == 2
    assert "valid: blue, brown, none, pink, purple, white" in result.stderr


def test_existing_output_folder_is_refused(tmp_path):
    out = tmp_path / "taken"
    out.mkdir()
    result = run_cli("none", "pid", "--out", str(out), timeout=60)
    assert result.returncode == 2 and "exists already" in result.stderr
    assert list(out.iterdir()) == []


def test_info_and_metrics_work_on_a_finished_run_without_its_processes(runs_dir):
    run = finished_run(runs_dir, "clean", "none", "backstepping", "--duration", "6.0")
    info = run_cli_module("info", str(run))
    assert info.returncode == 0
    for topic in topics.BASE_TOPICS:
        assert topic in info.stdout
    assert '"status": "finished"' in info.stdout
    metrics = run_cli_module("metrics", str(run), "--json")
    rows = json.loads(metrics.stdout)
    assert {r["axis"] for r in rows} == {"roll", "pitch", "yaw", "altitude"}
    expected = [m.as_dict() for m in run_metrics(load_run(run))]
    assert rows == expected
    # The bag is bound to its run: the manifest keeps the closed file's SHA-256.
    import hashlib
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["bag_sha256"] == hashlib.sha256((run / "bag" / "bag.mcap").read_bytes()).hexdigest()
    # Each step scored over the scenario's window, which the manifest keeps (issue 44);
    # --window scores it over another.
    assert manifest["metrics_window_s"] == 15.0 and {r["window"] for r in rows} == {5.0}
    shorter = json.loads(run_cli_module("metrics", str(run), "--json", "--window", "2").stdout)
    assert {r["window"] for r in shorter} == {2.0} and shorter != rows


def run_cli_module(*args):
    return run_python("-m", "run_analysis", *args)


def test_small_campaign_report_equals_metrics_recomputed_from_the_bags(tmp_path):
    out = tmp_path / "campaign"
    result = run_cli("all", "backstepping", "--duration", "3", "--out", str(out),
                     "-p", "quad_plant:reference_times=[0.0,0.5]", timeout=600)
    assert result.returncode == 0, result.stderr
    for noise in ("white", "pink", "brown", "blue", "purple"):
        assert f"{noise} / backstepping: finished" in result.stdout
        assert (out / "report" / f"{noise}.png").stat().st_size > 10_000
        with open(out / "report" / f"{noise}.csv", newline="") as f:
            rows = {r["axis"]: r for r in csv.DictReader(f)}
        cells = by_hand.first_steps(load_run(out / f"{noise}_backstepping"))
        for axis, cell in cells.items():
            for value, column in zip(cell, ("rise_time_s", "overshoot_pct", "settling_time_s")):
                written = rows[axis][column]
                if math.isnan(value):
                    assert written == ""
                else:
                    assert float(written) == pytest.approx(value, rel=1e-5)
            assert rows[axis]["paper_rise_time_s"] != ""
    report = (out / "report" / "report.md").read_text()
    assert "Side by side with the paper's Table 7" in report
    assert not processes_mentioning(str(out))


@pytest.mark.parametrize("param, bound", [("quad_plant:mass=1e-300", ">= 0.001"),
                                          ("quad_plant:inertia_x=1e-300", ">= 1e-09")])
def test_a_physically_absurd_vehicle_is_refused_before_anything_starts(tmp_path, param, bound):
    """mass 1e-300 once ended finished at 1.2e299 m; inertia_x 1e-300 crashed the plant."""
    out = tmp_path / "run"
    result = run_cli("none", "pid", "-p", param, "--out", str(out), timeout=60)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert param.split(":")[1].split("=")[0] in line and bound in line
    assert not out.exists()


def test_an_out_where_nothing_can_be_made_is_one_line_exit_2():
    """/sys passes access() for root, and mkdir there failed with a traceback."""
    result = run_cli("none", "pid", "--out", "/sys/quadsil-run", timeout=60)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith("error: output folder /sys/quadsil-run cannot be created")


def test_a_law_that_raises_mid_run_is_named_with_its_time(tmp_path):
    # A KeyboardInterrupt out of compute ended the controller with exit code 0, and the run
    # said "controller exited with code 0:     raise KeyboardInterrupt" (issue 25).
    out = tmp_path / "run"
    law = "tests.plugin_laws:LateInterruptingLaw"
    result = run_cli("none", law, "--duration", "1", "--out", str(out), timeout=120)
    assert result.returncode == 1
    [line] = result.stderr.strip().splitlines()
    assert (f"controller exited with code 1: law {law!r}: compute at t = 0.500 s raised "
            f"KeyboardInterrupt") in line, line
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "t = 0.500 s" in manifest["failure"]
    assert not processes_mentioning(str(out))


def test_a_controller_stopped_after_its_last_command_leaves_the_run_finished(tmp_path):
    # It turned a complete run into "failed: controller exited with code 0" (issue 25).
    out = tmp_path / "run"
    result = run_cli("none", "tests.plugin_laws:StoppingLaw", "--duration", "1", "--no-metrics",
                     "--out", str(out), timeout=120)
    assert result.returncode == 0, result.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "finished"
    assert manifest["message_counts"][topics.WRENCH_COMMAND] == 101
    # Its exit is noted where it was seen before the recorder closed the bag, which is a
    # race (CI at 6cc1336 saw it later; then the orchestrator stops it, as any node); the
    # note itself: test_scenario.py. What is noted and what is printed agree.
    noted = manifest.get("exited_after_end", [])
    assert noted in ([], ["controller exited with code 0"])
    printed = "note: controller exited with code 0 after the plant's end" in result.stdout
    assert printed == bool(noted)
    assert not processes_mentioning(str(out))


def _running(pid: int) -> bool:
    """Alive and not a zombie (an exited orphan waits for init to reap it)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False


def test_a_process_a_law_leaves_behind_mid_run_is_killed_and_named(tmp_path):
    # A fork in compute at t = 0.5 s, in a session of its own, outlived the run (issue 25).
    out, pid_file = tmp_path / "run", tmp_path / "sleeper.pid"
    result = run_cli("none", "tests.plugin_laws:LateForkingLaw", "--duration", "1",
                     "-p", f"controller:forking.pid_file={pid_file}", "--no-metrics",
                     "--out", str(out), timeout=120)
    assert result.returncode == 0, result.stderr
    sleeper = int(pid_file.read_text())
    assert not _running(sleeper)
    manifest = json.loads((out / "manifest.json").read_text())
    [line] = manifest["strays_killed"]
    assert f"--params-file {out}/params.yaml" in line
    assert "note: killed a process the run's nodes left behind" in result.stdout
