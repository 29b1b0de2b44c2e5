"""Figures: one colour per controller, whichever others are drawn beside it (core)."""

import dataclasses

import pytest

from run_analysis.figure_style import CONTROLLER_COLORS, series_style


def test_a_controller_has_its_colour_in_any_company():
    """Backstepping was green in the 3-law report and orange in the 2-law one (issue 26)."""
    three = [series_style(k, law)["color"] for k, law in
             enumerate(("pid", "lyapunov", "backstepping"))]
    two = [series_style(k, law)["color"] for k, law in enumerate(("lyapunov", "backstepping"))]
    assert three[2] == two[1] == CONTROLLER_COLORS["backstepping"]
    assert three[1] == two[0] == CONTROLLER_COLORS["lyapunov"]
    assert len(set(CONTROLLER_COLORS.values())) == 3
    # a label that names the controller among other words, and one that names none
    assert series_style(5, "white / backstepping, seed 2")["color"] == CONTROLLER_COLORS[
        "backstepping"]
    assert series_style(0, "mylaw")["color"] == series_style(0)["color"]


def test_a_legend_of_many_runs_lies_inside_the_figure(tmp_path, monkeypatch):
    """With four overlaid runs the legend ran past both edges of responses.png (issue 26)."""
    import quadsil
    from run_analysis import figures

    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    sim = quadsil.simulate("none", "pid", duration=1.5)
    runs = {f"white / backstepping, a long label {k}": sim.data for k in range(6)}
    figures.tracking_figure(tmp_path / "responses", runs, 0.02, "caption")
    [fig] = drawn
    renderer = fig.canvas.get_renderer()
    [legend] = fig.legends
    box = legend.get_window_extent(renderer)
    assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1, (box, fig.bbox)


def test_a_sweep_figure_cuts_overshoot_at_0_flags_it_and_ticks_the_swept_values(tmp_path,
                                                                                  monkeypatch):
    """Its error bars ran down to -400 % unflagged, its ticks were not at the swept values
    (issue 26)."""
    import numpy as np

    from run_analysis import figures
    from run_analysis.statistics import campaign_statistics

    records = [{"controller": "pid", "noise": "white", "scale": 1.0, "injection": "actuator",
                "quad_plant:mass": mass, "seed": seed, "status": "finished", "engine": "graph",
                "run_dir": "r",
                "axis": "roll", "rise_time": 1.0, "overshoot": over, "settling_time": 2.0,
                "steady_state_error": 0.0}
               for mass, overs in ((0.52, (0.0, 8.0)), (0.78, (3.0, 3.5)))
               for seed, over in enumerate(overs)]
    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    figures.robustness_figure(tmp_path / "r", campaign_statistics(records), "quad_plant:mass",
                              "quad_plant:mass (kg)")
    [fig] = drawn
    top, bottom = fig.axes[0], fig.axes[1]
    assert list(bottom.get_xticks()) == [0.52, 0.78]
    lows = [seg[:, 1].min() for coll in top.collections for seg in coll.get_segments()]
    assert min(lows) == 0.0   # the first mass's interval, 4 +- 50.8, is cut at 0
    assert [t.get_text() for t in top.texts] == ["†"]
    assert np.isclose(top.get_ylim()[0], min(top.get_ylim()[0], 0.0))


def test_a_swept_parameter_s_unit_comes_from_its_spec():
    from quadsil.scenario.describe import tag_units

    assert tag_units({"quad_plant:mass": 0.7, "scale": 2.0, "controller:nothing": 1}) == {
        "quad_plant:mass": "kg"}


