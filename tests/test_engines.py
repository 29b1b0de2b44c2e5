"""A campaign's engine: simulate's runs are quadsil.simulate's, its statistics say so, and
no folder or report mixes engines (issue 26). The graph's side is in test_campaign.py."""

import json
import shutil
import subprocess
import sys
from dataclasses import astuple
from pathlib import Path

import numpy as np
import pytest

import quadsil
from helpers.cli import REPO
from quad_contract.runfolder import SIGNALS_FILE
from quadsil.campaigns import campaign_spec
from quadsil.scenario.files import ScenarioError
from run_analysis.report import build_report
from run_analysis.statistics import build_statistics_report

SPEC = {"controllers": ["backstepping"], "noises": ["brown"], "scales": [1.0],
        "injections": ["actuator"], "seeds": 2, "duration": 2.0, "band": 5.0,
        "params": ["quad_plant:reference_times=[0.0,0.5]"]}


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("engines") / "simulated"
    lines = []
    table = quadsil.campaign(SPEC, out=out, jobs=2, engine="simulate", progress=lines.append)
    return out, table, lines


def test_a_simulated_run_is_quadsil_simulate_s_run_stored(simulated):
    out, table, _ = simulated
    run_dir = out / "runs" / "backstepping_brown_x1_actuator_seed1"
    assert (run_dir / SIGNALS_FILE).is_file() and not (run_dir / "bag").exists()
    stored = quadsil.load(run_dir)
    direct = quadsil.simulate("brown", "backstepping", duration=2.0, seed=1,
                              params=["quad_plant:reference_times=[0.0,0.5]"])
    assert stored.manifest["engine"] == "simulate" and stored.status == "finished"
    assert 0 < stored.wall_time < 60 and stored.stepping_time is None
    assert stored.manifest["tags"] == {"scale": 1.0, "injection": "actuator"}
    for name in ("t", "euler", "position", "command", "noise", "applied", "rotor_speeds"):
        np.testing.assert_array_equal(getattr(stored, name), getattr(direct, name))
    np.testing.assert_equal([astuple(m) for m in stored.metrics(5.0)],  # NaN equals NaN
                            [astuple(m) for m in direct.metrics(5.0)])


def test_simulated_statistics_name_their_engine_and_come_from_every_seed(simulated):
    out, table, lines = simulated
    assert {row["engine"] for row in table} == {"simulate"} and len(table) == 4
    assert all(row["runs"] == 2 for row in table)
    text = table.report.read_text()
    assert "Engine: simulate" in text and "[run](../runs/backstepping_brown" in text
    assert "[bag]" not in text
    assert lines[-1].startswith("[2/2]") and "failed 0, diverged 0" in lines[-1]
    frame = table.runs_frame(5.0)
    assert set(frame["engine"]) == {"simulate"} and len(frame) == 8  # 2 seeds x 4 axes


def test_a_rerun_of_a_simulated_campaign_runs_nothing(simulated):
    out, _, _ = simulated
    lines = []
    quadsil.campaign(SPEC, out=out, jobs=2, engine="simulate", progress=lines.append)
    assert lines[0].startswith("2 runs: 2 already finished") and "0 to run" in lines[0]


def test_a_folder_of_one_engine_refuses_the_other_before_anything_runs(simulated, tmp_path):
    out, _, _ = simulated
    before = sorted(p.name for p in (out / "runs").iterdir())
    with pytest.raises(ScenarioError, match=r"holds runs 2 of engine simulate; a campaign "
                                            r"folder holds one engine's runs"):
        quadsil.campaign(SPEC, out=out, jobs=1)  # the graph's
    assert sorted(p.name for p in (out / "runs").iterdir()) == before


def test_a_report_refuses_a_mix_of_engines(simulated, tmp_path):
    out, _, _ = simulated
    mixed = tmp_path / "mixed"
    shutil.copytree(out / "runs", mixed / "runs")
    manifest = mixed / "runs" / "backstepping_brown_x1_actuator_seed0" / "manifest.json"
    manifest.write_text(json.dumps({**json.loads(manifest.read_text()), "engine": "graph"}))
    for build in (build_statistics_report, build_report):
        with pytest.raises(ValueError, match=r"holds runs 1 of engine graph, 1 of engine "
                                             r"simulate; a report is of one engine's runs"):
            build(mixed, band=0.05)
        assert not (mixed / "report").exists()


@pytest.mark.parametrize("change, culprit", [
    ({"injections": ["sensor"]}, "injection 'sensor': simulate adds noise to the command only"),
    ({"controllers": ["px4"]}, "px4 waits for a controller from outside each run"),
    ({"controllers": ["betaflight"]}, "controller 'betaflight' joins a graph of processes"),
])
def test_what_only_the_graph_runs_is_refused_for_simulate_before_any_run(change, culprit):
    with pytest.raises(ScenarioError, match=culprit):
        campaign_spec.load_spec({**SPEC, **change}, engine="simulate")


