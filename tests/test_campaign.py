"""Monte Carlo campaigns: backends agree, reruns resume, statistics match the bags."""

import csv
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers.cli import QUICK_DRAIN_PARAM, REPO, run_python
from helpers.processes import processes_mentioning
from run_analysis.reader import load_run
from run_analysis.statistics import build_statistics_report
import quadsil
from quadsil.campaigns import backends
from quadsil.campaigns import driver as campaign
from quadsil.campaigns import campaign_spec

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI

SMALL = REPO / "scenarios" / "campaigns" / "small.yaml"


def run_campaign_cli(*args, timeout=900):
    return run_python(str(REPO / "run_campaign.py"), *map(str, args), cwd=REPO, timeout=timeout)


def statistics(out: Path) -> list[dict]:
    with open(out / "report" / "statistics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:  # the worst run's folder differs by campaign root only
        row["worst_overshoot_run"] = Path(row["worst_overshoot_run"]).name
    return rows


# small.yaml's axes, duration and steps with 2 of its 3 seeds: n = 2 per cell gives every
# statistic still (a spread, a t interval), in 16 runs instead of 24 (8 fewer graph runs
# and 8 fewer simulated ones, about 16 CPU-s of the suite's 350).
SEEDS = 2
RUNS = 2 * 2 * 2 * SEEDS   # controllers x noises x scales x seeds


@pytest.fixture(scope="module")
def small_spec(tmp_path_factory) -> Path:
    text = SMALL.read_text()
    assert "\nseeds: 3\n" in text
    spec = tmp_path_factory.mktemp("spec") / "small.yaml"
    spec.write_text(text.replace("\nseeds: 3\n", f"\nseeds: {SEEDS}\n"))
    return spec


@pytest.fixture(scope="module")
def local_campaign(small_spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign") / "local"
    result = run_campaign_cli(small_spec, "--out", out, "--jobs", "2")
    assert result.returncode == 0, result.stderr + result.stdout
    assert (f"{RUNS} to run" in result.stdout and f"[{RUNS}/{RUNS}]" in result.stdout
            and "ETA" in result.stdout)
    return out


# The Dask back-end's cases: small.yaml's axes at one point each but scale and seed, so
# that the statistics still have n = 2 per cell and two scales (24 runs each took 90 to
# 110 s of the suite's time on Dask; these 4 take a fifth of it).
DASK_SPEC = ("controllers: [backstepping]\nnoises: [brown]\nscales: [0.5, 2.0]\n"
             "injections: [actuator]\nseeds: 2\nduration: 6.0\nband: 5.0\n"
             "params: [\"quad_plant:reference_times=[0.0,1.0]\"]\n")
DASK_RUNS = [f"backstepping_brown_x{scale}_actuator_seed{seed}"
             for scale in ("0.5", "2") for seed in (0, 1)]


@pytest.fixture(scope="module")
def dask_case(local_campaign, tmp_path_factory):
    """The spec the Dask tests run, and its statistics from the local pool: the same four
    runs of local_campaign (same scenario and seed, so the same bags), not run again."""
    root = tmp_path_factory.mktemp("dask_case")
    spec = root / "four.yaml"
    spec.write_text(DASK_SPEC)
    for name in DASK_RUNS:
        shutil.copytree(local_campaign / "runs" / name, root / "local" / "runs" / name)
    build_statistics_report(root / "local", band=campaign_spec.load_spec(spec).band)
    return spec, statistics(root / "local")


def recorder_run_dir(run_dir: Path) -> str:
    """Where the run was written: the recorder's run_dir parameter in its params.yaml."""
    import yaml
    params = yaml.safe_load((run_dir / "params.yaml").read_text())
    return params["metrics_recorder"]["ros__parameters"]["run_dir"]


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """Two local workers on loopback, shared by the Dask tests, and the folder they work in.
    The one test that kills a worker comes after the others in this file."""
    from dask.distributed import LocalCluster
    workers = tmp_path_factory.mktemp("dask_workers")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, local_directory=str(workers)) as cluster:
        yield cluster.scheduler_address, workers


def test_dask_workers_without_a_shared_disk_return_their_run_folders(dask_case, dask_cluster,
                                                                      tmp_path):
    spec, local_statistics = dask_case
    scheduler, workers = dask_cluster
    out = tmp_path / "dask"
    result = run_campaign_cli(spec, "--out", out, "--scheduler", scheduler)
    assert result.returncode == 0, result.stderr + result.stdout
    assert "4 to run on 2 at once" in result.stdout
    assert statistics(out) == local_statistics
    runs = sorted((out / "runs").iterdir())
    assert len(runs) == 4 and not [r for r in runs if r.name.startswith(".incoming")]
    for run_dir in runs:   # each was written in a worker's own folder, then sent back whole
        written = recorder_run_dir(run_dir)
        assert written.startswith(str(workers)) and written.endswith("/" + run_dir.name)
        assert (run_dir / "bag" / "metadata.yaml").is_file()
    assert not list(workers.rglob("quadsil-run-*"))   # and removed there
    assert not processes_mentioning(str(out)) and not processes_mentioning(str(workers))


def test_dask_with_a_shared_out_writes_the_runs_there(dask_case, dask_cluster, tmp_path):
    spec, local_statistics = dask_case
    scheduler, _ = dask_cluster
    out = tmp_path / "shared"
    result = run_campaign_cli(spec, "--out", out, "--scheduler", scheduler, "--shared-out")
    # The same cluster computes the runs in its workers with --engine simulate, and
    # returns their folders (arrays, no bag).
    simulated = run_campaign_cli(spec, "--out", tmp_path / "simulated", "--scheduler",
                                 scheduler, "--engine", "simulate")
    assert result.returncode == 0, result.stderr + result.stdout
    assert statistics(out) == local_statistics
    assert simulated.returncode == 0, simulated.stderr + simulated.stdout
    assert_engines_agree(local_statistics, statistics(tmp_path / "simulated"))
    assert not list((tmp_path / "simulated" / "runs").glob("*/bag"))
    # And as one batch per task (--engine batch): the same statistics as simulate's.
    batched = run_campaign_cli(spec, "--out", tmp_path / "batched", "--scheduler", scheduler,
                               "--engine", "batch")
    assert batched.returncode == 0, batched.stderr + batched.stdout
    assert "[4/4] a batch of 2 runs" in batched.stdout
    assert_same_numbers(statistics(tmp_path / "simulated"), statistics(tmp_path / "batched"),
                        "simulate", "batch")
    run_dir = next((out / "runs").iterdir())
    assert recorder_run_dir(run_dir) == str(run_dir)


@pytest.mark.parametrize("engine", ["simulate", "batch"])
def test_a_law_that_sleeps_on_a_dask_worker_fails_its_run_after_lockstep_timeout(
        dask_cluster, tmp_path, engine):
    """A worker computes its tasks in a thread, where no alarm can be armed: the campaign
    hung until SIGINT. The run is failed after lockstep_timeout, as on the local pool,
    and the other law's run of the task is unharmed."""
    scheduler, workers = dask_cluster
    spec = {"controllers": ["tests.plugin_laws:LateSleepingLaw", "backstepping"],
            "noises": ["none"], "scales": [1.0], "injections": ["actuator"], "seeds": 1,
            "duration": 1.0, "params": ["quad_plant:lockstep_timeout=1.0"]}
    table = quadsil.campaign(spec, out=tmp_path / engine, scheduler=scheduler, engine=engine,
                             progress=lambda line: None)
    manifests = {run.name.split("_none")[0]: json.loads((run / "manifest.json").read_text())
                 for run in (tmp_path / engine / "runs").iterdir()}
    sleeper = manifests["tests.plugin_laws:LateSleepingLaw"]
    assert sleeper["status"] == "failed" and sleeper["error"].endswith(
        "LawTimeout: compute gave no command within 1 s (the plant's lockstep_timeout, as "
        "the graph waits) for t = 0.500 s")
    assert manifests["backstepping"]["status"] == "finished" and table.failed == 1
    assert not processes_mentioning(str(tmp_path)) and not processes_mentioning(str(workers))


def ancestors(pid: int) -> list[int]:
    chain = []
    while pid > 1:
        try:
            pid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            break
        chain.append(pid)
    return chain


def test_a_worker_killed_mid_run_is_retried_and_the_campaign_completes(dask_cluster, tmp_path):
    # The shared cluster, after the tests that kill none of its workers: its nanny starts
    # the killed one again (a cluster of its own took 3 to 4 CPU-s to start and stop).
    from dask.distributed import Client
    scheduler, workers_dir = dask_cluster
    spec = tmp_path / "four.yaml"
    spec.write_text("controllers: [backstepping]\nnoises: [white]\nscales: [1.0]\n"
                    "injections: [actuator]\nseeds: 4\nduration: 3.0\n")  # killed at its start
    out = tmp_path / "four"
    with Client(scheduler) as client:
        workers = set(client.run(os.getpid).values())
    proc = subprocess.Popen([sys.executable, str(REPO / "run_campaign.py"), str(spec),
                             "--out", str(out), "--scheduler", scheduler],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    victim = None
    deadline = time.monotonic() + 120
    while victim is None and time.monotonic() < deadline and proc.poll() is None:
        for run_pid in processes_running("quadsil.campaigns.task"):
            owners = workers.intersection(ancestors(run_pid))
            if owners:
                victim = owners.pop()
                break
        else:
            time.sleep(0.05)  # polling for the first run to start, not a synchronisation
    assert victim is not None, "no run started on a worker"
    os.kill(victim, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr + stdout
    assert "[4/4]" in stdout and "failed 0" in stdout.splitlines()[-2]
    assert len([d for d in (out / "runs").iterdir() if campaign.is_done(d)]) == 4
    assert not processes_mentioning(str(out)) and not processes_mentioning(str(workers_dir))


def processes_running(module: str) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if module in (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode():
                    pids.append(int(entry.name))
            except OSError:
                pass
    return pids


def test_each_run_carries_its_campaign_coordinates_in_its_manifest(local_campaign):
    runs = sorted((local_campaign / "runs").iterdir())
    assert len(runs) == RUNS
    for run_dir in runs:
        m = json.loads((run_dir / "manifest.json").read_text())
        tags = m["tags"]
        assert run_dir.name == (f"{m['controller']}_{m['noise']}_x{tags['scale']:g}_"
                                f"{tags['injection']}_seed{m['seed']}")


def test_rerunning_a_finished_campaign_runs_nothing(small_spec, local_campaign):
    result = run_campaign_cli(small_spec, "--out", local_campaign)
    assert result.returncode == 0
    assert f"{RUNS} already finished" in result.stdout and "0 to run" in result.stdout
    assert "[1/" not in result.stdout


@pytest.mark.parametrize("sig, to_group", [(signal.SIGINT, True), (signal.SIGTERM, False)])
def test_a_campaign_killed_halfway_completes_only_the_missing_runs(tmp_path, sig, to_group):
    spec = tmp_path / "three.yaml"
    spec.write_text("controllers: [backstepping]\nnoises: [white]\nscales: [1.0]\n"
                    "injections: [actuator]\nseeds: 3\nduration: 2.0\n")
    out = tmp_path / "three"
    proc = subprocess.Popen([sys.executable, str(REPO / "run_campaign.py"), str(spec),
                             "--out", str(out), "--jobs", "1"], cwd=REPO, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    for line in proc.stdout:
        if line.startswith("[1/3]"):
            break
    if to_group:
        os.killpg(proc.pid, sig)  # Ctrl-C, as a terminal sends it
    else:
        proc.send_signal(sig)  # kill PID
    _, err = proc.communicate(timeout=120)
    # Once a Ctrl-C raised inside fork's at-fork hooks, where Python drops exceptions,
    # and the campaign ran on to the end; SIGTERM ended it without stopping its runs.
    assert proc.returncode == 130 and "interrupted; rerun the same command" in err, err
    assert not processes_mentioning(str(out))
    runs = list((out / "runs").iterdir())
    assert all((d / "manifest.json").is_file() for d in runs)  # none left half-written
    finished = [d for d in runs if campaign.is_done(d)]
    assert 1 <= len(finished) < 3
    mtimes = {d.name: (d / "manifest.json").stat().st_mtime_ns for d in finished}
    result = run_campaign_cli(spec, "--out", out)
    assert result.returncode == 0, result.stderr
    assert f"{len(finished)} already finished" in result.stdout
    assert f"{3 - len(finished)} to run" in result.stdout
    assert all(campaign.is_done(d) for d in (out / "runs").iterdir())
    assert {d.name: (out / "runs" / d.name / "manifest.json").stat().st_mtime_ns
            for d in finished} == mtimes


def test_statistics_match_a_direct_recomputation_from_the_bags(local_campaign):
    from scipy import stats  # here: 3 s to import, for every selection that collects this file
    rows = {(r["controller"], r["noise"], r["scale"], r["axis"]): r
            for r in csv.DictReader(open(local_campaign / "report" / "statistics.csv"))}
    for controller, noise, scale in (("pid", "brown", "2"), ("backstepping", "white", "0.5")):
        overshoots = []
        for seed in range(SEEDS):
            run = load_run(local_campaign / "runs" / f"{controller}_{noise}_x{scale}_actuator_seed{seed}")
            y, ref = run.euler[:, 0], run.reference[:, 0]  # roll
            k = int(np.flatnonzero(np.diff(ref))[0]) + 1
            size = ref[k] - y[k]
            overshoots.append(max(0.0, (np.max(y[k:]) - ref[k]) / size) * 100)
        row = rows[(controller, noise, scale, "roll")]
        assert float(row["overshoot_mean"]) == pytest.approx(np.mean(overshoots), rel=1e-5)
        ci = stats.t.ppf(0.975, SEEDS - 1) * np.std(overshoots, ddof=1) / math.sqrt(SEEDS)
        assert float(row["overshoot_ci95"]) == pytest.approx(ci, rel=1e-5)
        assert row["runs"] == str(SEEDS)


def test_the_simulate_engine_gives_the_graph_s_statistics(small_spec, local_campaign, tmp_path):
    # The same runs computed in-process (--engine simulate): every statistic equal to
    # the graph's to the arrays' 1e-9 (a quaternion on the wire), the engine named.
    import quadsil
    quadsil.campaign(small_spec, out=tmp_path / "simulated", jobs=2, engine="simulate")
    graph, simulated = statistics(local_campaign), statistics(tmp_path / "simulated")
    assert len(graph) == len(simulated) == 32
    assert_engines_agree(graph, simulated)


def assert_engines_agree(graph: list[dict], simulated: list[dict]) -> None:
    """statistics.csv of the graph and of simulate: every number to a relative 1e-6, the
    rest equal, each engine named."""
    assert len(graph) == len(simulated)
    assert {r["engine"] for r in graph} == {"graph"} and {r["engine"] for r in simulated} == {"simulate"}
    for ours, theirs in zip(graph, simulated):
        for key, value in ours.items():
            if key.endswith(("_mean", "_std", "_ci95")) and value:
                assert float(theirs[key]) == pytest.approx(float(value), rel=1e-6, abs=1e-8), key
            elif key != "engine":  # the rest as text: n, fractions, the worst run, '' for none
                assert theirs[key] == value, key


def assert_same_numbers(ours: list[dict], theirs: list[dict], engine: str, other: str,
                        rel: float = 1e-9) -> None:
    """Two engines' statistics.csv: every number to rel, the rest equal, each engine named."""
    assert len(ours) == len(theirs) > 0
    assert {r["engine"] for r in ours} == {engine} and {r["engine"] for r in theirs} == {other}
    for mine, yours in zip(ours, theirs):
        for key, value in mine.items():
            if key.endswith(("_mean", "_std", "_ci95")) and value:
                assert float(yours[key]) == pytest.approx(float(value), rel=rel, abs=1e-12), key
            elif key != "engine":
                assert yours[key] == value, key


def test_the_batch_engine_gives_simulate_s_statistics_of_small_yaml(tmp_path):
    import quadsil
    quadsil.campaign(SMALL, out=tmp_path / "simulated", jobs=2, engine="simulate")
    result = run_campaign_cli(SMALL, "--out", tmp_path / "batched", "--jobs", "2",
                              "--engine", "batch")
    assert result.returncode == 0, result.stderr + result.stdout
    lines = result.stdout.splitlines()
    assert lines[0].startswith("24 runs:") and "24 to run on 2 at once" in lines[0]
    assert re.fullmatch(r"\[12/24\] a batch of 12 runs in [\d.]+ s, [\d.]+ runs/s; running 2, "
                        r"failed 0, diverged 0, ETA \d+ s", lines[1]), lines[1]
    assert lines[2].startswith("[24/24] a batch of 12 runs")
    assert_same_numbers(statistics(tmp_path / "simulated"), statistics(tmp_path / "batched"),
                        "simulate", "batch")


def test_the_small_campaign_is_long_enough_for_backstepping_to_settle(local_campaign):
    rows = list(csv.DictReader(open(local_campaign / "report" / "statistics.csv")))
    mild = [r for r in rows if (r["controller"], r["scale"]) == ("backstepping", "0.5")]
    assert len(mild) == 8   # 2 colors x 4 axes
    settled = {(r["noise"], r["axis"]): float(r["settled_fraction"]) for r in mild}
    assert settled[("white", "altitude")] == settled[("brown", "altitude")] == 1.0, settled
    assert sum(settled.values()) / len(settled) >= 0.9, settled  # brown may drift in yaw


def test_statistics_md_links_open_the_worst_runs_and_every_cell_has_its_n(local_campaign):
    report = local_campaign / "report"
    text = (report / "statistics.md").read_text()
    links = re.findall(r"\[bag\]\(([^)]+)\)", text)
    assert len(links) == 2 * 2 * 2 * 4   # controllers x colors x scales x axes
    assert all((report / link / "metadata.yaml").exists() for link in links)
    rows = [line for line in text.splitlines() if line.startswith("| roll ")]
    # rise, overshoot, settling, steady-state error and the whole run's RMS error
    assert rows and all(line.count("(n=") == 5 for line in rows)
    claim = text[text.index("## The paper's claim over the seeds"):]
    assert claim.count("| brown | ") == claim.count("| white | ") == 2   # a table per scale
    svg = (report / "robustness_actuator.svg").read_text()
    assert "mean ± 95 % CI over seeds" in svg and "fraction of runs settled" in svg


def test_bad_campaign_spec_is_one_line_and_runs_nothing(tmp_path):
    spec = tmp_path / "bad.yaml"
    spec.write_text("controllers: [pidd]\nnoises: [white]\nscales: [1.0]\n"
                    "injections: [actuator]\nseeds: 2\n")
    result = run_campaign_cli(spec, "--out", tmp_path / "x", timeout=60)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert "did you mean 'pid'?" in line
    assert not (tmp_path / "x").exists()


GOOD = {"controllers": "[pid]", "noises": "[white]", "scales": "[1.0]",
        "injections": "[actuator]", "seeds": "1", "duration": "1.0"}


@pytest.mark.parametrize("key, value, culprit", [
    # Each gave a traceback or a campaign of failing runs before issue 16.
    ("band", "abc", "band 'abc'"),
    ("scales", '["a"]', "scales: expected a non-empty list of finite numbers"),
    ("scales", "[.nan]", "scales: expected a non-empty list of finite numbers"),
    ("duration", "1.005", "not a multiple"),
    ("duration", ".nan", "duration: expected a number > 0"),
    ("seeds", "-1", "seeds: expected a count >= 1"),
    ("seeds", "true", "seeds: expected a non-empty list"),
    ("seeds", "[1, 1]", "seeds: 1 given twice"),
    ("controllers", "[pid, pid]", "controllers: pid given twice"),
    ("params", '["quad_plant:mass=abc"]', "mass: expected a number"),
    ("params", "oops", "params: expected a list of NODE:NAME=VALUE"),
    # these ran seed 7 for every seed, labelled 0 and 1 (issue 25)
    ("params", '["/**:seed=7"]', "params: /**:seed names the run; give it as --seed"),
    ("sweep", '{"/**:seed": [7, 8]}', "sweep: /**:seed names the run"),
])
def test_every_bad_spec_value_is_one_line_exit_2_and_runs_nothing(tmp_path, key, value, culprit):
    spec = tmp_path / "bad.yaml"
    spec.write_text("".join(f"{k}: {value if k == key else v}\n"
                            for k, v in {**GOOD, key: value}.items()))
    result = run_campaign_cli(spec, "--out", tmp_path / "x", timeout=60)
    assert result.returncode == 2, result.stderr
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"error: {spec}") and culprit in line, line
    assert not (tmp_path / "x").exists()


def test_a_spec_read_as_yaml_1_2_and_an_out_that_is_a_file(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("".join(f"{k}: {v}\n" for k, v in {**GOOD, "scales": "[1e2]"}.items()))
    assert campaign_spec.load_spec(spec).scales == [100.0]  # PyYAML alone read 1e2 as a string
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    result = run_campaign_cli(spec, "--out", blocker, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip() == f"error: --out {blocker}: exists and is not a folder; choose another"
    folder = tmp_path / "spec_dir"
    folder.mkdir()
    result = run_campaign_cli(folder, timeout=60)
    assert result.returncode == 2 and "is a folder; expected a campaign file" in result.stderr


def test_a_campaign_whose_runs_all_fail_says_so_in_one_line(tmp_path):
    spec = tmp_path / "failing.yaml"
    spec.write_text("controllers: [tests.nan_law:NaNLaw]\nnoises: [white]\nscales: [1]\n"
                    "injections: [actuator]\nseeds: 1\nduration: 1.0\n"
                    f"params: ['quad_plant:lockstep_timeout=1', '{QUICK_DRAIN_PARAM}']\n")
    result = run_campaign_cli(spec, "--out", tmp_path / "out", "--jobs", "1", timeout=120)
    assert result.returncode == 1
    assert result.stderr == ""                      # no traceback, no warning
    assert "[1/1]" in result.stdout and "failed 1" in result.stdout
    assert "report: " in result.stdout              # the report says what failed
    [row] = [r for r in statistics(tmp_path / "out") if r["axis"] == "roll"]
    assert (row["runs"], row["failed_fraction"], row["overshoot_n"]) == ("1", "1", "0")


def test_a_bad_sweep_exits_2_naming_the_key_before_any_run(tmp_path):
    spec = tmp_path / "sweep.yaml"
    spec.write_text("controllers: [pid]\nnoises: [white]\nscales: [1.0]\n"
                    "injections: [actuator]\nseeds: 1\nduration: 1.0\n"
                    "sweep:\n  quad_plant:mass: [0.5, 2000.0]\n")
    result = run_campaign_cli(spec, "--out", tmp_path / "x", timeout=60)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"error: {spec}: sweep: quad_plant: mass: expected a number >= 0.001")
    assert not (tmp_path / "x").exists()


def test_a_scheduler_nobody_answers_is_one_line_within_its_timeout(tmp_path):
    """tcp://127.0.0.1:1 gave an OSError traceback after Dask's 30 s (issue 25)."""
    spec = tmp_path / "one.yaml"
    spec.write_text("controllers: [pid]\nnoises: [white]\nscales: [1.0]\n"
                    "injections: [actuator]\nseeds: 1\nduration: 1.0\n")
    began = time.monotonic()
    result = run_campaign_cli(spec, "--out", tmp_path / "x", "--scheduler", "tcp://127.0.0.1:1",
                              "--scheduler-timeout", "1.5", timeout=120)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line == ("error: scheduler tcp://127.0.0.1:1: no Dask scheduler answered within "
                    "1.5 s (OSError)")
    assert time.monotonic() - began < backends.SCHEDULER_TIMEOUT   # not the default's wait
    assert not (tmp_path / "x" / "runs").exists()


@pytest.mark.parametrize("args, says", [
    (("--scheduler", "tcp://127.0.0.1:1", "--scheduler-timeout", "0"),
     "error: --scheduler-timeout 0: expected a number > 0 and at most 86400 s (a day)"),
    (("--scheduler", "tcp://127.0.0.1:1", "--scheduler-timeout", "nan"),
     "error: --scheduler-timeout nan: expected a number > 0 and at most 86400 s (a day)"),
    (("--scheduler-timeout", "5"), "error: --scheduler-timeout: only with --scheduler")])
def test_a_bad_scheduler_timeout_is_one_line_exit_2(tmp_path, args, says):
    result = run_campaign_cli(SMALL, "--out", tmp_path / "x", *args)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [says]
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("out, says", [
    ("/sys/quadsil-campaign", "output folder /sys/quadsil-campaign cannot be created in /sys"),
    ("/proc", "output folder /proc cannot be written in"),
])
def test_a_campaign_out_where_nothing_can_be_written_is_one_line_exit_2(out, says):
    """A read-only file system (/sys and /proc pass access() for root) gave an OSError
    traceback once the campaign began (issue 25)."""
    result = run_campaign_cli(REPO / "scenarios" / "campaigns" / "small.yaml",
                              "--out", out, timeout=120)
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"error: {says}"), line