def test_several_seeds_are_drawn_each_faint_with_their_mean_bold(tmp_path, monkeypatch):
    """A multi-seed report drew one seed (issue 26)."""
    import numpy as np

    import quadsil
    from run_analysis import figures

    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    seeds = [quadsil.simulate("brown", "pid", duration=1.5, seed=s).data for s in range(3)]
    figures.tracking_figure(tmp_path / "responses", {"pid": seeds}, 0.02, "caption")
    [fig] = drawn
    roll = fig.axes[0]
    color = CONTROLLER_COLORS["pid"]
    faint = [line for line in roll.lines if line.get_alpha() == 0.55]
    assert len(faint) == 3 and all(line.get_color() == color for line in faint)
    # and their range shaded around the mean: faint lines alone were nearly invisible
    [spread] = [c for c in roll.collections if c.get_gid() == "seed spread"]
    low = np.min([d.euler[:, 0] for d in seeds], axis=0)
    high = np.max([d.euler[:, 0] for d in seeds], axis=0)
    edge = spread.get_paths()[0].vertices[:, 1]
    assert edge.min() == pytest.approx(low.min()) and edge.max() == pytest.approx(high.max())
    [mean] = [line for line in roll.lines if line.get_label() == "pid, mean of 3 seeds"]
    assert mean.get_color() == color and mean.get_alpha() is None
    np.testing.assert_allclose(mean.get_ydata(), np.mean([d.euler[:, 0] for d in seeds], axis=0))
    assert not any(line.get_label().endswith("settled") for line in roll.lines)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "pid, each seed" in labels and "pid, mean of 3 seeds" in labels


def test_the_mean_of_seeds_keeps_a_diverged_seed_while_it_lasted():
    import numpy as np

    import quadsil
    from run_analysis.figures import mean_run

    full = quadsil.simulate("none", "pid", duration=1.0).data
    short = quadsil.simulate("brown", "pid", duration=0.5).data
    mean = mean_run([full, short])
    k = len(short.t)
    np.testing.assert_allclose(mean.euler[:k], (full.euler[:k] + short.euler) / 2)
    np.testing.assert_array_equal(mean.euler[k:], full.euler[k:])
    assert mean_run([full]) is full


