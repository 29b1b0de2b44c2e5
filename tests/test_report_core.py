"""The report's rules on hand-made run folders (manifest and params only), without ROS."""

import json
import math

import pytest
import yaml

from run_analysis.claim import Cell, claim_cell
from run_analysis.figure_style import band_edges
from run_analysis.spectrum_figures import slope_label
from run_analysis.runs import check_one_setup, find_runs, setup_differences
from run_analysis.summary import CROSSES_ZERO, LOWER_BOUNDS, interval_text, summarize

PARAMS = {"/**": {"ros__parameters": {"duration": 20.0, "mass": 0.65}},
          "quad_plant": {"ros__parameters": {"reference_times": [0.0, 1.0]}},
          "noise_injector": {"ros__parameters": {"color": "brown", "seed": 0,
                                                 "power": [0.01, 1e-6, 1e-6, 1e-6]}},
          "controller": {"ros__parameters": {"law": "pid", "pid.kp": [0.82, 0.12, 0.14, 0.13]}},
          "metrics_recorder": {"ros__parameters": {"run_dir": "x"}}}


def fake_run(folder, noise="brown", controller="pid", seed=0, started="2026-12-15T08:00:00",
             status="finished", tags=None, **changes):
    """A run folder as find_runs and the set-up check read it: manifest.json and params.yaml."""
    folder.mkdir(parents=True)
    params = json.loads(json.dumps(PARAMS))
    params["noise_injector"]["ros__parameters"].update(color=noise, seed=seed)
    params["controller"]["ros__parameters"]["law"] = controller
    params["metrics_recorder"]["ros__parameters"]["run_dir"] = str(folder)
    for key, value in changes.items():
        node, name = key.split("__")
        params[node.replace("shared", "/**")]["ros__parameters"][name] = value
    (folder / "params.yaml").write_text(yaml.safe_dump(params))
    (folder / "manifest.json").write_text(json.dumps({
        "noise": noise, "controller": controller, "seed": seed, "status": status,
        "started_at": started, "tags": tags or {}}))
    return folder


def test_the_newest_run_of_a_seed_wins_not_the_last_path(tmp_path):
    fake_run(tmp_path / "a_newer", started="2026-12-15T09:00:00")
    fake_run(tmp_path / "b_older", started="2026-12-15T08:00:00")
    runs, skipped = find_runs(tmp_path)
    assert [r.run_dir.name for r in runs] == ["a_newer"]


def test_the_same_seed_at_two_noise_scales_is_refused_not_merged(tmp_path):
    # a campaign's scale 0.5 and scale 2 runs of one seed: two set-ups, not one run twice
    fake_run(tmp_path / "x0.5", started="2026-12-15T09:00:00",
             noise_injector__power=[0.0025, 2.5e-7, 2.5e-7, 2.5e-7])
    fake_run(tmp_path / "x2", started="2026-12-15T08:00:00",
             noise_injector__power=[0.04, 4e-6, 4e-6, 4e-6])
    runs, _ = find_runs(tmp_path)
    assert len(runs) == 2
    with pytest.raises(ValueError, match="noise_injector:power"):
        check_one_setup(runs, tmp_path)


def test_each_seed_is_kept_and_unfinished_runs_are_counted_not_used(tmp_path):
    for seed in (0, 1, 2):
        fake_run(tmp_path / f"s{seed}", seed=seed)
    fake_run(tmp_path / "broken", seed=3, status="incomplete")
    fake_run(tmp_path / "fell", seed=4, status="diverged")
    runs, skipped = find_runs(tmp_path)
    assert sorted(r.seed for r in runs) == [0, 1, 2, 4]   # diverged is a result, kept
    assert skipped == {"incomplete": 1}


def test_runs_of_different_set_ups_are_refused_naming_each_key(tmp_path):
    fake_run(tmp_path / "long", seed=0)
    fake_run(tmp_path / "short", seed=1, shared__duration=2.5,
             noise_injector__power=[0.04, 4e-6, 4e-6, 4e-6])
    runs, _ = find_runs(tmp_path)
    with pytest.raises(ValueError) as err:
        check_one_setup(runs, tmp_path)
    text = str(err.value)
    assert "\n" not in text
    assert "/**:duration (20.0 in long, 2.5 in short)" in text
    assert "noise_injector:power" in text


