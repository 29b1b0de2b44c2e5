"""The paper's claim, checked by hand-made cells (run_analysis/report.py), without ROS."""

import math

from run_analysis.claim import Cell, claim_cell, claim_check, winners

NAN = math.nan
CONTROLLERS = ["pid", "lyapunov", "backstepping"]


def cells_for(noise, axis, **by_controller):
    return {(noise, c, axis): Cell(*values) for c, values in by_controller.items()}


def test_a_response_that_never_rose_does_not_win_the_overshoot():
    # Lyapunov never reached 90 % (no rise time), so its 0 % overshoot was "least".
    cells = cells_for("pink", "yaw", pid=(0.5, 8.0, 2.0), lyapunov=(NAN, 0.0, NAN),
                      backstepping=(0.4, 3.0, 1.5))
    assert winners(cells, "pink", "yaw", "overshoot", CONTROLLERS) == ["backstepping"]
    assert claim_cell(cells, "pink", "yaw", "overshoot", CONTROLLERS) == ""
    # and backstepping never rising fails the claim, whatever its overshoot reads
    cells = cells_for("pink", "yaw", pid=(0.5, 8.0, 2.0), backstepping=(NAN, 0.0, NAN))
    assert claim_cell(cells, "pink", "yaw", "overshoot", CONTROLLERS) == (
        "yaw: backstepping has none")


def test_a_tie_does_not_count_for_backstepping():
    cells = cells_for("white", "roll", pid=(0.5, 0.0, 1.0), backstepping=(0.4, 0.0, 0.9))
    assert claim_cell(cells, "white", "roll", "overshoot", CONTROLLERS) == (
        "roll: tie with pid (0.00)")
    assert claim_cell(cells, "white", "roll", "settling_time", CONTROLLERS) == ""


def test_every_metric_has_the_same_denominator_and_none_is_left_out():
    cells = {}
    for noise in ("none", "white", "brown"):
        for axis in ("roll", "pitch", "yaw", "altitude"):
            cells.update(cells_for(noise, axis, pid=(0.5, 5.0, NAN),   # pid never settles
                                   backstepping=(0.4, 6.0, 2.0)))
    lines = claim_check(cells, ["none", "white", "brown"], CONTROLLERS)
    table = [line for line in lines if line.startswith("| white") or line.startswith("| brown")]
    assert len(table) == 2 and not any(line.startswith("| none") for line in lines)
    assert "0 of 4 (fails: roll: pid 5.00 < 6.00;" in table[0]   # overshoot: pid is better
    assert "| 4 of 4 |" in table[0]                              # settling: pid has none
    assert lines[-2:] == ["- least overshoot: holds in 0 of 8 cells",
                          "- shortest settling time: holds in 8 of 8 cells"]


def test_without_a_noise_color_it_says_what_is_missing():
    cells = cells_for("none", "roll", pid=(0.5, 5.0, 1.0), backstepping=(0.4, 6.0, 2.0))
    assert claim_check(cells, ["none"], CONTROLLERS) == [
        "- needs a noise color (the claim is about noise types; `none` is not one)"]