def test_the_band_is_edged_and_every_zoom_is_labelled_with_nothing_overlapping(tmp_path,
                                                                              monkeypatch):
    """The band was a hairline, the zooms had no y-labels (issue 26)."""
    import quadsil
    from run_analysis import figures

    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    runs = {"pid": quadsil.simulate("none", "pid", duration=2.0).data}
    figures.tracking_figure(tmp_path / "responses", runs, 0.02, "caption")
    [fig] = drawn
    renderer = fig.canvas.get_renderer()
    for k, ax in enumerate(fig.axes):
        assert ax.get_ylabel() == figures.QUANTITY[figures.AXES[k // 2]]
        assert len([line for line in ax.lines if line.get_gid() == "band edge"]) == 2
        others = [other.get_window_extent(renderer) for other in fig.axes if other is not ax]
        for label in ax.get_xticklabels() + ax.get_yticklabels():
            if label.get_visible() and label.get_text():
                box = label.get_window_extent(renderer)
                assert not any(box.overlaps(o) for o in others), (k, label.get_text())


def test_metric_bars_carry_their_values_and_the_seeds_ci_cut_at_0(tmp_path, monkeypatch):
    """metrics.png had no values, no error bars, and a '–' too small to see (issue 26)."""
    import math

    import numpy as np

    from run_analysis import figures
    from run_analysis.metrics import StepMetrics
    from run_analysis.summary import summarize

    def step(axis, rise, settling):
        return StepMetrics(axis, 1.0, 0.0, 0.1, rise, 5.0, settling, 0.0, 0.0, 0.0)

    seeds = [[step(a, rise, math.nan) for a in figures.AXES] for rise in (0.5, 0.7, 1.9)]
    one = [step(a, 0.6, 2.0) for a in figures.AXES]
    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    figures.differences_figure(tmp_path / "m", {"pid, 3 seeds": seeds, "backstepping": one}, "c")
    [fig] = drawn
    rise, _, settling = fig.axes
    spread = summarize([0.5, 0.7, 1.9])
    bars = rise.patches[:4]
    assert [b.get_height() for b in bars] == pytest.approx([spread["mean"]] * 4)
    [caps] = [c for c in rise.collections if len(c.get_segments()) == 4][:1]
    low, high = caps.get_segments()[0][:, 1]
    assert low == 0.0 and high == pytest.approx(spread["mean"] + spread["ci95"])  # cut at 0
    values = [t.get_text() for t in rise.texts]
    assert f"{spread['mean']:.3g} (n=3)" in values and "0.6" in values
    # A metric that does not exist: no bar (height 0), and the word 'none' on the axis
    # itself, whatever the y range (a '–' read as a value, issue 44).
    nones = [t for t in settling.texts if t.get_text() == "none"]
    assert len(nones) == 4 and all(t.get_transform() == settling.get_xaxis_transform()
                                   and t.get_style() == "italic" for t in nones)
    assert [b.get_height() for b in settling.patches[:4]] == [0.0] * 4
    assert "2 (n" not in " ".join(t.get_text() for t in settling.texts)
    assert np.isfinite(settling.get_ylim()[1])


def test_two_runs_of_one_controller_keep_its_colour_and_differ_in_line_style():
    """Both kept the controller's colour and a solid line: one could not be told from the
    other (issue 26)."""
    from run_analysis.figures import series_styles

    styles = series_styles(["pid, white, seed 0", "pid, brown, seed 0", "backstepping",
                            "mylaw", "pid, blue, seed 0"])
    pid = CONTROLLER_COLORS["pid"]
    assert [styles[k]["color"] for k in ("pid, white, seed 0", "pid, brown, seed 0",
                                         "pid, blue, seed 0")] == [pid] * 3
    assert [styles[k]["linestyle"] for k in ("pid, white, seed 0", "pid, brown, seed 0",
                                             "pid, blue, seed 0")] == ["-", "--", "-."]
    assert styles["backstepping"] == {"color": CONTROLLER_COLORS["backstepping"], "linestyle": "-"}
    assert styles["mylaw"]["color"] not in CONTROLLER_COLORS.values()
    assert len({tuple(s.values()) for s in styles.values()}) == len(styles)


def test_a_legend_of_the_most_runs_a_figure_takes_covers_no_panel(tmp_path, monkeypatch):
    import quadsil
    from run_analysis import figures

    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    sim = quadsil.simulate("none", "pid", duration=0.5)
    runs = {f"run {k}, a label of some length": sim.data for k in range(figures.MAX_SERIES)}
    figures.tracking_figure(tmp_path / "responses", runs, 0.02, "caption")
    [fig] = drawn
    renderer = fig.canvas.get_renderer()
    [legend] = fig.legends
    box = legend.get_window_extent(renderer)
    assert not any(box.overlaps(ax.get_window_extent(renderer)) for ax in fig.axes)
    styles = {(line.get_color(), line.get_linestyle()) for line in fig.axes[0].lines
              if line.get_label().startswith("run ")}
    assert len(styles) == figures.MAX_SERIES


def test_a_figure_saved_with_its_box_measured_once_is_matplotlib_s_tight_png(tmp_path):
    """figures.save measures the tight box once for both files; its plain twin is
    savefig(bbox_inches="tight") per file. The PNG is the same byte for byte, and the
    SVG's page differs by less than the padding (its own measure uses the SVG renderer)."""
    import re

    from run_analysis import figures

    def drawn():
        plt = figures.pyplot()
        fig, grid = plt.subplots(2, 1, figsize=(6, 4))
        for k, ax in enumerate(grid):
            ax.plot([0, 1, 2], [0, 1 + k, 0.5], label=f"series {k}")
            ax.set_ylabel("roll angle φ (rad)")
            ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))   # outside the axes
        fig.suptitle("a title that reaches past the axes on both sides of the figure")
        return fig

    png, svg = figures.save(drawn(), tmp_path / "once")
    plain = drawn()
    for ext in figures.FORMATS:
        plain.savefig(tmp_path / f"tight.{ext}", bbox_inches="tight")
    assert png.read_bytes() == (tmp_path / "tight.png").read_bytes()

    def page(path):
        return [float(v) for v in re.search(r'viewBox="([^"]+)"', path.read_text())[1].split()]
    pad_pt = 72 * figures.pyplot().rcParams["savefig.pad_inches"]
    assert page(svg)[:2] == [0.0, 0.0]
    for ours, theirs in zip(page(svg)[2:], page(tmp_path / "tight.svg")[2:]):
        assert abs(ours - theirs) < pad_pt


