"""References as data (quad_contract.references): each shape against its formula."""

import math

import numpy as np
import pytest
import scipy.signal

import quadsil
from quad_contract.params import resolve
from quad_contract.references import (REFERENCE_PARAMS, Chirp, FromFile, Multisine, Sine,
                                      Staircase, StepSchedule, reference_signal)
from quadsil.scenario.files import ScenarioError, build
from run_analysis.metrics import axis_tracking, run_metrics, tracking_metrics

OFFSET, AMPLITUDE = [0.0, 0.0, 0.0, 1.0], [0.1, 0.0, -0.2, 0.5]
T_NS = np.arange(0, 30_000_000_001, 10_000_000)   # 0 to 30 s, 10 ms steps


def cfg(**given):
    return resolve(REFERENCE_PARAMS, given)


def test_a_sine_holds_its_offset_before_its_start_and_then_follows_its_formula():
    sine = Sine(OFFSET, AMPLITUDE, start=1.0, frequency=0.5)
    rows = sine.table(T_NS)
    t = T_NS * 1e-9
    assert np.all(rows[t < 1.0] == OFFSET)
    after = t >= 1.0
    expected = np.array(OFFSET) + np.sin(math.pi * (t[after] - 1.0))[:, None] * AMPLITUDE
    assert np.allclose(rows[after], expected, rtol=0, atol=1e-15)
    assert np.all(rows[:, 1] == 0.0)          # pitch's amplitude 0: its offset throughout


def test_a_chirp_is_scipy_s_logarithmic_chirp_then_the_offset():
    chirp = Chirp(OFFSET, AMPLITUDE, start=2.0, frequencies=[0.2, 4.0], sweep_time=20.0)
    tau = T_NS * 1e-9 - 2.0
    during = (tau >= 0) & (tau <= 20.0)
    scipy_wave = scipy.signal.chirp(tau[during], 0.2, 20.0, 4.0, method="logarithmic",
                                    phi=-90)   # its cos(phase - 90 deg) = sin(phase)
    rows = chirp.table(T_NS)
    assert np.allclose(rows[during, 0], 0.1 * scipy_wave, rtol=0, atol=1e-9)
    assert np.all(rows[tau > 20.0] == OFFSET) and np.all(rows[tau < 0] == OFFSET)
    assert chirp.frequency(np.array([0.0, 10.0, 20.0])) == pytest.approx(
        [0.2, math.sqrt(0.2 * 4.0), 4.0])


def test_a_multisine_holds_the_band_s_harmonics_peaks_at_its_amplitude_and_repeats():
    ms = Multisine(OFFSET, AMPLITUDE, start=1.0, band=[0.3, 2.0], period=5.0)
    assert ms.frequencies().tolist() == pytest.approx([0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6,
                                                       1.8, 2.0])
    rows = ms.table(T_NS)
    t = T_NS * 1e-9
    roll = rows[:, 0]
    assert np.max(np.abs(roll)) == pytest.approx(0.1, rel=0.01) and np.all(rows[t < 1, 0] == 0)
    one, next_one = (t >= 1.0) & (t < 6.0), (t >= 6.0) & (t < 11.0)
    assert np.allclose(roll[one], roll[next_one], atol=1e-12)       # its period
    spectrum = np.abs(np.fft.rfft(roll[one]))
    lines = np.flatnonzero(spectrum > 0.01 * spectrum.max())
    assert (lines / 5.0).tolist() == pytest.approx(ms.frequencies().tolist())
    with pytest.raises(ValueError, match="holds no harmonic"):
        Multisine(OFFSET, AMPLITUDE, 0.0, [0.31, 0.39], 5.0)


def test_a_staircase_climbs_one_stair_per_period_on_the_sample_of_each_stair():
    stairs = Staircase(OFFSET, AMPLITUDE, start=1.0, period=2.0, count=3)
    rows = stairs.table(T_NS)
    roll = rows[:, 0]
    changes = [int(i) + 1 for i in np.flatnonzero(np.diff(roll))]
    assert [T_NS[i] for i in changes] == [1_000_000_000, 3_000_000_000, 5_000_000_000]
    assert roll[changes] == pytest.approx([0.1, 0.2, 0.3]) and roll[-1] == pytest.approx(0.3)


