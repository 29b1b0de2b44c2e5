"""Sweeps of any parameter in a campaign spec, checked before anything runs (no ROS)."""

import json

import pytest

from quadsil.campaigns import campaign_spec
from quadsil.scenario.files import ScenarioError

BASE = {"controllers": ["pid", "backstepping"], "noises": ["white"], "scales": [1.0],
        "injections": ["actuator"], "seeds": 2, "duration": 1.0}


def test_a_sweep_multiplies_the_runs_and_each_run_carries_its_coordinates():
    spec = campaign_spec.load_spec({**BASE, "sweep": {"quad_plant:mass": [0.52, 0.78],
                                                 "controller:backstepping.roll": [[10.0, 6.9]]}})
    runs = spec.runs()
    assert len(runs) == 2 * 2 * 1 * 2   # controllers x masses x gains x seeds
    task = spec.task(runs[0], campaign_spec.Path("x"))
    assert task.tags["quad_plant:mass"] == 0.52
    assert task.scenario.sections["quad_plant"]["mass"] == 0.52
    # the controller's own model keeps the nominal mass: the sweep is a model mismatch
    assert task.scenario.value("controller", "mass") == 0.65
    assert runs[0].name == ("pid_white_x1_actuator_quad_plant.mass=0.52_"
                            "controller.backstepping.roll=[10.0,6.9]_seed0")
    assert len({r.name for r in runs}) == len(runs)


@pytest.mark.parametrize("sweep, named", [
    ({"quad_plant:masss": [1.0]}, "sweep: quad_plant: unknown key 'masss'; did you mean 'mass'?"),
    ({"quad_plant:mass": []}, "sweep: quad_plant:mass: expected a non-empty list"),
    ({"quad_plant:mass": 0.5}, "sweep: quad_plant:mass: expected a non-empty list"),
    ({"quad_plant:mass": [0.5, "heavy"]}, "sweep: quad_plant:mass: values of mixed types"),
    ({"quad_plant:mass": [0.5, True]}, "sweep: quad_plant:mass: values of mixed types"),
    ({"quad_plant:mass": [0.5, -1.0]}, "sweep: quad_plant: mass: expected a number >= 0.001"),
    ({"quad_plant:mass": [0.5, 0.5]}, "sweep: quad_plant:mass: a value is given twice"),
    ({"mass": [0.5]}, "sweep: mass: expected NODE:NAME"),
    ({"noise_injector:seed": [1, 2]}, "sweep: noise_injector:seed: set by the spec's seeds"),
    ({"nowhere:mass": [0.5]}, "unknown node 'nowhere'"),
])
def test_a_bad_sweep_is_one_line_naming_the_key(sweep, named):
    with pytest.raises(ScenarioError) as err:
        campaign_spec.load_spec({**BASE, "sweep": sweep})
    assert named in str(err.value) and "\n" not in str(err.value)


def test_the_api_raises_the_same_value_error_before_anything_starts(tmp_path):
    import quadsil
    with pytest.raises(ValueError, match="sweep: quad_plant:mass: values of mixed types"):
        quadsil.campaign({**BASE, "sweep": {"quad_plant:mass": [0.5, "x"]}}, out=tmp_path / "c")
    assert not (tmp_path / "c").exists()


def test_the_statistics_group_by_every_swept_coordinate():
    from run_analysis.statistics import campaign_statistics, swept_point
    point = swept_point({"tags": {"scale": 1.0, "quad_plant:mass": 0.52,
                                  "controller:pid.kp": [1, 2]}})
    assert point == {"controller:pid.kp": json.dumps([1, 2]), "quad_plant:mass": 0.52}
    records = [{"controller": "pid", "noise": "white", "scale": 1.0, "injection": "actuator",
                "quad_plant:mass": mass, "seed": seed, "status": "finished", "engine": "graph",
                "run_dir": "r",
                "axis": "altitude", "rise_time": 1.0, "overshoot": 0.0, "settling_time": 2.0,
                "steady_state_error": mass - 0.65}
               for mass in (0.52, 0.78) for seed in (0, 1)]
    rows = campaign_statistics(records)
    assert [(r["quad_plant:mass"], r["runs"]) for r in rows] == [(0.52, 2), (0.78, 2)]
    assert rows[1]["steady_state_error_mean"] == pytest.approx(0.13)


@pytest.mark.parametrize("extra, says", [
    # each ran for over a minute with no output, or raised OverflowError (issue 25)
    ({"seeds": 10_000_000}, "20000000 runs; more than 5000 must be asked for (--max-runs"),
    # a list of 10^12 seeds was built before the count was looked at: a bare MemoryError
    ({"seeds": 10**12}, "2000000000000 runs; more than 5000 must be asked for"),
    ({"sweep": {"quad_plant:mass": [0.5 + 0.001 * i for i in range(300)],
                "quad_plant:arm_length": [0.2 + 0.001 * i for i in range(300)]}},
     "360000 runs; more than 5000"),
    ({"scales": [1e200]}, "scales: expected numbers from 0 to 1000"),
    ({"controllers": ["external"]}, "external waits for a controller from outside each run"),
    ({"controllers": ["px4"]}, "px4 waits for a controller from outside each run"),
])
def test_a_spec_too_large_or_unrunnable_is_refused_saying_why(extra, says):
    with pytest.raises(ScenarioError, match=None) as err:
        campaign_spec.load_spec({**BASE, **extra})
    assert says in str(err.value)


