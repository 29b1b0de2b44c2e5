"""The Python API (docs/api.md): the same graph as the CLI, runs as objects, one-line errors."""

import builtins
import csv
import re

import numpy as np
import pytest

import quadsil
from quadsil.api import ArgumentError
from helpers.cli import REPO, run_cli, run_python
from helpers.processes import processes_mentioning
from run_analysis.metrics import run_metrics
from run_analysis.reader import load_run, raw_messages

pytestmark = pytest.mark.graph  # starts the graph


@pytest.fixture(scope="module")
def api_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("api") / "brown"
    run = quadsil.run("brown", "backstepping", duration=2.0, seed=5, out=out)
    assert not processes_mentioning(str(out))
    return run


def test_runs_from_one_process_leave_it_free_to_fork_the_next_run_s_nodes(tmp_path):
    """The orchestrator's own participant left Fast DDS's shared-memory watchdog thread in
    the calling process, which may then not fork: every later quadsil.run of a study's loop
    started its four nodes as fresh interpreters (1.5 s more each). A script of a user's,
    run as they run it (python study.py), two runs in a row."""
    script = tmp_path / "study.py"
    script.write_text(
        "import json, sys\n"
        "import quadsil\n"
        "from quadsil.graph import forking\n"
        "seen = []\n"
        "for k in range(2):\n"
        "    lines = []\n"
        "    run = quadsil.run('none', 'pid', duration=0.2, out=f'run{k}', progress=lines.append)\n"
        "    seen.append([run.status, forking.fork_is_safe(), lines])\n"
        "print(json.dumps(seen))\n")
    result = run_python(str(script), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    import json
    seen = json.loads(result.stdout.strip().splitlines()[-1])
    assert [status for status, _, _ in seen] == ["finished", "finished"]
    assert [free for _, free, _ in seen] == [True, True]
    assert all(any(line.startswith("stepping") for line in lines) for _, _, lines in seen)
    assert not processes_mentioning(str(tmp_path))


def test_an_interrupted_run_from_python_closes_its_run_and_raises_keyboardinterrupt(tmp_path):
    """Ctrl-C in a user's script (SIGINT to it): its run, in a forked child, ends
    interrupted with its bag closed; the script gets KeyboardInterrupt, nothing is left."""
    import signal

    from helpers import forked_cli
    from helpers.processes import stop
    script = tmp_path / "long.py"
    script.write_text(
        "import signal, sys\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)   # as from a terminal\n"
        "import quadsil\n"
        "try:\n"
        "    quadsil.run('none', 'pid', duration=120, out='run', progress=print)\n"
        "except KeyboardInterrupt:\n"
        "    sys.exit('KeyboardInterrupt')\n")
    proc = forked_cli.Python(str(script), cwd=tmp_path)
    try:
        for line in proc.stdout:
            if line.startswith("stepping"):
                break
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        stop(proc)
    assert proc.returncode == 1 and err.strip().splitlines()[-1] == "KeyboardInterrupt"
    assert quadsil.load(tmp_path / "run").status == "interrupted"
    assert raw_messages(tmp_path / "run" / "bag")   # closed, readable
    assert not processes_mentioning(str(tmp_path))


def test_a_run_from_python_is_the_cli_run_payload_for_payload(api_run, tmp_path):
    result = run_cli("brown", "backstepping", "--duration", "2", "--seed", "5",
                     "--out", str(tmp_path / "cli"))
    assert result.returncode == 0, result.stderr
    assert raw_messages(api_run.run_dir / "bag") == raw_messages(tmp_path / "cli" / "bag")
    assert api_run.status == "finished" and api_run.wall_time > 0


def test_load_gives_the_same_run_with_its_arrays_and_metrics(api_run):
    run = quadsil.load(api_run.run_dir / "bag")   # the bag folder is accepted too
    data = load_run(api_run.run_dir)
    assert run.run_dir == api_run.run_dir and run.manifest["seed"] == 5
    # a loaded run has its times too, from timing.json (they were None, issue 26)
    assert run.wall_time == api_run.wall_time > run.stepping_time > 0
    assert run.t.shape == (201,) and np.array_equal(run.euler, data.euler)
    assert [m.as_dict() for m in run.metrics(band=5.0)] == [
        m.as_dict() for m in run_metrics(data, band=0.05)]
    assert repr(run).endswith("brown / backstepping, seed 5, finished)")


def test_to_csv_writes_every_column_without_pandas(api_run, tmp_path, monkeypatch):
    # pandas imported already, as in a long session (CI's order): the check for it must
    # still go through the import statement this test stands in for
    import pandas  # noqa: F401
    real_import = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas":
            raise ImportError("no pandas here")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    path = api_run.to_csv(tmp_path / "run.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(api_run.t)
    assert float(rows[-1]["z_m"]) == pytest.approx(api_run.position[-1, 2], rel=1e-8)
    assert float(rows[150]["command_u2_nm"]) == pytest.approx(api_run.command[150, 1], rel=1e-8)
    with pytest.raises(ImportError, match="pip install pandas"):
        api_run.to_dataframe()


def test_to_csv_into_a_folder_is_one_line_naming_a_file_to_give(api_run, tmp_path):
    """It raised IsADirectoryError from numpy (issue 42)."""
    with pytest.raises(ArgumentError) as refused:
        api_run.to_csv(tmp_path)
    assert "is a folder: give a file in it, e.g." in str(refused.value)
    assert "\n" not in str(refused.value) and list(tmp_path.iterdir()) == []


def test_to_dataframe_where_pandas_is_installed(api_run):
    pandas = pytest.importorskip("pandas")
    frame = api_run.to_dataframe()
    assert isinstance(frame, pandas.DataFrame) and len(frame) == 201
    assert frame["yaw_rad"].iloc[-1] == api_run.euler[-1, 2]


@pytest.mark.parametrize("args, kwargs", [
    (("brwn", "pid"), {}),
    (("white", "pid"), {"params": {"quad_plant:mass": -1.0}}),
    (("white", "pid"), {"duration": float("nan")}),
])
def test_bad_input_raises_the_line_the_cli_prints(args, kwargs, tmp_path):
    with pytest.raises(ValueError) as err:
        quadsil.run(*args, out=tmp_path / "x", **kwargs)
    cli = ["-p", "quad_plant:mass=-1.0"] if "params" in kwargs else (
        ["--duration", "nan"] if "duration" in kwargs else [])
    result = run_cli(*args, *cli, "--out", str(tmp_path / "y"))
    assert result.returncode == 2
    assert result.stderr.strip() == f"error: {err.value}"
    assert not (tmp_path / "x").exists()


def test_a_run_that_does_not_finish_raises_with_its_folder_or_returns_on_request(tmp_path):
    with pytest.raises(quadsil.RunError) as err:
        quadsil.run("white", "pid", duration=2.0, noise_level="as_printed", out=tmp_path / "a")
    assert re.match(r"run diverged at t = 0\.\d+ s", str(err.value))
    assert quadsil.load(err.value.run_dir).status == "diverged"
    run = quadsil.run("white", "pid", duration=2.0, noise_level="as_printed",
                      out=tmp_path / "b", check=False)
    assert run.status == "diverged" and run.manifest["tags"]["noise_level"] == "as_printed"


def test_load_of_a_folder_that_is_not_a_run(tmp_path):
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        quadsil.load(tmp_path)


def test_a_campaign_returns_its_statistics(tmp_path):
    table = quadsil.campaign({"controllers": ["backstepping"], "noises": ["white"],
                              "scales": [1.0], "injections": ["actuator"], "seeds": 2,
                              "duration": 1.5}, out=tmp_path / "c", jobs=2)
    assert len(table) == 4 and {r["axis"] for r in table} == {"roll", "pitch", "yaw", "altitude"}
    assert all(r["runs"] == 2 for r in table)
    assert (tmp_path / "c" / "report" / "statistics.md").exists()
    pytest.importorskip("pandas")
    runs = table.runs_frame()   # every run's metrics, not only the statistics (issue 26)
    assert len(runs) == 8 and sorted(set(runs["seed"])) == [0, 1]
    assert set(runs["scale"]) == {1.0} and set(runs["injection"]) == {"actuator"}
    assert {"rms_error", "control_effort", "effort_unit", "engine"} <= set(runs.columns)
    per_dof = runs.groupby("dof").agg(n=("seed", "count"), rms=("rms_error", "mean"))
    assert list(per_dof["n"]) == [2, 2, 2, 2]


def test_the_study_in_docs_api_md_runs_as_written(tmp_path, monkeypatch):
    pytest.importorskip("pandas")
    text = (REPO / "docs" / "api.md").read_text()
    code = text.split("A study in ten lines", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    assert len(code.strip().splitlines()) <= 12
    monkeypatch.chdir(tmp_path)
    scope = {}
    exec(compile(code, "docs/api.md", "exec"), scope)
    table, check = scope["table"], scope["check"]
    assert check.status == "finished" and len(table) == 12   # 3 laws x 4 degrees of freedom
    assert table.loc[("backstepping", "roll"), "overshoot"] >= 0


def test_the_example_in_docs_api_md_runs_as_written(tmp_path, monkeypatch, capsys):
    text = (REPO / "docs" / "api.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)   # its runs/ go here
    exec(compile(code, "docs/api.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == "finished"
    assert [line.split()[0] for line in printed[1:5]] == ["roll", "pitch", "yaw", "altitude"]
    assert printed[5] == "(301,) (301, 3)"
    masses = [float(line.split()[0]) for line in printed[6:]]
    assert masses == [0.65, 0.78]
