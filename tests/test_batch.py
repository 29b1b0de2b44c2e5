"""The batch engine (issue 41): each run of a batch equals simulate's run of the same
scenario, and each fast part equals its plain twin."""

import numpy as np
import pytest

import quadsil
from noise_injector.colored import HeldNoise
from quad_contract.params import stack_values
from quad_contract.references import StepSchedule
from quad_contract.vehicle import (QuadParams, rotor_speeds, rotor_speeds_many, stack_vehicles,
                                   wrench_from_rotor_speeds, wrench_many)
from quad_plant import jit, model
from quadsil.scenario import run_keys
from quadsil.scenario.files import build
from quadsil.engines.batch import batch_key, simulate_scenarios
from quadsil.engines.closed_loop import simulate_scenario
from quadsil.scenario.files import ScenarioError

SHORT = {"quad_plant": {"reference_times": [0.0, 0.2]}}   # a step at 0.2 s of a 1 s run
RNG = np.random.default_rng(41)


def scenario(noise="brown", law="backstepping", seed=0, duration=1.0, **sections):
    overrides = {name: dict(values) for name, values in SHORT.items()}
    for section, values in sections.items():
        overrides.setdefault(section, {}).update(values)
    return build(noise, law, overrides,
                           named={run_keys.DURATION: duration, run_keys.SEED: seed})


def assert_runs_equal(batch, plain):
    """States and every signal within 1e-9 relative (1e-12 absolute near zero), the
    same status and the same last row."""
    assert batch.manifest["status"] == plain.manifest["status"]
    assert batch.manifest["plant_report"] == plain.manifest["plant_report"]
    for name in ("t", "position", "velocity", "euler", "reference", "command", "noise",
                 "applied", "rotor_speeds"):
        np.testing.assert_allclose(getattr(batch, name), getattr(plain, name), rtol=1e-9,
                                   atol=1e-12, err_msg=name)


def test_every_law_and_color_of_a_batch_equals_simulate_run_by_run():
    runs = [scenario(noise, law, seed) for law in ("pid", "lyapunov", "backstepping")
            for noise in ("white", "pink", "brown", "blue", "purple") for seed in (0, 1)]
    for batch, run in zip(simulate_scenarios(runs), runs):
        assert batch.manifest["engine"] == "batch"
        assert_runs_equal(batch, simulate_scenario(run))


def test_vehicles_and_gains_may_differ_run_by_run_inside_one_batch():
    runs = [scenario("white", "pid", 0, quad_plant={"mass": mass, "inertia_x": ix},
                     controller={"inertia_y": iy, "pid.kp": [0.82, kp, 0.14, 0.13]})
            for mass, ix, iy, kp in ((0.5, 6e-3, 7.5e-3, 0.12), (0.8, 9e-3, 6e-3, 0.2),
                                     (0.65, 7.5e-3, 9e-3, 0.05))]
    results = simulate_scenarios(runs)
    for batch, run in zip(results, runs):
        assert_runs_equal(batch, simulate_scenario(run))
    rolls = [r.euler[:, 0] for r in results]
    assert not np.allclose(rolls[0], rolls[1])  # the sweep changed something


def test_a_run_that_diverges_stops_at_its_step_and_the_others_fly_on():
    runs = [scenario("white", "pid", 0, quad_plant={"divergence_tilt": tilt})
            for tilt in (0.05, 1.5, 0.08)]
    results = simulate_scenarios(runs)
    assert [r.manifest["status"] for r in results] == ["diverged", "finished", "diverged"]
    assert len(results[0].t) < len(results[2].t) < len(results[1].t) == 101
    for batch, run in zip(results, runs):
        assert_runs_equal(batch, simulate_scenario(run))


def test_a_law_without_batched_runs_run_by_run_with_the_same_results():
    runs = [scenario("pink", law, seed) for law in ("examples.pd_law:PDLaw",
                                                    "examples.pd_law:BatchedPDLaw")
            for seed in (0, 1)]
    results = simulate_scenarios(runs)
    for batch, run in zip(results, runs):
        assert_runs_equal(batch, simulate_scenario(run))
    np.testing.assert_allclose(results[0].euler, results[2].euler, rtol=1e-9, atol=1e-12)