def test_a_law_that_is_not_built_in_never_takes_a_built_in_colour():
    """A plug-in law was drawn in Lyapunov's orange, a Betaflight run in PID's blue."""
    from run_analysis.figure_style import OTHER_COLORS, series_styles
    labels = ["examples.pd_law:PD", "betaflight", "PID", "tests.plugin_laws:X", "backstepping",
              "external"]
    styles = series_styles(labels)
    built_in = set(CONTROLLER_COLORS.values())
    assert styles["PID"]["color"] == CONTROLLER_COLORS["pid"]
    assert styles["backstepping"]["color"] == CONTROLLER_COLORS["backstepping"]
    others = [styles[k]["color"] for k in labels if k not in ("PID", "backstepping")]
    assert not built_in & set(others) and others == list(OTHER_COLORS)
    for k in range(12):
        assert series_style(k, "mylaw")["color"] not in built_in


def test_the_legend_sits_on_the_panels_with_no_gap(tmp_path, monkeypatch):
    """Every plot had 60 to 80 px between its legend and its panels (issue 44)."""
    import quadsil
    from run_analysis import figures

    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    sim = quadsil.simulate("brown", "pid", duration=1.5)
    figures.tracking_figure(tmp_path / "responses", {"PID": sim.data}, 0.02, "caption")
    figures.commands_figure(tmp_path / "commands", {"PID": sim.data}, "caption",
                            {"PID": sim.vehicle()})
    for fig in drawn:
        renderer = fig.canvas.get_renderer()
        [legend] = fig.legends
        bottom = legend.get_window_extent(renderer).y0
        top = max(ax.get_tightbbox(renderer).y1 for ax in fig.axes)
        assert 0 <= bottom - top <= 10 * fig.dpi / 100, (bottom, top)


def test_a_short_saturation_is_labelled_with_its_digits_not_a_false_zero():
    import math
    from run_analysis.figures import percent_label
    assert percent_label(0.05) == "0.05" and percent_label(0.0) == "0"   # it read '0.0'
    assert percent_label(12.34) == "12.3" and percent_label(math.nan) == "–"


def test_rotor_speeds_are_drawn_on_their_own_range_with_the_limits_said(tmp_path, monkeypatch):
    """A 0-1000 rad/s axis flattened a signal near 225 rad/s (issue 44)."""
    import quadsil
    from run_analysis import figures

    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    sim = quadsil.simulate("brown", "backstepping", duration=2.0)
    figures.rotors_figure(tmp_path / "rotors", {"backstepping": sim.data},
                          {"backstepping": sim.vehicle()}, "caption")
    [fig] = drawn
    for i, ax in enumerate(fig.axes):
        low, high = ax.get_ylim()
        speeds = sim.data.rotor_speeds[:, i]
        assert low <= speeds.min() and speeds.max() <= high
        assert high - low < 2 * (speeds.max() - speeds.min()) + 10   # the data fill the panel
        [said] = [t.get_text() for t in ax.texts]
        assert said == "limits: 1000 rad/s above, not reached; 0 rad/s below, not reached"


def test_commands_of_three_runs_take_a_column_each_with_a_short_legend(tmp_path, monkeypatch):
    """Three runs in one panel: a 10-entry legend, nine lines hiding each other, and an
    applied line too pale to see (issue 44)."""
    import quadsil
    from run_analysis import figures

    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    runs = {law: quadsil.simulate("brown", law, duration=1.5) for law in
            ("pid", "lyapunov", "backstepping")}
    figures.commands_figure(tmp_path / "c", {k: s.data for k, s in runs.items()}, "caption",
                            {k: s.vehicle() for k, s in runs.items()})
    [fig] = drawn
    assert len(fig.axes) == 12
    [legend] = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [
        "command", "applied (command + noise)", "delivered by the rotors", "limit ±0.15 N m"]
    for ax in fig.axes:
        data = [line for line in ax.lines if not line.get_label().startswith("limit")]
        assert len(data) == 3
        applied = [line for line in data if line.get_label().startswith("applied")]
        assert applied and (applied[0].get_alpha() or 1.0) >= 0.9
    assert [ax.get_title(loc="left") for ax in fig.axes[:3]] == ["pid", "lyapunov", "backstepping"]


