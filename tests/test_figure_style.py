"""Figures: one colour per controller, whichever others are drawn beside it (core)."""

from run_analysis.figures import CONTROLLER_COLORS, series_style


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
