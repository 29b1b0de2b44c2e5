"""The three studies of scenarios/studies/ (README, docs/scenarios.md) build and fly."""

from pathlib import Path

import numpy as np
import pytest

import quadsil

STUDIES = Path(__file__).resolve().parents[1] / "scenarios" / "studies"


@pytest.mark.parametrize("study, shape, disturbed", [
    ("wind_robustness", "steps", True),
    ("trajectory_tracking", "file", False),
    ("frequency_sweep", "chirp", False),
])
def test_each_study_flies_what_its_file_says(study, shape, disturbed):
    sim = quadsil.simulate("none", "backstepping", duration=3.0,
                           scenario_files=[STUDIES / f"{study}.yaml"])
    assert sim.status == "finished" and sim.manifest["reference_shape"] == shape
    assert bool(sim.manifest["disturbances"]) == disturbed
    assert np.ptp(sim.reference, axis=0).any()


def test_the_trajectory_study_follows_the_rows_of_its_csv():
    sim = quadsil.simulate("none", "backstepping", duration=12.0,
                           scenario_files=[STUDIES / "trajectory_tracking.yaml"])
    rows = np.loadtxt(STUDIES / "trajectory.csv", delimiter=",", skiprows=1)
    for t, roll, pitch, yaw, altitude in rows:
        k = int(round(t / 0.01))
        assert sim.reference[k] == pytest.approx([roll, pitch, yaw, altitude])
