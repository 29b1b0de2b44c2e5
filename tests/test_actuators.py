"""What the actuators did, and the plot views that show it: delivered wrench, saturation,
rotor speeds and limits, the PSD of any signal (issue 26; core)."""

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

import quadsil
from quad_contract.vehicle import QuadParams
from run_analysis import actuators, columns, figures
from run_analysis.cli import main as analysis_main
from run_analysis.plot import labelled, plot_runs, seed_groups, signal_psds

VEHICLE = QuadParams()


@pytest.fixture(scope="module")
def saturating():
    """Backstepping's roll step asks for more than 0.15 N m for a few steps."""
    return quadsil.simulate("none", "backstepping", duration=2.0).data


def test_the_fractions_count_the_steps_at_each_limit():
    w = np.full((10, 4), 300.0)
    w[:3, 0] = VEHICLE.max_rotor_speed  # rotor 1 at its top speed 3 of 10 steps
    w[9, 1] = 0.0                       # rotor 2 stopped once
    u = np.zeros((10, 4))
    u[:2, 1] = 0.2                      # U2 beyond +0.15 twice
    u[5, 2] = -0.151                    # U3 beyond -0.15 once
    u[7, 3] = 0.15                      # U4 at the limit, not beyond it
    u[8, 3] = np.nan                    # a step with no value is left out
    got = actuators.saturation_fractions(u, w, VEHICLE)
    assert got == {"rotor_1": 0.3, "rotor_2": 0.1, "rotor_3": 0.0, "rotor_4": 0.0,
                   "u2": 0.2, "u3": 0.1, "u4": 0.0}


def test_the_rotors_deliver_what_was_applied_until_a_limit_holds(saturating):
    delivered = actuators.delivered_wrench(saturating.rotor_speeds, VEHICLE)
    free = np.all(np.abs(saturating.applied[:, 1:]) <= VEHICLE.max_torque, axis=1)
    assert 0 < np.count_nonzero(~free) < len(free)
    np.testing.assert_allclose(delivered[free], saturating.applied[free], rtol=1e-9, atol=1e-12)
    assert saturating.applied[:, 1].max() > VEHICLE.max_torque
    assert delivered[:, 1].max() == pytest.approx(VEHICLE.max_torque, rel=1e-9)
    fractions = actuators.saturation_fractions(saturating.applied, saturating.rotor_speeds,
                                               VEHICLE)
    assert fractions["u2"] == np.count_nonzero(np.abs(saturating.applied[:, 1]) > 0.15) / len(free)


def test_the_vehicle_is_the_plant_s_in_the_run_s_params(tmp_path):
    (tmp_path / "params.yaml").write_text(
        "quad_plant:\n  ros__parameters:\n    mass: 0.8\n    max_torque: 0.2\n"
        "controller:\n  ros__parameters:\n    mass: 0.5\n")
    vehicle = actuators.vehicle_of(tmp_path)
    assert (vehicle.mass, vehicle.max_torque) == (0.8, 0.2)
    assert vehicle.max_rotor_speed == VEHICLE.max_rotor_speed


def test_the_commands_figure_draws_applied_delivered_and_the_torque_limits(saturating, tmp_path,
                                                                           monkeypatch):
    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    figures.commands_figure(tmp_path / "c", {"backstepping": saturating}, "caption",
                            {"backstepping": VEHICLE})
    [fig] = drawn
    u1, u2 = fig.axes[0], fig.axes[1]
    levels = sorted(line.get_ydata()[0] for line in u2.lines if line.get_label().startswith("limit"))
    assert levels == [-0.15, 0.15]
    assert not any(line.get_label().startswith("limit") for line in u1.lines)
    labels = {line.get_label(): line for line in u2.lines}
    np.testing.assert_array_equal(labels["applied (command + noise)"].get_ydata(),
                                  saturating.applied[:, 1])
    assert max(labels["delivered by the rotors"].get_ydata()) == pytest.approx(0.15)
    assert u1.get_title(loc="left") == "backstepping"