def test_a_trajectory_file_is_interpolated_and_held_at_both_ends(tmp_path):
    path = tmp_path / "traj.csv"
    path.write_text("t,roll,pitch,yaw,altitude\n1,0,0,0,1\n3,0.2,-0.1,0,2\n")
    ref = FromFile.read(path)
    assert ref.at(0) == ref.at(1_000_000_000)                 # before its start: row 1
    mid = ref.at(2_000_000_000)
    assert (mid.roll, mid.pitch, mid.altitude) == pytest.approx((0.1, -0.05, 1.5))
    assert ref.at(9_000_000_000).altitude == 2.0               # after its end: the last row


@pytest.mark.parametrize("text, says", [
    ("time,roll,pitch,yaw,altitude\n0,0,0,0,0\n1,0,0,0,0\n", "its header must be"),
    ("t,roll,pitch,yaw,altitude\n0,0,0,0,0\n0,0,0,0,1\n", "t must increase strictly"),
    ("t,roll,pitch,yaw,altitude\n0,0,0,0,x\n1,0,0,0,0\n", "every value must be a number"),
    ("t,roll,pitch,yaw,altitude\n0,0,0,0,0\n", "at least 2 rows"),
])
def test_a_bad_trajectory_file_is_refused_in_one_line_naming_it(tmp_path, text, says):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=says) as err:
        FromFile.read(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_every_shape_gives_the_same_floats_one_at_a_time_and_as_a_table(tmp_path):
    path = tmp_path / "traj.csv"
    path.write_text("t,roll,pitch,yaw,altitude\n0,0,0,0,1\n2.005,0.3,0,0.1,1.5\n")
    shapes = [cfg(), cfg(reference_shape="sine"), cfg(reference_shape="chirp"),
              cfg(reference_shape="multisine"), cfg(reference_shape="staircase"),
              cfg(reference_shape="file", reference_file=str(path))]
    for signal in map(reference_signal, shapes):
        table = signal.table(T_NS[::37])
        one = [list(vars(signal.at(int(t))).values()) for t in T_NS[::37]]
        assert np.array_equal(table, np.array(one)), signal.shape


def test_steps_stay_the_paper_s_schedule():
    assert isinstance(reference_signal(cfg()), StepSchedule)
    paper = reference_signal(cfg()).table(np.array([0, 999_999_999, 1_000_000_000]))
    assert paper.tolist() == [[0, 0, 0, 0], [0, 0, 0, 0], [0.1, 0.1, 0.1, 1.0]]


def test_a_scenario_s_trajectory_file_is_found_beside_the_scenario_file(tmp_path):
    (tmp_path / "traj.csv").write_text("t,roll,pitch,yaw,altitude\n0,0,0,0,1\n5,0.1,0,0,1\n")
    scenario_file = tmp_path / "tracking.yaml"
    scenario_file.write_text("quad_plant:\n  ros__parameters:\n    reference_shape: file\n"
                             "    reference_file: traj.csv\n")
    scenario = build("none", "pid", extra_files=[scenario_file])
    assert scenario.value("quad_plant", "reference_file") == str(tmp_path / "traj.csv")
    assert scenario.reference().at(5_000_000_000).roll == 0.1


def test_a_missing_trajectory_file_is_refused_before_anything_starts(tmp_path):
    with pytest.raises(ScenarioError, match="reference_file .*nowhere.csv.*No such file"):
        build("none", "pid", {"quad_plant": {"reference_shape": "file",
                                             "reference_file": str(tmp_path / "nowhere.csv")}})
    with pytest.raises(ScenarioError, match="needs reference_file"):
        build("none", "pid", {"quad_plant": {"reference_shape": "file"}})


def test_a_constant_error_tracks_to_its_integrals():
    t = np.linspace(0.0, 2.0, 201)
    m = axis_tracking("altitude", t, np.ones_like(t), np.full_like(t, 1.5), np.full_like(t, 3.0))
    assert (m.rms_error, m.peak_error, m.control_effort) == pytest.approx((0.5, 0.5, 3.0))
    assert (m.iae, m.ise, m.itae) == pytest.approx((1.0, 0.5, 1.0))


def test_a_sine_run_is_scored_as_tracking_and_has_no_step_metrics():
    sine = quadsil.simulate("none", "pid", duration=4.0,
                            params={"quad_plant:reference_shape": "sine"})
    assert sine.manifest["reference_shape"] == "sine"
    assert run_metrics(sine.data) == [] and sine.metrics() == []
    roll = tracking_metrics(sine.data)[0]
    assert roll.axis == "roll" and 0.0 < roll.rms_error < roll.peak_error <= 0.2
    steps = quadsil.simulate("none", "pid", duration=4.0)
    assert len(steps.metrics()) == 4 and steps.manifest["reference_shape"] == "steps"
