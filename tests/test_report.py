"""The campaign report a reviewer reads, built from real runs: seeds, plug-in laws, both
noise levels, the paper's band per table, the disclosures and the figures."""

import csv
import shutil
import subprocess

import pytest

from helpers.cli import REPO, finished_run, run_cli, run_python
from quad_contract.paper import PAPER_LAWS
from run_analysis.reader import load_run
from helpers import by_hand

pytestmark = pytest.mark.graph  # starts the CLI


def report_cli(*args):
    return run_python("-m", "run_analysis", "report", *map(str, args), cwd=REPO, timeout=300)


@pytest.fixture(scope="module")
def report_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("report_root")
    short = ("--duration", "3", "--no-metrics")
    # Seeds 0 and 1 of every paper law, each run alone into the folder `white all --seed S`
    # names it: that campaign's own report, which nothing here reads, cost 2-3 CPU-s.
    seeds = [(f"s{seed}/white_{law}", ("white", law, "--seed", str(seed)))
             for seed in (0, 1) for law in PAPER_LAWS]
    for out, args in (*seeds,
                      ("pd", ("white", "examples.pd_law:PDLaw")),
                      ("printed", ("white", "backstepping", "--noise-level", "as_printed")),
                      ("blue", ("blue", "backstepping"))):
        result = run_cli(*args, *short, "--out", str(root / out), timeout=300)
        assert result.returncode == 0, result.stderr + result.stdout
    result = report_cli(root)
    assert result.returncode == 0, result.stderr
    return root


def test_both_noise_levels_are_sections_with_their_own_disclosures(report_root):
    text = (report_root / "report" / "report.md").read_text()
    ours = text.index("## Our noise levels")
    printed = text.index("## The paper's noise as printed")
    assert ours < printed
    assert "10,000 times less power" in text[ours:printed]
    assert "P = [0.01, 0.01, 0.01, 0.01] on U1..U4" in text[printed:]
    for part in (text[ours:printed], text[printed:]):
        assert "The paper does not print its step sizes" in part
        assert "PID altitude gains" in part
    assert (report_root / "report" / "white_as_printed.svg").exists()


def test_a_plug_in_law_is_in_the_tables(report_root):
    table = (report_root / "report" / "white.md").read_text()
    assert "| Roll angle examples.pd_law:PDLaw |" in table


def test_several_seeds_give_means_with_n_and_the_claim_is_checked_on_them(report_root):
    table = (report_root / "report" / "white.md").read_text()
    pid_rows = [line for line in table.splitlines() if " PID |" in line]
    assert len(pid_rows) == 4 and all("(n=" in line for line in pid_rows)
    with open(report_root / "report" / "white.csv", newline="") as f:
        rows = {(r["controller"], r["axis"]): r for r in csv.DictReader(f)}
    assert rows[("pid", "roll")]["seeds"] == "2"
    seeds = [by_hand.first_steps(load_run(report_root / s / "white_pid"))["roll"]
             for s in ("s0", "s1")]
    mean = (seeds[0][0] + seeds[1][0]) / 2
    assert float(rows[("pid", "roll")]["rise_time_s"]) == pytest.approx(mean, rel=1e-5)
    text = (report_root / "report" / "report.md").read_text()
    assert "| white | " in text and "95 % CI" in text


def test_each_table_is_compared_at_the_paper_band_for_it(report_root):
    text = (report_root / "report" / "report.md").read_text()
    assert "Side by side with the paper's Table 8, at its settling band ±5 %" in text
    assert "Side by side with the paper's Table 5, at its settling band ±2 %" in text
    with open(report_root / "report" / "blue.csv", newline="") as f:
        row = next(r for r in csv.DictReader(f) if r["axis"] == "roll")
    at_5 = by_hand.first_steps(load_run(report_root / "blue"), band=0.05)["roll"]
    at_2 = by_hand.first_steps(load_run(report_root / "blue"), band=0.02)["roll"]
    assert at_5[2] < at_2[2]   # a wider band settles sooner: the two columns differ
    assert float(row["settling_time_at_paper_band_s"]) == pytest.approx(at_5[2], rel=1e-5)
    assert float(row["settling_time_s"]) == pytest.approx(at_2[2], rel=1e-5)


def test_figures_are_svg_too_with_units_band_and_seed(report_root):
    # white ran seeds 0 and 1: both are drawn, and their mean (it drew seed 0 only)
    svg = (report_root / "report" / "white.svg").read_text()
    for text in ("roll φ (rad)", "altitude z (m)", "±2 % band", "seeds 0, 1", "first 3 s after",
                 "PID, mean of 2 seeds", "PID, each seed"):
        assert text in svg, text
    assert (report_root / "report" / "white.png").read_bytes()[:4] == b"\x89PNG"


def test_runs_of_two_set_ups_are_refused_naming_the_difference(report_root, runs_dir, tmp_path):
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    shutil.copytree(report_root / "s0" / "white_pid", mixed / "white_pid")
    shutil.copytree(finished_run(runs_dir, "short_pid", "none", "pid", "--duration", "2"),
                    mixed / "short_pid")
    result = report_cli(mixed)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert "/**:duration (" in result.stderr and "not of one set-up" in result.stderr
    assert not (mixed / "report").exists()


@pytest.mark.parametrize("args, named", [
    (("--noise-level", "loud"), "invalid choice: 'loud' (choose from 'ours', 'as_printed', 'both')"),
    (("--tag", "noise_level=x"), "--tag noise_level: set by --noise-level")])
def test_a_bad_noise_level_is_one_line_and_starts_nothing(args, named, tmp_path):
    result = run_cli("white", "pid", *args, "--out", str(tmp_path / "run"))
    assert result.returncode == 2
    assert named in result.stderr and result.stderr.count("\n") == 1
    assert not (tmp_path / "run").exists()


def plot_cli(capsys, *args) -> subprocess.CompletedProcess:
    """python -m run_analysis plot ARGS, run in this process: the interpreter and its
    imports cost a subprocess 2 to 3 s, and test_tools.py starts the module as a user does."""
    from run_analysis.cli import main
    capsys.readouterr()
    code = main(["plot", *map(str, args)])
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(["plot", *args], code, out, err)


def test_plot_draws_one_run_or_overlays_several_with_their_metrics(report_root, tmp_path, capsys):
    one = report_root / "blue"
    result = plot_cli(capsys, one)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (one / "plots").iterdir()) == [
        "commands.png", "commands.svg", "responses.png", "responses.svg", "rotors.png",
        "rotors.svg", "saturation.png", "saturation.svg"]
    pair = [report_root / "s0" / "white_pid", report_root / "s0" / "white_backstepping"]
    result = plot_cli(capsys, *pair, "--out", tmp_path / "pair")
    assert result.returncode == 0, result.stderr
    assert len(result.stdout.split()) == 10  # and the metrics side by side
    svg = (tmp_path / "pair" / "metrics.svg").read_text()
    assert "pid, white, seed 0" in svg and "backstepping, white, seed 0" in svg
    assert "U1 thrust (N)" in (tmp_path / "pair" / "commands.svg").read_text()
    result = plot_cli(capsys, tmp_path / "nothing")
    assert result.returncode == 2 and "not a run folder" in result.stderr