def test_a_run_by_run_law_that_raises_fails_its_own_run_only():
    runs = [scenario("white", "pid"), scenario("white", "tests.plugin_laws:LateRaisingLaw"),
            scenario("white", "tests.nan_law:NaNLaw")]
    ok, raised, nan = simulate_scenarios(runs)
    assert ok.manifest["status"] == "finished" and len(ok.t) == 101
    assert isinstance(raised, ZeroDivisionError)
    with pytest.raises(ValueError) as plain:
        simulate_scenario(runs[2])
    assert isinstance(nan, ValueError) and str(nan) == str(plain.value)


def test_the_runs_of_a_batch_share_their_time_base():
    with pytest.raises(ValueError, match="share a time base"):
        simulate_scenarios([scenario(duration=1.0), scenario(duration=2.0)])
    assert batch_key(scenario(law="pid")) == batch_key(scenario(law="backstepping"))


def test_what_only_the_graph_runs_is_refused_by_the_batch_engine():
    with pytest.raises(ScenarioError, match="the graph runs it"):
        simulate_scenarios([scenario(noise_injector={"injection": "sensor"})])


# The fast parts and their plain twins.

def random_vehicles(n):
    return [QuadParams(mass=RNG.uniform(0.4, 1.0), inertia_x=RNG.uniform(5e-3, 1e-2),
                       inertia_y=RNG.uniform(5e-3, 1e-2), inertia_z=RNG.uniform(1e-2, 2e-2),
                       max_torque=RNG.uniform(0.05, 0.2)) for _ in range(n)]


@pytest.mark.parametrize("kernel", jit.KERNELS)
def test_step_many_equals_step_run_by_run(kernel, monkeypatch):
    if kernel == "numba" and jit.numba is None:
        pytest.skip("Numba is not installed (the jit extra)")
    monkeypatch.setenv("QUADSIL_JIT", "1" if kernel == "numba" else "0")
    assert jit.kernel_name() == kernel
    vehicles = random_vehicles(20)
    x = RNG.normal(0, 0.4, (12, 20))
    u = np.vstack([[v.mass * v.gravity * RNG.uniform(0.5, 1.5) for v in vehicles],
                   RNG.normal(0, 0.2, (3, 20))])   # torques past max_torque too
    stepped, w = jit.stepper()(x, u, stack_vehicles(vehicles), 0.001, 10)
    for i, vehicle in enumerate(vehicles):
        plain, plain_w = model.step(x[:, i], u[:, i], vehicle, 0.001, 10)
        if kernel == "numba":   # the scalar loop itself, compiled
            np.testing.assert_array_equal(stepped[:, i], plain)
        np.testing.assert_allclose(stepped[:, i], plain, rtol=1e-13, atol=1e-15)
        np.testing.assert_array_equal(w[:, i], plain_w)
        np.testing.assert_allclose(wrench_many(w, stack_vehicles(vehicles))[:, i],
                                   wrench_from_rotor_speeds(plain_w, vehicle), rtol=1e-15)


def test_rotor_speeds_many_serves_one_run_to_the_bit():
    vehicle = QuadParams()
    for u in ([6.4, 0.3, -0.2, 0.01], [0.0, 0.0, 0.0, 0.0], [100.0, 0.0, 0.0, -5.0]):
        np.testing.assert_array_equal(rotor_speeds_many(np.array(u), vehicle),
                                      rotor_speeds(np.array(u), vehicle))


def test_divergence_many_names_the_runs_divergence_names():
    x = np.zeros((12, 5))
    x[6, 1], x[7, 2], x[2, 3], x[4, 4] = 1.6, -1.6, -3.0, np.nan
    mask = model.divergence_many(x, np.full(5, 1.5), np.full(5, -2.0))
    assert list(mask) == [bool(model.divergence(x[:, i], 1.5, -2.0)) for i in range(5)]
    assert list(mask) == [False, True, True, True, True]