def test_a_robustness_figure_over_scales_is_log_dodged_and_says_like_with_like(tmp_path,
                                                                             monkeypatch):
    """robustness_actuator.png: a linear axis of x0.5/x2, error bars at the same x with
    their caps touching, † marks below 0, PID's altitude as the 'worst axis', no
    interval on the settled fraction and 'pid' for PID (issue 44)."""
    from run_analysis import figures
    from run_analysis.statistics import campaign_statistics

    records = [{"controller": law, "noise": "white", "scale": scale, "injection": "actuator",
                "seed": seed, "status": "finished", "engine": "batch", "run_dir": "r",
                "axis": axis, "rise_time": 1.0,
                "overshoot": (90.0 if axis == "altitude" else over + seed),
                "settling_time": 2.0 if seed else float("nan"), "steady_state_error": 0.0}
               for law in ("pid", "backstepping") for scale in (0.5, 1.0, 2.0)
               for seed in range(3) for axis, over in (("roll", 1.0), ("pitch", 2.0),
                                                       ("yaw", 0.5), ("altitude", 0.0))]
    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    figures.robustness_figure(tmp_path / "r", campaign_statistics(records), "scale", "scale")
    [fig] = drawn
    top, bottom = fig.axes
    assert bottom.get_xscale() == "log"
    assert [t.get_text() for t in bottom.get_xticklabels()] == ["×0.5", "×1", "×2"]
    xs = [c.lines[0].get_xdata() for c in top.containers]
    assert len(xs) == 2 and all(a != b for a, b in zip(*xs))        # set apart at each scale
    means = [c.lines[0].get_ydata() for c in top.containers]
    assert all(max(m) < 10 for m in means)        # the attitude axes' worst (pitch), not 90 %
    assert all(t.xyann[1] >= 0 for t in top.texts)   # no mark below 0
    [legend] = fig.legends
    assert sorted(t.get_text() for t in legend.get_texts()) == ["PID", "backstepping"]
    caps = [c for c in bottom.collections if len(c.get_segments()) == 3]
    assert caps and all(0 <= y <= 1 for c in caps for seg in c.get_segments() for y in seg[:, 1])
    assert "Wilson" in bottom.get_ylabel() and "attitude" in top.get_ylabel()


def test_settled_marks_of_two_runs_stand_apart_and_none_sits_on_the_zoom_s_edge(tmp_path,
                                                                              monkeypatch):
    """Two 'settled' lines lay on one another; blue.png's altitude mark sat on the zoom
    panel's edge; the zoom cut a 0.29 rad peak at 0.25 (issue 44)."""
    import quadsil
    from run_analysis import figures

    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    sim = quadsil.simulate("none", "backstepping", duration=6.0)
    figures.tracking_figure(tmp_path / "r", {"a backstepping": sim.data,
                                             "b backstepping": sim.data}, 0.02, "c",
                            zoom_s=1.3)
    [fig] = drawn
    whole, zoom = fig.axes[0], fig.axes[1]
    marks = [m for m in whole.lines if m.get_gid() == "settled mark"]
    assert len(marks) == 2 and marks[0].get_xdata()[0] == marks[1].get_xdata()[0]
    assert marks[0].get_ydata()[0] != marks[1].get_ydata()[0]      # one above the other
    lo, hi = zoom.get_xlim()
    for mark in (m for ax in fig.axes[1::2] for m in ax.lines if m.get_gid() == "settled mark"):
        x = mark.get_xdata()[0]
        assert mark.get_visible() == (lo < x < hi - 0.02 * (hi - lo))
    step = figures._first_step(figures.run_metrics(sim.data), "roll")
    peaky = dataclasses.replace(step, final=0.1, initial=0.0)
    fake = {"x": type("R", (), {"t": sim.data.t, "axis": lambda self, a: (
        0.29 * (sim.data.t > 1.2), sim.data.t)})()}
    low, high = figures._zoom_limits(fake, "roll", peaky, (0.9, 4.0))
    assert high >= 0.29                                          # the peak stays in view


