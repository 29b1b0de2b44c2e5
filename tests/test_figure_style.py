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
