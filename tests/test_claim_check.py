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


def seeded(settling, offset=0.0):
    return [Cell(0.5, 1.0, s + offset, seed) for seed, s in enumerate(settling)]


def test_laws_on_the_same_seeds_are_compared_in_pairs():
    # The seeds' spread is wide, so the means' intervals overlap ('not separable'), but
    # on every seed backstepping settles 0.1 s sooner: the paired test separates them.
    import scipy.stats
    spread = [1.0, 2.0, 3.5, 1.5, 2.5]
    cells = {("white", "backstepping", "roll"): seeded(spread),
             ("white", "pid", "roll"): seeded([s + d for s, d in
                                               zip(spread, [0.1, 0.12, 0.08, 0.11, 0.09])])}
    unpaired = {k: [Cell(c.rise_time, c.overshoot, c.settling_time) for c in v]
                for k, v in cells.items()}
    assert "not separable" in claim_cell(unpaired, "white", "roll", "settling_time",
                                         ["pid", "backstepping"])
    assert claim_cell(cells, "white", "roll", "settling_time", ["pid", "backstepping"]) == ""
    worse = {("white", "backstepping", "roll"): cells[("white", "pid", "roll")],
             ("white", "pid", "roll"): cells[("white", "backstepping", "roll")]}
    verdict = claim_cell(worse, "white", "roll", "settling_time", ["pid", "backstepping"])
    p = scipy.stats.ttest_rel([c.settling_time for c in worse[("white", "pid", "roll")]],
                              [c.settling_time for c in worse[("white", "backstepping", "roll")]])
    assert verdict.startswith("roll: pid lower (paired t, n=5: difference -0.10 ± ")
    assert f"p = {p.pvalue:.2g}, d_z = " in verdict


def test_a_paired_difference_the_test_cannot_tell_is_not_separable_and_says_the_test():
    cells = {("white", "backstepping", "roll"): seeded([1.0, 2.0, 3.0, 1.5, 2.5, 2.0, 1.2]),
             ("white", "pid", "roll"): seeded([1.1, 1.9, 3.1, 1.4, 2.6, 1.9, 1.3])}
    verdict = claim_cell(cells, "white", "roll", "settling_time", ["pid", "backstepping"])
    assert verdict.startswith("roll: not separable, backstepping ")
    assert "pid (Wilcoxon signed-rank, n=7: difference " in verdict and ", r = " in verdict