def test_spectra_take_a_panel_per_unit_and_one_seed_s_noise_is_drawn_once(tmp_path,
                                                                          monkeypatch):
    """psd.png put N m, rad and rad/s on one 'unit²/Hz' axis over 20 decades, drew one
    seed's noise curves on one another, and showed the roll step's own spectrum."""
    import numpy as np
    import quadsil
    from run_analysis import spectrum_figures
    from run_analysis.plot import signal_psds

    drawn = []
    monkeypatch.setattr(spectrum_figures, "save", lambda fig, stem: drawn.append(fig) or [])
    runs = {law: quadsil.simulate("brown", law, duration=6.0).data for law in ("pid", "lyapunov")}
    curves = signal_psds(runs, ["roll_rad", "noise_u2_nm", "rotor_1_rad_s"])
    assert "pid = lyapunov: noise_u2_nm" in curves                 # the same seed: one curve
    assert {"pid: roll_rad - reference", "lyapunov: roll_rad - reference"} <= set(curves)
    spectrum_figures.signals_psd_figure(tmp_path / "psd", curves, "caption")
    [fig] = drawn
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "PSD (rad)² / Hz", "PSD (N m)² / Hz", "PSD (rad/s)² / Hz"]
    assert [len(ax.lines) for ax in fig.axes] == [2, 1, 2]
    # the error's spectrum: the step (0.1 rad at t = 1 s) is not in it
    step_only = {"run": runs["pid"]}
    [(f, error, _)] = signal_psds(step_only, ["roll_rad"]).values()
    from run_analysis import spectrum
    raw = spectrum.psd(runs["pid"].euler[:, 0], 100.0, 512)[1]
    assert error[1] < raw[1] / 10
    assert np.all(np.isfinite(error))


def test_no_figure_has_an_artist_outside_it_or_a_legend_over_a_panel(tmp_path, monkeypatch):
    """Every view plot draws, for three laws' runs: the legend covers no panel and lies in
    the saved box with every text; the caption overlaps no panel."""
    import quadsil
    from run_analysis import figure_style, figures, spectrum_figures
    from run_analysis.plot import plot_runs

    drawn = []
    keep = lambda fig, stem: drawn.append(fig) or []   # noqa: E731
    monkeypatch.setattr(figures, "save", keep)
    monkeypatch.setattr(spectrum_figures, "save", keep)
    out = tmp_path / "c"
    quadsil.campaign({"controllers": ["pid", "lyapunov", "backstepping"], "noises": ["brown"],
                      "scales": [1.0], "injections": ["actuator"], "seeds": 1, "duration": 3.0},
                     out=out, engine="batch", progress=lambda line: None)
    plot_runs(sorted((out / "runs").iterdir()), tmp_path / "plots", psd=["noise_u2_nm"])
    assert len(drawn) == 7   # the campaign's robustness figure, then plot's six
    for fig in drawn:
        renderer = fig.canvas.get_renderer()
        box = fig.get_tightbbox(renderer).padded(figure_style.pyplot().rcParams[
            "savefig.pad_inches"]).transformed(fig.dpi_scale_trans)
        panels = [ax.get_window_extent(renderer) for ax in fig.axes]
        for legend in fig.legends:
            extent = legend.get_window_extent(renderer)
            assert not any(extent.overlaps(p) for p in panels)
            assert box.x0 <= extent.x0 and extent.x1 <= box.x1 and extent.y1 <= box.y1
        for text in fig.texts:   # the caption
            extent = text.get_window_extent(renderer)
            assert not any(extent.overlaps(p) for p in panels), text.get_text()[:40]
            assert box.x0 <= extent.x0 and extent.y0 >= box.y0