@pytest.mark.parametrize("key", ["quad_plant:clock_mode", "quad_plant:real_time_factor"])
def test_a_clock_key_is_refused_without_naming_an_argument_simulate_does_not_take(key):
    # It said "give it as --clock (clock= in Python)": simulate takes no clock= (issue 42).
    value = "stepped" if key.endswith("clock_mode") else 2.0
    with pytest.raises(ScenarioError) as refused:
        quadsil.simulate("none", "pid", duration=0.1, params={key: value})
    line = str(refused.value)
    assert f"{key} names the run" in line and "in quadsil.run" in line and "\n" not in line
    assert line.endswith("; simulate and campaigns run in lockstep only)"), line
    with pytest.raises(ScenarioError, match="simulate and campaigns run in lockstep only"):
        campaign_spec.load_spec({**SPEC, "params": [f"{key}={value}"]}, engine="simulate")


def test_an_unknown_engine_is_one_line_naming_the_choices(tmp_path):
    with pytest.raises(ScenarioError, match=r"^engine='warp': expected one of graph, simulate, batch$"):
        quadsil.campaign(SPEC, out=tmp_path / "x", engine="warp")
    assert not (tmp_path / "x").exists()


def test_a_simulated_law_that_raises_fails_its_run_and_says_why(tmp_path):
    spec = {**SPEC, "controllers": ["tests.plugin_laws:LateRaisingLaw"], "noises": ["none"],
            "seeds": 1}
    lines = []
    table = quadsil.campaign(spec, out=tmp_path / "out", jobs=1, engine="simulate",
                             progress=lines.append)
    assert table.failed == 1 and {row["failed_fraction"] for row in table} == {1.0}
    [run_dir] = (tmp_path / "out" / "runs").iterdir()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "ZeroDivisionError" in manifest["error"]
    assert "failed (error: tests.plugin_laws:LateRaisingLaw: ZeroDivisionError" in lines[-1]