def test_the_rotor_and_saturation_figures_show_limits_and_values(saturating, tmp_path,
                                                                 monkeypatch):
    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: drawn.append(fig) or [])
    figures.rotors_figure(tmp_path / "r", {"b": saturating}, {"b": VEHICLE}, "caption")
    fractions = actuators.saturation_fractions(saturating.applied, saturating.rotor_speeds, VEHICLE)
    figures.saturation_figure(tmp_path / "s", {"b": fractions}, "caption")
    rotors, saturation = drawn
    for ax in rotors.axes:   # each limit drawn where it is in view, else said in the panel
        drawn_at = {line.get_ydata()[0] for line in ax.lines
                    if line.get_label().startswith(("limit", "0 rad/s"))}
        said = " ".join(t.get_text() for t in ax.texts)
        assert all(level in drawn_at or f"{level:g} rad/s" in said for level in (1000.0, 0.0))
    [bars] = saturation.axes
    texts = [t.get_text() for t in bars.texts]
    assert texts[4] == figures.percent_label(100 * fractions["u2"]) and texts[4] != "0.0"
    assert bars.get_ylim()[1] > 100 * fractions["u2"]  # the short saturation is not flattened


def test_the_psd_of_a_signal_peaks_at_its_frequency(saturating):
    t = saturating.t
    euler = saturating.euler.copy()
    euler[:, 0] = np.sin(2 * np.pi * 5.0 * t)
    run = dataclasses.replace(saturating, euler=euler)
    [(f, pxx, unit)] = signal_psds({"run": run}, ["roll_rad"]).values()
    assert f[np.argmax(pxx)] == pytest.approx(5.0, abs=0.2) and unit == "rad"


def test_plot_draws_every_view_and_refuses_an_unknown_signal_first(tmp_path, capsys, monkeypatch):
    out = tmp_path / "runs"
    quadsil.campaign({"controllers": ["pid"], "noises": ["brown"], "scales": [1.0],
                      "injections": ["actuator"], "seeds": 2, "duration": 1.0},
                     out=out, jobs=1, engine="simulate")
    run_dir, other_seed = sorted((out / "runs").iterdir())
    assert analysis_main(["plot", str(run_dir), "--psd", "roll", "--out", str(tmp_path / "no")]) == 2
    [line] = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("error: signal 'roll': expected one of t_s, x_m") and "roll_rad" in line
    assert not (tmp_path / "no").exists()
    # Drawn, not written: the files are the graph tests' (test_report.py, plot's CLI).
    monkeypatch.setattr(figures, "save", lambda fig, stem: [Path(f"{stem}.png")])
    written = plot_runs([run_dir], tmp_path / "plots", psd=["noise_u2_nm"])
    assert {p.stem for p in written} == {"responses", "commands", "rotors", "saturation", "psd"}
    two = plot_runs([run_dir, other_seed], tmp_path / "plots")
    assert {p.stem for p in two} == {"responses", "commands", "rotors", "saturation", "metrics"}
    assert set(columns.NAMES) == set(quadsil.load(run_dir).columns())
    groups = seed_groups(labelled([run_dir, other_seed]))
    assert list(groups) == ["pid, brown, 2 seeds"] and len(groups["pid, brown, 2 seeds"]) == 2
    copy = shutil.copytree(run_dir, run_dir.with_name("copy"))
    assert len(seed_groups(labelled([run_dir, copy]))) == 2  # one seed twice: not a group


def test_plot_refuses_more_runs_than_a_figure_tells_apart_before_reading_any(tmp_path):
    with pytest.raises(ValueError, match=f"^{figures.MAX_SERIES + 1} runs: one figure tells at "
                                         f"most {figures.MAX_SERIES} apart"):
        plot_runs([tmp_path / f"r{k}" for k in range(figures.MAX_SERIES + 1)], tmp_path / "out")
    assert not (tmp_path / "out").exists()
