"""Tidy metric tables: names that pandas' idioms take, units in the names (core)."""

import math

import pytest

import quadsil
from run_analysis.tidy import COLUMNS, metric_records, table_labels


def test_a_simulation_s_metrics_frame_groups_with_a_named_aggregation():
    """A column named axis broke agg(axis=(...)) in pandas 3: pandas reads axis as its own
    keyword (issue 26)."""
    pd = pytest.importorskip("pandas")
    frame = pd.concat([quadsil.simulate("white", law, duration=2.0, seed=s).metrics_frame()
                       for law in ("pid", "backstepping") for s in (0, 1)])
    assert set(frame["engine"]) == {"simulate"} and set(frame["dof"]) == {
        "roll", "pitch", "yaw", "altitude"}
    summary = frame.groupby(["controller", "dof"]).agg(
        dof=("dof", "first"), runs=("seed", "nunique"), overshoot=("overshoot_pct", "mean"))
    assert len(summary) == 8 and set(summary["runs"]) == {2}


def test_records_carry_units_and_labels_and_nan_for_what_does_not_exist():
    sim = quadsil.simulate("none", "pid", duration=1.2)  # 0.2 s after the step: never settles
    [roll] = [r for r in metric_records(sim.metrics(), table_labels(sim.manifest))
              if r["dof"] == "roll"]
    assert set(COLUMNS.values()) <= set(roll) and roll["unit"] == "rad"
    assert roll["effort_unit"] == "N m" and roll["controller"] == "pid"
    assert math.isnan(roll["settling_time_s"])