@pytest.mark.graph  # the CLI
def test_the_cli_takes_engine_and_refuses_an_unknown_one_in_one_line(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(json.dumps(SPEC))
    bad = subprocess.run([sys.executable, str(REPO / "run_campaign.py"), str(spec), "--engine",
                          "warp", "--out", str(tmp_path / "x")], capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert ("--engine: invalid choice: 'warp' (choose from 'graph', 'simulate', 'batch')"
            in bad.stderr)
    for engine in ("simulate", "batch"):
        good = subprocess.run([sys.executable, str(REPO / "run_campaign.py"), str(spec),
                               "--engine", engine, "--out", str(tmp_path / engine)],
                              capture_output=True, text=True)
        assert good.returncode == 0, good.stderr
        report = (tmp_path / engine / "report" / "statistics.md").read_text()
        assert f"Engine: {engine}" in report


def test_the_paper_report_of_simulated_seeds_names_its_engine_and_draws_each_seed(
        simulated, tmp_path, monkeypatch):
    from run_analysis import figures

    out, _, _ = simulated
    shutil.copytree(out / "runs", tmp_path / "runs")
    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    text = build_report(tmp_path, band=0.05).read_text()  # one noise: drawn in this process
    assert "Runs: 2 below" in text and "Engine: simulate" in text
    [fig] = drawn
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "backstepping, mean of 2 seeds" in labels and "backstepping, each seed" in labels
    caption = fig.texts[0].get_text()
    assert "seeds 0, 1: each faint, their range shaded, their mean bold" in caption
    assert "the tables average each seed's metrics" in caption   # why the curve differs


def test_info_and_metrics_read_a_simulated_run(simulated, capsys):
    from run_analysis.cli import main as analysis_main

    out, _, _ = simulated
    run_dir = out / "runs" / "backstepping_brown_x1_actuator_seed0"
    assert analysis_main(["info", str(run_dir)]) == 0
    text = capsys.readouterr().out
    assert "engine simulate: computed in one process, no bag" in text and "201 control steps" in text
    assert analysis_main(["metrics", str(run_dir), "--band", "5"]) == 0
    assert "roll" in capsys.readouterr().out


def test_run_data_s_arrays_are_the_one_list_every_reader_and_writer_uses():
    """columns.ARRAYS is written by hand (reader imports columns, not the reverse): it
    must stay RunData's arrays, or signals.npz and Run would miss one."""
    from dataclasses import fields

    from run_analysis.columns import ARRAYS
    from run_analysis.reader import RunData

    assert ARRAYS == tuple(f.name for f in fields(RunData) if f.name != "manifest")


def test_a_batch_campaign_says_which_laws_it_asks_run_by_run_and_fails_only_their_runs(tmp_path):
    spec = {**SPEC, "controllers": ["examples.pd_law:PDLaw", "tests.plugin_laws:LateRaisingLaw",
                                    "backstepping"], "noises": ["none"], "seeds": 1}
    lines = []
    table = quadsil.campaign(spec, out=tmp_path / "out", jobs=1, engine="batch",
                             progress=lines.append)
    assert [line for line in lines if "no BATCHED" in line] == [
        f"law {law} has no BATCHED = True: the batch engine asks it run by run, as fast as "
        f"simulate (quad_controllers.base.ControlLaw)"
        for law in ("examples.pd_law:PDLaw", "tests.plugin_laws:LateRaisingLaw")]
    assert table.failed == 1
    statuses = {run.name.split("_none")[0]: json.loads((run / "manifest.json").read_text())
                for run in (tmp_path / "out" / "runs").iterdir()}
    assert {name: m["status"] for name, m in statuses.items()} == {
        "examples.pd_law:PDLaw": "finished", "tests.plugin_laws:LateRaisingLaw": "failed",
        "backstepping": "finished"}
    raised = statuses["tests.plugin_laws:LateRaisingLaw"]
    assert raised["engine"] == "batch" and "ZeroDivisionError" in raised["error"]
    from quad_plant.jit import kernel_name
    assert statuses["backstepping"]["batch"]["runs"] == 3
    assert statuses["backstepping"]["batch"]["kernel"] == kernel_name()
    assert any(line.startswith("  tests.plugin_laws:LateRaisingLaw_none_x1_actuator_seed0: "
                               "failed (tests.plugin_laws:LateRaisingLaw: ZeroDivisionError")
               for line in lines), lines
    stored = quadsil.load(tmp_path / "out" / "runs" / "backstepping_none_x1_actuator_seed0")
    direct = quadsil.simulate("none", "backstepping", duration=2.0, seed=0,
                              params=["quad_plant:reference_times=[0.0,0.5]"])
    np.testing.assert_allclose(stored.euler, direct.euler, rtol=1e-9, atol=1e-12)


@pytest.mark.graph  # a fresh interpreter for the batch
def test_a_batch_longer_than_an_argument_reaches_a_fresh_interpreter(tmp_path):
    # Where this process may not fork (a thread runs), each batch starts a fresh
    # interpreter; its task went on the command line, and 225 runs exceeded the 128 KiB
    # an argument may hold (OSError: Argument list too long).
    import threading
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        table = quadsil.campaign({**SPEC, "controllers": ["pid"], "seeds": 150, "duration": 0.3},
                                 out=tmp_path / "out", jobs=1, engine="batch")
    finally:
        stop.set()
        thread.join()
    assert table.failed == 0 and len(list((tmp_path / "out" / "runs").iterdir())) == 150


# Issue 42: what a law can do to an in-process engine's run.

def in_process_campaign(tmp_path, engine, controllers, *params):
    spec = {**SPEC, "controllers": controllers, "noises": ["none"], "seeds": 1,
            "params": [*SPEC["params"], *params]}
    lines = []
    table = quadsil.campaign(spec, out=tmp_path / engine, jobs=1, engine=engine,
                             progress=lines.append)
    manifests = {run.name.split("_none")[0]: json.loads((run / "manifest.json").read_text())
                 for run in (tmp_path / engine / "runs").iterdir()}
    return table, manifests, lines


@pytest.mark.parametrize("engine", ["simulate", "batch"])
def test_a_law_that_sleeps_fails_its_run_after_lockstep_timeout(tmp_path, engine):
    # It hung the campaign until SIGINT; the graph fails it after lockstep_timeout.
    table, manifests, _ = in_process_campaign(
        tmp_path, engine, ["tests.plugin_laws:LateSleepingLaw", "backstepping"],
        "quad_plant:lockstep_timeout=1.0")
    sleeper = manifests["tests.plugin_laws:LateSleepingLaw"]
    assert sleeper["status"] == "failed" and sleeper["error"].endswith(
        "LawTimeout: compute gave no command within 1 s (the plant's lockstep_timeout, as "
        "the graph waits) for t = 0.500 s")
    assert manifests["backstepping"]["status"] == "finished" and table.failed == 1


def test_quadsil_simulate_fails_a_sleeping_law_after_lockstep_timeout():
    from quadsil.engines.watchdog import LawTimeout
    with pytest.raises(LawTimeout, match=r"within 1 s .* for t = 0.500 s$"):
        quadsil.simulate("none", "tests.plugin_laws:LateSleepingLaw", duration=1.0,
                         params={"quad_plant:lockstep_timeout": 1.0})


@pytest.mark.parametrize("engine", ["simulate", "batch"])
def test_a_law_that_forks_leaves_nothing_running_and_its_stray_is_named(tmp_path, engine):
    pid_file = tmp_path / "sleeper.pid"
    table, manifests, lines = in_process_campaign(
        tmp_path, engine, ["tests.plugin_laws:LateForkingLaw"],
        f"controller:forking.pid_file={pid_file}")
    [manifest] = manifests.values()
    assert manifest["status"] == "finished" and len(manifest["strays_killed"]) == 1
    assert not running(int(pid_file.read_text()))
    assert [line for line in lines if "note: killed a process the runs left behind" in line]


def running(pid: int) -> bool:
    """pid is a live process (a zombie is not: it waits only for init to reap it)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.parametrize("engine", ["simulate", "batch"])
@pytest.mark.parametrize("law, why", [
    ("LateCrashingLaw", "its process exited with code 3 before the run ended"),
    ("LateSegfaultingLaw", "its process was killed by SIGSEGV before the run ended")])
def test_a_law_whose_process_dies_leaves_failed_runs_that_say_why(tmp_path, engine, law, why):
    # It gave 'failed ()', no run folder, then 'no report: no runs below'.
    table, manifests, lines = in_process_campaign(
        tmp_path, engine, [f"tests.plugin_laws:{law}", "backstepping"])
    crashed = manifests[f"tests.plugin_laws:{law}"]
    assert crashed["status"] == "failed" and crashed["error"] == why
    assert crashed["engine"] == engine and crashed["tags"]["scale"] == 1.0
    # A batch is one process: its other runs died with it, and say so.
    assert manifests["backstepping"]["status"] == ("failed" if engine == "batch" else "finished")
    assert table.report.is_file() and any(why in line for line in lines)


def test_metrics_of_a_run_that_says_running_say_whether_it_died(simulated, tmp_path, capsys):
    from run_analysis.cli import main as analysis_main
    out, _, _ = simulated
    run_dir = tmp_path / "run"
    shutil.copytree(out / "runs" / "backstepping_brown_x1_actuator_seed1", run_dir)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    (run_dir / "manifest.json").write_text(json.dumps({**manifest, "status": "running"}))
    note = ("note: the run says running and died (no process holds its run lock); metrics "
            "cover only what its bag holds, not a run that ended")
    assert analysis_main(["metrics", str(run_dir)]) == 0
    assert capsys.readouterr().out.startswith(note + "\n")
    assert analysis_main(["metrics", str(run_dir), "--json"]) == 0
    printed = capsys.readouterr()
    assert printed.err == note + "\n" and json.loads(printed.out)[0]["axis"] == "roll"


def test_the_scenario_s_metrics_window_reaches_the_manifest_and_scores_the_steps():
    from quad_contract.runfolder import METRICS_WINDOW
    sim = quadsil.simulate("brown", "backstepping", duration=6.0,
                           params={"metrics_recorder:metrics_window": 2.5})
    assert sim.manifest[METRICS_WINDOW] == 2.5
    assert {m.window for m in sim.metrics()} == {2.5}
    assert {m.window for m in sim.metrics(window=1.0)} == {1.0}
    with pytest.raises(ValueError, match=r"^window= 0: expected seconds after each step"):
        sim.metrics(window=0)


def test_a_batch_campaign_sweeps_the_turbulence_and_scores_the_whole_run(tmp_path):
    """Wind robustness as a campaign: the turbulence's intensity swept, the attitude's
    RMS error over the whole run in the statistics; each run as simulate flies it."""
    spec = {**SPEC, "noises": ["none"], "seeds": 2,
            "params": ["quad_plant:drag_translational=[0.3,0.3,0.3]",
                       "quad_plant:wind_velocity=[3.0,0.0,0.0]"],
            "sweep": {"quad_plant:turbulence": ["light", "severe"]}}
    table = quadsil.campaign(spec, out=tmp_path / "out", jobs=1, engine="batch")
    assert table.failed == 0
    roll = {r["quad_plant:turbulence"]: r for r in table if r["axis"] == "roll"}
    assert roll["light"]["runs"] == roll["severe"]["runs"] == 2
    assert 0 < roll["light"]["run_rms_error_mean"] < roll["severe"]["run_rms_error_mean"]
    run = tmp_path / "out" / "runs" / ("backstepping_none_x1_actuator_"
                                       "quad_plant.turbulence=severe_seed1")
    stored = quadsil.load(run)
    assert stored.manifest["disturbances"]["turbulence"] == "severe"
    direct = quadsil.simulate("none", "backstepping", duration=2.0, seed=1,
                              params=[*spec["params"], "quad_plant:turbulence=severe"])
    np.testing.assert_allclose(stored.euler, direct.euler, rtol=1e-9, atol=1e-12)
    assert "RMS error, whole run" in (tmp_path / "out" / "report" / "statistics.md").read_text()