def test_what_may_differ_does_not_stop_the_report(tmp_path):
    # colors, seeds, controllers (with their own gains) and a second noise level
    fake_run(tmp_path / "a", noise="brown", seed=0)
    fake_run(tmp_path / "b", noise="white", seed=1)
    fake_run(tmp_path / "c", controller="backstepping", **{"controller__pid.kp": None})
    fake_run(tmp_path / "d", tags={"noise_level": "as_printed"},
             noise_injector__power=[0.01] * 4)
    runs, _ = find_runs(tmp_path)
    assert setup_differences(runs) == []
    # but the same controller with other gains is another set-up
    fake_run(tmp_path / "e", seed=7, **{"controller__pid.kp": [1.0, 0.1, 0.1, 0.1]})
    runs, _ = find_runs(tmp_path)
    assert [d.split(" ")[0] for d in setup_differences(runs)] == ["controller:pid.kp"]


def test_over_seeds_overlapping_intervals_are_not_separable_and_disjoint_ones_decide():
    def seeds(*settling):
        return [Cell(0.5, 1.0, s) for s in settling]
    close = {("white", "backstepping", "roll"): seeds(1.0, 1.4, 1.2),
             ("white", "pid", "roll"): seeds(1.1, 1.5, 1.3)}
    verdict = claim_cell(close, "white", "roll", "settling_time", ["pid", "backstepping"])
    assert verdict.startswith("roll: not separable, backstepping 1.20 ± ")
    apart = {("white", "backstepping", "roll"): seeds(1.0, 1.1, 1.05),
             ("white", "pid", "roll"): seeds(3.0, 3.2, 3.1)}
    assert claim_cell(apart, "white", "roll", "settling_time", ["pid", "backstepping"]) == ""
    worse = {("white", "backstepping", "roll"): seeds(3.0, 3.2, 3.1),
             ("white", "pid", "roll"): seeds(1.0, 1.1, 1.05)}
    assert claim_cell(worse, "white", "roll", "settling_time",
                      ["pid", "backstepping"]).startswith("roll: pid 1.05 ± ")


def test_the_confidence_interval_is_student_t_s():
    """With 2 and 3 samples t's 97.5 % quantile has closed forms: tan(0.475 pi) for one
    degree of freedom, 0.95 / sqrt(2 * 0.975 * 0.025) for two."""
    two, three = summarize([1.0, 3.0]), summarize([1.0, 2.0, 6.0])
    assert two["ci95"] == pytest.approx(math.tan(0.475 * math.pi) * two["std"] / math.sqrt(2),
                                        rel=1e-12)
    t2 = 0.95 / math.sqrt(2 * 0.975 * 0.025)
    assert three["ci95"] == pytest.approx(t2 * three["std"] / math.sqrt(3), rel=1e-12)
    assert three["std"] == pytest.approx(math.sqrt(7.0), rel=1e-12)  # mean 3: (4 + 1 + 9) / 2


def test_n_is_always_shown_and_an_interval_past_its_bound_is_cut_and_flagged():
    assert interval_text(summarize([2.0])) == "2.00 (n=1)"
    assert interval_text(summarize([])) == "– (n=0)"
    wide = summarize([0.0, 0.0, 3.0])
    assert wide["mean"] - wide["ci95"] < 0
    # Settling times read '8.60 ± 20.56 (n=3)', reaching below 0 without the mark.
    for key in ("rise_time", "overshoot", "settling_time"):
        text = interval_text(wide, lower_bound=LOWER_BOUNDS[key])
        assert text == f"1.00 (0.00 to {1 + wide['ci95']:.2f}) {CROSSES_ZERO} (n=3)"
    assert "steady_state_error" not in LOWER_BOUNDS           # an error may be either sign
    assert CROSSES_ZERO not in interval_text(wide)
    assert CROSSES_ZERO not in interval_text(summarize([5.0, 5.2, 5.1]), lower_bound=0.0)


def test_a_conditional_n_is_spelled_out():
    # '(n=1)' in a cell of 3 seeds read like a mean of all three.
    assert interval_text(summarize([2.0]), of=3) == "2.00 (n=1 of 3)"
    assert interval_text(summarize([2.0, 2.2]), of=2).endswith("(n=2)")
    assert interval_text(summarize([]), of=3) == "– (n=0 of 3)"