def test_noise_samples_equal_the_streams_values():
    t_ns = np.arange(0, 301) * 10_000_000
    for color in ("white", "pink", "brown", "blue", "purple"):
        plain = HeldNoise(color, 0.02, [0.1, 0.2, 0.3, 0.4], 7)
        values = HeldNoise(color, 0.02, [0.1, 0.2, 0.3, 0.4], 7).samples(t_ns)
        np.testing.assert_allclose(values, [plain.at(int(t)) for t in t_ns], rtol=0,
                                   atol=1e-12)


def test_a_read_stream_refuses_samples():
    stream = HeldNoise("white", 0.01, [1.0], 0)
    stream.at(0)
    with pytest.raises(ValueError, match="fresh stream"):
        stream.samples(np.array([0]))


def test_a_step_table_equals_the_schedule_at_each_time():
    schedule = StepSchedule([0.0, 1.0, 2.5], [0.0, 0.1, -0.1], [0, 0, 0.2], [0, 0.1, 0.1], [0, 1, 2])
    t_ns = np.array([0, 999_999_999, 1_000_000_000, 2_499_999_999, 2_500_000_000, 9_000_000_000])
    assert [tuple(row) for row in schedule.table(t_ns)] == [
        (r.roll, r.pitch, r.yaw, r.altitude) for r in (schedule.at(int(t)) for t in t_ns)]


def test_stacked_values_are_rows_of_runs_and_shared_texts():
    stacked = stack_values([{"k": [1.0, 2.0], "g": 3.0, "mode": "error"},
                            {"k": [4.0, 5.0], "g": 6.0, "mode": "error"}])
    np.testing.assert_array_equal(stacked["k"], [[1.0, 4.0], [2.0, 5.0]])
    np.testing.assert_array_equal(stacked["g"], [3.0, 6.0])
    assert stacked["mode"] == "error"
    with pytest.raises(ValueError, match="share their text"):
        stack_values([{"mode": "error"}, {"mode": "measurement"}])


# The Python API.

def test_simulate_batch_gives_simulate_s_runs_for_each_point_and_seed():
    done = []
    sims = quadsil.simulate_batch("brown", "pid", seeds=[3, 1], sweep={"quad_plant:mass": [0.5, 0.8]},
                                  duration=1.0, params=["quad_plant:reference_times=[0.0,0.2]"],
                                  progress=lambda n, total: done.append((n, total)))
    assert [s.manifest["tags"]["quad_plant:mass"] for s in sims] == [0.5, 0.5, 0.8, 0.8]
    assert done == [(4, 4)]
    one = quadsil.simulate("brown", "pid", seed=1, duration=1.0,
                           params={"quad_plant:mass": 0.8, "quad_plant:reference_times": [0.0, 0.2]})
    assert_runs_equal(sims[3], one)


@pytest.mark.parametrize("kwargs, says", [
    ({"seeds": [1, 1]}, "seeds: expected distinct integers >= 0"),
    ({"seeds": "12"}, "seeds: expected an iterable of integers"),
    ({"sweep": {"quad_plant:mass": 0.5}}, "sweep: expected {'NODE:NAME': [values, ...]}"),
    ({"sweep": {"quad_plant:mass": [-1.0]}}, "mass"),
])
def test_simulate_batch_refuses_bad_input_in_one_line(kwargs, says):
    with pytest.raises(ValueError, match=says.replace("[", r"\[").replace("{", r"\{")) as err:
        quadsil.simulate_batch("white", "pid", duration=1.0, **kwargs)
    assert "\n" not in str(err.value)


# A campaign's batches.

def spec_tasks(tmp_path, **keys):
    from quadsil.campaigns import campaign_spec
    spec = campaign_spec.load_spec({"controllers": ["pid", "backstepping"], "noises": ["white"],
                                    "scales": [1.0], "injections": ["actuator"], "seeds": 5,
                                    "duration": 1.0, **keys}, engine="batch")
    return [spec.task(run, tmp_path / run.name) for run in spec.runs()]