def test_the_bound_is_the_caller_s_to_raise():
    with pytest.raises(ScenarioError, match="14 runs; more than 13 must be asked for"):
        campaign_spec.load_spec({**BASE, "seeds": 7}, max_runs=13)
    assert len(campaign_spec.load_spec({**BASE, "seeds": 7}, max_runs=14).runs()) == 14


@pytest.mark.parametrize("extra, key, reader", [
    ({"sweep": {"controller:pid.kp": [[0.82, 0.12, 0.14, 0.13], [1.0, 0.12, 0.14, 0.13]]}},
     "sweep: controller:pid.kp", "pid"),
    ({"params": ["controller:lyapunov.kz=3.0"]}, "params: controller:lyapunov.kz", "lyapunov"),
    ({"sweep": {"controller:betaflight.yaw_gain": [1.0, 2.0]}},
     "sweep: controller:betaflight.yaw_gain", "betaflight"),
])
def test_a_controller_key_no_controller_of_the_campaign_reads_is_refused(extra, key, reader):
    """Accepted, such a sweep gave statistics rows a pid.kp coordinate that changed
    nothing (issue 42); once a controller of the campaign reads it, it is accepted."""
    spec = {**BASE, "controllers": ["backstepping"], **extra}
    with pytest.raises(ScenarioError) as refused:
        campaign_spec.load_spec(spec)
    assert f"{key}: none of this campaign's controllers (backstepping) reads it" in \
        str(refused.value)
    if reader != "betaflight":   # a Betaflight campaign needs the firmware installed
        assert campaign_spec.load_spec({**spec, "controllers": ["backstepping", reader]}).runs()


def test_a_sweep_whose_run_folder_names_are_too_long_is_refused_before_any_run():
    """Long sweep values made folder names over 255 bytes: OSError once the campaign ran."""
    long_gains = [[0.1234567890123 + i for i in range(4)], [0.9876543210987 + i for i in range(4)]]
    spec = {**BASE, "sweep": {"controller:pid.kp": long_gains,
                              "controller:pid.ki": long_gains, "controller:pid.kd": long_gains}}
    with pytest.raises(ScenarioError, match=r"its folder name is \d+ bytes, more than the 255"):
        campaign_spec.load_spec(spec)


def test_each_run_s_scenario_is_the_one_its_own_build_gives_seed_and_all():
    """The spec builds a scenario once per coordinates but the seed and sets each run's
    seed on it (the fast path); building each run whole (build_run) is its plain twin."""
    spec = campaign_spec.load_spec({**BASE, "seeds": [0, 3, 11], "scales": [0.5, 2],
                                    "sweep": {"quad_plant:mass": [0.52, 0.78]}})
    runs = spec.runs()
    assert len(runs) == 2 * 2 * 2 * 3   # controllers, masses, scales, seeds
    for run in runs:
        fast = spec.task(run, campaign_spec.Path("x")).scenario
        plain = spec.build_run(run)
        assert fast.sections == plain.sections and fast.files == plain.files
        assert list(fast.sections["noise_injector"]) == list(plain.sections["noise_injector"])
        assert fast.value("noise_injector", "seed") == run.seed


def test_a_turbulent_run_s_plant_draws_from_the_run_s_seed_on_the_fast_path_too():
    """The fast path set the seed on the noise injector only: every run of a turbulence
    sweep flew seed 0's turbulence (its plant's copy of the seed was the seedless build's)."""
    spec = campaign_spec.load_spec({**BASE, "seeds": [0, 3], "params": [
        "quad_plant:drag_translational=[0.3,0.3,0.3]", "quad_plant:wind_velocity=[2.0,0.0,0.0]"],
        "sweep": {"quad_plant:turbulence": ["light", "severe"]}})
    for run in spec.runs():
        fast = spec.task(run, campaign_spec.Path("x")).scenario
        assert fast.sections == spec.build_run(run).sections
        assert fast.value("quad_plant", "seed") == run.seed


def test_a_campaign_sweeps_a_reference_s_frequency():
    spec = campaign_spec.load_spec({**BASE, "seeds": 1, "params": [
        "quad_plant:reference_shape=sine"], "sweep": {"quad_plant:reference_frequency": [0.5, 2.0]}})
    frequencies = {spec.task(run, campaign_spec.Path("x")).scenario.reference().frequency
                   for run in spec.runs()}
    assert frequencies == {0.5, 2.0}