def test_the_band_follows_each_step_and_is_absent_before_the_first():
    reference = [0.0, 0.0, 1.0, 1.0, 0.5]
    low, high = band_edges(reference, 0.02)
    assert math.isnan(low[0]) and math.isnan(high[1])
    assert (low[2], high[3]) == pytest.approx((0.98, 1.02))
    assert (low[4], high[4]) == pytest.approx((0.49, 0.51))   # 2 % of the 0.5 step down


@pytest.mark.parametrize("alpha, text", [(0, "flat"), (1, "1/f"), (2, "1/f²"), (-1, "f"),
                                         (-2, "f²")])
def test_psd_slopes_read_as_written(alpha, text):
    assert slope_label(alpha) == text


def test_an_unreadable_run_is_named_and_left_out_not_fatal(tmp_path):
    """report PARENT aborted on one run whose manifest was a folder or a list (issue 25)."""
    from run_analysis.runs import find_runs

    fake_run(tmp_path / "good")
    bad = fake_run(tmp_path / "folder_manifest")
    (bad / "manifest.json").unlink()
    (bad / "manifest.json").mkdir()
    listed = fake_run(tmp_path / "list_manifest")
    (listed / "manifest.json").write_text("[1, 2, 3]")
    bare = fake_run(tmp_path / "bare_manifest")   # KeyError: 'noise' before (issue 42)
    (bare / "manifest.json").write_text('{"status": "finished"}')
    runs, skipped = find_runs(tmp_path)
    assert [r.run_dir.name for r in runs] == ["good"]
    assert skipped == {f"unreadable ({bad})": 1, f"unreadable ({listed})": 1,
                       f"unreadable ({bare})": 1}


@pytest.mark.parametrize("keep", [0, 30, 0.5])
def test_a_truncated_signals_file_is_one_line_naming_it(tmp_path, keep):
    """np.load raised zipfile.BadZipFile (or EOFError) for a cut signals.npz (issue 42)."""
    import numpy as np

    from quad_contract.runfolder import ENGINE_SIMULATE, SIGNALS_FILE, write_manifest
    from run_analysis.reader import load_run

    path = tmp_path / SIGNALS_FILE
    with open(path, "wb") as f:
        np.savez(f, t=np.arange(1000.0), x=np.ones(1000))
    data = path.read_bytes()
    path.write_bytes(data[:keep if isinstance(keep, int) else int(len(data) * keep)])
    write_manifest(tmp_path, {"status": "finished", "engine": ENGINE_SIMULATE})
    with pytest.raises(ValueError) as refused:
        load_run(tmp_path)
    assert "a simulated run's signals are missing or damaged" in str(refused.value)
    assert "\n" not in str(refused.value)


def test_the_set_up_names_the_references_and_the_disturbances_a_run_flew(tmp_path):
    from quadsil.api.checks import build_scenario
    from run_analysis.report import _disturbances_line, _references_line
    from run_analysis.runs import FoundRun

    windy = build_scenario("none", "pid", params={
        "quad_plant:reference_shape": "chirp", "quad_plant:drag_translational": [0.3] * 3,
        "quad_plant:wind_velocity": [3.0, 0.0, 0.0], "quad_plant:turbulence": "severe"})
    manifest = windy.scoring()
    setup = {f"quad_plant:{k}": v for k, v in windy.sections["quad_plant"].items()}
    run = FoundRun(tmp_path, manifest, setup)
    assert _references_line(run).startswith("- **References:** chirp: 0.1 to 5 Hz over 20 s")
    line = _disturbances_line(run)
    assert "turbulence severe" in line and "wind_velocity [3.0, 0.0, 0.0]" in line
    assert "drag_translational [0.3, 0.3, 0.3]" in line and "seed" not in line
    plain = build_scenario("none", "pid")
    paper = FoundRun(tmp_path, plain.scoring(),
                     {"quad_plant:reference_times": [0.0, 1.0],
                      **{f"quad_plant:reference_{a}": [0.0, 0.1]
                         for a in ("roll", "pitch", "yaw")},
                      "quad_plant:reference_altitude": [0.0, 1.0]})
    assert plain.scoring()["disturbances"] == {}
    assert _disturbances_line(paper).startswith("- **Disturbances:** none")
    assert _references_line(paper).startswith("- **Steps:** at t = [0.0, 1.0] s: roll 0 → 0.1")
