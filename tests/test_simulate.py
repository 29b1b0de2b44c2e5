"""quadsil.simulate: the graph's closed loop in this process, and how close it is."""

import numpy as np
import pytest

import quadsil
from helpers.cli import finished_run
from run_analysis.reader import load_run

ARRAYS = ("t", "position", "velocity", "euler", "reference", "command", "noise", "applied")


def test_simulate_gives_a_run_like_result_without_ros():
    sim = quadsil.simulate("brown", "pid", duration=2.0, seed=1)
    assert sim.status == "finished" and sim.manifest["engine"] == "simulate"
    assert sim.t.shape == (201,) and sim.euler.shape == (201, 3)
    assert np.any(sim.noise != 0) and np.allclose(sim.applied, sim.command + sim.noise)
    assert {m.axis for m in sim.metrics()} == {"roll", "pitch", "yaw", "altitude"}
    assert sim.columns()["t_s"][-1] == pytest.approx(2.0)
    assert {"t", "euler", "position"} <= set(dir(sim)) and "simulate" in dir(quadsil)


def test_simulate_refuses_what_only_the_graph_runs():
    with pytest.raises(ValueError, match="'external' joins a graph of processes"):
        quadsil.simulate("none", "external")
    with pytest.raises(ValueError, match="injection 'sensor': simulate adds noise to the "
                                         "command only"):
        quadsil.simulate("white", "pid", params={"noise_injector:injection": "sensor"})


def test_a_diverging_simulation_ends_diverged_as_the_plant_does():
    sim = quadsil.simulate("none", "pid", duration=2.0,
                           params={"quad_plant:divergence_tilt": 0.05})
    assert sim.status == "diverged" and sim.t[-1] < 2.0
    assert "|roll|" in sim.manifest["plant_report"]["message"]


@pytest.mark.graph
def test_simulate_equals_the_graph_in_lockstep(runs_dir):
    """Same plant, law and noise stream: equal to 1e-9 (the state crosses the wire as a
    quaternion, so the last digits differ)."""
    graph = load_run(finished_run(runs_dir, "brown_a", "brown", "backstepping",
                                  "--duration", "3", "--seed", "4"))
    sim = quadsil.simulate("brown", "backstepping", duration=3.0, seed=4)
    for name in ARRAYS:
        assert getattr(sim, name) == pytest.approx(getattr(graph, name), abs=1e-9), name
    assert sim.rotor_speeds == pytest.approx(graph.rotor_speeds, rel=1e-9)
    ours, theirs = sim.metrics(), quadsil.load(runs_dir / "brown_a").metrics()
    assert [m.axis for m in ours] == [m.axis for m in theirs]
    numbers = [[v for v in m.as_dict().values() if not isinstance(v, str)] for m in ours]
    expected = [[v for v in m.as_dict().values() if not isinstance(v, str)] for m in theirs]
    assert np.allclose(np.array(numbers, float), np.array(expected, float), atol=1e-6,
                       equal_nan=True)


BEYOND_STEPS = {"quad_plant:reference_shape": "file",
                "quad_plant:drag_translational": [0.3, 0.3, 0.3],
                "quad_plant:wind_velocity": [3.0, 0.0, 0.0], "quad_plant:turbulence": "moderate",
                "quad_plant:gust_times": [1.5], "quad_plant:gust_velocity": [0.0, 2.0, 0.0],
                "quad_plant:disturbance_times": [2.0], "quad_plant:disturbance_durations": [0.01],
                "quad_plant:disturbance_torque": [0.01, 0.0, 0.0]}


@pytest.mark.graph
def test_simulate_equals_the_graph_with_wind_gusts_a_torque_and_a_trajectory_file(tmp_path):
    """The same test as on steps, on a run with every kind of disturbance and a file."""
    from helpers.cli import run_cli
    from quad_contract import topics
    from quadsil.api.checks import build_scenario
    from run_analysis.reader import messages

    trajectory = tmp_path / "traj.csv"
    trajectory.write_text("t,roll,pitch,yaw,altitude\n0,0,0,0,1\n1,0.05,0,0,1\n"
                          "3,0,-0.05,0.1,1.5\n")
    params = {**BEYOND_STEPS, "quad_plant:reference_file": str(trajectory)}
    options = [arg for key, value in params.items()
               for arg in ("-p", f"{key}={value}".replace(" ", ""))]
    out = tmp_path / "run"
    result = run_cli("brown", "backstepping", "--duration", "3", "--seed", "2", *options,
                     "--out", str(out))
    assert result.returncode == 0, result.stderr + result.stdout
    graph = load_run(out)
    sim = quadsil.simulate("brown", "backstepping", duration=3.0, seed=2, params=params)
    for name in ARRAYS:
        assert getattr(sim, name) == pytest.approx(getattr(graph, name), abs=1e-9), name
    assert np.ptp(graph.reference[:, 0]) == pytest.approx(0.05)   # the file's roll
    wind = np.array([[m.vector.x, m.vector.y, m.vector.z]
                     for _, _, m in messages(out / "bag", [topics.WIND])])
    expected = build_scenario("brown", "backstepping", duration=3.0, seed=2,
                              params=params).disturbances().air
    assert np.array_equal(wind, expected) and np.std(wind[:, 0]) > 0.1   # turbulent
    wrench = [m.wrench.torque.x for _, _, m in messages(out / "bag", [topics.EXTERNAL_WRENCH])]
    assert np.flatnonzero(wrench).tolist() == [200]                       # the 10 ms pulse