def test_a_campaign_is_cut_into_even_batches_one_a_job_or_of_at_most_a_chunk(tmp_path):
    from quadsil.campaigns.driver import batches
    todo = spec_tasks(tmp_path)
    assert [len(b.runs) for b in batches(todo, jobs=2)] == [5, 5]   # laws share a batch
    assert [len(b.runs) for b in batches(todo, jobs=1, chunk=4)] == [3, 3, 4]
    assert [r.run_dir for b in batches(todo, jobs=3) for r in b.runs] == [t.run_dir for t in todo]


def test_a_batch_holds_as_many_runs_as_its_rows_allow(tmp_path):
    from quadsil.engines import batch
    short, long = scenario(duration=1.0), scenario(duration=2000.0)
    assert batch.chunk_size(short) == batch.CHUNK
    assert batch.chunk_size(long) == batch.CHUNK_BYTES // (200_001 * batch.ROW_BYTES) == 5


def test_runs_of_another_duration_are_another_batch(tmp_path):
    from quadsil.campaigns.driver import batches
    todo = spec_tasks(tmp_path) + spec_tasks(tmp_path / "long", duration=2.0)
    assert sorted({b.runs[0].scenario.named(run_keys.DURATION) for b in batches(todo, jobs=1)}) == [1.0, 2.0]
    assert all(len({r.scenario.named(run_keys.DURATION) for r in b.runs}) == 1
               for b in batches(todo, jobs=1))


WINDY = {"drag_translational": [0.3, 0.3, 0.3], "wind_velocity": [3.0, 0.0, 0.0],
         "turbulence": "moderate", "gust_times": [0.3], "gust_duration": 0.4,
         "gust_velocity": [0.0, 2.0, 0.0], "disturbance_times": [0.5],
         "disturbance_durations": [0.05], "disturbance_torque": [0.01, 0.0, 0.0]}


def test_disturbed_and_paper_runs_of_one_batch_each_equal_simulate():
    """Turbulence of two seeds and two intensities, a gust and a torque pulse, beside a
    run of the paper's model and a chirp's: each as simulate flies it."""
    runs = [scenario("brown", law, seed, quad_plant={**WINDY, "turbulence": level})
            for law in ("pid", "backstepping") for seed in (0, 1)
            for level in ("light", "severe")] + [
        scenario("brown", "pid", 0), scenario("white", "lyapunov", 2, quad_plant={
            "reference_shape": "chirp", "reference_start": 0.1, "reference_chirp_time": 0.8})]
    results = simulate_scenarios(runs)
    for batch, run in zip(results, runs):
        assert_runs_equal(batch, simulate_scenario(run))
    assert not np.allclose(results[0].position, results[1].position)   # the intensity
    assert results[-2].manifest["disturbances"] == {}
    assert results[-1].manifest["reference_shape"] == "chirp"


def test_step_disturbed_many_equals_step_disturbed_run_by_run():
    vehicles = random_vehicles(8)
    x = RNG.normal(0, 0.4, (12, 8))
    u = np.vstack([[v.mass * v.gravity for v in vehicles], RNG.normal(0, 0.05, (3, 8))])
    outside = [RNG.uniform(0, 1, (3, 8)), RNG.normal(0, 3, (3, 8)), RNG.normal(0, 1, (3, 8)),
               RNG.normal(0, 0.01, (3, 8))]
    stepped, w = model.step_disturbed_many(x, u, stack_vehicles(vehicles), 0.001, 10, *outside)
    for i, vehicle in enumerate(vehicles):
        plain, plain_w = model.step_disturbed(x[:, i], u[:, i], vehicle, 0.001, 10,
                                              *(o[:, i] for o in outside))
        np.testing.assert_allclose(stepped[:, i], plain, rtol=1e-13, atol=1e-15)
        np.testing.assert_array_equal(w[:, i], plain_w)
