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
