"""A run in the formats people open: Parquet, MATLAB's .mat, PX4's ULog (read back by
Flight Review's own parser, pyulog), from the API and from python -m run_analysis export."""

import math

import numpy as np
import pytest

import quadsil
from helpers.cli import run_python
from quad_contract import frames
from run_analysis.columns import columns


@pytest.fixture(scope="module")
def sim():
    return quadsil.simulate("brown", "backstepping", duration=2.0,
                            params={"/**:mass": 0.7, "/**:max_rotor_speed": 900.0})


def test_parquet_holds_every_column(sim, tmp_path):
    import pandas
    frame = pandas.read_parquet(sim.to_parquet(tmp_path / "run.parquet"))
    expected = columns(sim.data)
    assert list(frame.columns) == list(expected)
    for name, values in expected.items():
        np.testing.assert_array_equal(frame[name].to_numpy(), values)


def test_a_mat_file_holds_every_column_and_what_names_the_run(sim, tmp_path):
    from scipy.io import loadmat
    mat = loadmat(sim.to_mat(tmp_path / "run.mat"), squeeze_me=True)
    for name, values in columns(sim.data).items():
        np.testing.assert_array_equal(mat[name], values)
    run = mat["run"]
    assert str(run["controller"]) == "backstepping" and str(run["noise"]) == "brown"
    assert int(run["seed"]) == 0


def test_a_ulog_reads_back_in_pyulog_under_px4_s_names_and_frames(sim, tmp_path):
    from pyulog import ULog
    log = ULog(str(sim.to_ulog(tmp_path / "run.ulg")))
    assert log.msg_info_dict["sys_name"] == "quadsil"
    names = {d.name for d in log.data_list}
    assert names == {"vehicle_attitude", "vehicle_attitude_setpoint", "vehicle_angular_velocity",
                     "vehicle_local_position", "vehicle_thrust_setpoint",
                     "vehicle_torque_setpoint", "actuator_motors"}
    data = sim.data
    attitude = log.get_dataset("vehicle_attitude").data
    np.testing.assert_array_equal(attitude["timestamp"], np.round(data.t * 1e6).astype(np.uint64))
    k = 150
    expected = frames.attitude_ned_frd(frames.euler_to_quaternion(*data.euler[k]))
    got = [attitude[f"q[{i}]"][k] for i in range(4)]
    assert got == pytest.approx(expected, abs=1e-6)       # float32 in the file
    position = log.get_dataset("vehicle_local_position").data
    assert position["z"] == pytest.approx(-data.position[:, 2], abs=1e-5)   # NED: down
    assert position["x"] == pytest.approx(data.position[:, 1], abs=1e-5)    # north = ENU y
    motors = log.get_dataset("actuator_motors").data
    assert motors["control[0]"] == pytest.approx(data.rotor_speeds[:, 0] / 900.0, rel=1e-6)
    thrust = log.get_dataset("vehicle_thrust_setpoint").data
    full = 4 * 3.13e-5 * 900.0 ** 2
    assert thrust["xyz[2]"] == pytest.approx(-data.command[:, 0] / full, rel=1e-6)
    torque = log.get_dataset("vehicle_torque_setpoint").data
    assert torque["xyz[1]"] == pytest.approx(-data.command[:, 2] / 0.15, rel=1e-5, abs=1e-7)


def test_the_rates_in_the_ulog_are_the_body_rates_of_the_recorded_angles(sim, tmp_path):
    from pyulog import ULog
    log = ULog(str(sim.to_ulog(tmp_path / "run.ulg")))
    rates = log.get_dataset("vehicle_angular_velocity").data
    euler = sim.data.euler
    k = 120
    d = (euler[k + 1] - euler[k - 1]) / (sim.data.t[k + 1] - sim.data.t[k - 1])
    p, q, r = frames.flu_to_frd(frames.euler_rates_to_body_rates(euler[k, 0], euler[k, 1], *d))
    assert [rates[f"xyz[{i}]"][k] for i in range(3)] == pytest.approx([p, q, r], rel=1e-4, abs=1e-7)


def test_export_writes_the_format_its_suffix_says_and_refuses_others_in_one_line(sim, tmp_path):
    from run_analysis.exports import export, optional
    for suffix in (".csv", ".parquet", ".mat", ".ulg"):
        assert export(tmp_path / f"run{suffix}", sim.data).stat().st_size > 1000
    with pytest.raises(ValueError, match=r"unknown format '.txt' \(valid: .csv, .parquet, .mat, "
                                         r"\.ulg\)$"):
        export(tmp_path / "run.txt", sim.data)
    with pytest.raises(ImportError, match=r"pip install -e '.\[parquet\]' \(or pip install "
                                          r"no_such_module_here\)$"):
        optional("no_such_module_here", "parquet")


def test_the_export_command_and_a_campaign_s_runs_frame_to_parquet(tmp_path):
    import pandas
    out = tmp_path / "campaign"
    table = quadsil.campaign({"controllers": ["pid"], "noises": ["white"], "scales": [1.0],
                              "injections": ["actuator"], "seeds": 2, "duration": 2.0,
                              "params": ["quad_plant:reference_times=[0.0,0.5]"]},
                             out=out, engine="batch", progress=lambda line: None)
    [run_dir, _] = sorted((out / "runs").iterdir())
    done = run_python("-m", "run_analysis", "export", str(run_dir), str(tmp_path / "a.ulg"))
    assert done.returncode == 0 and done.stdout.strip() == str(tmp_path / "a.ulg")
    refused = run_python("-m", "run_analysis", "export", str(run_dir), str(tmp_path))
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1
    assert "is a folder" in refused.stderr
    table.runs_frame(window=0.5).to_parquet(tmp_path / "runs.parquet")
    back = pandas.read_parquet(tmp_path / "runs.parquet")
    assert len(back) == 8 and set(back["window_s"]) == {0.5}
    assert math.isfinite(back["iae"].sum())
